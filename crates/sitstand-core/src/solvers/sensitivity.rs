//! How the optimum of an [`OptimalControlProblem`] moves when its cost weights
//! move: `dU*/dθ = −H⁻¹ ∂(∇_U J)/∂θ` from the optimality conditions at a DDP
//! solution, not from finite differences of whole solves.
//!
//! The route is the multiple-shooting KKT system at the solution (as in the
//! parametric sensitivity analysis of Büskens & Maurer 2001, in discrete time):
//! with the Lagrangian `L = Σ ℓ_k(x_k, u_k) + ℓ_N(x_N) + Σ λ_{k+1}ᵀ (f_k − x_{k+1})`,
//! the costates come from the adjoint recursion `λ_N = ∇ℓ_N`, `λ_k = ∇_x ℓ_k +
//! f_xᵀ λ_{k+1}`; the exact per-knot Hessians `∇²(ℓ_k + λ_{k+1}ᵀ f_k)` come from
//! hyper-dual numbers (the second derivatives of the dynamics count here, unlike in
//! the solver's Gauss-Newton iLQR); and differentiating the KKT conditions with
//! respect to a parameter gives an equality-constrained LQ problem (dynamics
//! linearised, `δx_0 = 0`, the controls at a bound held there: strict
//! complementarity assumed) whose linear term is the parameter's mixed derivative
//! `∂∇_z ℓ_k/∂θ`. One Riccati factorisation serves every parameter: only the linear
//! terms differ.
//!
//! A parameter here is a direction in the weights: `∂wᵢ/∂θ` for every running
//! residual at every knot and every terminal one (the cost is `Σ wᵢ rᵢ²`, so
//! `∂∇_z ℓ/∂θ = 2 Jᵀ diag(∂w/∂θ) r`). The augmented-Lagrangian terms of the
//! solution's last inner solve (multipliers and penalty fixed) count as cost, since
//! that is the function the iterate is stationary for.
//!
//! Rejected: finite differences of whole solves (each a full DDP run, accurate
//! only to the solver's tolerance); the Gauss-Newton Hessian of the solver (it
//! drops `r ∇²r` and `λᵀ∇²f`, so the gradient would be wrong wherever the
//! residuals or costates are not small, e.g. at a recorded motion the model does
//! not fit).

use super::autodiff;
use super::ddp::{DdpSolution, OptimalControlProblem};
use crate::dynamics::linalg::{cholesky_in_place, cholesky_solve};
use num_dual::HyperDualVec;
use rayon::prelude::*;

/// Width of a hyper-dual block: one pass gives a `B × B` block of a Hessian.
const B: usize = 6;
type H = HyperDualVec<f64, nalgebra::Const<B>, nalgebra::Const<B>>;

/// A direction in the weights: `∂wᵢ/∂θ` of every running residual (`N × nr`,
/// knot-major, as `running_weights` writes them) and terminal residual (`nt`).
#[derive(Clone, Debug, PartialEq)]
pub struct WeightDirection {
    pub running: Vec<f64>,
    pub terminal: Vec<f64>,
}

/// The first-order change of the optimum along each direction: states
/// `(N + 1) × nx` and controls `N × nu` per direction, and the costates.
#[derive(Clone, Debug)]
pub struct Sensitivity {
    pub dx: Vec<Vec<f64>>,
    pub du: Vec<Vec<f64>>,
    /// `λ_1..λ_N` (index 0 unused, zeros), `(N + 1) × nx`.
    pub costates: Vec<f64>,
    /// Largest `|∇_u L|` over the free controls: how stationary the solution was.
    pub stationarity: f64,
    /// Controls held at a bound.
    pub active_bounds: usize,
    /// Knots where the exact `Q_uu` was not positive definite and was
    /// regularised (the sensitivity there is approximate), and the largest
    /// regularisation.
    pub regularised_knots: usize,
    pub max_regularisation: f64,
    /// The regularised knots, ascending, and the knot of the largest `|∇_u L|`.
    pub regularised_at: Vec<usize>,
    pub worst_knot: usize,
}

