//! Inverse optimal control (seed 003 §2.5, eq. 7): the cost weights of the
//! sit-to-stand problem identified from recorded motion by a bilevel fit.
//!
//! The lower level is the `ddp` pipeline's problem ([`crate::methods::ddp::setup`]) for
//! each recorded trial, its horizon the recording's duration, solved by DDP and
//! warm-started from the previous accepted solve of the same trial. The upper
//! level is weighted least squares of recorded minus predicted CoM path and/or
//! joint angles on normalised time, over the log of the chosen weights within
//! their boxes, by bounded Levenberg-Marquardt ([`crate::solvers::bounded_lm`]).
//! Its Jacobian comes from the implicit sensitivity of each lower-level optimum
//! ([`crate::solvers::sensitivity`]), not from finite differences of solves.
//!
//! The optimum of the lower level does not change when every weight is scaled
//! by one factor: one weight (`reference`) is held at the template's value and
//! fixes the scale. The box of a weight defaults to 10⁻² to 10² times the
//! template's value: the seed's footnote prints "W_i·10⁻² to W_i·10⁻²", read as
//! a typo for that (docs/reproduction.md).

use crate::problems::sts::{StsProblem, StsScratch};
use crate::solvers::bounded_lm::Residuals;
use crate::solvers::ddp::{DdpSettings, DdpSolution, OptimalControlProblem};
use crate::strategies::Setup;
use crate::strategies::continuation::{Predictor, lower_solve, lower_solve_near, set_weight};
use num_dual::Dual64;
use rayon::prelude::*;
use std::sync::Mutex;

/// The weights a fit can identify, as `[fit]` names them: Table 2's
/// ([`crate::papers::geravand2016::WEIGHT_NAMES`]).
pub use crate::papers::geravand2016::WEIGHT_NAMES;

/// What is fitted of a trial, on normalised time `s ∈ [0, 1]` (the model's
/// frame: origin at the ankle, the person facing −x).
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// The samples' normalised times, in `[0, 1]`.
    pub s: Vec<f64>,
    /// CoM `(x, y)` per sample (m).
    pub com: Option<Vec<[f64; 2]>>,
    /// Joint angles per sample (rad), one per joint.
    pub angles: Option<Vec<Vec<f64>>>,
}

/// One recorded trial and the problem that predicts it.
pub struct Trial {
    /// The trial's name (its file stem, or `<subject>_<strategy>`).
    pub name: String,
    /// The DDP problem that predicts it, at the current weights.
    pub setup: Setup,
    /// The recorded samples it is fitted to.
    pub target: Target,
    /// The subject's weight `m g` (N), which scales the final-state weights.
    pub w_body: f64,
}

/// Weights of the upper level's residuals: per m of CoM, per rad of angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DataWeights {
    /// Weight of a CoM residual, per m.
    pub com: f64,
    /// Weight of a joint-angle residual, per rad.
    pub angles: f64,
}

/// The predicted outputs of a trial at the samples, and their Jacobian in the
/// states: `(values, rows of ∂y/∂x_k by knot)`. Linear interpolation between
/// knots on `s N`.
struct Outputs {
    values: Vec<f64>,
    /// Per output: `(knot, weight, ∂y/∂x at that knot (nx))`, two knots each.
    grads: Vec<[(usize, f64); 2]>,
    /// Per knot: CoM `[x, y]` and its `∂/∂q` (`2 × nq`).
    com: Vec<([f64; 2], Vec<f64>)>,
}

/// CoM of pose `q` and its Jacobian (`2 × nq`, row-major) by dual numbers.
fn com_and_jacobian(p: &StsProblem, s: &mut StsScratch<Dual64>, q: &[f64]) -> ([f64; 2], Vec<f64>) {
    let n = q.len();
    let mut jac = vec![0.0; 2 * n];
    let mut c0 = [0.0; 2];
    for j in 0..n {
        let qd: Vec<Dual64> = (0..n)
            .map(|i| {
                if i == j {
                    Dual64::from(q[i]).derivative()
                } else {
                    Dual64::from(q[i])
                }
            })
            .collect();
        let c = p.com(s, &qd);
        c0 = [c[0].re, c[1].re];
        jac[j] = c[0].eps;
        jac[n + j] = c[1].eps;
    }
    (c0, jac)
}

/// The samples' knot pair and weights.
fn bracket(s: f64, n: usize) -> [(usize, f64); 2] {
    let t = (s * n as f64).clamp(0.0, n as f64);
    let k = (t.floor() as usize).min(n.saturating_sub(1));
    let w = t - k as f64;
    [(k, 1.0 - w), (k + 1, w)]
}

