//! What a solve returns: the point, its status, multipliers and KKT residual.

#[derive(Clone, Debug, PartialEq)]
pub enum SqpStatus {
    /// KKT conditions met to tolerance.
    Converged,
    /// The constraints cannot be met: the elastic slacks stay positive at a
    /// stationary point of the constraint violation.
    Infeasible {
        violation: f64,
    },
    /// Feasible and stationary to 1000 × the KKT tolerance, but no closer: the
    /// objective settled to 1e-6 over fifteen iterations, or no step decreases the
    /// merit function any more. An answer, less exact.
    Acceptable {
        kkt_residual: f64,
    },
    IterationLimit,
    /// No step along the search direction decreases the merit function.
    LineSearchFailure,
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
pub struct SqpSolution {
    pub status: SqpStatus,
    pub x: Vec<f64>,
    pub objective: f64,
    pub iterations: usize,
    /// Largest |c_E| and max(0, c_I) and bound violation.
    pub constraint_violation: f64,
    /// ‖∇f + J_Eᵀλ_E + J_Iᵀλ_I + ν‖∞ at the end (ν the bound multipliers).
    pub kkt_residual: f64,
    pub multipliers_eq: Vec<f64>,
    pub multipliers_ineq: Vec<f64>,
    pub seconds: f64,
}
