//! Control-limited differential dynamic programming (Tassa, Mansard & Todorov 2014)
//! for discrete dynamics `x_{k+1} = f_k(x_k, u_k)` with box limits on `u`, inside an
//! augmented-Lagrangian loop for state constraints `g_k(x_k) ≤ 0` (as ALTRO does).
//!
//! The solver knows nothing of people. A problem gives its dynamics, its cost as
//! weighted squared residuals `Σ wᵢ rᵢ(x, u)²` (hinges such as `max(0, ·)` are
//! residuals too), its constraints and its bounds, all generic over the scalar:
//! the solver differentiates them exactly with vector dual numbers, and uses the
//! Gauss-Newton Hessian `2 Jᵀ W J` of the cost and first-order dynamics (iLQR, as in
//! Tassa et al.). The backward pass solves a box QP per knot and keeps clamped
//! directions out of the feedback gains; Levenberg-Marquardt regularisation of
//! `Q_uu` follows Tassa's adaptive schedule; the forward pass is a backtracking line
//! search on the actual cost.
//!
//! With [`Shooting::Multiple`] it is feasibility-driven DDP (Mastalli et al. 2020,
//! Crocoddyl's Box-FDDP): the states are a guess with gaps that the steps close, which
//! on Crocoddyl's three-link problem takes 12 iterations instead of 32; it is not the
//! default because on two assisted examples it ends in worse local optima
//! (docs/reproduction.md). `kkt_tolerance` switches the stopping rule from the cost
//! change to the model decrease of the full step.

use super::autodiff::{self, D};
use super::box_qp::BoxQp;
use crate::scalar::Scalar;
use rayon::prelude::*;
use std::time::Instant;

/// A discrete-time optimal control problem over knots `0..N`: states `x_0..x_N`
/// (`x_0` given), controls `u_0..u_{N−1}`.
pub trait OptimalControlProblem: Sync {
    /// Scratch space of the problem's functions, one per thread and scalar type.
    type Scratch<T: Scalar>;
    fn scratch<T: Scalar>(&self) -> Self::Scratch<T>;
    fn state_dim(&self) -> usize;
    fn control_dim(&self) -> usize;
    /// N, the number of controls.
    fn knots(&self) -> usize;
    /// Residuals of the running cost at a knot, and of the terminal cost.
    fn running_dim(&self) -> usize;
    fn terminal_dim(&self) -> usize;
    /// State constraints `g_k(x_k) ≤ 0` per knot (`k = 1..=N`); 0 for none.
    fn constraint_dim(&self) -> usize {
        0
    }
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
    fn terminal<T: Scalar>(&self, s: &mut Self::Scratch<T>, x: &[T], r: &mut [T]);
    fn terminal_weights(&self, w: &mut [f64]);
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

/// How a solve ended.
#[derive(Clone, Debug, PartialEq)]
pub enum DdpStatus {
    /// The cost change and the expected improvement met their tolerances, and the
    /// constraints hold to tolerance.
    Converged,
    /// The iteration cap was reached first.
    IterationLimit,
    /// The constraints could not be met: the augmented-Lagrangian loop ended with
    /// a violation above tolerance, at its penalty or outer-iteration cap or when
    /// the raised penalty left no descent direction (a local verdict, as IPOPT's
    /// infeasibility detection is).
    ConstraintsUnmet { violation: f64 },
    /// A non-finite value, or regularisation beyond its cap (no descent direction).
    NumericalFailure(String),
    /// The inputs cannot start a solve (wrong lengths, a non-finite initial state):
    /// what is wrong. Nothing was solved.
    InvalidInput(String),
}

/// Settings, with Tassa's defaults where he gives them.
#[derive(Clone, Debug)]
pub struct DdpSettings {
    pub max_iterations: usize,
    /// Converged when an accepted step changes the cost by less than this, relatively.
    pub cost_tolerance: f64,
    /// Converged when the mean over knots of max_i |kᵢ| / (|uᵢ| + 1) is below this.
    pub gradient_tolerance: f64,
    pub regularization_init: f64,
    pub regularization_min: f64,
    pub regularization_max: f64,
    pub regularization_factor: f64,
    /// Line-search step lengths, tried in order.
    pub line_search: Vec<f64>,
    /// Accept a step when actual / expected reduction exceeds this.
    pub armijo: f64,
    /// Augmented Lagrangian: initial penalty, growth factor, cap, outer iterations
    /// and the constraint tolerance.
    pub penalty_init: f64,
    pub penalty_factor: f64,
    pub penalty_max: f64,
    pub max_outer_iterations: usize,
    pub constraint_tolerance: f64,
    /// Cost tolerance of the inner solves while the constraints are still violated
    /// (ALTRO's looser intermediate tolerance).
    pub intermediate_cost_tolerance: f64,
    /// Differentiate the knots in parallel (rayon).
    pub parallel: bool,
    /// Single shooting (every iterate a rollout) or feasibility-driven multiple
    /// shooting (FDDP: the states are free, with gaps the steps close).
    pub shooting: Shooting,
    /// The KKT stopping rule, on when positive: once the gaps are closed and the
    /// constraints hold to `constraint_tolerance`, converged when the decrease the
    /// model predicts for the full step, `−(dv₀ + dv₁) = ½ gᵀ Q_uu⁻¹ g` over the
    /// free controls (the squared KKT residual of the box-constrained controls in
    /// the `Q_uu⁻¹` metric), is at most this × max(1, |J|); the cost-change rule
    /// then stops only at `stall_tolerance`. 0: the cost-change rule alone.
    pub kkt_tolerance: f64,
    /// Under the KKT rule, converged also when an accepted step changes the cost by
    /// less than this, relatively: where hinge residuals keep the Gauss-Newton
    /// model from predicting the actual decrease, the iterate stalls without the
    /// model decrease ever vanishing.
    pub stall_tolerance: f64,
}

/// How the states of an iterate relate to its controls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Shooting {
    /// Every iterate is the rollout of its controls (classical DDP, Tassa et al.).
    #[default]
    Single,
    /// Feasibility-driven DDP (Mastalli et al. 2020, Crocoddyl's FDDP): the states
    /// start as a guess (`x_k = x_0` unless given), the gaps
    /// `f_k = f(x_{k−1}, u_{k−1}) − x_k` enter the backward pass, a step of length
    /// α leaves `(1 − α) f_k`, and a full step closes them, after which it is DDP.
    /// While gaps remain, the feedback is that of the unconstrained `Q_uu` (the
    /// forward pass still clamps), as in Crocoddyl's Box-FDDP.
    Multiple,
}

impl Default for DdpSettings {
    fn default() -> Self {
        DdpSettings {
            max_iterations: 200,
            cost_tolerance: 1e-7,
            gradient_tolerance: 1e-4,
            regularization_init: 0.0,
            regularization_min: 1e-8,
            regularization_max: 1e10,
            regularization_factor: 1.6,
            line_search: (0..11).map(|i| 10f64.powf(-0.3 * i as f64)).collect(),
            armijo: 1e-4,
            penalty_init: 1.0,
            penalty_factor: 10.0,
            penalty_max: 1e9,
            max_outer_iterations: 12,
            constraint_tolerance: 1e-4,
            intermediate_cost_tolerance: 1e-4,
            parallel: true,
            shooting: Shooting::Single,
            kkt_tolerance: 0.0,
            stall_tolerance: 1e-9,
        }
    }
}

