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

mod lq;
mod polish;
mod second_order;

pub(crate) use lq::{Factor, factorise_shifted};
pub(crate) use polish::{
    PolicyStep, bounds, decrement, diagonal_scale, newton_step, policy_trial, rollout_cost,
    rollout_policy_cost,
};
pub use polish::{Polish, newton_polish, polish};
pub(crate) use second_order::KnotSecond;

use super::ddp::{DdpSolution, OptimalControlProblem};
use lq::{factorise, lq_solve};
use second_order::{control_gradient, exact_hessians, first_and_costates, mixed, stationarity};

/// A direction in the weights: `∂wᵢ/∂θ` of every running residual (`N × nr`,
/// knot-major, as `running_weights` writes them) and terminal residual (`nt`).
#[derive(Clone, Debug, PartialEq)]
pub struct WeightDirection {
    /// `∂wᵢ/∂θ` of the running residuals, `N × nr`, knot-major.
    pub running: Vec<f64>,
    /// `∂wᵢ/∂θ` of the terminal residuals, `nt`.
    pub terminal: Vec<f64>,
}

/// The first-order change of the optimum along each direction: states
/// `(N + 1) × nx` and controls `N × nu` per direction, and the costates.
#[derive(Clone, Debug)]
pub struct Sensitivity {
    /// `dx/dθ` per direction, `(N + 1) × nx` each (`dx_0 = 0`: the initial state is given).
    pub dx: Vec<Vec<f64>>,
    /// `du/dθ` per direction, `N × nu` each (zero on the controls held at a bound).
    pub du: Vec<Vec<f64>>,
    /// `λ_1..λ_N` (index 0 unused, zeros), `(N + 1) × nx`.
    pub costates: Vec<f64>,
    /// Largest `|∇_u L|` over the free controls: how stationary the solution was.
    pub stationarity: f64,
    /// Controls held at a bound.
    pub active_bounds: usize,
    /// How many knots had an exact `Q_uu` that was not positive definite and was
    /// regularised (the sensitivity there is approximate).
    pub regularised_knots: usize,
    /// The largest regularisation added to a `Q_uu` diagonal (0 when none was needed).
    pub max_regularisation: f64,
    /// The regularised knots, ascending.
    pub regularised_at: Vec<usize>,
    /// The knot of the largest `|∇_u L|` over the free controls.
    pub worst_knot: usize,
}

/// What the sensitivity needs of the solve besides the problem: the solution's
/// trajectory and its augmented-Lagrangian multipliers and penalty.
pub(crate) struct At<'a> {
    pub x: &'a [f64],
    pub u: &'a [f64],
    pub lambda: &'a [f64],
    pub mu: f64,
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
    let (mut data, costates) = first_and_costates(p, at)?;
    exact_hessians(p, at, &costates, &mut data);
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