/// The exact second-order data at one knot.
pub(crate) struct KnotSecond {
    /// `∂f/∂x` (`nx × nx`) and `∂f/∂u` (`nx × nu`), row-major.
    pub fx: Vec<f64>,
    pub fu: Vec<f64>,
    /// `∇_z ℓ` (`nz`), `z = [x, u]`.
    pub grad: Vec<f64>,
    /// `∇²_z (ℓ + λᵀ f)` (`nz × nz`).
    pub hess: Vec<f64>,
    /// Residual values and Jacobian (`nres × nz`), for the mixed derivatives.
    r: Vec<f64>,
    jr: Vec<f64>,
}

/// What the sensitivity needs of the solve besides the problem: the solution's
/// trajectory and its augmented-Lagrangian multipliers and penalty.
pub(crate) struct At<'a> {
    pub x: &'a [f64],
    pub u: &'a [f64],
    pub lambda: &'a [f64],
    pub mu: f64,
}

/// The knot, the costate `λ_{k+1}` that multiplies its dynamics (empty at the
/// terminal knot) and its residual weights.
#[derive(Clone, Copy)]
struct Local<'a> {
    k: usize,
    costate: &'a [f64],
    w: &'a [f64],
}

/// `max(0, a)`, on any scalar.
fn pos<T: crate::scalar::Scalar>(a: T) -> T {
    if a.val() > 0.0 { a } else { T::c(0.0) }
}

/// The scalar `ℓ_k(z) + costᵀ f_k(z)` (with the knot's augmented-Lagrangian
/// terms) on hyper-dual numbers.
fn knot_scalar<P: OptimalControlProblem>(
    p: &P,
    s: &mut P::Scratch<H>,
    z: &[H],
    local: &Local<'_>,
    at: &At<'_>,
    buf: &mut [H],
) -> H {
    let Local { k, costate, w } = *local;
    let (nx, n, ng) = (p.state_dim(), p.knots(), p.constraint_dim());
    let terminal = k == n;
    let (xd, ud) = z.split_at(nx);
    let nres = if terminal {
        p.terminal_dim()
    } else {
        p.running_dim()
    };
    let (next, rest) = buf.split_at_mut(if terminal { 0 } else { nx });
    let (r, g) = rest.split_at_mut(nres);
    if terminal {
        p.terminal(s, xd, r);
    } else {
        p.dynamics_and_running(s, k, xd, ud, next, r);
    }
    let mut phi = H::from_re(0.0);
    for i in 0..nres {
        if w[i] != 0.0 {
            phi += r[i] * r[i] * w[i];
        }
    }
    for j in 0..next.len() {
        phi += next[j] * costate[j];
    }
    if k > 0 && ng > 0 {
        p.constraints(s, k, xd, &mut g[..ng]);
        for i in 0..ng {
            let a = pos(g[i] + at.lambda[k * ng + i] / at.mu);
            phi += a * a * (0.5 * at.mu);
        }
    }
    phi
}

/// The exact Hessian of [`knot_scalar`] in `z`, one `B × B` block per pass.
fn knot_hessian<P: OptimalControlProblem>(
    p: &P,
    z: &[f64],
    local: &Local<'_>,
    at: &At<'_>,
    hess: &mut [f64],
) {
    let nz = z.len();
    let nx = p.state_dim();
    let rows = nx + p.running_dim().max(p.terminal_dim()) + p.constraint_dim();
    let mut s = p.scratch::<H>();
    let mut zd = vec![H::from_re(0.0); nz];
    let mut buf = vec![H::from_re(0.0); rows];
    let blocks = nz.div_ceil(B);
    for bi in 0..blocks {
        for bj in bi..blocks {
            for i in 0..nz {
                let mut v = H::from_re(z[i]);
                if i / B == bi {
                    v = v.derivative1(i % B);
                }
                if i / B == bj {
                    v = v.derivative2(i % B);
                }
                zd[i] = v;
            }
            let phi = knot_scalar(p, &mut s, &zd, local, at, &mut buf);
            let m = phi
                .eps1eps2
                .unwrap_generic(nalgebra::Const::<B>, nalgebra::Const::<B>);
            for a in 0..B.min(nz - bi * B) {
                for b in 0..B.min(nz - bj * B) {
                    let (i, j) = (bi * B + a, bj * B + b);
                    hess[i * nz + j] = m[(a, b)];
                    hess[j * nz + i] = m[(a, b)];
                }
            }
        }
    }
}

