//! Sequential quadratic programming for small dense NLPs,
//!
//! ```text
//! min f(x)   subject to   c_E(x) = 0,   c_I(x) ≤ 0,   l ≤ x ≤ u,
//! ```
//!
//! the method of direct transcriptions (seeds 000 and 001). Each iteration solves an
//! elastic (Sℓ₁QP) subproblem with clarabel, so that it is always feasible and an
//! infeasible NLP shows as slacks that cannot be driven to zero; the Hessian of the
//! Lagrangian is a damped BFGS update (Powell 1978); steps are accepted by an ℓ₁
//! merit-function line search; convergence is tested on the KKT conditions.
//!
//! The solver knows nothing of people: the problem evaluates `f`, `c_E`, `c_I` for
//! any scalar, and the solver differentiates them exactly with vector dual numbers.

use super::autodiff::{self, D};
use crate::scalar::Scalar;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as QpStatus,
    SupportedConeT, ZeroConeT,
};
use std::time::Instant;

/// A nonlinear program.
pub trait NlpProblem {
    type Scratch<T: Scalar>;
    fn scratch<T: Scalar>(&self) -> Self::Scratch<T>;
    fn n(&self) -> usize;
    fn n_eq(&self) -> usize;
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
    /// ([`SqpSettings::active_set_qp`]): a start then stays in its own basin
    /// instead of leaping by a first Gauss-Newton step into another one, which
    /// is what a multi-start search wants.
    fn step_limits(&self, limits: &mut [f64]) {
        limits.iter_mut().for_each(|v| *v = f64::INFINITY);
    }
}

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
pub struct SqpSettings {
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
    /// ([`super::dense_qp`]), falling back to the elastic QP (clarabel) when it is
    /// infeasible or fails or a multiplier exceeds the elastic penalty (then the
    /// two QPs differ). For many inequalities of which few are active.
    pub active_set_qp: bool,
    /// For a least-squares objective whose residuals the problem returns
    /// ([`NlpProblem::derivatives`]): add to the Gauss-Newton Hessian a secant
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

/// Values and first derivatives at a point: what a problem may compute itself
/// ([`NlpProblem::derivatives`]). Dense row-major Jacobians; for a least-squares
/// objective `r` and `jr` hold the residuals and their Jacobian, `f = Σ r²` and
/// `g = 2 J_rᵀ r`.
#[derive(Clone, Debug)]
pub struct Derivatives {
    pub f: f64,
    pub g: Vec<f64>,
    pub ce: Vec<f64>,
    pub ci: Vec<f64>,
    /// `n_eq × n`
    pub je: Vec<f64>,
    /// `n_ineq × n`
    pub ji: Vec<f64>,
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

type Point = Derivatives;

/// The iterate of a solve and what carries over between iterations.
struct SqpState<P: NlpProblem> {
    x: Vec<f64>,
    /// Values and derivatives at `x`.
    pt: Point,
    /// The Hessian model of the Lagrangian, `n × n` row-major.
    b: Vec<f64>,
    lam_e: Vec<f64>,
    lam_i: Vec<f64>,
    kkt: f64,
    /// Elastic penalty `ρ` of the subproblem, merit penalty `ν` of the line search.
    rho: f64,
    nu: f64,
    /// Whether the quasi-Newton model was reset since the last accepted step.
    reset_done: bool,
    /// The structured secant term `S` added to the Gauss-Newton Hessian
    /// ([`SqpSettings::structured_hessian`]), `n × n`; empty when unused.
    s_term: Vec<f64>,
    /// Objectives of the latest run of feasible, nearly stationary iterates.
    history: Vec<f64>,
    iterations: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The objective's scale factor (`scale_objective`).
    scale: f64,
    sd: P::Scratch<D>,
    sf: P::Scratch<f64>,
}

pub struct Sqp<'a, P: NlpProblem> {
    pub problem: &'a P,
    pub settings: SqpSettings,
    /// Set after a failed line search with the active-set subproblem: the next
    /// subproblems are the elastic QP's until a step is accepted (its slacks are
    /// what tells an infeasible NLP from a hard one).
    elastic_only: std::cell::Cell<bool>,
}

impl<'a, P: NlpProblem> Sqp<'a, P> {
    pub fn new(problem: &'a P, settings: SqpSettings) -> Self {
        Sqp {
            problem,
            settings,
            elastic_only: std::cell::Cell::new(false),
        }
    }