/// A solve's result. Trajectories are flat, knot-major.
#[derive(Clone, Debug)]
pub struct DdpSolution {
    pub status: DdpStatus,
    /// States, `(N + 1) × nx`.
    pub x: Vec<f64>,
    /// Controls, `N × nu`.
    pub u: Vec<f64>,
    /// Feedforward terms of the last backward pass, `N × nu`.
    pub feedforward: Vec<f64>,
    /// Feedback gains `K_k`, `N × nu × nx` row-major: `u = ū + K (x − x̄)`.
    pub gains: Vec<f64>,
    /// The cost (without the augmented-Lagrangian terms).
    pub cost: f64,
    /// DDP iterations over all outer loops.
    pub iterations: usize,
    pub outer_iterations: usize,
    /// Cost after every accepted iteration (with the AL terms of its outer loop).
    pub cost_history: Vec<f64>,
    /// Line-search step of every accepted iteration.
    pub step_history: Vec<f64>,
    /// Largest `max(0, g)` over knots and constraints.
    pub constraint_violation: f64,
    /// The last gradient measure and regularisation.
    pub gradient: f64,
    pub regularization: f64,
    pub seconds: f64,
    /// Time in the expansions, the backward passes and the line searches (s).
    pub phase_seconds: [f64; 3],
    /// The augmented-Lagrangian multipliers `(N + 1) × ng` and penalty of the last
    /// inner solve: the iterate is a stationary point of the cost plus those terms
    /// (what a sensitivity analysis of the optimum differentiates). Empty and 1 without
    /// constraints.
    pub multipliers: Vec<f64>,
    pub penalty: f64,
}

impl DdpSolution {
    pub fn state(&self, k: usize, nx: usize) -> &[f64] {
        &self.x[k * nx..(k + 1) * nx]
    }
    pub fn control(&self, k: usize, nu: usize) -> &[f64] {
        &self.u[k * nu..(k + 1) * nu]
    }
}

/// The expansion of one knot: dynamics Jacobians and the Gauss-Newton cost
/// gradient and Hessian (row-major).
#[derive(Clone, Debug)]
pub struct KnotDerivs {
    /// ∂f/∂x, `nx × nx`.
    pub fx: Vec<f64>,
    /// ∂f/∂u, `nx × nu`.
    pub fu: Vec<f64>,
    pub lx: Vec<f64>,
    pub lu: Vec<f64>,
    pub lxx: Vec<f64>,
    pub luu: Vec<f64>,
    /// ∂²ℓ/∂u∂x, `nu × nx`.
    pub lux: Vec<f64>,
}

impl KnotDerivs {
    fn new(nx: usize, nu: usize) -> Self {
        KnotDerivs {
            fx: vec![0.0; nx * nx],
            fu: vec![0.0; nx * nu],
            lx: vec![0.0; nx],
            lu: vec![0.0; nu],
            lxx: vec![0.0; nx * nx],
            luu: vec![0.0; nu * nu],
            lux: vec![0.0; nu * nx],
        }
    }
}

/// Per-thread scratch of the derivative pass.
struct DerivScratch<P: OptimalControlProblem> {
    s: P::Scratch<D>,
    /// The knot's inputs `z = [x, u]`, as values and as seeded duals.
    z: Vec<f64>,
    zd: Vec<D>,
    /// Outputs `[x_{k+1}, r, g]` as duals, their values and their Jacobian (rows of `nz`).
    out: Vec<D>,
    val: Vec<f64>,
    jac: Vec<f64>,
    w: Vec<f64>,
}

/// Augmented-Lagrangian state: multipliers `(N + 1) × ng` and the penalty.
struct Lagrangian {
    lambda: Vec<f64>,
    mu: f64,
}

/// The nominal controls `ū` and their box bounds, over the horizon or at one
/// knot: what the backward pass clamps the feedforward step against.
struct ControlBox<'a> {
    u: &'a [f64],
    lo: &'a [f64],
    hi: &'a [f64],
}

/// The policy the backward pass writes, over the horizon or at one knot: the
/// feedforward steps `k` (`nu` per knot) and the feedback gains `K` (`nu × nx`
/// per knot, row-major).
struct Policy<'a> {
    kff: &'a mut [f64],
    gains: &'a mut [f64],
}

/// Multiple shooting's share of a backward pass: the gaps it shifts the value
/// function by, where it keeps every `V_xx`, and the gap terms of the expected
/// improvement it sums.
struct GapPass<'a> {
    f: &'a [f64],
    vxx: &'a mut [f64],
    terms: &'a mut [f64; 2],
}

/// Working memory of the backward pass, allocated once per solve: the value
/// function `V_x`, `V_xx` carried from knot to knot, the `Q` expansion of the
/// current knot (Tassa et al. 2014, eq. 5) and the box-QP workspace.
struct BackwardScratch {
    vx: Vec<f64>,
    vxx: Vec<f64>,
    qx: Vec<f64>,
    qu: Vec<f64>,
    qxx: Vec<f64>,
    quu: Vec<f64>,
    quu_reg: Vec<f64>,
    qux: Vec<f64>,
    /// `V_xx f_x` and `V_xx f_u`.
    vfx: Vec<f64>,
    vfu: Vec<f64>,
    du: Vec<f64>,
    /// `Q_uu k`.
    quu_k: Vec<f64>,
    /// `V_xx f` of a gap.
    vf: Vec<f64>,
    /// Bounds of the feedforward step, `lower − ū` and `upper − ū`.
    lo_k: Vec<f64>,
    hi_k: Vec<f64>,
    qp: BoxQp,
}

impl BackwardScratch {
    fn new(nx: usize, nu: usize) -> Self {
        BackwardScratch {
            vx: vec![0.0; nx],
            vxx: vec![0.0; nx * nx],
            qx: vec![0.0; nx],
            qu: vec![0.0; nu],
            qxx: vec![0.0; nx * nx],
            quu: vec![0.0; nu * nu],
            quu_reg: vec![0.0; nu * nu],
            qux: vec![0.0; nu * nx],
            vfx: vec![0.0; nx * nx],
            vfu: vec![0.0; nx * nu],
            du: vec![0.0; nu],
            quu_k: vec![0.0; nu],
            vf: vec![0.0; nx],
            lo_k: vec![0.0; nu],
            hi_k: vec![0.0; nu],
            qp: BoxQp::new(nu),
        }
    }
}

/// The iterate of a solve and everything that carries over between iterations.
struct SolveState<P: OptimalControlProblem> {
    x: Vec<f64>,
    u: Vec<f64>,
    /// The line search's trial trajectory, swapped in when accepted.
    x_new: Vec<f64>,
    u_new: Vec<f64>,
    /// Control bounds, `N × nu`.
    lo: Vec<f64>,
    hi: Vec<f64>,
    al: Lagrangian,
    derivs: Vec<KnotDerivs>,
    kff: Vec<f64>,
    gains: Vec<f64>,
    /// Expected cost change `α dv[0] + α² dv[1]` of the last backward pass.
    dv: [f64; 2],
    /// Multiple shooting: the gaps `f_k = f(x_{k−1}, u_{k−1}) − x_k`, `(N + 1) × nx`
    /// (`f_0 = 0`: `x_0` is given), the line search's trial gaps, and whether they
    /// are closed (always, in single shooting).
    gaps: Vec<f64>,
    gaps_new: Vec<f64>,
    feasible: bool,
    /// `V_xx` at every knot of the last backward pass, `(N + 1) × nx × nx`, and the
    /// gap terms `[−Σ V̂_xᵀf, Σ fᵀV_xx f]` of the expected improvement (Crocoddyl's
    /// `dg`, `dq` less the control terms): multiple shooting only.
    vxx_all: Vec<f64>,
    gap_terms: [f64; 2],
    /// `Σ fᵀV_xx (x̂ − x)` of the last trial (Crocoddyl's `dv`).
    dv_trial: f64,
    /// Control bounds of the unconstrained backward pass while gaps remain.
    free_lo: Vec<f64>,
    free_hi: Vec<f64>,
    /// Cost of the iterate, with the AL terms, and its constraint violation.
    cost: f64,
    violation: f64,
    /// Regularisation `ρ` of `Q_uu` and its multiplicative step `Δ` (Tassa's schedule).
    rho: f64,
    drho: f64,
    gnorm: f64,
    iterations: usize,
    outer: usize,
    history: Vec<f64>,
    steps: Vec<f64>,
    phases: [f64; 3],
    bw: BackwardScratch,
    fs: P::Scratch<f64>,
    rbuf: Vec<f64>,
    wbuf: Vec<f64>,
}

