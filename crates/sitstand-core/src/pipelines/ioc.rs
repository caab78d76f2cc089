//! Inverse optimal control (seed 003 §2.5, eq. 7): the cost weights of the
//! sit-to-stand problem identified from recorded motion by a bilevel fit.
//!
//! The lower level is the `ddp` pipeline's problem ([`super::ddp::setup`]) for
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

use super::ddp::Setup;
use crate::error::{Error, Result};
use crate::problems::sts::{StsProblem, StsScratch};
use crate::solvers::bounded_lm::Residuals;
use crate::solvers::ddp::{Ddp, DdpSettings, DdpSolution, DdpStatus, OptimalControlProblem};
use crate::solvers::sensitivity::{Polish, WeightDirection, polish, weight_sensitivity};
use num_dual::Dual64;
use rayon::prelude::*;
use std::sync::Mutex;

/// The weights a fit can identify, as `[fit]` names them: Table 2's
/// ([`crate::papers::geravand2016::WEIGHT_NAMES`]).
pub use crate::papers::geravand2016::WEIGHT_NAMES;

/// The value of a named weight in `p` (Table 2 units), read from the cost's
/// terms ([`StsProblem::weight`]); `w_body` the body weight (N), which must be
/// the problem's own ([`StsProblem::body_weight`]).
pub fn get_weight(p: &StsProblem, name: &str, w_body: f64) -> Option<f64> {
    debug_assert_eq!(w_body, p.body_weight(), "the problem's body weight");
    p.weight(name)
}

/// Sets a named weight in `p` on the cost's terms, in place
/// ([`StsProblem::set_weight`]: nothing to rebuild); false for an unknown name.
/// The arm joints take the hip's effort weight, as in the `ddp` pipeline.
/// `w_body` as in [`get_weight`].
pub fn set_weight(p: &mut StsProblem, name: &str, value: f64, w_body: f64) -> bool {
    debug_assert_eq!(w_body, p.body_weight(), "the problem's body weight");
    p.set_weight(name, value)
}

/// Every residual weight of a problem: running `N × nr`, then terminal.
fn all_weights(p: &StsProblem) -> (Vec<f64>, Vec<f64>) {
    let (n, nr, nt) = (p.knots(), p.running_dim(), p.terminal_dim());
    let mut running = vec![0.0; n * nr];
    for k in 0..n {
        p.running_weights(k, &mut running[k * nr..(k + 1) * nr]);
    }
    let mut terminal = vec![0.0; nt];
    p.terminal_weights(&mut terminal);
    (running, terminal)
}

/// `∂w/∂(log θ)` of every residual weight for the named weight θ at its value in
/// `p`: the residual weights are linear in θ, so the difference between the
/// problem with θ = 1 and θ = 0 is `∂w/∂θ` exactly.
pub fn weight_direction(p: &StsProblem, name: &str, w_body: f64) -> Result<WeightDirection> {
    let theta = get_weight(p, name, w_body)
        .ok_or_else(|| Error::Numerical(format!("no weight `{name}`")))?;
    let at = |v: f64| -> Result<(Vec<f64>, Vec<f64>)> {
        let mut q = p.clone();
        set_weight(&mut q, name, v, w_body);
        Ok(all_weights(&q))
    };
    let (r1, t1) = at(1.0)?;
    let (r0, t0) = at(0.0)?;
    Ok(WeightDirection {
        running: r1.iter().zip(&r0).map(|(a, b)| theta * (a - b)).collect(),
        terminal: t1.iter().zip(&t0).map(|(a, b)| theta * (a - b)).collect(),
    })
}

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

/// The lower-level settings of a fit: the scenario's, with the DDP stopped
/// at a relative cost change of 1e-8 and the rest left to [`lower_solve`]'s
/// Newton polish. Gauss-Newton iLQR converges linearly on the chair rise: at
/// 1e-8 it stops with `|∇_u L|` near 10⁵, where the costates are wrong and the
/// implicit Jacobian would be off by 10 to 1000× (docs/ioc.md); five Newton
/// steps applied as a feedback policy take the Newton decrement from there to
/// 10⁻²⁰ of the cost, and the Jacobian agrees with finite differences of whole
/// solves to 10⁻⁵. Until 2026-12-18 the DDP ran to 1e-14 (about 280
/// iterations per warm-started solve instead of about 20) because the polish
/// stepped open loop and failed from farther away.
pub fn lower_settings(base: &DdpSettings) -> DdpSettings {
    DdpSettings {
        cost_tolerance: 1e-8,
        gradient_tolerance: 1e-9,
        max_iterations: base.max_iterations.max(3000),
        ..base.clone()
    }
}

