//! The NLP the solver is given, and the values and derivatives it works with.

use crate::scalar::Scalar;

/// A nonlinear program.
pub trait NlpProblem {
    /// Scratch space of the problem's functions, one per scalar type.
    type Scratch<T: Scalar>;
    /// A fresh scratch for scalar `T` (`f64` for values, dual numbers for derivatives).
    fn scratch<T: Scalar>(&self) -> Self::Scratch<T>;
    /// The number of variables `n`.
    fn n(&self) -> usize;
    /// The number of equality constraints `c_E(x) = 0`.
    fn n_eq(&self) -> usize;
    /// The number of inequality constraints `c_I(x) ≤ 0`.
    fn n_ineq(&self) -> usize;
    /// Variable bounds (infinite for none).
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// `f(x)`, and `c_E(x)`, `c_I(x)` into the slices.
    fn evaluate<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        x: &[T],
        ce: &mut [T],
        ci: &mut [T],
    ) -> T;
    /// A least-squares objective may say so: `f = Σ rᵢ²` with these residuals. The
    /// solver then uses the Gauss-Newton Hessian `2 JᵀJ` instead of quasi-Newton.
    fn n_residuals(&self) -> usize {
        0
    }
    /// The residuals `rᵢ(x)` of a least-squares objective (`n_residuals` of them); unused when that is 0.
    fn residuals<T: Scalar>(&self, _s: &mut Self::Scratch<T>, _x: &[T], _r: &mut [T]) {}
    /// `c_E(x)`, `c_I(x)` alone; a least-squares problem may give it to spare the
    /// solver an objective it gets from the residuals. Defaults to `evaluate`.
    fn constraints<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        x: &[T],
        ce: &mut [T],
        ci: &mut [T],
    ) {
        self.evaluate(s, x, ce, ci);
    }
    /// Values and first derivatives at `x` computed by the problem itself (one
    /// that knows its sparsity: each output depends on a few variables). `None`,
    /// the default: the solver differentiates `evaluate` (or `residuals` and
    /// `constraints`) with vector dual numbers over all the variables.
    fn derivatives(&self, _x: &[f64]) -> Option<Derivatives> {
        None
    }
    /// Largest `|d_j|` of a step (a box trust region), per variable; infinite
    /// (the default) for none. Honoured by the active-set subproblem
    /// ([`super::SqpSettings::active_set_qp`]): a start then stays in its own basin
    /// instead of leaping by a first Gauss-Newton step into another one, which
    /// is what a multi-start search wants.
    fn step_limits(&self, limits: &mut [f64]) {
        limits.iter_mut().for_each(|v| *v = f64::INFINITY);
    }
}

/// Values and first derivatives at a point: what a problem may compute itself
/// ([`NlpProblem::derivatives`]). Dense row-major Jacobians; for a least-squares
/// objective `r` and `jr` hold the residuals and their Jacobian, `f = Σ r²` and
/// `g = 2 J_rᵀ r`.
#[derive(Clone, Debug)]
pub struct Derivatives {
    /// The objective `f(x)`.
    pub f: f64,
    /// Its gradient `∇f`, `n`.
    pub g: Vec<f64>,
    /// `c_E(x)`, `n_eq`.
    pub ce: Vec<f64>,
    /// `c_I(x)`, `n_ineq`.
    pub ci: Vec<f64>,
    /// `n_eq × n`
    pub je: Vec<f64>,
    /// `n_ineq × n`
    pub ji: Vec<f64>,
    /// The residuals of a least-squares objective, `n_residuals` (empty otherwise).
    pub r: Vec<f64>,
    /// `n_residuals × n`
    pub jr: Vec<f64>,
}

impl Derivatives {
    /// All zero, for `n` variables, `me` equalities, `mi` inequalities and `nr` residuals.
    pub fn zeros(n: usize, me: usize, mi: usize, nr: usize) -> Derivatives {
        Derivatives {
            f: 0.0,
            g: vec![0.0; n],
            ce: vec![0.0; me],
            ci: vec![0.0; mi],
            je: vec![0.0; me * n],
            ji: vec![0.0; mi * n],
            r: vec![0.0; nr],
            jr: vec![0.0; nr * n],
        }
    }

    /// `f = Σ r²` and `g = 2 J_rᵀ r` from the residuals and their Jacobian.
    pub fn finish_least_squares(&mut self) {
        let n = self.g.len();
        self.f = self.r.iter().map(|v| v * v).sum();
        self.g.iter_mut().for_each(|v| *v = 0.0);
        for (i, ri) in self.r.iter().enumerate() {
            if *ri == 0.0 {
                continue;
            }
            let row = &self.jr[i * n..(i + 1) * n];
            for j in 0..n {
                self.g[j] += 2.0 * ri * row[j];
            }
        }
    }
}