/// How one DDP iteration ended.
enum Step {
    /// Go on iterating.
    Continue,
    /// The inner problem (multipliers fixed) converged.
    Converged,
    /// Stop with this status, the iterate kept (regularisation beyond its cap).
    Stop(DdpStatus),
    /// Abort on non-finite values: the solution carries no cost.
    Abort(String),
}

/// What the solver reports after every accepted iteration.
#[derive(Clone, Copy, Debug)]
pub struct IterationLog {
    pub iteration: usize,
    pub outer: usize,
    pub cost: f64,
    pub step: f64,
    pub regularization: f64,
    pub violation: f64,
}

/// The solver.
pub struct Ddp<'a, P: OptimalControlProblem> {
    pub problem: &'a P,
    pub settings: DdpSettings,
    /// Called after every accepted iteration (a progress line, a log).
    pub observer: Option<&'a (dyn Fn(&IterationLog) + Sync)>,
    nx: usize,
    nu: usize,
    n: usize,
    nr: usize,
    nt: usize,
    ng: usize,
}

impl<'a, P: OptimalControlProblem> Ddp<'a, P> {
    pub fn new(problem: &'a P, settings: DdpSettings) -> Self {
        Ddp {
            problem,
            settings,
            observer: None,
            nx: problem.state_dim(),
            nu: problem.control_dim(),
            n: problem.knots(),
            nr: problem.running_dim(),
            nt: problem.terminal_dim(),
            ng: problem.constraint_dim(),
        }
    }

    /// Roll out `u` from `x0`; returns the states. Fails on a non-finite state.
    pub fn rollout(&self, x0: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        let (nx, nu) = (self.nx, self.nu);
        let mut s = self.problem.scratch::<f64>();
        let mut x = vec![0.0; (self.n + 1) * nx];
        x[..nx].copy_from_slice(x0);
        for k in 0..self.n {
            let (cur, rest) = x.split_at_mut((k + 1) * nx);
            self.problem.dynamics(
                &mut s,
                k,
                &cur[k * nx..],
                &u[k * nu..(k + 1) * nu],
                &mut rest[..nx],
            );
            if rest[..nx].iter().any(|v| !v.is_finite()) {
                return Err(format!("the state became non-finite at knot {}", k + 1));
            }
        }
        Ok(x)
    }

    /// The gaps `f(x_{k−1}, u_{k−1}) − x_k` of a trajectory, `(N + 1) × nx`, the
    /// first zero. Fails on a non-finite state.
    fn defects(&self, x: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        let (nx, nu) = (self.nx, self.nu);
        let mut s = self.problem.scratch::<f64>();
        let mut g = vec![0.0; (self.n + 1) * nx];
        for k in 0..self.n {
            let next = &mut g[(k + 1) * nx..(k + 2) * nx];
            self.problem.dynamics(
                &mut s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                next,
            );
            for (i, v) in next.iter_mut().enumerate() {
                *v -= x[(k + 1) * nx + i];
            }
            if next.iter().any(|v| !v.is_finite()) {
                return Err(format!("the state became non-finite at knot {}", k + 1));
            }
        }
        Ok(g)
    }

    /// The cost (without augmented-Lagrangian terms) of rolling `u` out from
    /// `x0`: what a solution's `cost` is, for any controls. At an optimum, its
    /// change with a parameter of the problem at fixed `u` is the optimal cost's
    /// (the envelope theorem; the control bounds are fixed).
    pub fn trajectory_cost(&self, x0: &[f64], u: &[f64]) -> Result<f64, String> {
        let x = self.rollout(x0, u)?;
        let al = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let (plain, _) = self.cost(&x, u, &al);
        Ok(plain)
    }

    /// The cost of a trajectory: (plain cost, augmented-Lagrangian terms).
    fn cost(&self, x: &[f64], u: &[f64], al: &Lagrangian) -> (f64, f64) {
        let (nx, nu, p) = (self.nx, self.nu, self.problem);
        let mut s = p.scratch::<f64>();
        let mut r = vec![0.0; self.nr];
        let mut w = vec![0.0; self.nr];
        let mut running = 0.0;
        for k in 0..self.n {
            p.running(
                &mut s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                &mut r,
            );
            p.running_weights(k, &mut w);
            running += (0..self.nr).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        }
        let (fin, aug) = self.final_and_constraint_cost(&mut s, x, al);
        (running + fin, aug)
    }

    /// Terminal cost and augmented-Lagrangian terms of a trajectory.
    fn final_and_constraint_cost(
        &self,
        s: &mut P::Scratch<f64>,
        x: &[f64],
        al: &Lagrangian,
    ) -> (f64, f64) {
        let (nx, p) = (self.nx, self.problem);
        let mut r = vec![0.0; self.nt];
        let mut w = vec![0.0; self.nt];
        p.terminal(s, &x[self.n * nx..], &mut r);
        p.terminal_weights(&mut w);
        let fin = (0..self.nt).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        let mut aug = 0.0;
        if self.ng > 0 {
            let mut g = vec![0.0; self.ng];
            for k in 1..=self.n {
                p.constraints(s, k, &x[k * nx..(k + 1) * nx], &mut g);
                for i in 0..self.ng {
                    let lam = al.lambda[k * self.ng + i];
                    let a = (g[i] + lam / al.mu).max(0.0);
                    aug += 0.5 * al.mu * a * a - lam * lam / (2.0 * al.mu);
                }
            }
        }
        (fin, aug)
    }

    /// Largest constraint violation along a trajectory.
    pub fn violation(&self, x: &[f64]) -> f64 {
        if self.ng == 0 {
            return 0.0;
        }
        let mut s = self.problem.scratch::<f64>();
        let mut g = vec![0.0; self.ng];
        let mut v = 0.0f64;
        for k in 1..=self.n {
            self.problem
                .constraints(&mut s, k, &x[k * self.nx..(k + 1) * self.nx], &mut g);
            v = g.iter().fold(v, |a, b| a.max(*b));
        }
        v.max(0.0)
    }

    fn new_deriv_scratch(&self) -> DerivScratch<P> {
        let nz = self.nx + self.nu;
        let rows = self.nx + self.nr.max(self.nt) + self.ng;
        DerivScratch {
            s: self.problem.scratch::<D>(),
            z: vec![0.0; nz],
            zd: vec![D::from_re(0.0); nz],
            out: vec![D::from_re(0.0); rows],
            val: vec![0.0; rows],
            jac: vec![0.0; rows * nz],
            w: vec![0.0; rows],
        }
    }