fn outputs(trial: &Trial, sol: &DdpSolution, dw: DataWeights) -> Outputs {
    let p = &trial.setup.problem;
    let (nx, n, nq) = (p.state_dim(), p.knots(), p.nq());
    let mut s = p.scratch::<Dual64>();
    let com: Vec<([f64; 2], Vec<f64>)> = (0..=n)
        .map(|k| com_and_jacobian(p, &mut s, &sol.x[k * nx..k * nx + nq]))
        .collect();
    let mut values = vec![];
    let mut grads = vec![];
    let (sc, sa) = (dw.com.sqrt(), dw.angles.sqrt());
    for (j, &sj) in trial.target.s.iter().enumerate() {
        let b = bracket(sj, n);
        if let Some(c) = &trial.target.com {
            for axis in 0..2 {
                let pred: f64 = b.iter().map(|&(k, w)| w * com[k].0[axis]).sum();
                values.push(sc * (pred - c[j][axis]));
                grads.push(b);
            }
        }
        if let Some(a) = &trial.target.angles {
            for q in 0..nq {
                let pred: f64 = b.iter().map(|&(k, w)| w * sol.x[k * nx + q]).sum();
                values.push(sa * (pred - a[j][q]));
                grads.push(b);
            }
        }
    }
    Outputs { values, grads, com }
}

/// `∂(residual)/∂(log θ_p)` of the outputs from the state sensitivities `dx_p`.
fn output_jacobian(trial: &Trial, out: &Outputs, dx: &[Vec<f64>], dw: DataWeights) -> Vec<f64> {
    let p = &trial.setup.problem;
    let (nx, nq) = (p.state_dim(), p.nq());
    let np = dx.len();
    let m = out.values.len();
    let mut jac = vec![0.0; m * np];
    let (sc, sa) = (dw.com.sqrt(), dw.angles.sqrt());
    let per_sample = 2 * usize::from(trial.target.com.is_some())
        + nq * usize::from(trial.target.angles.is_some());
    for row in 0..m {
        let within = row % per_sample.max(1);
        for (pi, d) in dx.iter().enumerate() {
            let mut v = 0.0;
            for &(k, w) in &out.grads[row] {
                if w == 0.0 {
                    continue;
                }
                let dxk = &d[k * nx..k * nx + nq];
                let dy = if trial.target.com.is_some() && within < 2 {
                    let jc = &out.com[k].1[within * nq..(within + 1) * nq];
                    sc * jc.iter().zip(dxk).map(|(a, b)| a * b).sum::<f64>()
                } else {
                    let q = within - 2 * usize::from(trial.target.com.is_some());
                    sa * dxk[q]
                };
                v += w * dy;
            }
            jac[row * np + pi] = v;
        }
    }
    jac
}

/// How one lower-level solve ended, for the report.
#[derive(Clone, Debug, Default)]
pub struct LowerStats {
    /// Lower-level solves.
    pub solves: usize,
    /// Solves that ended without a usable optimum.
    pub failures: usize,
    /// DDP iterations over every solve.
    pub iterations: usize,
    /// Newton steps of the polish after the DDP, over every solve.
    pub newton_steps: usize,
    /// The last failure's message.
    pub last_failure: Option<String>,
}

/// The standard deviation of the noise on each upper-level residual of a
/// trial (in the residual's weighted units) when the CoM samples carry noise
/// `sd[0]` (m) and the angles `sd[1]` (rad), the start excepted: the row order
/// of [`outputs`].
pub(crate) fn row_noise(trial: &Trial, data: DataWeights, sd: [f64; 2]) -> Vec<f64> {
    let nq = trial.setup.problem.nq();
    let mut out = vec![];
    for j in 0..trial.target.s.len() {
        let on = if j == 0 { 0.0 } else { 1.0 };
        if trial.target.com.is_some() {
            out.extend([on * data.com.sqrt() * sd[0]; 2]);
        }
        if trial.target.angles.is_some() {
            out.extend(std::iter::repeat_n(on * data.angles.sqrt() * sd[1], nq));
        }
    }
    out
}

/// One trial's state across upper-level evaluations.
struct TrialState {
    /// The last and the accepted solves with their sensitivities (the next
    /// solve's start; before the first is accepted, the template's controls).
    last: Option<Predictor>,
    accepted: Option<Predictor>,
}

