//! An augmented-Lagrangian method whose inner solves are projected Newton steps
//! with the exact Hessian: the refinement that takes a DDP solution of a
//! state-constrained problem to a KKT point.
//!
//! Why: the augmented-Lagrangian DDP (ALTRO's scheme) stops its inner solves on
//! a relative cost change, and its Gauss-Newton iLQR converges only linearly
//! where residuals are large, so it updates the multipliers at points that are
//! not stationary and stops when the violation is small, wherever that is
//! (maximal assist b: 0.19 % above IPOPT's optimum, docs/reproduction.md). Here
//! every inner solve ends on the projected gradient of the augmented Lagrangian
//! (Bertsekas 1982: the controls at a bound whose gradient pushes them out are
//! held, the rest take a Newton step), and the method ends on the KKT conditions
//! of the constrained problem: stationarity of the free controls, the
//! violation, and complementarity `λ·|g| ` small where `λ > 0`. The multipliers
//! follow the method of multipliers, `λ ← max(0, λ + μ g)`; the penalty grows
//! only when the violation did not fall by a quarter (LANCELOT's rule, Conn,
//! Gould & Toint 1991).
//!
//! The Newton steps are the sensitivity module's LQ problem (exact stagewise
//! Hessians from hyper-dual numbers, one Riccati pass), so this costs a few
//! dozen DDP iterations' worth of derivatives, not a dense factorisation.

use super::ddp::{DdpSolution, DdpStatus, OptimalControlProblem};
use super::sensitivity::{
    At, Expansion, Hold, bounds, expand_with, factorise_shifted, lq_solve, multipliers,
    rollout_cost, rollout_policy_cost,
};
use std::time::Instant;

/// When the refinement stops.
#[derive(Clone, Debug)]
pub struct AlNewtonSettings {
    /// Converged when the largest `|dL/du|` over the free controls is at most
    /// this × max(1, |J|) ...
    pub stationarity_tolerance: f64,
    /// ... the largest constraint value at most this ...
    pub constraint_tolerance: f64,
    /// ... and the largest `λ_i · |g_i|` at most this × max(1, |J|).
    pub complementarity_tolerance: f64,
    pub max_outer_iterations: usize,
    /// Newton steps per inner solve.
    pub max_inner_steps: usize,
    /// Penalty growth when the violation did not fall enough, and its cap.
    pub penalty_factor: f64,
    pub penalty_max: f64,
    /// The starting penalty, with the multipliers at zero; 0: the start's own
    /// penalty and multipliers.
    pub penalty_init: f64,
}

impl Default for AlNewtonSettings {
    fn default() -> Self {
        AlNewtonSettings {
            stationarity_tolerance: 1e-9,
            constraint_tolerance: 1e-7,
            complementarity_tolerance: 1e-9,
            max_outer_iterations: 30,
            max_inner_steps: 40,
            penalty_factor: 10.0,
            penalty_max: 1e12,
            penalty_init: 0.0,
        }
    }
}

/// What one refinement did, besides the solution it returns.
#[derive(Clone, Debug, Default)]
pub struct AlNewtonReport {
    pub outer_iterations: usize,
    pub newton_steps: usize,
    /// Largest `|dL/du|` over the free controls at the end.
    pub stationarity: f64,
    pub complementarity: f64,
    pub violation: f64,
}