    /// `f` times `scale`, and the constraints.
    fn values(&self, s: &mut P::Scratch<f64>, x: &[f64], scale: f64) -> (f64, Vec<f64>, Vec<f64>) {
        let p = self.problem;
        let mut ce = vec![0.0; p.n_eq()];
        let mut ci = vec![0.0; p.n_ineq()];
        let f = p.evaluate(s, x, &mut ce, &mut ci);
        (f * scale, ce, ci)
    }

    /// Values and derivatives, the objective (and its residuals) scaled by `scale`.
    fn point(&self, s: &mut P::Scratch<D>, x: &[f64], scale: f64) -> Point {
        let p = self.problem;
        if let Some(mut pt) = p.derivatives(x) {
            pt.f *= scale;
            pt.g.iter_mut().for_each(|v| *v *= scale);
            let rs = scale.sqrt();
            pt.jr.iter_mut().for_each(|v| *v *= rs);
            pt.r.iter_mut().for_each(|v| *v *= rs);
            return pt;
        }
        let (n, me, mi, nr) = (p.n(), p.n_eq(), p.n_ineq(), p.n_residuals());
        // outputs [f, c_E, c_I, r]: their Jacobian rows are ∇f, J_E, J_I, J_r
        let m = 1 + me + mi + nr;
        let mut xd = vec![D::from_re(0.0); n];
        let mut out = vec![D::from_re(0.0); m];
        let mut val = vec![0.0; m];
        let mut jac = vec![0.0; m * n];
        autodiff::jacobian(x, &mut xd, &mut out, &mut val, &mut jac, |xd, o| {
            let (f, rest) = o.split_at_mut(1);
            let (ce, rest) = rest.split_at_mut(me);
            let (ci, rd) = rest.split_at_mut(mi);
            // least squares: f = Σ r², ∇f = 2 Jᵀr from the residuals, the
            // constraints on their own
            f[0] = if nr > 0 {
                p.residuals(s, xd, rd);
                p.constraints(s, xd, ce, ci);
                rd.iter().fold(D::from_re(0.0), |a, v| a + *v * *v)
            } else {
                p.evaluate(s, xd, ce, ci)
            };
        });
        let (je0, ji0, jr0) = (n, n + me * n, n + (me + mi) * n);
        let mut pt = Point {
            f: val[0],
            g: jac[..n].to_vec(),
            ce: val[1..1 + me].to_vec(),
            ci: val[1 + me..1 + me + mi].to_vec(),
            je: jac[je0..ji0].to_vec(),
            ji: jac[ji0..jr0].to_vec(),
            r: vec![],
            jr: jac[jr0..].to_vec(),
        };
        pt.f *= scale;
        pt.g.iter_mut().for_each(|v| *v *= scale);
        let rs = scale.sqrt();
        pt.jr.iter_mut().for_each(|v| *v *= rs);
        pt
    }

    fn violation(&self, ce: &[f64], ci: &[f64], x: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
        let mut v = 0.0f64;
        for c in ce {
            v = v.max(c.abs());
        }
        for c in ci {
            v = v.max(*c);
        }
        for i in 0..x.len() {
            v = v.max(lo[i] - x[i]).max(x[i] - hi[i]);
        }
        v.max(0.0)
    }

    fn l1(&self, ce: &[f64], ci: &[f64]) -> f64 {
        ce.iter().map(|c| c.abs()).sum::<f64>() + ci.iter().map(|c| c.max(0.0)).sum::<f64>()
    }

    /// Why `x0` cannot start a solve, if it cannot.
    fn check_input(&self, x0: &[f64]) -> Option<String> {
        let n = self.problem.n();
        if x0.len() != n {
            return Some(format!(
                "x0 has {} entries, the problem has {n} variables",
                x0.len()
            ));
        }
        let i = x0.iter().position(|v| !v.is_finite())?;
        Some(format!("x0[{i}] = {} is not finite", x0[i]))
    }

    /// The start: `x0` clamped into the bounds, the objective's scale, `B = I`.
    fn initial_state(&self, x0: &[f64]) -> SqpState<P> {
        let p = self.problem;
        let set = &self.settings;
        let (n, me, mi) = (p.n(), p.n_eq(), p.n_ineq());
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        p.bounds(&mut lo, &mut hi);
        let x: Vec<f64> = (0..n).map(|i| x0[i].clamp(lo[i], hi[i])).collect();
        let mut sd = p.scratch::<D>();
        // With `scale_objective`, the objective is scaled so that its gradient at the
        // start is at most 100 (as IPOPT does): the elastic penalty and the
        // tolerances then mean the same whatever the objective's units. Results are
        // reported unscaled.
        let mut pt = self.point(&mut sd, &x, 1.0);
        let g0 = pt.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let scale = if set.scale_objective && g0.is_finite() && g0 > 100.0 {
            100.0 / g0
        } else {
            1.0
        };
        if scale != 1.0 {
            pt = self.point(&mut sd, &x, scale);
        }
        let mut b = vec![0.0; n * n];
        for i in 0..n {
            b[i * n + i] = 1.0;
        }
        SqpState {
            x,
            pt,
            b,
            lam_e: vec![0.0; me],
            lam_i: vec![0.0; mi],
            kkt: f64::INFINITY,
            rho: set.elastic_penalty,
            nu: 1.0,
            reset_done: false,
            s_term: vec![],
            history: vec![],
            iterations: 0,
            lo,
            hi,
            scale,
            sd,
            sf: p.scratch::<f64>(),
        }
    }