/// The upper level's residuals: every trial solved at the weights, in parallel.
pub struct FitProblem<'a> {
    /// The trials, their problems set to the weights last evaluated.
    pub trials: &'a mut [Trial],
    /// The identified weights, by name, in the parameters' order (`ln w`).
    pub names: Vec<String>,
    /// The residuals' weights.
    pub data: DataWeights,
    /// The lower level's DDP settings ([`lower_settings`]).
    pub settings: DdpSettings,
    states: Vec<Mutex<TrialState>>,
    /// The lower level's solves so far.
    pub stats: LowerStats,
    /// Called after every trial solve (a progress bar).
    pub tick: &'a (dyn Fn() + Sync),
}

impl<'a> FitProblem<'a> {
    /// The upper level over `trials` in the weights `names`, no solve yet;
    /// `tick` is called after every trial solve.
    pub fn new(
        trials: &'a mut [Trial],
        names: Vec<String>,
        data: DataWeights,
        settings: DdpSettings,
        tick: &'a (dyn Fn() + Sync),
    ) -> Self {
        let states = trials
            .iter()
            .map(|_| {
                Mutex::new(TrialState {
                    last: None,
                    accepted: None,
                })
            })
            .collect();
        FitProblem {
            trials,
            names,
            data,
            settings,
            states,
            stats: LowerStats::default(),
            tick,
        }
    }

    /// The accepted solutions, per trial.
    pub fn solutions(&self) -> Vec<Option<DdpSolution>> {
        self.states
            .iter()
            .map(|s| {
                s.lock()
                    .map(|s| s.accepted.as_ref().map(|a| a.sol.clone()))
                    .unwrap_or(None)
            })
            .collect()
    }
}

/// What a trial solve needs of the fit besides the trial.
struct Lower<'a> {
    names: &'a [String],
    data: DataWeights,
    settings: &'a DdpSettings,
    tick: &'a (dyn Fn() + Sync),
}

/// Solve one trial at log-weights `logw`, warm-started from its last accepted
/// solve: residuals, Jacobian, DDP iterations and Newton steps.
fn solve_trial(
    lower: &Lower<'_>,
    trial: &mut Trial,
    state: &Mutex<TrialState>,
    logw: &[f64],
) -> std::result::Result<(Vec<f64>, Vec<f64>, usize, usize), String> {
    for (name, lw) in lower.names.iter().zip(logw) {
        set_weight(&mut trial.setup.problem, name, lw.exp(), trial.w_body);
    }
    let p = &trial.setup.problem;
    let x0 = &trial.setup.x0;
    let accepted = state.lock().map_err(|e| e.to_string())?.accepted.clone();
    let solved = match &accepted {
        Some(a) => lower_solve_near(p, x0, a, logw, lower.settings),
        None => lower_solve(p, x0, &trial.setup.u0, lower.settings),
    };
    (lower.tick)();
    let (sol, pol) = solved.map_err(|e| format!("{}: {e}", trial.name))?;
    let its = sol.iterations;
    let out = outputs(trial, &sol, lower.data);
    let pred = Predictor::at(p, sol, lower.names, logw, trial.w_body)
        .map_err(|e| format!("{}: {e}", trial.name))?;
    let jac = output_jacobian(trial, &out, &pred.dx, lower.data);
    state.lock().map_err(|e| e.to_string())?.last = Some(pred);
    Ok((out.values, jac, its, pol.steps))
}

impl Residuals for FitProblem<'_> {
    fn evaluate(&mut self, logw: &[f64]) -> std::result::Result<(Vec<f64>, Vec<f64>), String> {
        let lower = Lower {
            names: &self.names,
            data: self.data,
            settings: &self.settings,
            tick: self.tick,
        };
        // the trials are independent: one rayon task each (the DDP's own knots
        // run in parallel inside)
        let outs: Vec<_> = self
            .trials
            .par_iter_mut()
            .zip(self.states.par_iter())
            .map(|(t, s)| solve_trial(&lower, t, s, logw))
            .collect();
        let mut r = vec![];
        let mut j = vec![];
        let mut err = None;
        for o in outs {
            self.stats.solves += 1;
            match o {
                Ok((rv, jv, its, steps)) => {
                    self.stats.iterations += its;
                    self.stats.newton_steps += steps;
                    r.extend(rv);
                    j.extend(jv);
                }
                Err(e) => {
                    self.stats.failures += 1;
                    self.stats.last_failure = Some(e.clone());
                    err = Some(e);
                }
            }
        }
        match err {
            Some(e) => Err(e),
            None => Ok((r, j)),
        }
    }

    fn accept(&mut self) {
        for s in &self.states {
            if let Ok(mut s) = s.lock()
                && let Some(pred) = s.last.take()
            {
                s.accepted = Some(pred);
            }
        }
    }
}
