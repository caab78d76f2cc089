//! An augmented-Lagrangian method whose inner solves are projected Newton steps
//! with the exact Hessian: the refinement that takes a DDP solution of a
//! state-constrained problem to a KKT point.
//!
//! Why: the augmented-Lagrangian DDP (ALTRO's scheme) stops its inner solves on
//! a relative cost change, its Gauss-Newton iLQR converges only linearly where
//! residuals are large, and it raises the penalty until the violation is small
//! (10⁹ on maximal assist b), so it ends at a feasible point that is not
//! stationary: maximal assist b 0.19 % above IPOPT's optimum
//! (docs/reproduction.md). Here:
//! - the multipliers restart at zero with a moderate penalty `μ₀ = ratio ×
//!   max(1, |J|)` (the DDP's own are estimates at a penalty so stiff that a
//!   step crossing a constraint's kink is useless);
//! - every inner solve is Newton on the augmented Lagrangian at fixed `(λ, μ)`
//!   with the exact stagewise Hessians (the sensitivity module's LQ problem:
//!   hyper-dual second derivatives, one Riccati pass per step), a
//!   Levenberg-Marquardt shift where it is indefinite, and the step applied as
//!   the feedback policy it is (an open-loop change of the first torques grows
//!   along an unstable rise: the cost's curvature in `u_0` is ~10¹³);
//! - the controls at a bound are held when their gradient pushes them out, or
//!   when their Newton step does (Bertsekas 1982's projected Newton: a released
//!   control whose step leaves the box would be clamped, and the model would say
//!   nothing of the clamped step; without this the inner solves stall);
//! - the multipliers follow the method of multipliers `λ ← max(0, λ + μ g)`,
//!   the penalty grows ×10 only when the violation did not fall by 4×
//!   (LANCELOT's rule, Conn, Gould & Toint 1991);
//! - the inner solves are inexact while the violation is large (decrement
//!   tolerance 10⁻³ × the last violation, from 10⁻⁶ down to a tenth of the
//!   final one): 25-30 % fewer Newton steps on the moderate cases;
//! - it ends on the KKT conditions: the Newton decrement `½ gᵀH⁻¹g` of the
//!   free controls (scale-free, unlike `max |∂J/∂u|`, which the stiff first
//!   knots keep at the cost's rounding floor), the violation, and
//!   complementarity `max λᵢ|gᵢ|` (what moving off the constraints could gain).

use super::ddp::{DdpSolution, DdpStatus, OptimalControlProblem};
use super::sensitivity::{
    At, Expansion, Hold, PolicyStep, bounds, decrement, diagonal_scale, expand_with,
    factorise_shifted, newton_step, policy_trial, rollout_cost,
};
use std::time::Instant;

/// When the refinement stops, and how it starts.
#[derive(Clone, Debug)]
pub struct AlNewtonSettings {
    /// Converged when the Newton decrement of the free controls is at most this
    /// × max(1, |J|) ...
    pub stationarity_tolerance: f64,
    /// ... the largest constraint value at most this ...
    pub constraint_tolerance: f64,
    /// ... and the largest `λᵢ |gᵢ|` at most this × max(1, |J|).
    pub complementarity_tolerance: f64,
    /// Cap on the augmented-Lagrangian outer iterations (multiplier and penalty updates).
    pub max_outer_iterations: usize,
    /// Newton steps per inner solve.
    pub max_inner_steps: usize,
    /// Penalty growth when the violation did not fall enough.
    pub penalty_factor: f64,
    /// Cap on the penalty `μ`.
    pub penalty_max: f64,
    /// The starting penalty relative to the start's cost, `μ₀ = this × max(1,
    /// |J|)`, with the multipliers at zero.
    pub penalty_ratio: f64,
}

impl Default for AlNewtonSettings {
    fn default() -> Self {
        AlNewtonSettings {
            stationarity_tolerance: 1e-9,
            constraint_tolerance: 1e-7,
            complementarity_tolerance: 1e-8,
            max_outer_iterations: 30,
            max_inner_steps: 40,
            penalty_factor: 10.0,
            penalty_max: 1e12,
            penalty_ratio: 1.0,
        }
    }
}

/// What one refinement did, besides the solution it returns.
#[derive(Clone, Debug, Default)]
pub struct AlNewtonReport {
    /// Outer iterations made (multiplier and penalty updates).
    pub outer_iterations: usize,
    /// Newton steps accepted, over all inner solves.
    pub newton_steps: usize,
    /// The Newton decrement of the free controls at the end.
    pub stationarity: f64,
    /// The largest `λᵢ |gᵢ|` at the end, relative to max(1, |J|).
    pub complementarity: f64,
    /// The largest constraint value `max(0, g)` at the end.
    pub violation: f64,
    /// Wall-clock time of the refinement (s).
    pub seconds: f64,
}

/// How an inner solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum InnerEnd {
    /// The Newton decrement met its tolerance.
    Stationary,
    /// No shift lowered the cost: the gradient is at the cost's rounding floor
    /// or the model is wrong.
    Stalled,
    StepCap,
}

