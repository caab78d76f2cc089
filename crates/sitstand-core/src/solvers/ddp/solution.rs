//! What a solve returns and what it reports while it runs.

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
    ConstraintsUnmet {
        /// The largest `max(0, g)` at the end.
        violation: f64,
    },
    /// A non-finite value, or regularisation beyond its cap (no descent direction).
    NumericalFailure(String),
    /// The inputs cannot start a solve (wrong lengths, a non-finite initial state):
    /// what is wrong. Nothing was solved.
    InvalidInput(String),
}

/// A solve's result. Trajectories are flat, knot-major.
#[derive(Clone, Debug)]
pub struct DdpSolution {
    /// How the solve ended.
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
    /// Outer (augmented-Lagrangian) iterations, 1 without constraints.
    pub outer_iterations: usize,
    /// Cost after every accepted iteration (with the AL terms of its outer loop).
    pub cost_history: Vec<f64>,
    /// Line-search step of every accepted iteration.
    pub step_history: Vec<f64>,
    /// Largest `max(0, g)` over knots and constraints.
    pub constraint_violation: f64,
    /// The last gradient measure (as `gradient_tolerance` reads it).
    pub gradient: f64,
    /// The regularisation `ρ` of `Q_uu` at the end.
    pub regularization: f64,
    /// Wall-clock time of the solve (s).
    pub seconds: f64,
    /// Time in the expansions, the backward passes and the line searches (s).
    pub phase_seconds: [f64; 3],
    /// The augmented-Lagrangian multipliers `(N + 1) × ng` and penalty of the last
    /// inner solve: the iterate is a stationary point of the cost plus those terms
    /// (what a sensitivity analysis of the optimum differentiates). Empty and 1 without
    /// constraints.
    pub multipliers: Vec<f64>,
    /// The penalty `μ` of the last inner solve.
    pub penalty: f64,
}

impl DdpSolution {
    /// The state `x_k` (`nx` entries).
    pub fn state(&self, k: usize, nx: usize) -> &[f64] {
        &self.x[k * nx..(k + 1) * nx]
    }
    /// The control `u_k` (`nu` entries).
    pub fn control(&self, k: usize, nu: usize) -> &[f64] {
        &self.u[k * nu..(k + 1) * nu]
    }
}

/// What the solver reports after every accepted iteration.
#[derive(Clone, Copy, Debug)]
pub struct IterationLog {
    /// DDP iterations so far, over all outer loops.
    pub iteration: usize,
    /// The outer (augmented-Lagrangian) iteration, from 1.
    pub outer: usize,
    /// The cost after the step, with the augmented-Lagrangian terms of its outer loop.
    pub cost: f64,
    /// The accepted line-search step length α.
    pub step: f64,
    /// `ρ` after the step (decreased).
    pub regularization: f64,
    /// The largest `max(0, g)` after the step (0 without constraints).
    pub violation: f64,
}