/// First-order data at knot `k`: dynamics Jacobians, residuals and their
/// Jacobian, and `∇_z ℓ` (with the augmented-Lagrangian terms).
fn knot_first<P: OptimalControlProblem>(
    p: &P,
    k: usize,
    z: &[f64],
    at: &At<'_>,
    w: &[f64],
    out: &mut KnotSecond,
) {
    let (nx, n, ng) = (p.state_dim(), p.knots(), p.constraint_dim());
    let terminal = k == n;
    let nz = z.len();
    let nd = if terminal { 0 } else { nx };
    let nres = if terminal {
        p.terminal_dim()
    } else {
        p.running_dim()
    };
    let nc = if k > 0 { ng } else { 0 };
    let m = nd + nres + nc;
    let mut s = p.scratch::<autodiff::D>();
    let mut zd = vec![autodiff::D::from_re(0.0); nz];
    let mut od = vec![autodiff::D::from_re(0.0); m];
    let mut val = vec![0.0; m];
    let mut jac = vec![0.0; m * nz];
    autodiff::jacobian(z, &mut zd, &mut od, &mut val, &mut jac, |zd, o| {
        let (xd, ud) = zd.split_at(nx);
        let (next, rest) = o.split_at_mut(nd);
        let (r, g) = rest.split_at_mut(nres);
        if terminal {
            p.terminal(&mut s, xd, r);
        } else {
            p.dynamics_and_running(&mut s, k, xd, ud, next, r);
        }
        if nc > 0 {
            p.constraints(&mut s, k, xd, g);
        }
    });
    let nu = nz - nx;
    for i in 0..nd {
        out.fx[i * nx..(i + 1) * nx].copy_from_slice(&jac[i * nz..i * nz + nx]);
        out.fu[i * nu..(i + 1) * nu].copy_from_slice(&jac[i * nz + nx..(i + 1) * nz]);
    }
    out.r = val[nd..nd + nres].to_vec();
    out.jr = jac[nd * nz..(nd + nres) * nz].to_vec();
    out.grad.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..nres {
        let c = 2.0 * w[i] * val[nd + i];
        for a in 0..nz {
            out.grad[a] += c * jac[(nd + i) * nz + a];
        }
    }
    for i in 0..nc {
        let a = val[nd + nres + i] + at.lambda[k * ng + i] / at.mu;
        if a > 0.0 {
            for b in 0..nx {
                out.grad[b] += at.mu * a * jac[(nd + nres + i) * nz + b];
            }
        }
    }
}

/// The Riccati factorisation of the sensitivity LQ problem, per knot: the
/// feedback on the free controls and what the linear recursion needs.
pub(crate) struct Factor {
    free: Vec<usize>,
    /// Cholesky factor of `Q_uu` on the free set (`m × m`).
    chol: Vec<f64>,
    /// `K` (`nu × nx`), zero on held rows.
    pub gain: Vec<f64>,
}

/// The KKT expansion at a trajectory: per-knot first and exact second
/// derivatives, the costates, the controls held at a bound and the Riccati
/// factorisation of the LQ problem.
pub(crate) struct Expansion {
    pub data: Vec<KnotSecond>,
    pub costates: Vec<f64>,
    pub held: Vec<bool>,
    pub factors: Vec<Factor>,
    pub stationarity: (f64, usize),
    /// Knots whose `Q_uu` needed regularisation, and the largest one added.
    pub regularised: Regularised,
}

/// The knots whose `Q_uu` was regularised, and the largest regularisation.
pub(crate) type Regularised = (Vec<usize>, f64);

/// The expansion at `(x, u)` with multipliers `lambda` and penalty `mu`.
fn expand<P: OptimalControlProblem>(p: &P, at: &At<'_>) -> Result<Expansion, String> {
    expand_with(p, at, Hold::AtBound)
}