/// The iterate of the refinement: trajectory, multipliers, penalty.
struct Iterate {
    x: Vec<f64>,
    u: Vec<f64>,
    lambda: Vec<f64>,
    mu: f64,
}

/// Refine `start` (a DDP solution of `problem` from `x0`) to a KKT point.
///
/// The status is `Converged` only when the three KKT tests hold;
/// `IterationLimit` at the outer cap; `ConstraintsUnmet` at the penalty cap;
/// `NumericalFailure` when an unconstrained problem's Newton steps stall above
/// the tolerance. The solution's gains and feedforward are those of the last
/// Newton step's Riccati pass (exact Hessian). An error when a derivative or
/// the start's rollout is not finite.
pub fn refine<P: OptimalControlProblem>(
    problem: &P,
    x0: &[f64],
    start: &DdpSolution,
    set: &AlNewtonSettings,
) -> Result<(DdpSolution, AlNewtonReport), String> {
    let t0 = Instant::now();
    let p = problem;
    let (ng, n) = (p.constraint_dim(), p.knots());
    let lambda = vec![0.0; (n + 1) * ng];
    let mu = set.penalty_ratio * start.cost.abs().max(1.0);
    let (x, _) =
        rollout_cost(p, x0, &start.u, &lambda, mu).ok_or("the start's rollout is not finite")?;
    let mut it = Iterate {
        x,
        u: start.u.clone(),
        lambda,
        mu,
    };
    let mut rep = AlNewtonReport::default();
    let mut prev_violation = f64::INFINITY;
    let mut status = DdpStatus::IterationLimit;
    while rep.outer_iterations < set.max_outer_iterations {
        rep.outer_iterations += 1;
        // inexact inner solves while the violation is large (the multipliers
        // are still far off, so a tight stationarity there buys nothing): the
        // decrement tolerance falls with the violation to a tenth of the final one
        let final_tol = 0.1 * set.stationarity_tolerance;
        let inner_tol = if ng == 0 {
            final_tol
        } else {
            (1e-3 * prev_violation).clamp(final_tol, 1e-6f64.max(final_tol))
        };
        let (stat, steps, end) = inner(p, x0, &mut it, inner_tol, set)?;
        rep.newton_steps += steps;
        rep.stationarity = stat;
        let plain = rollout_cost(p, x0, &it.u, &[], 1.0).map_or(f64::NAN, |r| r.1);
        let scale = plain.abs().max(1.0);
        let (viol, compl) = update_multipliers(p, &mut it);
        rep.violation = viol;
        rep.complementarity = compl;
        let stationary = stat <= set.stationarity_tolerance * scale;
        if stationary
            && viol <= set.constraint_tolerance
            && compl <= set.complementarity_tolerance * scale
        {
            status = DdpStatus::Converged;
            break;
        }
        if ng == 0 {
            // nothing for an outer loop to change
            status = DdpStatus::NumericalFailure(format!(
                "the Newton steps {} with a decrement of {stat:.1e} (tolerance {:.1e})",
                if end == InnerEnd::Stalled {
                    "stalled"
                } else {
                    "reached their cap"
                },
                set.stationarity_tolerance * scale
            ));
            break;
        }
        if viol > 0.25 * prev_violation && viol > set.constraint_tolerance {
            if it.mu >= set.penalty_max {
                status = DdpStatus::ConstraintsUnmet { violation: viol };
                break;
            }
            it.mu = (it.mu * set.penalty_factor).min(set.penalty_max);
        }
        prev_violation = viol;
    }
    let (feedforward, gains) = policy_at(p, &it)?;
    let cost = rollout_cost(p, x0, &it.u, &[], 1.0).map_or(f64::NAN, |r| r.1);
    rep.seconds = t0.elapsed().as_secs_f64();
    let sol = DdpSolution {
        status,
        x: it.x,
        u: it.u,
        feedforward,
        gains,
        cost,
        iterations: start.iterations + rep.newton_steps,
        outer_iterations: start.outer_iterations + rep.outer_iterations,
        cost_history: start.cost_history.clone(),
        step_history: start.step_history.clone(),
        constraint_violation: rep.violation,
        gradient: rep.stationarity,
        regularization: 0.0,
        seconds: start.seconds + rep.seconds,
        phase_seconds: start.phase_seconds,
        multipliers: it.lambda,
        penalty: it.mu,
    };
    Ok((sol, rep))
}

/// The multiplier update `λ ← max(0, λ + μ g)` at the iterate, and the KKT
/// measures there: the largest violation and `max λᵢ |gᵢ|` (new multipliers).
fn update_multipliers<P: OptimalControlProblem>(p: &P, it: &mut Iterate) -> (f64, f64) {
    let (nx, ng, n) = (p.state_dim(), p.constraint_dim(), p.knots());
    let mut s = p.scratch::<f64>();
    let mut g = vec![0.0; ng];
    let (mut viol, mut compl) = (0.0f64, 0.0f64);
    for k in 1..=n {
        p.constraints(&mut s, k, &it.x[k * nx..(k + 1) * nx], &mut g);
        for i in 0..ng {
            let l = &mut it.lambda[k * ng + i];
            *l = (*l + it.mu * g[i]).max(0.0);
            viol = viol.max(g[i]);
            compl = compl.max(*l * g[i].abs());
        }
    }
    (viol.max(0.0), compl)
}