    /// Solve from `x0` (clamped into the bounds). An `x0` of the wrong length or
    /// with a non-finite entry gives [`SqpStatus::InvalidInput`] without a solve.
    pub fn solve(&self, x0: &[f64]) -> SqpSolution {
        let start = Instant::now();
        if let Some(why) = self.check_input(x0) {
            let p = self.problem;
            return SqpSolution {
                status: SqpStatus::InvalidInput(why),
                x: x0.to_vec(),
                objective: f64::NAN,
                iterations: 0,
                constraint_violation: f64::NAN,
                kkt_residual: f64::NAN,
                multipliers_eq: vec![0.0; p.n_eq()],
                multipliers_ineq: vec![0.0; p.n_ineq()],
                seconds: start.elapsed().as_secs_f64(),
            };
        }
        let mut st = self.initial_state(x0);
        let mut status = SqpStatus::IterationLimit;
        for it in 0..self.settings.max_iterations {
            st.iterations = it + 1;
            if let Some(s) = self.iteration(&mut st) {
                status = s;
                break;
            }
        }
        let (f, ce, ci) = self.values(&mut st.sf, &st.x, 1.0);
        let scale = st.scale;
        st.lam_e
            .iter_mut()
            .chain(st.lam_i.iter_mut())
            .for_each(|v| *v /= scale);
        SqpSolution {
            status,
            constraint_violation: self.violation(&ce, &ci, &st.x, &st.lo, &st.hi),
            objective: f,
            x: st.x,
            iterations: st.iterations,
            kkt_residual: st.kkt / scale,
            multipliers_eq: st.lam_e,
            multipliers_ineq: st.lam_i,
            seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// One SQP iteration: the Hessian model, the elastic QP subproblem, the
    /// convergence tests, the elastic and merit penalties, the line search and the
    /// quasi-Newton update (Nocedal & Wright 2006, Alg. 18.3). A status ends the solve.
    fn iteration(&self, st: &mut SqpState<P>) -> Option<SqpStatus> {
        let set = &self.settings;
        let n = st.x.len();
        let iterations = st.iterations;
        let pt = &st.pt;
        if !pt.f.is_finite()
            || pt
                .g
                .iter()
                .chain(&pt.ce)
                .chain(&pt.ci)
                .any(|v| !v.is_finite())
        {
            return Some(SqpStatus::NumericalFailure(format!(
                "non-finite function or derivative at iteration {iterations}"
            )));
        }
        let nr = self.problem.n_residuals();
        if nr > 0 {
            gauss_newton_hessian(&st.pt, nr, n, &mut st.b);
            if st.s_term.len() == n * n {
                let mut b = st.b.clone();
                for k in 0..n * n {
                    b[k] += st.s_term[k];
                }
                // kept only while the sum stays positive definite (the QP needs it)
                if crate::dynamics::linalg::cholesky_in_place(&mut b.clone(), n) {
                    st.b = b;
                } else {
                    st.s_term.iter_mut().for_each(|v| *v = 0.0);
                }
            }
        }
        let Some(qp) = self.subproblem(&st.pt, &st.b, &st.x, &st.lo, &st.hi, st.rho) else {
            return Some(SqpStatus::NumericalFailure(
                "the QP subproblem failed".into(),
            ));
        };
        st.lam_e.copy_from_slice(&qp.lam_e);
        st.lam_i.copy_from_slice(&qp.lam_i);
        // KKT residual of the NLP at x with the QP's multipliers (bounds: their own)
        st.kkt = {
            let mut r = lagrangian_gradient(&st.pt, &st.lam_e, &st.lam_i);
            for j in 0..n {
                r[j] += qp.lam_bound[j];
            }
            r.iter().fold(0.0f64, |a, v| a.max(v.abs()))
        };
        let viol = self.violation(&st.pt.ce, &st.pt.ci, &st.x, &st.lo, &st.hi);
        let gscale = 1.0 + st.pt.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let dnorm = qp.d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let xnorm = st.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if let Some(s) = self.convergence_test(st, viol, gscale, dnorm, xnorm) {
            return Some(s);
        }
        // the elastic penalty must beat the objective's pull: raise it while the QP
        // keeps the whole violation in its slacks
        // (or while a multiplier sits at the penalty: then ρ is no exact penalty)
        let lcap = qp
            .lam_e
            .iter()
            .chain(&qp.lam_i)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        if qp.slack > set.feasibility_tolerance
            && (qp.slack_ratio > 0.99 || lcap > 0.99 * st.rho)
            && st.rho < 1e10
            && dnorm > 1e-9 * (1.0 + xnorm)
        {
            st.rho *= 10.0;
            return None;
        }
        if qp.slack > set.feasibility_tolerance && dnorm <= 1e-9 * (1.0 + xnorm) {
            // the linearised constraints cannot be met and no step reduces their violation
            if st.rho < 1e10 {
                st.rho *= 10.0;
                return None;
            }
            return Some(SqpStatus::Infeasible { violation: viol });
        }
        let Some(xn) = self.line_search(st, &qp) else {
            if self.settings.active_set_qp && !self.elastic_only.get() {
                self.elastic_only.set(true);
                return None;
            }
            // a stale quasi-Newton model: start it again once before giving up
            if !st.reset_done {
                st.reset_done = true;
                reset_hessian(&mut st.b, n);
                return None;
            }
            return Some(
                if viol <= set.feasibility_tolerance && st.kkt <= 1e3 * set.kkt_tolerance * gscale {
                    // stalled at a point that is KKT to a looser tolerance
                    SqpStatus::Acceptable {
                        kkt_residual: st.kkt / st.scale,
                    }
                } else {
                    SqpStatus::LineSearchFailure
                },
            );
        };
        let new = self.point(&mut st.sd, &xn, st.scale);
        if nr > 0 && self.settings.structured_hessian && new.r.len() == nr && st.pt.r.len() == nr {
            if st.s_term.is_empty() {
                st.s_term = vec![0.0; n * n];
            }
            structured_update(
                &mut st.s_term,
                &st.x,
                &xn,
                &new,
                &st.pt,
                &st.lam_e,
                &st.lam_i,
            );
        }
        bfgs_update(&mut st.b, &st.x, &xn, &new, &st.pt, &st.lam_e, &st.lam_i);
        st.x = xn;
        st.pt = new;
        st.reset_done = false;
        self.elastic_only.set(false);
        None
    }

    /// The convergence tests on the KKT conditions (Nocedal & Wright 2006, eq. 12.34)
    /// or a vanishing step, and the acceptable level.
    fn convergence_test(
        &self,
        st: &mut SqpState<P>,
        viol: f64,
        gscale: f64,
        dnorm: f64,
        xnorm: f64,
    ) -> Option<SqpStatus> {
        let set = &self.settings;
        let kkt = st.kkt;
        if viol <= set.feasibility_tolerance
            && (kkt <= set.kkt_tolerance * gscale || dnorm <= set.step_tolerance * (1.0 + xnorm))
        {
            return Some(SqpStatus::Converged);
        }
        // acceptable (as IPOPT's "solved to acceptable level"): fifteen iterations
        // in a row feasible, KKT within 1000 × the tolerance and the objective
        // still to 1e-6, while the ℓ₁ merit admits only short steps
        let history = &mut st.history;
        if viol <= set.feasibility_tolerance && kkt <= 1e3 * set.kkt_tolerance * gscale {
            history.push(st.pt.f);
        } else {
            history.clear();
        }
        if history.len() >= 15
            && history[history.len() - 15..]
                .iter()
                .all(|f| (f - st.pt.f).abs() <= 1e-6 * st.pt.f.abs().max(1e-12))
        {
            return Some(SqpStatus::Acceptable {
                kkt_residual: kkt / st.scale,
            });
        }
        None
    }

    /// The elastic QP at `pt`. An ill-conditioned QP the interior point cannot
    /// finish is tried again with the Hessian damped (Levenberg-Marquardt), 1e-6
    /// then 1e-4 and 1e-2 of its largest diagonal: a shorter step, not a wrong one.
    fn subproblem(
        &self,
        pt: &Point,
        b: &[f64],
        x: &[f64],
        lo: &[f64],
        hi: &[f64],
        rho: f64,
    ) -> Option<QpStep> {
        let n = x.len();
        // elastic QP over z = [d (n), v (me), w (me), t (mi)] ≥ slacks
        let mut qp = self.qp(pt, b, x, lo, hi, rho);
        let big = (0..n)
            .map(|i| b[i * n + i])
            .fold(0.0f64, f64::max)
            .max(1e-12);
        for damping in [1e-6, 1e-4, 1e-2] {
            if qp.is_some() {
                break;
            }
            let mut damped = b.to_vec();
            for i in 0..n {
                damped[i * n + i] += damping * big;
            }
            qp = self.qp(pt, &damped, x, lo, hi, rho);
        }
        qp
    }

    /// The ℓ₁ merit line search (Nocedal & Wright 2006, Sec. 18.3): the full step,
    /// then (Maratos effect) a second-order correction that re-linearises the
    /// constraints at `x + d` (ibid. Sec. 18.3, eq. 18.51), then backtracking by
    /// halves. Raises the merit penalty `ν` above the multipliers first. The
    /// accepted point, or none.
    fn line_search(&self, st: &mut SqpState<P>, qp: &QpStep) -> Option<Vec<f64>> {
        let (n, me, mi) = (st.x.len(), st.pt.ce.len(), st.pt.ci.len());
        let d = &qp.d;
        // merit penalty above the multipliers
        let lmax = st
            .lam_e
            .iter()
            .chain(&st.lam_i)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        // (Powell's rule, letting ν follow the multipliers down, was tried: it
        // took the 3D amputee 145 iterations instead of 93)
        st.nu = st.nu.max(1.1 * lmax).max(1e-8);
        let (nu, scale) = (st.nu, st.scale);
        let SqpState {
            x,
            pt,
            b,
            lo,
            hi,
            sf,
            ..
        } = st;
        let (x, pt, lo, hi) = (&*x, &*pt, &*lo, &*hi);
        let merit = |f: f64, ce: &[f64], ci: &[f64]| f + nu * self.l1(ce, ci);
        let m0 = merit(pt.f, &pt.ce, &pt.ci);
        let gd: f64 = (0..n).map(|j| pt.g[j] * d[j]).sum();
        // directional derivative of the ℓ₁ merit along a step that fixes the linearisation
        let dir = gd - nu * self.l1(&pt.ce, &pt.ci) * (1.0 - qp.slack_ratio);
        let mut alpha = 1.0;
        let try_point = |xt: &[f64], sf: &mut P::Scratch<f64>, alpha: f64| {
            let (f, ce, ci) = self.values(sf, xt, scale);
            let mt = merit(f, &ce, &ci);
            (
                mt.is_finite() && mt <= m0 + 1e-4 * alpha * dir.min(0.0),
                ce,
                ci,
            )
        };
        let full: Vec<f64> = (0..n).map(|j| (x[j] + d[j]).clamp(lo[j], hi[j])).collect();
        let (ok, ce_full, ci_full) = try_point(&full, sf, 1.0);
        if ok {
            return Some(full);
        }
        let mut shifted = Point {
            f: pt.f,
            g: pt.g.clone(),
            ce: pt.ce.clone(),
            ci: pt.ci.clone(),
            je: pt.je.clone(),
            ji: pt.ji.clone(),
            r: vec![],
            jr: vec![],
        };
        for k in 0..me {
            shifted.ce[k] = ce_full[k] - (0..n).map(|j| pt.je[k * n + j] * d[j]).sum::<f64>();
        }
        for k in 0..mi {
            shifted.ci[k] = ci_full[k] - (0..n).map(|j| pt.ji[k * n + j] * d[j]).sum::<f64>();
        }
        if let Some(soc) = self.qp(&shifted, b, x, lo, hi, st.rho) {
            let xt: Vec<f64> = (0..n)
                .map(|j| (x[j] + soc.d[j]).clamp(lo[j], hi[j]))
                .collect();
            if try_point(&xt, sf, 1.0).0 {
                return Some(xt);
            }
        }
        alpha *= 0.5;
        while alpha > 1e-10 {
            let xt: Vec<f64> = (0..n)
                .map(|j| (x[j] + alpha * d[j]).clamp(lo[j], hi[j]))
                .collect();
            if try_point(&xt, sf, alpha).0 {
                return Some(xt);
            }
            alpha *= 0.5;
        }
        None
    }

    /// The elastic QP: min ½dᵀBd + gᵀd + ρ Σ(v + w + t) s.t. c_E + J_E d = v − w,
    /// c_I + J_I d ≤ t, l ≤ x + d ≤ u, v, w, t ≥ 0.
    fn qp(
        &self,
        pt: &Point,
        b: &[f64],
        x: &[f64],
        lo: &[f64],
        hi: &[f64],
        rho: f64,
    ) -> Option<QpStep> {
        let (n, me, mi) = (pt.g.len(), pt.ce.len(), pt.ci.len());
        let mut dmax = vec![f64::INFINITY; n];
        self.problem.step_limits(&mut dmax);
        if self.settings.active_set_qp
            && !self.elastic_only.get()
            && let Some(step) = active_set_step(pt, b, x, lo, hi, &dmax)
        {
            return Some(step);
        }
        let nz = n + 2 * me + mi;
        // P: B (upper triangle) and a tiny weight on the slacks
        let mut trip = vec![];
        for j in 0..n {
            for i in 0..=j {
                let v = 0.5 * (b[i * n + j] + b[j * n + i]);
                if v != 0.0 {
                    trip.push((i, j, v));
                }
            }
        }
        for k in n..nz {
            trip.push((k, k, 1e-10));
        }
        let pm = csc(nz, nz, trip);
        let mut q = vec![0.0; nz];
        q[..n].copy_from_slice(&pt.g);
        for v in &mut q[n..] {
            *v = rho;
        }
        // rows: equalities (zero cone), then inequalities and bounds (nonnegative cone: b − A z ≥ 0)
        let mut a = vec![];
        let mut rhs = vec![];
        for k in 0..me {
            for j in 0..n {
                let v = pt.je[k * n + j];
                if v != 0.0 {
                    a.push((k, j, v));
                }
            }
            a.push((k, n + k, -1.0));
            a.push((k, n + me + k, 1.0));
            rhs.push(-pt.ce[k]);
        }
        let mut row = me;
        for k in 0..mi {
            for j in 0..n {
                let v = pt.ji[k * n + j];
                if v != 0.0 {
                    a.push((row, j, v));
                }
            }
            a.push((row, n + 2 * me + k, -1.0));
            rhs.push(-pt.ci[k]);
            row += 1;
        }
        let mut bound_rows = vec![];
        for j in 0..n {
            if hi[j].is_finite() {
                a.push((row, j, 1.0));
                rhs.push(hi[j] - x[j]);
                bound_rows.push((row, j, 1.0));
                row += 1;
            }
            if lo[j].is_finite() {
                a.push((row, j, -1.0));
                rhs.push(x[j] - lo[j]);
                bound_rows.push((row, j, -1.0));
                row += 1;
            }
        }
        for k in n..nz {
            a.push((row, k, -1.0));
            rhs.push(0.0);
            row += 1;
        }
        let am = csc(row, nz, a);
        let mut cones: Vec<SupportedConeT<f64>> = vec![];
        if me > 0 {
            cones.push(ZeroConeT(me));
        }
        if row > me {
            cones.push(NonnegativeConeT(row - me));
        }
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let mut s = DefaultSolver::new(&pm, &q, &am, &rhs, &cones, settings).ok()?;
        s.solve();
        if !matches!(s.solution.status, QpStatus::Solved | QpStatus::AlmostSolved) {
            return None;
        }
        let z = &s.solution.x;
        let slack: f64 = z[n..].iter().map(|v| v.max(0.0)).sum();
        let l1 = pt.ce.iter().map(|c| c.abs()).sum::<f64>()
            + pt.ci.iter().map(|c| c.max(0.0)).sum::<f64>();
        let mut lam_bound = vec![0.0; n];
        for (r, j, sign) in bound_rows {
            lam_bound[j] += sign * s.solution.z[r];
        }
        Some(QpStep {
            d: z[..n].to_vec(),
            lam_e: s.solution.z[..me].to_vec(),
            lam_i: s.solution.z[me..me + mi].to_vec(),
            lam_bound,
            slack,
            slack_ratio: if l1 > 0.0 { (slack / l1).min(1.0) } else { 0.0 },
        })
    }
}

/// The subproblem without slacks by the dense dual active set: `None` when it is
/// infeasible or fails. Its step is the elastic QP's for any penalty above its
/// largest multiplier (ℓ₁ exact penalty); the elastic penalty `ρ` itself is left
/// to the elastic QP, which alone uses it.
fn active_set_step(
    pt: &Point,
    b: &[f64],
    x: &[f64],
    lo: &[f64],
    hi: &[f64],
    dmax: &[f64],
) -> Option<QpStep> {
    let (n, mi) = (pt.g.len(), pt.ci.len());
    let mut ai = pt.ji.clone();
    let mut bi: Vec<f64> = pt.ci.iter().map(|c| -c).collect();
    // bounds as rows: d_j ≤ u_j − x_j, −d_j ≤ x_j − l_j, or the step limit
    // where it is tighter (its multiplier is no bound's: `None`)
    let mut bound_rows = vec![];
    for j in 0..n {
        for (sign, lim) in [(1.0, hi[j] - x[j]), (-1.0, x[j] - lo[j])] {
            let (lim, nlp) = if dmax[j] < lim {
                (dmax[j], false)
            } else {
                (lim, true)
            };
            if lim.is_finite() {
                let mut r = vec![0.0; n];
                r[j] = sign;
                ai.extend_from_slice(&r);
                bi.push(lim);
                bound_rows.push((j, sign, nlp));
            }
        }
    }
    let e: Vec<f64> = pt.ce.iter().map(|c| -c).collect();
    let bsym: Vec<f64> = (0..n * n)
        .map(|k| 0.5 * (b[k] + b[(k % n) * n + k / n]))
        .collect();
    let qp = super::dense_qp::DenseQp {
        n,
        b: &bsym,
        g: &pt.g,
        je: &pt.je,
        e: &e,
        ai: &ai,
        bi: &bi,
    };
    let sol = qp.solve(10 * (n + bi.len()) + 100).ok()?;
    let lmax = sol
        .lam_e
        .iter()
        .chain(&sol.lam_i)
        .fold(0.0f64, |a, v| a.max(v.abs()));
    if sol.d.iter().any(|v| !v.is_finite()) || !lmax.is_finite() {
        return None;
    }
    let mut lam_bound = vec![0.0; n];
    for (k, &(j, sign, nlp)) in bound_rows.iter().enumerate() {
        if nlp {
            lam_bound[j] += sign * sol.lam_i[mi + k];
        }
    }
    Some(QpStep {
        d: sol.d,
        lam_e: sol.lam_e,
        lam_i: sol.lam_i[..mi].to_vec(),
        lam_bound,
        slack: 0.0,
        slack_ratio: 0.0,
    })
}

struct QpStep {
    d: Vec<f64>,
    lam_e: Vec<f64>,
    lam_i: Vec<f64>,
    lam_bound: Vec<f64>,
    slack: f64,
    slack_ratio: f64,
}

/// The Gauss-Newton Hessian `2 JᵀJ` of a least-squares objective into `b`, lightly
/// damped (1e-9 of its largest diagonal) so that the QP stays strictly convex.
fn gauss_newton_hessian(pt: &Point, nr: usize, n: usize, b: &mut [f64]) {
    let jr = nalgebra::DMatrix::from_row_slice(nr, n, &pt.jr);
    let jtj = jr.transpose() * &jr;
    for i in 0..n {
        for j in 0..n {
            b[i * n + j] = 2.0 * jtj[(i, j)];
        }
    }
    let tr = (0..n).map(|i| b[i * n + i]).fold(0.0f64, f64::max).max(1.0);
    for i in 0..n {
        b[i * n + i] += 1e-9 * tr;
    }
}

/// A quasi-Newton model gone stale, started again: its largest diagonal (at
/// least 1) times the identity.
fn reset_hessian(b: &mut [f64], n: usize) {
    let scale = b
        .iter()
        .step_by(n + 1)
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1.0);
    b.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n {
        b[i * n + i] = scale;
    }
}

/// Powell's damped BFGS update (Powell 1978; Nocedal & Wright 2006, Proc. 18.2) of
/// `b` for the step `x → xn` and the change of the Lagrangian gradient at the
/// multipliers of the step: `y` is blended with `B s` so that `sᵀr ≥ 0.2 sᵀBs`
/// and `B` stays positive definite.
fn bfgs_update(
    b: &mut [f64],
    x: &[f64],
    xn: &[f64],
    new: &Point,
    old: &Point,
    lam_e: &[f64],
    lam_i: &[f64],
) {
    let n = x.len();
    let s_: Vec<f64> = (0..n).map(|j| xn[j] - x[j]).collect();
    let (g1, g0) = (
        lagrangian_gradient(new, lam_e, lam_i),
        lagrangian_gradient(old, lam_e, lam_i),
    );
    let y: Vec<f64> = (0..n).map(|j| g1[j] - g0[j]).collect();
    let bs: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| b[i * n + j] * s_[j]).sum())
        .collect();
    let sbs: f64 = (0..n).map(|j| s_[j] * bs[j]).sum();
    let sy: f64 = (0..n).map(|j| s_[j] * y[j]).sum();
    if sbs > 1e-16 {
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        let r: Vec<f64> = (0..n)
            .map(|j| theta * y[j] + (1.0 - theta) * bs[j])
            .collect();
        let sr: f64 = (0..n).map(|j| s_[j] * r[j]).sum();
        if sr > 1e-16 {
            for i in 0..n {
                for j in 0..n {
                    b[i * n + j] += r[i] * r[j] / sr - bs[i] * bs[j] / sbs;
                }
            }
        }
    }
}

