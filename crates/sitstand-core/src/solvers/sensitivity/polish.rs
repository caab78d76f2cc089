//! Newton polishing of a DDP solution with the exact Hessian of the Lagrangian,
//! each step applied as a feedback policy, and the rollouts it is judged by.

use super::lq::{Factor, factorise_shifted, lq_solve};
use super::second_order::control_gradient;
use super::{At, Expansion, Hold, expand_with, multipliers};
use crate::solvers::ddp::{DdpSolution, OptimalControlProblem};

/// The cost with the augmented-Lagrangian terms at fixed multipliers (none for
/// empty `lambda`), of rolling `u` out from `x0`: `(x, cost)`, none when the
/// state became non-finite.
pub(crate) fn rollout_cost<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    u: &[f64],
    lambda: &[f64],
    mu: f64,
) -> Option<(Vec<f64>, f64)> {
    let mut u = u.to_vec();
    rollout_policy_cost(p, x0, &mut u, |_, _, _| {}, lambda, mu)
}

/// [`rollout_cost`] under a policy: `policy(k, x_k, u_k)` sets the control of
/// knot `k` from the state reached (a feedback law), `u` holds the controls
/// applied afterwards.
pub(crate) fn rollout_policy_cost<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    u: &mut [f64],
    mut policy: impl FnMut(usize, &[f64], &mut [f64]),
    lambda: &[f64],
    mu: f64,
) -> Option<(Vec<f64>, f64)> {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt, ng) = (p.running_dim(), p.terminal_dim(), p.constraint_dim());
    let mut s = p.scratch::<f64>();
    let mut x = vec![0.0; (n + 1) * nx];
    x[..nx].copy_from_slice(x0);
    let mut r = vec![0.0; nr.max(nt)];
    let mut w = vec![0.0; nr.max(nt)];
    let mut g = vec![0.0; ng];
    let mut cost = 0.0;
    for k in 0..=n {
        if k < n {
            let (cur, rest) = x.split_at_mut((k + 1) * nx);
            policy(k, &cur[k * nx..], &mut u[k * nu..(k + 1) * nu]);
            p.dynamics_and_running(
                &mut s,
                k,
                &cur[k * nx..],
                &u[k * nu..(k + 1) * nu],
                &mut rest[..nx],
                &mut r[..nr],
            );
            p.running_weights(k, &mut w[..nr]);
            cost += (0..nr).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        } else {
            p.terminal(&mut s, &x[n * nx..], &mut r[..nt]);
            p.terminal_weights(&mut w[..nt]);
            cost += (0..nt).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        }
        if k > 0 && ng > 0 && !lambda.is_empty() {
            p.constraints(&mut s, k, &x[k * nx..(k + 1) * nx], &mut g);
            for i in 0..ng {
                let a = (g[i] + lambda[k * ng + i] / mu).max(0.0);
                cost += 0.5 * mu * a * a;
            }
        }
    }
    (cost.is_finite() && x.iter().all(|v| v.is_finite())).then_some((x, cost))
}

/// What [`polish`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polish {
    /// Newton steps accepted.
    pub steps: usize,
    /// The Newton decrement `½ gᵀH⁻¹g = −½ Σ g·δu` of the iterate kept,
    /// relative to `max(1, |J|)`: the cost still to gain by the quadratic model.
    pub decrement: f64,
    /// Largest `|∇_u L|` over the free controls of the iterate kept.
    pub stationarity: f64,
}

