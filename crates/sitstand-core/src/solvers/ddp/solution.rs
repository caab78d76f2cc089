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
    ConstraintsUnmet { violation: f64 },
    /// A non-finite value, or regularisation beyond its cap (no descent direction).
    NumericalFailure(String),
    /// The inputs cannot start a solve (wrong lengths, a non-finite initial state):
    /// what is wrong. Nothing was solved.
    InvalidInput(String),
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