/// The feedforward and gains of a Newton step at the iterate (exact Hessian,
/// controls held as the step holds them), `N × nu` and `N × nu × nx`.
fn policy_at<P: OptimalControlProblem>(
    p: &P,
    it: &Iterate,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let at = At {
        x: &it.x,
        u: &it.u,
        lambda: &it.lambda,
        mu: it.mu,
    };
    let e = expand_with(p, &at, Hold::PushedOut)?;
    let (_, kff) = newton_step(&e, nx, nu);
    let gains = e
        .factors
        .iter()
        .flat_map(|f| f.gain.iter().copied())
        .collect();
    Ok((kff, gains))
}

/// Projected Newton on the augmented Lagrangian at fixed `(λ, μ)`, with a
/// Levenberg-Marquardt shift of every `Q_uu` (the exact Hessian is indefinite
/// at knots where the costates weigh the dynamics' curvature). Steps until the
/// Newton decrement is at most `tolerance` × max(1, |L|), no shift lowers the
/// cost, or the step cap. Returns the decrement, the steps taken and how it
/// ended.
fn inner<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    it: &mut Iterate,
    tolerance: f64,
    set: &AlNewtonSettings,
) -> Result<(f64, usize, InnerEnd), String> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let mut cost = rollout_cost(p, x0, &it.u, &it.lambda, it.mu)
        .map(|r| r.1)
        .ok_or("the rollout is not finite")?;
    let mut steps = 0;
    let mut shift = 0.0f64;
    loop {
        let at = At {
            x: &it.x,
            u: &it.u,
            lambda: &it.lambda,
            mu: it.mu,
        };
        let mut e = expand_with(p, &at, Hold::PushedOut)?;
        let (du0, _) = newton_step(&e, nx, nu);
        let dec = decrement(&e, &du0, nx, nu);
        if dec <= tolerance * cost.abs().max(1.0) {
            return Ok((dec, steps, InnerEnd::Stationary));
        }
        if steps >= set.max_inner_steps {
            return Ok((dec, steps, InnerEnd::StepCap));
        }
        steps += 1;
        match shifted_step(p, x0, it, &mut e, &mut shift, cost)? {
            Some(c) => cost = c,
            None => return Ok((dec, steps, InnerEnd::Stalled)),
        }
    }
}

/// One Levenberg-Marquardt step from the expansion `e`: the shift raised ×10
/// until the shifted `Q_uu` are positive definite and the policy's rollout
/// lowers the augmented Lagrangian, then lowered ÷3. The new cost, or none
/// when twenty shifts gave no decrease (the iterate is left as it was).
fn shifted_step<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    it: &mut Iterate,
    e: &mut Expansion,
    shift: &mut f64,
    cost: f64,
) -> Result<Option<f64>, String> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let (lo, hi) = bounds(p);
    let diag = diagonal_scale(e, nx, nu);
    let base_held = e.held.clone();
    for _ in 0..20 {
        e.held.clone_from(&base_held);
        let Some(kff) = held_step(e, &it.u, (&lo, &hi), *shift, nx, nu)? else {
            *shift = (*shift * 10.0).max(1e-8 * diag);
            continue;
        };
        let step = PolicyStep {
            factors: &e.factors,
            kff: &kff,
            alpha: 1.0,
            bounds: (&lo, &hi),
        };
        if let Some((xt, ut, c)) = policy_trial(p, x0, (&it.x, &it.u), &step, &it.lambda, it.mu)
            && c < cost
        {
            (it.x, it.u) = (xt, ut);
            *shift /= 3.0;
            return Ok(Some(c));
        }
        *shift = (*shift * 10.0).max(1e-8 * diag);
    }
    Ok(None)
}

/// The feedforward of the LQ step at `shift`, its held set grown by the
/// released controls whose step leaves the box (up to three rounds); none when
/// a shifted `Q_uu` is not positive definite.
fn held_step(
    e: &mut Expansion,
    u: &[f64],
    (lo, hi): (&[f64], &[f64]),
    shift: f64,
    nx: usize,
    nu: usize,
) -> Result<Option<Vec<f64>>, String> {
    let mut step = None;
    for round in 0..4 {
        let (factors, reg) = factorise_shifted(&e.data, &e.held, nx, nu, shift)?;
        if !reg.0.is_empty() {
            return Ok(None);
        }
        e.factors = factors;
        let (du, kff) = newton_step(e, nx, nu);
        let mut changed = false;
        for i in 0..u.len() {
            let tol = 1e-10 * (1.0 + u[i].abs());
            let out = (u[i] <= lo[i] + tol && du[i] < 0.0) || (u[i] >= hi[i] - tol && du[i] > 0.0);
            if out && !e.held[i] {
                e.held[i] = true;
                changed = true;
            }
        }
        step = Some(kff);
        if !changed || round == 3 {
            break;
        }
    }
    Ok(step)
}