/// Newton steps on the solution's controls with the exact Hessian of the
/// Lagrangian (the same LQ problem, its linear term the cost gradient),
/// controls at a bound whose gradient pushes outward held, the multipliers
/// fixed. Each step is applied as the policy it is, `u_k = ū_k + α k_k +
/// K_k (x_k − x̄_k)` with `k_k = δu_k − K_k δx_k`, along a backtracking line
/// search on the cost, then with a Levenberg-Marquardt shift of every `Q_uu`
/// when no length lowers it. Stops when the Newton decrement is at most
/// `tolerance` × max(1, |J|), no step lowers the cost, or after `max_steps`.
///
/// Why a policy: a sit-to-stand is unstable, so an open-loop change of the
/// first torques grows along the rise (the cost's curvature in `u_0` is ~10¹³
/// on the chair rise) and open-loop Newton steps fail or are tiny. Why the
/// decrement: the largest `|∇_u L|` is dominated by those stiff first knots,
/// where a large gradient is worth almost nothing; the decrement weighs each
/// direction by its curvature (the KKT residual in the `H⁻¹` metric, the DDP's
/// own KKT rule with the exact Hessian). Gauss-Newton iLQR converges linearly
/// where the residuals are large: a few of these quadratic steps replace
/// hundreds of its iterations. `sol` keeps the iterate of lowest cost, or among
/// those within rounding of it the one of smallest decrement (its `x`, `u`,
/// `cost` updated, and `gradient` set to the stationarity, as
/// `al_newton::refine` does).
pub fn polish<P: OptimalControlProblem>(
    problem: &P,
    x0: &[f64],
    sol: &mut DdpSolution,
    max_steps: usize,
    tolerance: f64,
) -> Result<Polish, String> {
    let p = problem;
    let lambda = multipliers(p, sol);
    let mut cost = rollout_cost(p, x0, &sol.u, &lambda, sol.penalty)
        .map(|(_, c)| c)
        .ok_or("the solution's rollout is not finite")?;
    // the iterate of lowest cost, and among those within rounding of it the one
    // of smallest decrement: near the optimum the cost is flat to rounding, and
    // a step it accepts can cross a hinge's kink
    let mut best: Option<(Polish, Vec<f64>, Vec<f64>, f64)> = None;
    let mut steps = 0;
    loop {
        let at = At {
            x: &sol.x,
            u: &sol.u,
            lambda: &lambda,
            mu: sol.penalty,
        };
        let mut e = expand_with(p, &at, Hold::PushedOut)?;
        let (du, kff) = newton_step(&e, p.state_dim(), p.control_dim());
        let dec = decrement(&e, &du, p.state_dim(), p.control_dim()) / cost.abs().max(1.0);
        let here = Polish {
            steps,
            decrement: dec,
            stationarity: e.stationarity.0,
        };
        // lower cost first; within rounding of it, the smaller decrement
        let better = best.as_ref().is_none_or(|b| {
            let flat = (b.3 - cost).abs() <= 1e-13 * cost.abs().max(1.0);
            if flat {
                dec < b.0.decrement
            } else {
                cost < b.3
            }
        });
        if better {
            best = Some((here, sol.x.clone(), sol.u.clone(), cost));
        }
        if dec <= tolerance || steps >= max_steps {
            break;
        }
        match policy_step(p, x0, sol, &mut e, kff, &lambda, cost)? {
            Some(c) => cost = c,
            None => break,
        }
        steps += 1;
    }
    let (mut rep, x, u, _) = best.ok_or("no iterate")?;
    rep.steps = steps;
    (sol.x, sol.u) = (x, u);
    sol.gradient = rep.stationarity;
    // the plain cost, as the solver reports it (no multipliers: no AL terms)
    if let Some((_, c)) = rollout_cost(p, x0, &sol.u, &[], 1.0) {
        sol.cost = c;
    }
    Ok(rep)
}

/// [`polish`], returning the stationarity reached; `tolerance` is on the
/// relative Newton decrement.
pub fn newton_polish<P: OptimalControlProblem>(
    problem: &P,
    x0: &[f64],
    sol: &mut DdpSolution,
    max_steps: usize,
    tolerance: f64,
) -> Result<f64, String> {
    polish(problem, x0, sol, max_steps, tolerance).map(|r| r.stationarity)
}

/// The Newton step of an expansion: `δu` (with the feedback's response to
/// `δx`) and the feedforward `k = δu − K δx`.
pub(crate) fn newton_step(e: &Expansion, nx: usize, nu: usize) -> (Vec<f64>, Vec<f64>) {
    let n = e.data.len() - 1;
    let term = e.data[n].grad.clone();
    let run = |k: usize| e.data[k].grad.clone();
    let (dx, du) = lq_solve(&e.data, &e.factors, term, &run, nx, nu);
    let mut kff = du.clone();
    for (k, f) in e.factors.iter().enumerate() {
        for a in 0..nu {
            for j in 0..nx {
                kff[k * nu + a] -= f.gain[a * nx + j] * dx[k * nx + j];
            }
        }
    }
    (du, kff)
}