/// Newton steps after a lower-level solve, and the Newton decrement (relative
/// to the cost) they aim at: near rounding, so that the optimality conditions
/// the sensitivity differentiates hold. The steps converge quadratically
/// (10⁻¹² to 10⁻²⁰ in one step on the chair rise), so the tolerance rarely
/// costs a step.
pub(crate) const POLISH_STEPS: usize = 8;
/// The relative cost change the polish's Newton steps stop at: near rounding.
pub const POLISH_TOLERANCE: f64 = 1e-14;

/// The relative cost change the DDP resumes to when the polish does not reach
/// [`POLISH_TOLERANCE`] from its first stop (the former lower level).
const FALLBACK_COST_TOLERANCE: f64 = 1e-14;
/// The largest Newton decrement (relative to the cost) a solve may end with
/// and still count: above it the optimality conditions the sensitivity
/// differentiates do not hold. On the quasi-static rise of STS_SB subject1
/// (3.3 s) the DDP "converges" on its relative cost change with `|∇_u L|`
/// near 10¹⁵ and the polish cannot recover it: the implicit gradient there
/// was −19.9 against 0.012 by central differences (docs/validation.md).
const STATIONARY_DECREMENT: f64 = 1e-10;
/// Each resumed DDP stops at this factor of the last one's tolerance.
const FALLBACK_FACTOR: f64 = 1e-2;