/// The structured secant update of `S` (Dennis, Gay & Welsch 1981): `S s = y#`
/// after the step `s = x⁺ − x`, with `y# = 2 (J_r⁺ − J_r)ᵀ r⁺ + (J_c⁺ − J_c)ᵀ λ` the
/// change of the Lagrangian gradient the Gauss-Newton term does not model; a
/// symmetric rank-two correction in the direction `y = ∇L⁺ − ∇L`, `S` first sized
/// down by `min(1, |sᵀy#| / |sᵀSs|)` so that it does not outgrow the curvature seen.
fn structured_update(
    sm: &mut [f64],
    x: &[f64],
    xn: &[f64],
    new: &Point,
    old: &Point,
    lam_e: &[f64],
    lam_i: &[f64],
) {
    let n = x.len();
    let st: Vec<f64> = (0..n).map(|j| xn[j] - x[j]).collect();
    // y# from the residuals at x⁺ and the constraint Jacobians
    let mut ys = vec![0.0; n];
    for (i, ri) in new.r.iter().enumerate() {
        for j in 0..n {
            ys[j] += 2.0 * ri * (new.jr[i * n + j] - old.jr[i * n + j]);
        }
    }
    for (jac_new, jac_old, lam) in [(&new.je, &old.je, lam_e), (&new.ji, &old.ji, lam_i)] {
        for (k, l) in lam.iter().enumerate() {
            if *l == 0.0 {
                continue;
            }
            for j in 0..n {
                ys[j] += l * (jac_new[k * n + j] - jac_old[k * n + j]);
            }
        }
    }
    let (g1, g0) = (
        lagrangian_gradient(new, lam_e, lam_i),
        lagrangian_gradient(old, lam_e, lam_i),
    );
    let y: Vec<f64> = (0..n).map(|j| g1[j] - g0[j]).collect();
    let sy: f64 = (0..n).map(|j| st[j] * y[j]).sum();
    if !(sy > 1e-16) {
        return;
    }
    let ss_: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| sm[i * n + j] * st[j]).sum())
        .collect();
    let sss: f64 = (0..n).map(|j| st[j] * ss_[j]).sum();
    let sys: f64 = (0..n).map(|j| st[j] * ys[j]).sum();
    let size = if sss.abs() > 1e-16 {
        (sys.abs() / sss.abs()).min(1.0)
    } else {
        1.0
    };
    sm.iter_mut().for_each(|v| *v *= size);
    let w: Vec<f64> = (0..n).map(|j| ys[j] - size * ss_[j]).collect();
    let ws: f64 = (0..n).map(|j| w[j] * st[j]).sum();
    for i in 0..n {
        for j in 0..n {
            sm[i * n + j] += (w[i] * y[j] + y[i] * w[j]) / sy - ws * y[i] * y[j] / (sy * sy);
        }
    }
}