/// Refine `start` (a DDP solution of `problem` from `x0`) to a KKT point of the
/// constrained problem. Returns the refined solution (its status `Converged`
/// only when the three KKT tests hold; `IterationLimit` at the outer cap;
/// `ConstraintsUnmet` at the penalty cap) and a report. An error when a
/// derivative is not finite.
pub fn refine<P: OptimalControlProblem>(
    problem: &P,
    x0: &[f64],
    start: &DdpSolution,
    set: &AlNewtonSettings,
) -> Result<(DdpSolution, AlNewtonReport), String> {
    let t0 = Instant::now();
    let p = problem;
    let (nx, ng, n) = (p.state_dim(), p.constraint_dim(), p.knots());
    let (mut lambda, mut mu) = if set.penalty_init > 0.0 {
        (vec![0.0; (n + 1) * ng], set.penalty_init)
    } else {
        (multipliers(p, start), start.penalty.max(1.0))
    };
    let mut u = start.u.clone();
    let (mut x, _) = rollout_cost(p, x0, &u, &lambda, mu).ok_or("the start's rollout is not finite")?;
    let mut rep = AlNewtonReport::default();
    let mut prev_violation = f64::INFINITY;
    let mut status = DdpStatus::IterationLimit;
    let mut g = vec![0.0; ng];
    let mut s = p.scratch::<f64>();
    while rep.outer_iterations < set.max_outer_iterations {
        rep.outer_iterations += 1;
        let (xs, us, stat, steps) = inner(p, x0, x, u, &lambda, mu, set)?;
        (x, u) = (xs, us);
        rep.newton_steps += steps;
        rep.stationarity = stat;
        let plain = rollout_cost(p, x0, &u, &[], 1.0).map_or(f64::NAN, |r| r.1);
        let scale = plain.abs().max(1.0);
        // the KKT tests at the multipliers this inner solve's optimum implies
        let mut viol = 0.0f64;
        let mut compl = 0.0f64;
        let mut next = lambda.clone();
        for k in 1..=n {
            p.constraints(&mut s, k, &x[k * nx..(k + 1) * nx], &mut g);
            for i in 0..ng {
                let l = (lambda[k * ng + i] + mu * g[i]).max(0.0);
                next[k * ng + i] = l;
                viol = viol.max(g[i]);
                compl = compl.max(l * g[i].abs());
            }
        }
        rep.violation = viol.max(0.0);
        rep.complementarity = compl;
        lambda = next;
        if stat <= set.stationarity_tolerance * scale
            && rep.violation <= set.constraint_tolerance
            && compl <= set.complementarity_tolerance * scale
        {
            status = DdpStatus::Converged;
            break;
        }
        if rep.violation > 0.25 * prev_violation && rep.violation > set.constraint_tolerance {
            if mu >= set.penalty_max {
                status = DdpStatus::ConstraintsUnmet {
                    violation: rep.violation,
                };
                break;
            }
            mu = (mu * set.penalty_factor).min(set.penalty_max);
        }
        prev_violation = rep.violation;
    }
    let cost = rollout_cost(p, x0, &u, &[], 1.0).map_or(f64::NAN, |r| r.1);
    let iterations = start.iterations + rep.newton_steps;
    let sol = DdpSolution {
        status,
        x,
        u,
        feedforward: vec![],
        gains: vec![],
        cost,
        iterations,
        outer_iterations: start.outer_iterations + rep.outer_iterations,
        cost_history: start.cost_history.clone(),
        step_history: start.step_history.clone(),
        constraint_violation: rep.violation,
        gradient: rep.stationarity,
        regularization: 0.0,
        seconds: start.seconds + t0.elapsed().as_secs_f64(),
        phase_seconds: start.phase_seconds,
        multipliers: lambda,
        penalty: mu,
    };
    Ok((sol, rep))
}