/// One lower-level solve as the fit does it: the DDP at `settings` (see
/// [`lower_settings`]) from the controls `warm`, then the Newton polish; when
/// the polish stops short of its tolerance (the DDP stopped too far from the
/// optimum for Newton steps), the DDP resumes from the polished controls at a
/// relative cost change 100× smaller (down to 1e-14), and the polish runs
/// again. Returns the solution (its `iterations` the DDP's over every run)
/// and the last polish; an error when a DDP run ends unusable ([`usable`]),
/// a derivative is not finite, or the last polish ends above
/// `STATIONARY_DECREMENT` (1e-10).
pub fn lower_solve(
    p: &StsProblem,
    x0: &[f64],
    warm: &[f64],
    settings: &DdpSettings,
) -> std::result::Result<(DdpSolution, Polish), String> {
    let mut sol = Ddp::new(p, settings.clone()).solve(x0, warm);
    if !usable(&sol.status) {
        return Err(format!("lower level {:?}", sol.status));
    }
    let mut pol = polish(p, x0, &mut sol, POLISH_STEPS, POLISH_TOLERANCE)?;
    let mut tolerance = settings.cost_tolerance;
    while pol.decrement > POLISH_TOLERANCE && tolerance > FALLBACK_COST_TOLERANCE {
        tolerance = (tolerance * FALLBACK_FACTOR).max(FALLBACK_COST_TOLERANCE);
        let tight = DdpSettings {
            cost_tolerance: tolerance,
            ..settings.clone()
        };
        let first = sol.iterations;
        let steps = pol.steps;
        let mut again = Ddp::new(p, tight).solve(x0, &sol.u);
        if !usable(&again.status) {
            return Err(format!("lower level (resumed) {:?}", again.status));
        }
        pol = polish(p, x0, &mut again, POLISH_STEPS, POLISH_TOLERANCE)?;
        pol.steps += steps;
        again.iterations += first;
        sol = again;
    }
    if pol.decrement > STATIONARY_DECREMENT {
        // the DDP's stop (a relative cost change) was met far from a stationary
        // point: the sensitivity of such a point is not the optimum's
        return Err(format!(
            "lower level not stationary: Newton decrement {:.1e} of the cost \
             after the DDP to {FALLBACK_COST_TOLERANCE:.0e} and {} Newton steps",
            pol.decrement, pol.steps
        ));
    }
    Ok((sol, pol))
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

/// Whether a solve ended at an optimum the sensitivity can use: converged, or
/// stopped at the noise floor of its cost.
pub(crate) fn usable(status: &DdpStatus) -> bool {
    match status {
        DdpStatus::Converged => true,
        DdpStatus::NumericalFailure(why) => why.starts_with("no step decreases the cost"),
        _ => false,
    }
}

/// A solve and its sensitivity in the weights: what predicts the optimum at
/// nearby weights to first order.
#[derive(Clone, Debug)]
pub struct Predictor {
    /// The log-weights solved at.
    pub logw: Vec<f64>,
    /// The lower level's optimum there.
    pub sol: DdpSolution,
    /// `∂x*/∂ ln θ_p` and `∂u*/∂ ln θ_p` per identified weight.
    pub dx: Vec<Vec<f64>>,
    /// `∂u*/∂ ln θ_p` per identified weight.
    pub du: Vec<Vec<f64>>,
}

impl Predictor {
    /// `sol`, solved at `logw` in the named weights, with its sensitivity.
    pub fn at(
        p: &StsProblem,
        sol: DdpSolution,
        names: &[String],
        logw: &[f64],
        w_body: f64,
    ) -> std::result::Result<Self, String> {
        let dirs = names
            .iter()
            .map(|n| weight_direction(p, n, w_body).map_err(|e| e.to_string()))
            .collect::<std::result::Result<Vec<_>, String>>()?;
        let sens = weight_sensitivity(p, &sol, &dirs)?;
        Ok(Predictor {
            logw: logw.to_vec(),
            sol,
            dx: sens.dx,
            du: sens.du,
        })
    }
}

/// The warm start of a solve at `logw` from a solve near it: the first-order
/// prediction `x̂ = x* + Σ ∂x*/∂ ln θ_p Δ_p`, `û` likewise, rolled out on `p`
/// as the policy `u_k = û_k + K_k (x_k − x̂_k)` (`K` the DDP gains the solve
/// carries: its last DDP run's, possibly a few solves back when Newton steps
/// alone finished the later ones; any stabilising gain serves), clamped to the
/// box; its states, controls and cost. None when that rollout is not
/// finite. Why: a step of the upper level moves every knot of the rise, and
/// from the previous optimum (the prediction of order zero) the DDP converged
/// linearly over hundreds of iterations; the prediction's error is of second
/// order in the step. Why a policy: the rise is unstable, so the predicted
/// controls applied open loop drift from the predicted states.
pub fn predicted_warm_start(
    p: &StsProblem,
    x0: &[f64],
    pred: &Predictor,
    logw: &[f64],
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let sol = &pred.sol;
    if sol.gains.len() != sol.u.len() * nx || logw.len() != pred.du.len() {
        return None;
    }
    let delta: Vec<f64> = logw.iter().zip(&pred.logw).map(|(a, b)| a - b).collect();
    let shift = |base: &[f64], d: &[Vec<f64>]| -> Vec<f64> {
        let mut v = base.to_vec();
        for (dp, step) in d.iter().zip(&delta) {
            v.iter_mut().zip(dp).for_each(|(a, b)| *a += b * step);
        }
        v
    };
    let (xh, uh) = (shift(&sol.x, &pred.dx), shift(&sol.u, &pred.du));
    let (lo, hi) = crate::solvers::sensitivity::bounds(p);
    let mut u = uh.clone();
    let policy = |k: usize, xk: &[f64], uk: &mut [f64]| {
        let g = &sol.gains[k * nu * nx..(k + 1) * nu * nx];
        for a in 0..nu {
            let i = k * nu + a;
            let mut v = uh[i];
            for j in 0..nx {
                v += g[a * nx + j] * (xk[j] - xh[k * nx + j]);
            }
            uk[a] = v.clamp(lo[i], hi[i]);
        }
    };
    let (x, cost) =
        crate::solvers::sensitivity::rollout_policy_cost(p, x0, &mut u, policy, &[], 1.0)?;
    Some((x, u, cost))
}

/// [`lower_solve`] at log-weights `logw` near a solve `near`: from the
/// [`predicted_warm_start`] when it rolls out to a lower cost than the
/// previous optimum does at these weights (it should, by second order); and,
/// for a problem without hard constraints (whose multipliers would move with
/// the weights), the Newton polish first, straight from the prediction, the
/// DDP only when that stops short of [`POLISH_TOLERANCE`]. On the measured
/// rises the prediction lands within about 0.05 % of the new optimum's cost,
/// where the DDP still took 30-600 iterations to reach its 10⁻⁸ stop and the
/// Newton steps take two to five.
pub fn lower_solve_near(
    p: &StsProblem,
    x0: &[f64],
    near: &Predictor,
    logw: &[f64],
    settings: &DdpSettings,
) -> std::result::Result<(DdpSolution, Polish), String> {
    use crate::solvers::sensitivity::rollout_cost;
    let plain = rollout_cost(p, x0, &near.sol.u, &[], 1.0);
    let plain_cost = plain.as_ref().map_or(f64::INFINITY, |(_, c)| *c);
    let (x, warm, cost) = match (predicted_warm_start(p, x0, near, logw), plain) {
        (Some((x, u, c)), _) if c < plain_cost => (x, u, c),
        (_, Some((x, c))) => (x, near.sol.u.clone(), c),
        (_, None) => return lower_solve(p, x0, &near.sol.u, settings),
    };
    if p.constraint_dim() > 0 {
        return lower_solve(p, x0, &warm, settings);
    }
    let mut sol = DdpSolution {
        status: DdpStatus::Converged,
        x,
        u: warm,
        cost,
        iterations: 0,
        outer_iterations: 0,
        cost_history: vec![],
        step_history: vec![],
        constraint_violation: 0.0,
        multipliers: vec![],
        penalty: 1.0,
        ..near.sol.clone()
    };
    let first = polish(p, x0, &mut sol, POLISH_STEPS, POLISH_TOLERANCE)?;
    if first.decrement <= POLISH_TOLERANCE {
        return Ok((sol, first));
    }
    // short of it: the DDP from where the steps got to (the polish keeps its
    // iterate of lowest cost, so never worse than the prediction)
    let (s2, mut p2) = lower_solve(p, x0, &sol.u, settings)?;
    p2.steps += first.steps;
    Ok((s2, p2))
}

/// The longest step in any `ln w` of [`solve_by_continuation`]: the upper
/// level's trust radius, where the predicted warm starts are known to work.
pub(crate) const CONTINUATION_STEP: f64 = 0.5;

/// A problem solved at the weights `target` (Table 2 units) by continuation:
/// cold from `u0` at the problem's own weights (the template's), then along
/// the straight line in `ln w` in steps of at most [`CONTINUATION_STEP`], each
/// solve started from the prediction of the last ([`lower_solve_near`]). This
/// is how the fit itself reaches its weights (from the template, by short
/// steps); a cold solve far from the template can fail or land on another
/// optimum (STS_SB subject4 at the natural fit's weights: the DDP at its
/// 3000-iteration cap). `p` is left at `target`. Returns the solution, the
/// last polish and the number of steps.
pub fn solve_by_continuation(
    p: &mut StsProblem,
    (x0, u0): (&[f64], &[f64]),
    w_body: f64,
    target: &[(String, f64)],
    settings: &DdpSettings,
) -> std::result::Result<(DdpSolution, Polish, usize), String> {
    let names: Vec<String> = target.iter().map(|(n, _)| n.clone()).collect();
    let start: Vec<f64> = names
        .iter()
        .map(|n| {
            get_weight(p, n, w_body)
                .filter(|w| *w > 0.0)
                .map(f64::ln)
                .ok_or_else(|| format!("no positive weight `{n}` in the template"))
        })
        .collect::<std::result::Result<_, _>>()?;
    let end: Vec<f64> = target.iter().map(|(_, v)| v.ln()).collect();
    if end.iter().any(|v| !v.is_finite()) {
        return Err("a target weight is not positive".into());
    }
    let span = start
        .iter()
        .zip(&end)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let steps = (span / CONTINUATION_STEP).ceil() as usize;
    let (mut sol, mut pol) = lower_solve(p, x0, u0, settings)?;
    let mut at = start.clone();
    for i in 1..=steps {
        let near = Predictor::at(p, sol, &names, &at, w_body)?;
        let f = i as f64 / steps as f64;
        at = start
            .iter()
            .zip(&end)
            .map(|(a, b)| a + f * (b - a))
            .collect();
        for (n, lw) in names.iter().zip(&at) {
            set_weight(p, n, lw.exp(), w_body);
        }
        (sol, pol) = lower_solve_near(p, x0, &near, &at, settings)?;
    }
    Ok((sol, pol, steps))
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