    /// Dynamics Jacobians and the Gauss-Newton cost expansion at knot `k`
    /// (`k = N`: terminal, `u` empty).
    fn differentiate(
        &self,
        ds: &mut DerivScratch<P>,
        k: usize,
        x: &[f64],
        u: &[f64],
        al: &Lagrangian,
        out: &mut KnotDerivs,
    ) {
        let (nx, nu, p) = (self.nx, self.nu, self.problem);
        let terminal = k == self.n;
        let nuk = if terminal { 0 } else { nu };
        let nz = nx + nuk;
        let nres = if terminal { self.nt } else { self.nr };
        let nc = if k > 0 { self.ng } else { 0 };
        let rows = nres + nc;
        // outputs: the next state (none at the terminal knot), residuals, constraints
        let nd = if terminal { 0 } else { nx };
        let m = nd + rows;
        let DerivScratch {
            s,
            z,
            zd,
            out: od,
            val,
            jac,
            w,
        } = ds;
        z[..nx].copy_from_slice(x);
        z[nx..nz].copy_from_slice(&u[..nuk]);
        let (val, jac) = (&mut val[..m], &mut jac[..m * nz]);
        // the problem's own derivatives where it has them, else dual numbers
        let by_problem = !terminal && p.knot_derivatives(s, k, &z[..nz], val, jac);
        if !by_problem {
            autodiff::jacobian(&z[..nz], &mut zd[..nz], &mut od[..m], val, jac, |zd, o| {
                let (xd, ud) = zd.split_at(nx);
                let (next, rest) = o.split_at_mut(nd);
                let (r, g) = rest.split_at_mut(nres);
                if terminal {
                    p.terminal(s, xd, r);
                } else {
                    p.dynamics_and_running(s, k, xd, ud, next, r);
                }
                if nc > 0 {
                    p.constraints(s, k, xd, g);
                }
            });
        }
        for i in 0..nd {
            out.fx[i * nx..(i + 1) * nx].copy_from_slice(&jac[i * nz..i * nz + nx]);
            out.fu[i * nu..(i + 1) * nu].copy_from_slice(&jac[i * nz + nx..(i + 1) * nz]);
        }
        for i in 0..nc {
            // AL residual max(0, g + λ/μ), weight μ/2; the state enters only while active
            let lam = al.lambda[k * self.ng + i];
            let row = nd + nres + i;
            let a = val[row] + lam / al.mu;
            val[row] = a.max(0.0);
            for z in 0..nz {
                if !(a > 0.0 && z < nx) {
                    jac[row * nz + z] = 0.0;
                }
            }
        }
        if terminal {
            p.terminal_weights(&mut w[..nres]);
        } else {
            p.running_weights(k, &mut w[..nres]);
        }
        for i in 0..nc {
            w[nres + i] = 0.5 * al.mu;
        }
        // Gauss-Newton: ℓ_z = 2 Jᵀ W r, ℓ_zz = 2 Jᵀ W J
        out.lx.iter_mut().for_each(|v| *v = 0.0);
        out.lu.iter_mut().for_each(|v| *v = 0.0);
        out.lxx.iter_mut().for_each(|v| *v = 0.0);
        out.luu.iter_mut().for_each(|v| *v = 0.0);
        out.lux.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..rows {
            let wr = 2.0 * w[i];
            if wr == 0.0 {
                continue;
            }
            let row = &jac[(nd + i) * nz..(nd + i + 1) * nz];
            let r = val[nd + i];
            for a in 0..nz {
                let ja = row[a];
                if ja == 0.0 {
                    continue;
                }
                let wja = wr * ja;
                if a < nx {
                    out.lx[a] += wja * r;
                    for b in 0..nx {
                        out.lxx[a * nx + b] += wja * row[b];
                    }
                } else {
                    let au = a - nx;
                    out.lu[au] += wja * r;
                    for b in 0..nuk {
                        out.luu[au * nu + b] += wja * row[nx + b];
                    }
                    for b in 0..nx {
                        out.lux[au * nx + b] += wja * row[b];
                    }
                }
            }
        }
    }

    fn differentiate_all(&self, x: &[f64], u: &[f64], al: &Lagrangian, d: &mut [KnotDerivs]) {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        let work = |ds: &mut DerivScratch<P>, (k, out): (usize, &mut KnotDerivs)| {
            let uk = if k < n {
                &u[k * nu..(k + 1) * nu]
            } else {
                &u[..0]
            };
            self.differentiate(ds, k, &x[k * nx..(k + 1) * nx], uk, al, out);
        };
        if self.settings.parallel {
            d.par_iter_mut()
                .enumerate()
                .for_each_init(|| self.new_deriv_scratch(), work);
        } else {
            let mut ds = self.new_deriv_scratch();
            d.iter_mut()
                .enumerate()
                .for_each(|item| work(&mut ds, item));
        }
    }

    /// The expansion at knot `k` (`k = N`: terminal): what the backward pass sees,
    /// with the constraint terms at multipliers 0 and penalty 1.
    pub fn expansion(&self, k: usize, x: &[f64], u: &[f64]) -> KnotDerivs {
        let mut ds = self.new_deriv_scratch();
        let al = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let mut out = KnotDerivs::new(self.nx, self.nu);
        self.differentiate(&mut ds, k, x, u, &al, &mut out);
        out
    }

    /// Why `(x0, u_init)` cannot start a solve, if it cannot.
    fn check_input(&self, x0: &[f64], u_init: &[f64]) -> Option<String> {
        if x0.len() != self.nx {
            return Some(format!(
                "x0 has {} entries, the state dimension is {}",
                x0.len(),
                self.nx
            ));
        }
        if u_init.len() != self.n * self.nu {
            return Some(format!(
                "u_init has {} entries, knots × control dimension is {} × {} = {}",
                u_init.len(),
                self.n,
                self.nu,
                self.n * self.nu
            ));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Some(format!("x0[{i}] = {} is not finite", x0[i]));
        }
        if let Some(i) = u_init.iter().position(|v| v.is_nan()) {
            return Some(format!("u_init[{i}] is NaN"));
        }
        None
    }

    /// A solve that ended before it had a cost.
    fn failed(
        &self,
        status: DdpStatus,
        x: Vec<f64>,
        u: Vec<f64>,
        it: usize,
        start: Instant,
    ) -> DdpSolution {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        DdpSolution {
            status,
            x,
            u,
            feedforward: vec![0.0; n * nu],
            gains: vec![0.0; n * nu * nx],
            cost: f64::NAN,
            iterations: it,
            outer_iterations: 0,
            cost_history: vec![],
            step_history: vec![],
            constraint_violation: f64::NAN,
            gradient: f64::NAN,
            regularization: f64::NAN,
            seconds: start.elapsed().as_secs_f64(),
            phase_seconds: [0.0; 3],
            multipliers: vec![],
            penalty: 1.0,
        }
    }