/// `−½ Σ g·δu` over the free controls, `g` the reduced gradient `dJ/du`: the
/// decrease the quadratic model promises for the full step, `½ gᵀH⁻¹g`.
pub(crate) fn decrement(e: &Expansion, du: &[f64], nx: usize, nu: usize) -> f64 {
    let s: f64 = (0..du.len())
        .filter(|&i| !e.held[i])
        .map(|i| control_gradient(&e.data, &e.costates, i, nx, nu) * du[i])
        .sum();
    (-0.5 * s).abs()
}

/// One polish step applied as a feedback policy from `sol`: full length, then
/// shorter, then with a growing Levenberg-Marquardt shift of every `Q_uu`
/// (refactorised). Updates `sol.x`, `sol.u` and returns the new augmented cost
/// when one lowers `cost`; none when none does.
fn policy_step<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    sol: &mut DdpSolution,
    e: &mut Expansion,
    mut kff: Vec<f64>,
    lambda: &[f64],
    cost: f64,
) -> Result<Option<f64>, String> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let bounds = bounds(p);
    let scale = diagonal_scale(e, nx, nu);
    let mut shift = 0.0;
    for _ in 0..6 {
        for alpha in [1.0, 0.5, 0.25, 0.1] {
            let step = PolicyStep {
                factors: &e.factors,
                kff: &kff,
                alpha,
                bounds: (&bounds.0, &bounds.1),
            };
            if let Some((x, u, c)) =
                policy_trial(p, x0, (&sol.x, &sol.u), &step, lambda, sol.penalty)
                && c < cost
            {
                (sol.x, sol.u) = (x, u);
                return Ok(Some(c));
            }
        }
        // no length lowered the cost: shift the curvature (a shorter, more
        // gradient-like step) and refactorise
        shift = (shift * 100.0f64).max(1e-8 * scale);
        let (factors, _) = factorise_shifted(&e.data, &e.held, nx, nu, shift)?;
        e.factors = factors;
        kff = newton_step(e, nx, nu).1;
    }
    Ok(None)
}

/// A Newton step as a feedback policy about a nominal trajectory: the Riccati
/// factors (their gains `K`), the feedforward `k`, its length and the box.
pub(crate) struct PolicyStep<'a> {
    pub factors: &'a [Factor],
    pub kff: &'a [f64],
    pub alpha: f64,
    pub bounds: (&'a [f64], &'a [f64]),
}

/// The rollout of `u_k = ū_k + α k_k + K_k (x_k − x̄_k)`, clamped to the box,
/// from the nominal `(x̄, ū)`: its states, controls and augmented cost; none
/// when it is not finite.
pub(crate) fn policy_trial<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    (x, u): (&[f64], &[f64]),
    step: &PolicyStep<'_>,
    lambda: &[f64],
    mu: f64,
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let (lo, hi) = step.bounds;
    let mut trial = u.to_vec();
    let policy = |k: usize, xk: &[f64], uk: &mut [f64]| {
        let g = &step.factors[k].gain;
        for a in 0..nu {
            let i = k * nu + a;
            let mut v = u[i] + step.alpha * step.kff[i];
            for j in 0..nx {
                v += g[a * nx + j] * (xk[j] - x[k * nx + j]);
            }
            uk[a] = v.clamp(lo[i], hi[i]);
        }
    };
    let (xt, c) = rollout_policy_cost(p, x0, &mut trial, policy, lambda, mu)?;
    Some((xt, trial, c))
}

/// The largest `|∂²ℓ/∂u²|` on the knots' diagonals: the scale of a
/// Levenberg-Marquardt shift.
pub(crate) fn diagonal_scale(e: &Expansion, nx: usize, nu: usize) -> f64 {
    let nz = nx + nu;
    (0..e.data.len() - 1)
        .flat_map(|k| (nx..nz).map(move |a| (k, a)))
        .map(|(k, a)| e.data[k].hess[a * nz + a].abs())
        .fold(1e-12, f64::max)
}

pub(crate) fn bounds<P: OptimalControlProblem>(p: &P) -> (Vec<f64>, Vec<f64>) {
    let (nu, n) = (p.control_dim(), p.knots());
    let mut lo = vec![0.0; n * nu];
    let mut hi = vec![0.0; n * nu];
    for k in 0..n {
        p.control_bounds(
            k,
            &mut lo[k * nu..(k + 1) * nu],
            &mut hi[k * nu..(k + 1) * nu],
        );
    }
    (lo, hi)
}
