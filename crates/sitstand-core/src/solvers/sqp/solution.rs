//! What a solve returns: the point, its status, multipliers and KKT residual.

#[derive(Clone, Debug, PartialEq)]
/// How an SQP solve ended.
pub enum SqpStatus {
    /// KKT conditions met to tolerance.
    Converged,
    /// The constraints cannot be met: the elastic slacks stay positive at a
    /// stationary point of the constraint violation.
    Infeasible {
        /// The largest constraint violation at the end.
        violation: f64,
    },
    /// Feasible and stationary to 1000 × the KKT tolerance, but no closer: the
    /// objective settled to 1e-6 over fifteen iterations, or no step decreases the
    /// merit function any more. An answer, less exact.
    Acceptable {
        /// The KKT residual reached, in the units of the unscaled objective.
        kkt_residual: f64,
    },
    /// The iteration cap was reached first.
    IterationLimit,
    /// No step along the search direction decreases the merit function.
    LineSearchFailure,
    /// A non-finite function value or derivative, or a QP subproblem that failed: what happened.
    NumericalFailure(String),
    /// The input cannot start a solve (`x0` of the wrong length or not finite):
    /// what is wrong. Nothing was solved.
    InvalidInput(String),
}

impl SqpStatus {
    /// Converged, to tolerance or to the acceptable level.
    pub fn is_solution(&self) -> bool {
        matches!(self, SqpStatus::Converged | SqpStatus::Acceptable { .. })
    }
}

#[derive(Clone, Debug)]
/// What an SQP solve returns: the last iterate, its status, violation, KKT residual and multipliers.
pub struct SqpSolution {
    /// How the solve ended.
    pub status: SqpStatus,
    /// The last iterate.
    pub x: Vec<f64>,
    /// `f(x)`, unscaled.
    pub objective: f64,
    /// SQP iterations made.
    pub iterations: usize,
    /// Largest |c_E| and max(0, c_I) and bound violation.
    pub constraint_violation: f64,
    /// ‖∇f + J_Eᵀλ_E + J_Iᵀλ_I + ν‖∞ at the end (ν the bound multipliers).
    pub kkt_residual: f64,
    /// Multipliers `λ_E` of the equalities, of the last QP subproblem, for the unscaled objective.
    pub multipliers_eq: Vec<f64>,
    /// Multipliers `λ_I ≥ 0` of the inequalities, likewise.
    pub multipliers_ineq: Vec<f64>,
    /// Wall-clock time of the solve (s).
    pub seconds: f64,
}
