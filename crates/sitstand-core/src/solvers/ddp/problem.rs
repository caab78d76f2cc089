//! The problem the solver is given: dynamics, residuals, constraints and bounds.

use super::autodiff::D;
use crate::scalar::Scalar;

/// A discrete-time optimal control problem over knots `0..N`: states `x_0..x_N`
/// (`x_0` given), controls `u_0..u_{N−1}`.
pub trait OptimalControlProblem: Sync {
    /// Scratch space of the problem's functions, one per thread and scalar type.
    type Scratch<T: Scalar>;
    /// A fresh scratch for scalar `T` (the solver makes one per thread: `f64` for rollouts, dual numbers for derivatives).
    fn scratch<T: Scalar>(&self) -> Self::Scratch<T>;
    /// `nx`, the length of a state `x_k`.
    fn state_dim(&self) -> usize;
    /// `nu`, the length of a control `u_k`.
    fn control_dim(&self) -> usize;
    /// N, the number of controls.
    fn knots(&self) -> usize;
    /// `nr`, the residuals of the running cost `Σ wᵢ rᵢ(x_k, u_k)²` at a knot.
    fn running_dim(&self) -> usize;
    /// `nt`, the residuals of the terminal cost `Σ wᵢ rᵢ(x_N)²`.
    fn terminal_dim(&self) -> usize;
    /// State constraints `g_k(x_k) ≤ 0` per knot (`k = 1..=N`); 0 for none.
    fn constraint_dim(&self) -> usize {
        0
    }
    /// The next state `x_{k+1} = f_k(x_k, u_k)` into `next`, at knot `k < N`.
    fn dynamics<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
    );
    /// Running residuals at knot `k < N`: the cost there is `Σ wᵢ rᵢ²`.
    fn running<T: Scalar>(&self, s: &mut Self::Scratch<T>, k: usize, x: &[T], u: &[T], r: &mut [T]);
    /// The weights `wᵢ` of the running residuals at knot `k < N` (a zero weight switches its residual off: the solver skips the row).
    fn running_weights(&self, k: usize, w: &mut [f64]);
    /// `dynamics` then `running` at the same knot; a problem may override it to share
    /// work between the two (a forward dynamics, say).
    fn dynamics_and_running<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
        r: &mut [T],
    ) {
        self.dynamics(s, k, x, u, next);
        self.running(s, k, x, u, r);
    }
    /// Terminal residuals at `x_N`: the cost there is `Σ wᵢ rᵢ²`.
    fn terminal<T: Scalar>(&self, s: &mut Self::Scratch<T>, x: &[T], r: &mut [T]);
    /// The weights of the terminal residuals.
    fn terminal_weights(&self, w: &mut [f64]);
    /// The state constraints `g_k(x_k)` at knot `k = 1..=N` into `g` (`constraint_dim` entries), feasible when `≤ 0`; the default has none.
    fn constraints<T: Scalar>(&self, _s: &mut Self::Scratch<T>, _k: usize, _x: &[T], _g: &mut [T]) {
    }
    /// Control bounds at knot `k` (infinite for none).
    fn control_bounds(&self, k: usize, lower: &mut [f64], upper: &mut [f64]);
    /// The derivatives of a running knot `k < N` by the problem's own means:
    /// at `z = [x, u]`, the values of `[x_{k+1}, r, g]` into `val` and their
    /// Jacobian, row-major `val.len() × z.len()`, into `jac` (`g`, the
    /// constraints, only when `val` has room for them: `k > 0`). Exactly what
    /// the solver's dual pass over `dynamics_and_running` and `constraints`
    /// would give, up to round-off, only cheaper (analytic derivatives of the
    /// dynamics, say). False, the default: the solver differentiates by dual
    /// numbers.
    fn knot_derivatives(
        &self,
        _s: &mut Self::Scratch<D>,
        _k: usize,
        _z: &[f64],
        _val: &mut [f64],
        _jac: &mut [f64],
    ) -> bool {
        false
    }
}

/// A problem with its own knot derivatives switched off: the solver
/// differentiates it by dual numbers. To compare the two paths (tests, the
/// `ddp` bench) on one problem in one run.
pub struct DualPath<'a, P>(pub &'a P);

impl<P: OptimalControlProblem> OptimalControlProblem for DualPath<'_, P> {
    type Scratch<T: Scalar> = P::Scratch<T>;
    fn scratch<T: Scalar>(&self) -> P::Scratch<T> {
        self.0.scratch()
    }
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.control_dim()
    }
    fn knots(&self) -> usize {
        self.0.knots()
    }
    fn running_dim(&self) -> usize {
        self.0.running_dim()
    }
    fn terminal_dim(&self) -> usize {
        self.0.terminal_dim()
    }
    fn constraint_dim(&self) -> usize {
        self.0.constraint_dim()
    }
    fn dynamics<T: Scalar>(
        &self,
        s: &mut P::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
    ) {
        self.0.dynamics(s, k, x, u, next)
    }
    fn running<T: Scalar>(&self, s: &mut P::Scratch<T>, k: usize, x: &[T], u: &[T], r: &mut [T]) {
        self.0.running(s, k, x, u, r)
    }
    fn running_weights(&self, k: usize, w: &mut [f64]) {
        self.0.running_weights(k, w)
    }
    fn dynamics_and_running<T: Scalar>(
        &self,
        s: &mut P::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
        r: &mut [T],
    ) {
        self.0.dynamics_and_running(s, k, x, u, next, r)
    }
    fn terminal<T: Scalar>(&self, s: &mut P::Scratch<T>, x: &[T], r: &mut [T]) {
        self.0.terminal(s, x, r)
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        self.0.terminal_weights(w)
    }
    fn constraints<T: Scalar>(&self, s: &mut P::Scratch<T>, k: usize, x: &[T], g: &mut [T]) {
        self.0.constraints(s, k, x, g)
    }
    fn control_bounds(&self, k: usize, lower: &mut [f64], upper: &mut [f64]) {
        self.0.control_bounds(k, lower, upper)
    }
}