    /// Clamps the initial controls into their bounds and rolls them out (single
    /// shooting), or takes the state guess and its gaps (multiple shooting; `x_k = x_0`
    /// without a guess).
    fn initial_state(
        &self,
        x0: &[f64],
        x_init: Option<&[f64]>,
        u_init: &[f64],
    ) -> Result<SolveState<P>, (Vec<f64>, String)> {
        let (nx, nu, n, ng) = (self.nx, self.nu, self.n, self.ng);
        let set = &self.settings;
        let mut u = u_init.to_vec();
        // controls start inside their bounds
        let mut lo = vec![0.0; n * nu];
        let mut hi = vec![0.0; n * nu];
        for k in 0..n {
            self.problem.control_bounds(
                k,
                &mut lo[k * nu..(k + 1) * nu],
                &mut hi[k * nu..(k + 1) * nu],
            );
        }
        for i in 0..n * nu {
            u[i] = u[i].clamp(lo[i], hi[i]);
        }
        let multiple = set.shooting == Shooting::Multiple;
        let x = match (multiple, x_init) {
            (false, _) => match self.rollout(x0, &u) {
                Ok(x) => x,
                Err(e) => return Err((u, format!("initial rollout: {e}"))),
            },
            (true, Some(xi)) => {
                let mut x = xi.to_vec();
                x[..nx].copy_from_slice(x0);
                x
            }
            (true, None) => x0.repeat(n + 1),
        };
        let gaps = if multiple {
            match self.defects(&x, &u) {
                Ok(g) => g,
                Err(e) => return Err((u, format!("initial gaps: {e}"))),
            }
        } else {
            vec![]
        };
        let ms = |len: usize| if multiple { vec![0.0; len] } else { vec![] };
        Ok(SolveState {
            gaps_new: ms(gaps.len()),
            gaps,
            feasible: !multiple,
            vxx_all: ms((n + 1) * nx * nx),
            gap_terms: [0.0; 2],
            dv_trial: 0.0,
            free_lo: if multiple {
                vec![f64::NEG_INFINITY; n * nu]
            } else {
                vec![]
            },
            free_hi: if multiple {
                vec![f64::INFINITY; n * nu]
            } else {
                vec![]
            },
            x_new: x.clone(),
            u_new: u.clone(),
            x,
            u,
            lo,
            hi,
            al: Lagrangian {
                lambda: vec![0.0; (n + 1) * ng],
                mu: set.penalty_init,
            },
            derivs: (0..=n).map(|_| KnotDerivs::new(nx, nu)).collect(),
            kff: vec![0.0; n * nu],
            gains: vec![0.0; n * nu * nx],
            dv: [0.0; 2],
            cost: f64::NAN,
            violation: f64::INFINITY,
            rho: set.regularization_init,
            drho: 1.0,
            gnorm: f64::INFINITY,
            iterations: 0,
            outer: 0,
            history: Vec::new(),
            steps: Vec::new(),
            phases: [0.0; 3],
            bw: BackwardScratch::new(nx, nu),
            fs: self.problem.scratch::<f64>(),
            rbuf: vec![0.0; self.nr],
            wbuf: vec![0.0; self.nr],
        })
    }

    /// Solve from `x0` with the initial controls `u_init` (`N × nu`).
    ///
    /// The outer loop is the augmented Lagrangian (multipliers and penalty of the
    /// state constraints); the inner one is iLQR at fixed multipliers, one
    /// [`Self::iteration`] at a time. Inputs of the wrong size, or a non-finite `x0`,
    /// give [`DdpStatus::InvalidInput`] without a solve.
    pub fn solve(&self, x0: &[f64], u_init: &[f64]) -> DdpSolution {
        self.solve_guess(x0, None, u_init)
    }

    /// [`Self::solve`] from a guess of the states too, `(N + 1) × nx` (its first
    /// state is replaced by `x0`): multiple shooting starts there, gaps and all;
    /// single shooting ignores it and rolls the controls out.
    pub fn solve_from(&self, x0: &[f64], x_init: &[f64], u_init: &[f64]) -> DdpSolution {
        if x_init.len() != (self.n + 1) * self.nx || x_init.iter().any(|v| !v.is_finite()) {
            let why = format!(
                "x_init must hold (N + 1) × nx = {} finite entries",
                (self.n + 1) * self.nx
            );
            let (x, u) = (x_init.to_vec(), u_init.to_vec());
            return self.failed(DdpStatus::InvalidInput(why), x, u, 0, Instant::now());
        }
        self.solve_guess(x0, Some(x_init), u_init)
    }