/// Which controls at a bound the LQ problem holds there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Hold {
    /// Every control at a bound (the sensitivity's strict complementarity).
    AtBound,
    /// Those whose gradient pushes them out of the box (a projected Newton step,
    /// Bertsekas 1982: a control at its bound whose gradient points inside is
    /// free to leave it).
    PushedOut,
}

/// The expansion at `(x, u)`, the controls held by `hold`.
pub(crate) fn expand_with<P: OptimalControlProblem>(
    p: &P,
    at: &At<'_>,
    hold: Hold,
) -> Result<Expansion, String> {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt) = (p.running_dim(), p.terminal_dim());
    let (mut data, costates) = first_and_costates(p, at)?;
    // the exact Hessians, in parallel: the knots are independent given the costates
    data.par_iter_mut().enumerate().for_each(|(k, d)| {
        let nuk = if k == n { 0 } else { nu };
        let mut z = at.x[k * nx..(k + 1) * nx].to_vec();
        z.extend_from_slice(&at.u[k * nu..k * nu + nuk]);
        let mut w = vec![0.0; nr.max(nt)];
        weights_at(p, k, &mut w);
        let lam: &[f64] = if k < n {
            &costates[(k + 1) * nx..(k + 2) * nx]
        } else {
            &[]
        };
        let local = Local {
            k,
            costate: lam,
            w: &w,
        };
        knot_hessian(p, &z, &local, at, &mut d.hess);
    });
    if data.iter().any(|d| d.hess.iter().any(|v| !v.is_finite())) {
        return Err("non-finite second derivatives at the solution".into());
    }
    let (lo, hi) = bounds(p);
    let held: Vec<bool> = (0..n * nu)
        .map(|i| {
            let u = at.u[i];
            let tol = 1e-10 * (1.0 + u.abs());
            let (at_lo, at_hi) = (u <= lo[i] + tol, u >= hi[i] - tol);
            match hold {
                Hold::AtBound => at_lo || at_hi,
                Hold::PushedOut => {
                    let g = control_gradient(&data, &costates, i, nx, nu);
                    (at_lo && g >= 0.0) || (at_hi && g <= 0.0)
                }
            }
        })
        .collect();
    let stationarity = stationarity(&data, &costates, &held, nx, nu);
    let (factors, regularised) = factorise(&data, &held, nx, nu)?;
    Ok(Expansion {
        data,
        costates,
        held,
        factors,
        stationarity,
        regularised,
    })
}

/// The multipliers of a solution, zeros when it carries none.
pub(crate) fn multipliers<P: OptimalControlProblem>(p: &P, sol: &DdpSolution) -> Vec<f64> {
    let len = (p.knots() + 1) * p.constraint_dim();
    if sol.multipliers.len() == len {
        sol.multipliers.clone()
    } else {
        vec![0.0; len]
    }
}

/// Sensitivity of the solution `sol` of `problem` along each weight direction.
/// Where the exact `Q_uu` of a knot is not positive definite it is regularised
/// (counted in the result); errors when a direction has the wrong length.
pub fn weight_sensitivity<P: OptimalControlProblem>(
    problem: &P,
    sol: &DdpSolution,
    directions: &[WeightDirection],
) -> Result<Sensitivity, String> {
    let p = problem;
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt) = (p.running_dim(), p.terminal_dim());
    if sol.x.len() != (n + 1) * nx || sol.u.len() != n * nu {
        return Err("the solution's trajectory does not match the problem".into());
    }
    for (i, d) in directions.iter().enumerate() {
        if d.running.len() != n * nr || d.terminal.len() != nt {
            return Err(format!(
                "weight direction {i}: {} running and {} terminal entries, expected {} and {nt}",
                d.running.len(),
                d.terminal.len(),
                n * nr
            ));
        }
    }
    let lambda = multipliers(p, sol);
    let at = At {
        x: &sol.x,
        u: &sol.u,
        lambda: &lambda,
        mu: sol.penalty,
    };
    let e = expand(p, &at)?;
    let mut dx = vec![];
    let mut du = vec![];
    for d in directions {
        let term = mixed(&e.data[n], &d.terminal, nx);
        let run = |k: usize| mixed(&e.data[k], &d.running[k * nr..(k + 1) * nr], nx + nu);
        let (x, u) = lq_solve(&e.data, &e.factors, term, &run, nx, nu);
        dx.push(x);
        du.push(u);
    }
    Ok(Sensitivity {
        dx,
        du,
        costates: e.costates,
        stationarity: e.stationarity.0,
        active_bounds: e.held.iter().filter(|h| **h).count(),
        regularised_knots: e.regularised.0.len(),
        max_regularisation: e.regularised.1,
        regularised_at: e.regularised.0,
        worst_knot: e.stationarity.1,
    })
}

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