/// `∇f + J_Eᵀλ_E + J_Iᵀλ_I` at a point.
fn lagrangian_gradient(q: &Point, lam_e: &[f64], lam_i: &[f64]) -> Vec<f64> {
    let n = q.g.len();
    let mut r = q.g.clone();
    for (k, l) in lam_e.iter().enumerate() {
        for j in 0..n {
            r[j] += q.je[k * n + j] * l;
        }
    }
    for (k, l) in lam_i.iter().enumerate() {
        for j in 0..n {
            r[j] += q.ji[k * n + j] * l;
        }
    }
    r
}

/// Column-compressed matrix from triplets (duplicates summed).
pub fn csc(m: usize, n: usize, mut t: Vec<(usize, usize, f64)>) -> CscMatrix<f64> {
    t.sort_by_key(|&(i, j, _)| (j, i));
    let mut colptr = vec![0; n + 1];
    let mut rows = vec![];
    let mut vals: Vec<f64> = vec![];
    let mut last: Option<(usize, usize)> = None;
    for (i, j, v) in t {
        if last == Some((i, j)) {
            *vals.last_mut().expect("a previous entry") += v;
            continue;
        }
        rows.push(i);
        vals.push(v);
        colptr[j + 1] += 1;
        last = Some((i, j));
    }
    for j in 0..n {
        colptr[j + 1] += colptr[j];
    }
    CscMatrix::new(m, n, colptr, rows, vals)
}
