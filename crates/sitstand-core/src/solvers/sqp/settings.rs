//! Tolerances and switches of the solver.

#[derive(Clone, Debug)]
/// Tolerances and switches of an SQP solve ([`super::Sqp`]).
pub struct SqpSettings {
    /// Cap on SQP iterations.
    pub max_iterations: usize,
    /// Stationarity tolerance, relative to `1 + |∇f|`.
    pub kkt_tolerance: f64,
    /// Constraint tolerance (absolute).
    pub feasibility_tolerance: f64,
    /// Step tolerance, relative to `1 + |x|`.
    pub step_tolerance: f64,
    /// Penalty on the elastic slacks (ℓ₁), raised when needed.
    pub elastic_penalty: f64,
    /// Scale the objective so that its gradient at the start is at most 100.
    pub scale_objective: bool,
    /// Solve each subproblem first without slacks by the dense dual active set
    /// ([`crate::solvers::dense_qp`]), falling back to the elastic QP (clarabel) when it is
    /// infeasible or fails or a multiplier exceeds the elastic penalty (then the
    /// two QPs differ). For many inequalities of which few are active.
    pub active_set_qp: bool,
    /// For a least-squares objective whose residuals the problem returns
    /// ([`super::NlpProblem::derivatives`]): add to the Gauss-Newton Hessian a secant
    /// model of what it leaves out, `Σ 2 rᵢ ∇²rᵢ + Σ λ ∇²c` (Dennis, Gay & Welsch
    /// 1981, NL2SOL's structured update). Gauss-Newton alone converges linearly
    /// when the residuals stay large at the optimum, as Σ τ² does.
    pub structured_hessian: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iterations: 200,
            kkt_tolerance: 1e-6,
            feasibility_tolerance: 1e-8,
            step_tolerance: 1e-10,
            elastic_penalty: 1e4,
            scale_objective: false,
            active_set_qp: false,
            structured_hessian: false,
        }
    }
}
