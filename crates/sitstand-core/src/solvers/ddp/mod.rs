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

mod backward;
mod derivatives;
mod forward;
mod problem;
mod settings;
mod solution;
mod start;
mod trajectory;

pub use derivatives::KnotDerivs;
pub use problem::{DualPath, OptimalControlProblem};
pub use settings::{DdpSettings, Shooting};
pub use solution::{DdpSolution, DdpStatus, IterationLog};

use super::autodiff;
use super::box_qp;
use backward::BackwardScratch;
use std::time::Instant;

/// Augmented-Lagrangian state: multipliers `(N + 1) × ng` and the penalty.
struct Lagrangian {
    lambda: Vec<f64>,
    mu: f64,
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

/// The solver.
pub struct Ddp<'a, P: OptimalControlProblem> {
    /// The problem solved.
    pub problem: &'a P,
    /// The settings of every solve.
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
    /// A solver for `problem`, its dimensions read once, without an observer.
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

    /// Solve from `x0` with the initial controls `u_init` (`N × nu`).
    ///
    /// The outer loop is the augmented Lagrangian (multipliers and penalty of the
    /// state constraints); the inner one is iLQR at fixed multipliers, one
    /// iteration (expansion, backward pass, line search) at a time. Inputs of
    /// the wrong size, or a non-finite `x0`, give [`DdpStatus::InvalidInput`]
    /// without a solve.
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