    fn solve_guess(&self, x0: &[f64], x_init: Option<&[f64]>, u_init: &[f64]) -> DdpSolution {
        let start = Instant::now();
        if let Some(why) = self.check_input(x0, u_init) {
            let u = u_init.to_vec();
            return self.failed(DdpStatus::InvalidInput(why), vec![], u, 0, start);
        }
        let mut st = match self.initial_state(x0, x_init, u_init) {
            Ok(st) => st,
            Err((u, why)) => {
                return self.failed(DdpStatus::NumericalFailure(why), vec![], u, 0, start);
            }
        };
        let set = &self.settings;
        let mut status = DdpStatus::IterationLimit;
        'outer: while st.outer < set.max_outer_iterations.max(1) {
            st.outer += 1;
            let (c, a) = self.cost(&st.x, &st.u, &st.al);
            st.cost = c + a;
            st.violation = self.violation(&st.x);
            if !st.cost.is_finite() {
                let why = DdpStatus::NumericalFailure("the initial cost is not finite".into());
                return self.failed(why, st.x, st.u, st.iterations, start);
            }
            let mut inner_converged = false;
            while st.iterations < set.max_iterations {
                match self.iteration(&mut st, x0) {
                    Step::Continue => {}
                    Step::Converged => {
                        inner_converged = true;
                        break;
                    }
                    Step::Stop(s) => {
                        status = self.stopped(&st, s);
                        break 'outer;
                    }
                    Step::Abort(why) => {
                        let why = DdpStatus::NumericalFailure(why);
                        return self.failed(why, st.x, st.u, st.iterations, start);
                    }
                }
            }
            if let Some(s) = self.outer_update(&mut st, inner_converged) {
                status = s;
                break;
            }
        }
        self.finish(st, status, start)
    }

    /// One iLQR iteration: expand every knot, run the backward pass (raising the
    /// regularisation until it succeeds), test the gradient, and search along the
    /// new feedback policy.
    fn iteration(&self, st: &mut SolveState<P>, x0: &[f64]) -> Step {
        let set = &self.settings;
        st.iterations += 1;
        let iterations = st.iterations;
        let t_phase = Instant::now();
        self.differentiate_all(&st.x, &st.u, &st.al, &mut st.derivs);
        st.phases[0] += t_phase.elapsed().as_secs_f64();
        let t_phase = Instant::now();
        if st.derivs.iter().any(|d| {
            d.fx.iter()
                .chain(&d.fu)
                .chain(&d.lx)
                .chain(&d.lxx)
                .any(|v| !v.is_finite())
        }) {
            return Step::Abort(format!("non-finite derivatives at iteration {iterations}"));
        }
        let backward_ok = self.backward_pass(st);
        st.phases[1] += t_phase.elapsed().as_secs_f64();
        if !backward_ok {
            return Step::Stop(DdpStatus::NumericalFailure(format!(
                "regularisation above {:.1e} without a positive-definite Q_uu (iteration {iterations})",
                set.regularization_max
            )));
        }
        st.gnorm = self.gradient_measure(&st.kff, &st.u);
        if st.feasible && st.gnorm < set.gradient_tolerance && st.rho < 1e-5 {
            return Step::Converged;
        }
        if self.kkt_rule_applies(st) {
            let decrement = -(st.dv[0] + st.dv[1]);
            if decrement <= set.kkt_tolerance * st.cost.abs().max(1.0) {
                return Step::Converged;
            }
        }
        let t_phase = Instant::now();
        let searched = self.line_search(st, x0);
        st.phases[2] += t_phase.elapsed().as_secs_f64();
        match searched {
            Some(true) => Step::Converged,
            Some(false) => Step::Continue,
            None if !self.increase_regularization(&mut st.rho, &mut st.drho) => {
                Step::Stop(DdpStatus::NumericalFailure(format!(
                    "no step decreases the cost (regularisation above {:.1e}, iteration {iterations})",
                    set.regularization_max
                )))
            }
            None => Step::Continue,
        }
    }

    /// The status of a solve that stopped without a descent direction. When the
    /// penalty had to be raised because the hard constraints stayed violated and
    /// they still are, the stiffness that broke the backward pass is the penalty's:
    /// the constraints cannot be met from here (IPOPT's "locally infeasible"), which
    /// says more than the regularisation does.
    fn stopped(&self, st: &SolveState<P>, status: DdpStatus) -> DdpStatus {
        if !matches!(status, DdpStatus::NumericalFailure(_)) || self.ng == 0 || st.outer < 2 {
            return status;
        }
        let violation = self.violation(&st.x);
        if violation > self.settings.constraint_tolerance {
            DdpStatus::ConstraintsUnmet { violation }
        } else {
            status
        }
    }

    /// Tassa's increase: `Δ ← max(Δ β, β)`, `ρ ← max(ρ Δ, ρ_min)`; false above `ρ_max`.
    fn increase_regularization(&self, rho: &mut f64, drho: &mut f64) -> bool {
        let set = &self.settings;
        *drho = (*drho * set.regularization_factor).max(set.regularization_factor);
        *rho = (*rho * *drho).max(set.regularization_min);
        *rho <= set.regularization_max
    }

    /// Tassa's decrease: `Δ ← min(Δ / β, 1 / β)`, `ρ ← ρ Δ`, zero below `ρ_min`.
    fn decrease_regularization(&self, rho: &mut f64, drho: &mut f64) {
        let set = &self.settings;
        *drho = (*drho / set.regularization_factor).min(1.0 / set.regularization_factor);
        *rho *= *drho;
        if *rho < set.regularization_min {
            *rho = 0.0;
        }
    }

    /// The mean over knots of max_i |kᵢ| / (|uᵢ| + 1): a scale-free measure of the
    /// feedforward step, small at a stationary point.
    fn gradient_measure(&self, kff: &[f64], u: &[f64]) -> f64 {
        let (nu, n) = (self.nu, self.n);
        (0..n)
            .map(|k| {
                (0..nu)
                    .map(|i| kff[k * nu + i].abs() / (u[k * nu + i].abs() + 1.0))
                    .fold(0.0, f64::max)
            })
            .sum::<f64>()
            / n.max(1) as f64
    }

    /// The backward pass, raising the regularisation until every `Q_uu + ρI` is
    /// positive definite on its free set (Tassa et al. 2014, Sec. II-F). Leaves the
    /// gains, feedforward terms and expected improvement in `st`; false when `ρ`
    /// passed its cap.
    fn backward_pass(&self, st: &mut SolveState<P>) -> bool {
        // while gaps remain the policy is the unconstrained one (Box-FDDP): the
        // box QP's clamped rows would drop the feedback that closes them
        let gapped = !st.feasible;
        loop {
            let (lo, hi) = if gapped {
                (&st.free_lo[..], &st.free_hi[..])
            } else {
                (&st.lo[..], &st.hi[..])
            };
            let gaps = gapped.then(|| GapPass {
                f: &st.gaps,
                vxx: &mut st.vxx_all,
                terms: &mut st.gap_terms,
            });
            let sweep = self.backward_sweep(
                &st.derivs,
                ControlBox { u: &st.u, lo, hi },
                st.rho,
                Policy {
                    kff: &mut st.kff,
                    gains: &mut st.gains,
                },
                gaps,
                &mut st.bw,
            );
            if let Some(dv) = sweep {
                st.dv = dv;
                return true;
            }
            if !self.increase_regularization(&mut st.rho, &mut st.drho) {
                return false;
            }
        }
    }

    /// One backward sweep at regularisation `rho`, from the terminal knot down:
    /// the expected improvement `[Σ kᵀQ_u, ½ Σ kᵀQ_uu k]`, or none when a box QP
    /// failed (`Q_uu + ρI` not positive definite).
    fn backward_sweep(
        &self,
        derivs: &[KnotDerivs],
        controls: ControlBox<'_>,
        rho: f64,
        policy: Policy<'_>,
        mut gaps: Option<GapPass<'_>>,
        bw: &mut BackwardScratch,
    ) -> Option<[f64; 2]> {
        let (nx, nu) = (self.nx, self.nu);
        let ControlBox { u, lo, hi } = controls;
        let Policy { kff, gains } = policy;
        let t = &derivs[self.n];
        bw.vx.copy_from_slice(&t.lx);
        bw.vxx.copy_from_slice(&t.lxx);
        let mut dv = [0.0; 2];
        if let Some(g) = gaps.as_mut() {
            *g.terms = [0.0; 2];
            shift_by_gap(nx, self.n, g, bw);
        }
        for k in (0..self.n).rev() {
            q_expansion(nx, nu, &derivs[k], bw);
            let (ku, kg) = (k * nu..(k + 1) * nu, k * nu * nx..(k + 1) * nu * nx);
            let controls = ControlBox {
                u: &u[ku.clone()],
                lo: &lo[ku.clone()],
                hi: &hi[ku.clone()],
            };
            let policy = Policy {
                kff: &mut kff[ku.clone()],
                gains: &mut gains[kg.clone()],
            };
            if !knot_policy(nx, nu, rho, controls, policy, bw) {
                return None;
            }
            value_update(nx, nu, &kff[ku], &gains[kg], bw, &mut dv);
            if let Some(g) = gaps.as_mut() {
                shift_by_gap(nx, k, g, bw);
            }
        }
        Some(dv)
    }

    /// The rollout of the policy `u = ū + α k + K (x − x̄)`, controls clamped into
    /// their bounds, into `st.x_new`, `st.u_new`: its cost with the AL terms, or none
    /// when the state became non-finite. With gaps (multiple shooting) each state is
    /// `f(x̂, û) − (1 − α) f_k`, which leaves the gaps `(1 − α) f_k` in `st.gaps_new`
    /// (Crocoddyl's FDDP forward pass), and `st.dv_trial` is set.
    fn forward_pass(&self, st: &mut SolveState<P>, x0: &[f64], alpha: f64) -> Option<f64> {
        let (nx, nu) = (self.nx, self.nu);
        let gapped = !st.feasible;
        let SolveState {
            x,
            u,
            x_new,
            u_new,
            lo,
            hi,
            kff,
            gains,
            fs,
            rbuf,
            wbuf,
            gaps,
            gaps_new,
            ..
        } = st;
        x_new[..nx].copy_from_slice(x0);
        let mut running = 0.0;
        for k in 0..self.n {
            for i in 0..nu {
                let mut v = u[k * nu + i] + alpha * kff[k * nu + i];
                for j in 0..nx {
                    v += gains[(k * nu + i) * nx + j] * (x_new[k * nx + j] - x[k * nx + j]);
                }
                u_new[k * nu + i] = v.clamp(lo[k * nu + i], hi[k * nu + i]);
            }
            let (cur, rest) = x_new.split_at_mut((k + 1) * nx);
            self.problem.dynamics_and_running(
                fs,
                k,
                &cur[k * nx..],
                &u_new[k * nu..(k + 1) * nu],
                &mut rest[..nx],
                rbuf,
            );
            if gapped {
                for i in 0..nx {
                    let next = rest[i];
                    rest[i] = next - (1.0 - alpha) * gaps[(k + 1) * nx + i];
                    gaps_new[(k + 1) * nx + i] = next - rest[i];
                }
            }
            self.problem.running_weights(k, wbuf);
            running += (0..self.nr)
                .map(|i| wbuf[i] * rbuf[i] * rbuf[i])
                .sum::<f64>();
            if rest[..nx].iter().any(|v| !v.is_finite()) {
                return None;
            }
        }
        if gapped {
            st.dv_trial = self.trial_gap_term(st);
        }
        let (c, a) = self.final_and_constraint_cost(&mut st.fs, &st.x_new, &st.al);
        Some(running + c + a)
    }

    /// `Σ f_kᵀ V_xx,k (x̂_k − x_k)` over the trial: the part of the expected
    /// improvement of multiple shooting that depends on where the trial went
    /// (Crocoddyl's `dv`).
    fn trial_gap_term(&self, st: &SolveState<P>) -> f64 {
        let nx = self.nx;
        let mut dv = 0.0;
        for k in 1..=self.n {
            let f = &st.gaps[k * nx..(k + 1) * nx];
            let vxx = &st.vxx_all[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                if f[i] == 0.0 {
                    continue;
                }
                let row: f64 = (0..nx)
                    .map(|j| vxx[i * nx + j] * (st.x_new[k * nx + j] - st.x[k * nx + j]))
                    .sum();
                dv += f[i] * row;
            }
        }
        dv
    }

    /// Backtracking on the actual cost (Tassa et al. 2014, Sec. II-D): the first
    /// step length whose actual reduction is above `armijo` × the expected one is
    /// accepted, and the regularisation decreased. None when no step was accepted;
    /// otherwise whether the cost change met its tolerance.
    fn line_search(&self, st: &mut SolveState<P>, x0: &[f64]) -> Option<bool> {
        let set = &self.settings;
        for &alpha in &set.line_search {
            let Some(new_cost) = self.forward_pass(st, x0, alpha) else {
                continue;
            };
            let expected = self.expected_reduction(st, alpha);
            let actual = st.cost - new_cost;
            let ratio = if expected > 0.0 {
                actual / expected
            } else if !st.feasible {
                // closing gaps may cost: accept up to twice the predicted increase
                // (Crocoddyl's th_acceptnegstep)
                if actual > 2.0 * expected { 1.0 } else { -1.0 }
            } else {
                actual.signum()
            };
            if new_cost.is_finite() && ratio > set.armijo {
                std::mem::swap(&mut st.x, &mut st.x_new);
                std::mem::swap(&mut st.u, &mut st.u_new);
                if !st.feasible {
                    std::mem::swap(&mut st.gaps, &mut st.gaps_new);
                    // a full step closes every gap: from here on it is DDP
                    if alpha == 1.0 {
                        st.feasible = true;
                        st.gaps.iter_mut().for_each(|g| *g = 0.0);
                    }
                }
                let change = actual;
                st.cost = new_cost;
                st.history.push(st.cost);
                st.steps.push(alpha);
                self.decrease_regularization(&mut st.rho, &mut st.drho);
                let viol_now = if self.ng > 0 {
                    self.violation(&st.x)
                } else {
                    0.0
                };
                if let Some(obs) = self.observer {
                    obs(&IterationLog {
                        iteration: st.iterations,
                        outer: st.outer,
                        cost: st.cost,
                        step: alpha,
                        regularization: st.rho,
                        violation: viol_now,
                    });
                }
                st.violation = viol_now;
                if !st.feasible {
                    return Some(false);
                }
                // ALTRO's looser tolerance while the constraints are still violated
                let tol = if self.ng > 0 && viol_now > set.constraint_tolerance {
                    set.intermediate_cost_tolerance
                } else if self.kkt_rule_applies(st) {
                    set.stall_tolerance
                } else {
                    set.cost_tolerance
                };
                return Some(change.abs() < tol * st.cost.abs().max(1.0));
            }
        }
        None
    }

    /// Whether the KKT rule decides convergence: it is on, the gaps are closed and
    /// the constraints hold to tolerance (before, the AL loop's looser
    /// intermediate cost-change rule stays in charge).
    fn kkt_rule_applies(&self, st: &SolveState<P>) -> bool {
        let set = &self.settings;
        set.kkt_tolerance > 0.0
            && st.feasible
            && (self.ng == 0 || st.violation <= set.constraint_tolerance)
    }

    /// The cost reduction the quadratic model predicts for a step of length α:
    /// `−(α dv₀ + α² dv₁)` without gaps; with them Crocoddyl's FDDP model
    /// `α (d₀ + ½ α d₁)`, `d₀ = −dv₀ + g₀ + dv`, `d₁ = −2 dv₁ + g₁ − 2 dv` (`g` the gap
    /// terms of the backward pass, `dv` the trial's).
    fn expected_reduction(&self, st: &SolveState<P>, alpha: f64) -> f64 {
        if st.feasible {
            return -(alpha * st.dv[0] + alpha * alpha * st.dv[1]);
        }
        let d0 = -st.dv[0] + st.gap_terms[0] + st.dv_trial;
        let d1 = -2.0 * st.dv[1] + st.gap_terms[1] - 2.0 * st.dv_trial;
        alpha * (d0 + 0.5 * alpha * d1)
    }

    /// After an inner solve: the final status, or none after the multiplier and
    /// penalty update of the augmented Lagrangian (Bertsekas 1982; as ALTRO):
    /// `λ ← max(0, λ + μ g)`, `μ ← min(φ μ, μ_max)`.
    fn outer_update(&self, st: &mut SolveState<P>, inner_converged: bool) -> Option<DdpStatus> {
        let (nx, n, ng) = (self.nx, self.n, self.ng);
        let set = &self.settings;
        let viol = self.violation(&st.x);
        if !inner_converged {
            return Some(DdpStatus::IterationLimit);
        }
        if ng == 0 || viol <= set.constraint_tolerance {
            return Some(DdpStatus::Converged);
        }
        if st.outer >= set.max_outer_iterations || st.al.mu >= set.penalty_max {
            return Some(DdpStatus::ConstraintsUnmet { violation: viol });
        }
        let mut g = vec![0.0; ng];
        for k in 1..=n {
            self.problem
                .constraints(&mut st.fs, k, &st.x[k * nx..(k + 1) * nx], &mut g);
            for i in 0..ng {
                let l = &mut st.al.lambda[k * ng + i];
                *l = (*l + st.al.mu * g[i]).max(0.0);
            }
        }
        st.al.mu = (st.al.mu * set.penalty_factor).min(set.penalty_max);
        // the new penalty changes the landscape: restart the regularisation
        st.rho = set.regularization_init;
        st.drho = 1.0;
        None
    }

    /// The solution from the last iterate, its cost without the AL terms.
    fn finish(&self, mut st: SolveState<P>, status: DdpStatus, start: Instant) -> DdpSolution {
        // multiple shooting that stopped with gaps still open (iteration limit,
        // failure): its states are not what its controls do, so report the
        // controls' own rollout, and the cost and violation of that
        if !st.feasible
            && let Ok(x) = self.rollout(&st.x[..self.nx], &st.u)
        {
            st.x = x;
        }
        let plain = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let (cost, _) = self.cost(&st.x, &st.u, &plain);
        let constraint_violation = self.violation(&st.x);
        DdpSolution {
            status,
            x: st.x,
            u: st.u,
            feedforward: st.kff,
            gains: st.gains,
            cost,
            iterations: st.iterations,
            outer_iterations: st.outer,
            cost_history: st.history,
            step_history: st.steps,
            constraint_violation,
            gradient: st.gnorm,
            regularization: st.rho,
            seconds: start.elapsed().as_secs_f64(),
            phase_seconds: st.phases,
            multipliers: st.al.lambda,
            penalty: st.al.mu,
        }
    }
}