fn weights_at<P: OptimalControlProblem>(p: &P, k: usize, w: &mut [f64]) {
    if k == p.knots() {
        p.terminal_weights(&mut w[..p.terminal_dim()]);
    } else {
        p.running_weights(k, &mut w[..p.running_dim()]);
    }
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

/// First-order data of every knot, then the costates by the adjoint recursion.
fn first_and_costates<P: OptimalControlProblem>(
    p: &P,
    at: &At<'_>,
) -> Result<(Vec<KnotSecond>, Vec<f64>), String> {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt) = (p.running_dim(), p.terminal_dim());
    let mut data: Vec<KnotSecond> = (0..=n)
        .map(|k| {
            let nz = nx + if k == n { 0 } else { nu };
            KnotSecond {
                fx: vec![0.0; nx * nx],
                fu: vec![0.0; nx * nu],
                grad: vec![0.0; nz],
                hess: vec![0.0; nz * nz],
                r: vec![],
                jr: vec![],
            }
        })
        .collect();
    data.par_iter_mut().enumerate().for_each(|(k, d)| {
        let nuk = if k == n { 0 } else { nu };
        let mut z = at.x[k * nx..(k + 1) * nx].to_vec();
        z.extend_from_slice(&at.u[k * nu..k * nu + nuk]);
        let mut w = vec![0.0; nr.max(nt)];
        weights_at(p, k, &mut w);
        knot_first(p, k, &z, at, &w, d);
    });
    if data.iter().any(|d| {
        d.grad
            .iter()
            .chain(&d.fx)
            .chain(&d.fu)
            .any(|v| !v.is_finite())
    }) {
        return Err("non-finite derivatives at the solution".into());
    }
    let mut lam = vec![0.0; (n + 1) * nx];
    lam[n * nx..].copy_from_slice(&data[n].grad[..nx]);
    for k in (1..n).rev() {
        for i in 0..nx {
            let mut s = data[k].grad[i];
            for j in 0..nx {
                s += data[k].fx[j * nx + i] * lam[(k + 1) * nx + j];
            }
            lam[k * nx + i] = s;
        }
    }
    Ok((data, lam))
}

/// `dJ/du` of control `i` (knot-major): `∇_u ℓ_k + f_uᵀ λ_{k+1}`.
pub(crate) fn control_gradient(
    data: &[KnotSecond],
    lam: &[f64],
    i: usize,
    nx: usize,
    nu: usize,
) -> f64 {
    let (k, a) = (i / nu, i % nu);
    let mut s = data[k].grad[nx + a];
    for j in 0..nx {
        s += data[k].fu[j * nu + a] * lam[(k + 1) * nx + j];
    }
    s
}

/// Largest `|∇_u ℓ_k + f_uᵀ λ_{k+1}|` over the free controls, and its knot.
fn stationarity(
    data: &[KnotSecond],
    lam: &[f64],
    held: &[bool],
    nx: usize,
    nu: usize,
) -> (f64, usize) {
    let n = data.len() - 1;
    let mut worst = (0.0f64, 0);
    for k in 0..n {
        for a in 0..nu {
            if held[k * nu + a] {
                continue;
            }
            let mut s = data[k].grad[nx + a];
            for j in 0..nx {
                s += data[k].fu[j * nu + a] * lam[(k + 1) * nx + j];
            }
            if s.abs() > worst.0 {
                worst = (s.abs(), k);
            }
        }
    }
    worst
}