/// Projected Newton on the augmented Lagrangian at fixed `(λ, μ)`, with a
/// Levenberg-Marquardt shift of every `Q_uu`: the exact Hessian is indefinite
/// at knots where the costates weigh the dynamics' curvature, and a step there
/// is only as good as its shift. Steps until the stationarity is a tenth of the
/// outer tolerance (relative to the cost), no shift gives a lower cost, or the
/// step cap. Returns the iterate, its stationarity and the steps taken.
fn inner<P: OptimalControlProblem>(
    p: &P,
    x0: &[f64],
    mut x: Vec<f64>,
    mut u: Vec<f64>,
    lambda: &[f64],
    mu: f64,
    set: &AlNewtonSettings,
) -> Result<(Vec<f64>, Vec<f64>, f64, usize), String> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let (lo, hi) = bounds(p);
    let mut cost = rollout_cost(p, x0, &u, lambda, mu)
        .map(|r| r.1)
        .ok_or("the rollout is not finite")?;
    let dbg = std::env::var("ALN_DEBUG").is_ok();
    let mut steps = 0;
    let mut stat;
    let mut shift = 0.0f64;
    loop {
        let at = At {
            x: &x,
            u: &u,
            lambda,
            mu,
        };
        let mut e = expand_with(p, &at, Hold::PushedOut)?;
        stat = e.stationarity.0;
        if stat <= 0.1 * set.stationarity_tolerance * cost.abs().max(1.0)
            || steps >= set.max_inner_steps
        {
            break;
        }
        let n = e.data.len() - 1;
        if std::env::var("ALN_FD").is_ok() && shift > 1e8 {
            let k = e.stationarity.1;
            for a in 0..nu {
                let i = k * nu + a;
                let g = grad_u(&e, i, nx, nu);
                for h in [1e-4, 1e-6, 1e-8] {
                    let mut up = u.clone();
                    up[i] += h;
                    let mut dn = u.clone();
                    dn[i] -= h;
                    let cp = rollout_cost(p, x0, &up, lambda, mu).unwrap().1;
                    let cm = rollout_cost(p, x0, &dn, lambda, mu).unwrap().1;
                    eprintln!("FD k {k} a {a} u {:.6} [{:.3},{:.3}] held {} g {g:e} h {h:e}: fwd {:e} bwd {:e}", u[i], lo[i], hi[i], e.held[i], (cp - cost) / h, (cost - cm) / h);
                }
            }
        }
        let diag = diagonal_scale(&e, nx, nu);
        let mut accepted = false;
        for _ in 0..20 {
            let (factors, reg) = factorise_shifted(&e.data, &e.held, nx, nu, shift)?;
            if !reg.0.is_empty() {
                shift = (shift * 10.0).max(1e-8 * diag);
                continue;
            }
            e.factors = factors;
            let term = e.data[n].grad.clone();
            let run = |k: usize| e.data[k].grad.clone();
            let (dx, du) = lq_solve(&e.data, &e.factors, term, &run, nx, nu);
            // applied as the policy it is, not open loop: a sit-to-stand is
            // unstable, and an open-loop change of the first torques grows along
            // the rise (the cost's curvature in u_0 is ~10¹³ here)
            let kff = feedforward(&e, &dx, &du, nx, nu);
            let mut trial = u.clone();
            let policy = |k: usize, xk: &[f64], uk: &mut [f64]| {
                let g = &e.factors[k].gain;
                for a in 0..nu {
                    let mut v = u[k * nu + a] + kff[k * nu + a];
                    for j in 0..nx {
                        v += g[a * nx + j] * (xk[j] - x[k * nx + j]);
                    }
                    uk[a] = v.clamp(lo[k * nu + a], hi[k * nu + a]);
                }
            };
            let rc = rollout_policy_cost(p, x0, &mut trial, policy, lambda, mu);
            if dbg {
                let dmax = du.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                eprintln!(
                    "  step {steps} cost {cost:.6} stat {stat:e} shift {shift:e} |du| {dmax:e} -> {:?}",
                    rc.as_ref().map(|r| r.1 - cost)
                );
            }
            if let Some((xt, c)) = rc
                && c < cost
            {
                (x, u, cost) = (xt, trial, c);
                accepted = true;
                shift /= 3.0;
                break;
            }
            shift = (shift * 10.0).max(1e-8 * diag);
        }
        steps += 1;
        if !accepted {
            break;
        }
    }
    Ok((x, u, stat, steps))
}

/// The feedforward of the LQ step, `k = δu − K δx` knot by knot.
fn feedforward(e: &Expansion, dx: &[f64], du: &[f64], nx: usize, nu: usize) -> Vec<f64> {
    let mut kff = du.to_vec();
    for (k, f) in e.factors.iter().enumerate() {
        for a in 0..nu {
            for j in 0..nx {
                kff[k * nu + a] -= f.gain[a * nx + j] * dx[k * nx + j];
            }
        }
    }
    kff
}

/// The largest `|∂²ℓ/∂u²|` on the knots' diagonals: the scale of the shift.
fn diagonal_scale(e: &Expansion, nx: usize, nu: usize) -> f64 {
    let nz = nx + nu;
    let n = e.data.len() - 1;
    (0..n)
        .flat_map(|k| (nx..nz).map(move |a| (k, a)))
        .map(|(k, a)| e.data[k].hess[a * nz + a].abs())
        .fold(1e-12, f64::max)
}

fn grad_u(e: &super::sensitivity::Expansion, i: usize, nx: usize, nu: usize) -> f64 {
    super::sensitivity::control_gradient(&e.data, &e.costates, i, nx, nu)
}