/// The `Q` expansion at a knot from its derivatives and the value function of the
/// next one (Tassa et al. 2014, eq. 5, first-order dynamics):
/// `Q_x = ℓ_x + f_xᵀV_x`, `Q_u = ℓ_u + f_uᵀV_x`, `Q_xx = ℓ_xx + f_xᵀV_xx f_x`,
/// `Q_uu = ℓ_uu + f_uᵀV_xx f_u`, `Q_ux = ℓ_ux + f_uᵀV_xx f_x`.
fn q_expansion(nx: usize, nu: usize, d: &KnotDerivs, bw: &mut BackwardScratch) {
    let BackwardScratch {
        vx,
        vxx,
        qx,
        qu,
        qxx,
        quu,
        qux,
        vfx,
        vfu,
        ..
    } = bw;
    for i in 0..nx {
        let mut s = d.lx[i];
        for j in 0..nx {
            s += d.fx[j * nx + i] * vx[j];
        }
        qx[i] = s;
    }
    for i in 0..nu {
        let mut s = d.lu[i];
        for j in 0..nx {
            s += d.fu[j * nu + i] * vx[j];
        }
        qu[i] = s;
    }
    // V fx, V fu
    for i in 0..nx {
        for j in 0..nx {
            let mut s = 0.0;
            for m in 0..nx {
                s += vxx[i * nx + m] * d.fx[m * nx + j];
            }
            vfx[i * nx + j] = s;
        }
        for j in 0..nu {
            let mut s = 0.0;
            for m in 0..nx {
                s += vxx[i * nx + m] * d.fu[m * nu + j];
            }
            vfu[i * nu + j] = s;
        }
    }
    for i in 0..nx {
        for j in i..nx {
            let mut s = d.lxx[i * nx + j];
            for m in 0..nx {
                s += d.fx[m * nx + i] * vfx[m * nx + j];
            }
            qxx[i * nx + j] = s;
            qxx[j * nx + i] = s;
        }
    }
    for i in 0..nu {
        for j in i..nu {
            let mut s = d.luu[i * nu + j];
            for m in 0..nx {
                s += d.fu[m * nu + i] * vfu[m * nu + j];
            }
            quu[i * nu + j] = s;
            quu[j * nu + i] = s;
        }
        for j in 0..nx {
            let mut s = d.lux[i * nx + j];
            for m in 0..nx {
                s += d.fu[m * nu + i] * vfx[m * nx + j];
            }
            qux[i * nx + j] = s;
        }
    }
}