/// `Q` blocks at knot `k` from the next value Hessian `P`:
/// `(Q_xx, Q_uu, Q_ux)` with `Q = H_k + [A B]ᵀ P [A B]`.
fn q_blocks(d: &KnotSecond, pm: &[f64], nx: usize, nu: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nz = nx + nu;
    // AB = [A B] (nx × nz), P AB (nx × nz)
    let ab = |i: usize, c: usize| {
        if c < nx {
            d.fx[i * nx + c]
        } else {
            d.fu[i * nu + c - nx]
        }
    };
    let mut pab = vec![0.0; nx * nz];
    for i in 0..nx {
        for c in 0..nz {
            pab[i * nz + c] = (0..nx).map(|m| pm[i * nx + m] * ab(m, c)).sum();
        }
    }
    let mut q = d.hess.clone();
    for a in 0..nz {
        for b in 0..nz {
            q[a * nz + b] += (0..nx).map(|m| ab(m, a) * pab[m * nz + b]).sum::<f64>();
        }
    }
    let mut qxx = vec![0.0; nx * nx];
    let mut quu = vec![0.0; nu * nu];
    let mut qux = vec![0.0; nu * nx];
    for i in 0..nx {
        for j in 0..nx {
            qxx[i * nx + j] = q[i * nz + j];
        }
    }
    for a in 0..nu {
        for b in 0..nu {
            quu[a * nu + b] = q[(nx + a) * nz + nx + b];
        }
        for j in 0..nx {
            qux[a * nx + j] = q[(nx + a) * nz + j];
        }
    }
    (qxx, quu, qux)
}

/// The Riccati factorisation, terminal knot down, controls at a bound held.
fn factorise(
    data: &[KnotSecond],
    held: &[bool],
    nx: usize,
    nu: usize,
) -> Result<(Vec<Factor>, Regularised), String> {
    factorise_shifted(data, held, nx, nu, 0.0)
}

/// [`factorise`] with `shift` added to every `Q_uu`'s diagonal first (a
/// Levenberg-Marquardt step); the knots listed as regularised needed more.
pub(crate) fn factorise_shifted(
    data: &[KnotSecond],
    held: &[bool],
    nx: usize,
    nu: usize,
    shift: f64,
) -> Result<(Vec<Factor>, Regularised), String> {
    let n = data.len() - 1;
    let mut reg = (vec![], 0.0f64);
    let mut pm = data[n].hess.clone();
    let mut out: Vec<Factor> = Vec::with_capacity(n);
    for k in (0..n).rev() {
        let (qxx, quu, qux) = q_blocks(&data[k], &pm, nx, nu);
        let free: Vec<usize> = (0..nu).filter(|a| !held[k * nu + a]).collect();
        let m = free.len();
        let fill = |rho: f64| {
            let mut c = vec![0.0; m * m];
            for (i, &a) in free.iter().enumerate() {
                for (j, &b) in free.iter().enumerate() {
                    c[i * m + j] = quu[a * nu + b];
                }
                c[i * m + i] += rho;
            }
            c
        };
        let mut chol = fill(shift);
        if !cholesky_in_place(&mut chol, m) {
            // not a strict local minimum in the exact Hessian here (a kink of the
            // seat contact or a hinge, or a saddle of the true Lagrangian that
            // Gauss-Newton cannot see): regularise as Levenberg-Marquardt does,
            // from a millionth of the diagonal up, and count the knot
            let scale = (0..m)
                .map(|i| chol_diag(&quu, nu, &free, i))
                .fold(0.0, f64::max);
            let mut rho = 1e-6 * scale.max(1e-12);
            loop {
                chol = fill(shift + rho);
                if cholesky_in_place(&mut chol, m) {
                    break;
                }
                rho *= 10.0;
                if !(rho < 1e6 * scale.max(1.0)) {
                    return Err(format!(
                        "the reduced Hessian Q_uu at knot {k} is not positive definite \
                         even regularised by {rho:.1e}"
                    ));
                }
            }
            reg.0.push(k);
            reg.1 = reg.1.max(rho);
        }
        let mut gain = vec![0.0; nu * nx];
        let mut col = vec![0.0; m];
        for j in 0..nx {
            for (i, &a) in free.iter().enumerate() {
                col[i] = -qux[a * nx + j];
            }
            cholesky_solve(&chol, m, &mut col);
            for (i, &a) in free.iter().enumerate() {
                gain[a * nx + j] = col[i];
            }
        }
        // P = Q_xx + Q_uxᵀ K (K optimal on the free set: Kᵀ Q_uu K + Kᵀ Q_ux = 0)
        for i in 0..nx {
            for j in 0..nx {
                pm[i * nx + j] = qxx[i * nx + j]
                    + (0..nu)
                        .map(|a| qux[a * nx + i] * gain[a * nx + j])
                        .sum::<f64>();
            }
        }
        // symmetrise against rounding
        for i in 0..nx {
            for j in 0..i {
                let v = 0.5 * (pm[i * nx + j] + pm[j * nx + i]);
                pm[i * nx + j] = v;
                pm[j * nx + i] = v;
            }
        }
        out.push(Factor { free, chol, gain });
    }
    out.reverse();
    reg.0.reverse();
    Ok((out, reg))
}

