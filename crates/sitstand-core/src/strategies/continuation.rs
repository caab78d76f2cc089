//! Continuation in the cost weights: a problem solved at weights far from its
//! template's by short steps in `ln w`, each solve started from the first-order
//! prediction of the last (the implicit sensitivity of its optimum), with the
//! Newton polish that makes each optimum stationary enough for that prediction.
//! The fit's lower level (`studies::ioc`) and the `ddp` method's fitted presets
//! both reach their weights this way; weights are read and set by Table 2's names
//! on the cost's terms.

use crate::error::{Error, Result};
use crate::problems::sts::StsProblem;
use crate::solvers::ddp::{Ddp, DdpSettings, DdpSolution, DdpStatus, OptimalControlProblem};
use crate::solvers::sensitivity::{Polish, WeightDirection, polish, weight_sensitivity};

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