/// The policy at a knot (Tassa et al. 2014, Sec. III): the feedforward `kk` by
/// the box QP `min ½ δuᵀ(Q_uu + ρI)δu + Q_uᵀδu` within the bounds less `u`
/// (warm-started from `kk`), and the feedback `gk = −Q_uu,ff⁻¹ Q_ux,f` on the
/// free set, zero on the clamped rows. False when the box QP failed.
fn knot_policy(
    nx: usize,
    nu: usize,
    rho: f64,
    controls: ControlBox<'_>,
    policy: Policy<'_>,
    bw: &mut BackwardScratch,
) -> bool {
    let ControlBox { u, lo, hi } = controls;
    let Policy { kff: kk, gains: gk } = policy;
    bw.quu_reg.copy_from_slice(&bw.quu);
    for i in 0..nu {
        bw.quu_reg[i * nu + i] += rho;
    }
    for i in 0..nu {
        let uk = u[i];
        bw.lo_k[i] = lo[i] - uk;
        bw.hi_k[i] = hi[i] - uk;
    }
    let qp = &mut bw.qp;
    let st = qp.solve(&bw.quu_reg, &bw.qu, &bw.lo_k, &bw.hi_k, kk);
    if !st.is_solution() && st != super::box_qp::BoxQpStatus::IterationLimit {
        return false;
    }
    gk.iter_mut().for_each(|v| *v = 0.0);
    let m = qp.n_free;
    if m > 0 {
        let du = &mut bw.du;
        for j in 0..nx {
            for a in 0..m {
                du[a] = -bw.qux[qp.free_index[a] * nx + j];
            }
            crate::dynamics::linalg::cholesky_solve(&qp.chol[..m * m], m, &mut du[..m]);
            for a in 0..m {
                gk[qp.free_index[a] * nx + j] = du[a];
            }
        }
    }
    true
}

/// Multiple shooting at knot `k`, after its value update: keeps `V_xx`, moves the
/// gradient to where the gap lands, `V̂_x = V_x + V_xx f_k` (what the knot before
/// sees: its step reaches `x_k + f_k` before the gap is closed), and adds
/// `−V̂_xᵀf_k` and `f_kᵀV_xx f_k` to the gap terms (Mastalli et al. 2020, as
/// Crocoddyl's FDDP).
fn shift_by_gap(nx: usize, k: usize, g: &mut GapPass<'_>, bw: &mut BackwardScratch) {
    let f = &g.f[k * nx..(k + 1) * nx];
    g.vxx[k * nx * nx..(k + 1) * nx * nx].copy_from_slice(&bw.vxx);
    for i in 0..nx {
        bw.vf[i] = (0..nx).map(|j| bw.vxx[i * nx + j] * f[j]).sum();
    }
    for i in 0..nx {
        bw.vx[i] += bw.vf[i];
        g.terms[0] -= bw.vx[i] * f[i];
        g.terms[1] += f[i] * bw.vf[i];
    }
}

/// The expected improvement of the knot's policy, added to `dv`, and the value
/// function at the knot into `bw.vx`, `bw.vxx` (Tassa et al. 2014, eq. 11):
/// `V_x = Q_x + Kᵀ Q_uu k + Kᵀ Q_u + Q_uxᵀ k`,
/// `V_xx = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K`.
fn value_update(
    nx: usize,
    nu: usize,
    kk: &[f64],
    gk: &[f64],
    bw: &mut BackwardScratch,
    dv: &mut [f64; 2],
) {
    let BackwardScratch {
        vx,
        vxx,
        qx,
        qu,
        qxx,
        quu,
        qux,
        quu_k,
        ..
    } = bw;
    for i in 0..nu {
        quu_k[i] = (0..nu).map(|j| quu[i * nu + j] * kk[j]).sum();
    }
    dv[0] += (0..nu).map(|i| kk[i] * qu[i]).sum::<f64>();
    dv[1] += 0.5 * (0..nu).map(|i| kk[i] * quu_k[i]).sum::<f64>();
    for i in 0..nx {
        let mut s = qx[i];
        for a in 0..nu {
            s += gk[a * nx + i] * (quu_k[a] + qu[a]) + qux[a * nx + i] * kk[a];
        }
        vx[i] = s;
    }
    for i in 0..nx {
        for j in i..nx {
            let mut s = qxx[i * nx + j];
            for a in 0..nu {
                let mut kq = 0.0; // (Kᵀ Q_uu K)_ij
                for b in 0..nu {
                    kq += quu[a * nu + b] * gk[b * nx + j];
                }
                s += gk[a * nx + i] * kq
                    + gk[a * nx + i] * qux[a * nx + j]
                    + qux[a * nx + i] * gk[a * nx + j];
            }
            vxx[i * nx + j] = s;
            vxx[j * nx + i] = s;
        }
    }
}