/// `|Q_uu|` on the diagonal of free control `i`.
fn chol_diag(quu: &[f64], nu: usize, free: &[usize], i: usize) -> f64 {
    quu[free[i] * nu + free[i]].abs()
}

/// `2 Jᵀ diag(dw) r` at a knot: the mixed derivative `∂∇_z ℓ/∂θ`.
fn mixed(d: &KnotSecond, dw: &[f64], nz: usize) -> Vec<f64> {
    let mut g = vec![0.0; nz];
    for i in 0..d.r.len() {
        let c = 2.0 * dw[i] * d.r[i];
        if c != 0.0 {
            for a in 0..nz {
                g[a] += c * d.jr[i * nz + a];
            }
        }
    }
    g
}

/// The LQ problem's solution for one linear term (terminal `g_N`, running
/// `g_k(k)`): the linear backward recursion on the shared factorisation, then
/// the forward rollout from `δx_0 = 0`.
pub(crate) fn lq_solve(
    data: &[KnotSecond],
    factors: &[Factor],
    terminal: Vec<f64>,
    running: &dyn Fn(usize) -> Vec<f64>,
    nx: usize,
    nu: usize,
) -> (Vec<f64>, Vec<f64>) {
    let n = data.len() - 1;
    let nz = nx + nu;
    let mut pv = terminal;
    let mut kff = vec![0.0; n * nu];
    for k in (0..n).rev() {
        let d = &data[k];
        // q = g + [A B]ᵀ p
        let mut q = running(k);
        for c in 0..nz {
            for i in 0..nx {
                let ab = if c < nx {
                    d.fx[i * nx + c]
                } else {
                    d.fu[i * nu + c - nx]
                };
                q[c] += ab * pv[i];
            }
        }
        let f = &factors[k];
        let m = f.free.len();
        let mut col: Vec<f64> = f.free.iter().map(|&a| -q[nx + a]).collect();
        cholesky_solve(&f.chol, m, &mut col[..m]);
        for (i, &a) in f.free.iter().enumerate() {
            kff[k * nu + a] = col[i];
        }
        // p = q_x + Kᵀ q_u (the terms in k cancel with K optimal)
        for i in 0..nx {
            pv[i] = q[i] + (0..nu).map(|a| f.gain[a * nx + i] * q[nx + a]).sum::<f64>();
        }
    }
    let mut dx = vec![0.0; (n + 1) * nx];
    let mut du = vec![0.0; n * nu];
    for k in 0..n {
        let f = &factors[k];
        for a in 0..nu {
            let mut v = kff[k * nu + a];
            for j in 0..nx {
                v += f.gain[a * nx + j] * dx[k * nx + j];
            }
            du[k * nu + a] = v;
        }
        let d = &data[k];
        for i in 0..nx {
            let mut v = 0.0;
            for j in 0..nx {
                v += d.fx[i * nx + j] * dx[k * nx + j];
            }
            for a in 0..nu {
                v += d.fu[i * nu + a] * du[k * nu + a];
            }
            dx[(k + 1) * nx + i] = v;
        }
    }
    (dx, du)
}
