//! The solver's settings: iteration caps, tolerances, regularisation schedule,
//! line search, augmented-Lagrangian penalty and the shooting mode.

/// Settings, with Tassa's defaults where he gives them.
#[derive(Clone, Debug)]
pub struct DdpSettings {
    /// Cap on DDP iterations (a backward and a forward pass each), over all outer loops.
    pub max_iterations: usize,
    /// Converged when an accepted step changes the cost by less than this, relatively.
    pub cost_tolerance: f64,
    /// Converged when the mean over knots of max_i |kᵢ| / (|uᵢ| + 1) is below this.
    pub gradient_tolerance: f64,
    /// Starting `ρ`, the Levenberg-Marquardt term on `Q_uu`'s diagonal (and its value after every penalty update).
    pub regularization_init: f64,
    /// Smallest non-zero `ρ`: a decrease below it sets `ρ = 0`, an increase starts from it.
    pub regularization_min: f64,
    /// Largest `ρ`: past it no descent direction was found (`NumericalFailure`).
    pub regularization_max: f64,
    /// Tassa's `β`, the factor of `ρ`'s multiplicative step `Δ`.
    pub regularization_factor: f64,
    /// Line-search step lengths, tried in order.
    pub line_search: Vec<f64>,
    /// Accept a step when actual / expected reduction exceeds this.
    pub armijo: f64,
    /// Augmented Lagrangian: the initial penalty `μ₀` of the constraint terms
    /// `½ μ max(0, g + λ/μ)²`.
    pub penalty_init: f64,
    /// Growth factor `φ` of the penalty `μ` after an inner solve that left the constraints violated.
    pub penalty_factor: f64,
    /// Cap on `μ`: reached with the constraints violated, the solve ends in `ConstraintsUnmet`.
    pub penalty_max: f64,
    /// Cap on the outer (augmented-Lagrangian) iterations, each one inner solve.
    pub max_outer_iterations: usize,
    /// The constraints hold when every `g_k(x_k)` is at most this (in the constraints' own units).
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
