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

mod hessian;
mod line_search;
mod problem;
mod settings;
mod solution;
mod subproblem;

pub use problem::{Derivatives, NlpProblem};
pub use settings::SqpSettings;
pub use solution::{SqpSolution, SqpStatus};
pub use subproblem::csc;

use super::autodiff::{self, D};
use hessian::{
    bfgs_update, gauss_newton_hessian, lagrangian_gradient, reset_hessian, structured_update,
};
use std::ops::ControlFlow;
use std::time::Instant;
use subproblem::QpStep;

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

/// The SQP solver of an [`NlpProblem`]: [`Sqp::solve`] runs it from a start.
pub struct Sqp<'a, P: NlpProblem> {
    /// The problem solved.
    pub problem: &'a P,
    /// The settings of every solve.
    pub settings: SqpSettings,
    /// Set after a failed line search with the active-set subproblem: the next
    /// subproblems are the elastic QP's until a step is accepted (its slacks are
    /// what tells an infeasible NLP from a hard one).
    elastic_only: std::cell::Cell<bool>,
}

impl<'a, P: NlpProblem> Sqp<'a, P> {
    /// A solver for `problem`.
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
        if let Some(failure) = non_finite_point(st) {
            return Some(failure);
        }
        let nr = self.problem.n_residuals();
        if nr > 0 {
            structured_hessian_model(st, nr);
        }
        let Some(qp) = self.subproblem(&st.pt, &st.b, &st.x, &st.lo, &st.hi, st.rho) else {
            return Some(SqpStatus::NumericalFailure(
                "the QP subproblem failed".into(),
            ));
        };
        take_multipliers(st, &qp);
        let viol = self.violation(&st.pt.ce, &st.pt.ci, &st.x, &st.lo, &st.hi);
        let gscale = 1.0 + st.pt.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let dnorm = qp.d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let xnorm = st.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if let Some(s) = self.convergence_test(st, viol, gscale, dnorm, xnorm) {
            return Some(s);
        }
        if let ControlFlow::Break(end) = self.elastic_penalty(st, &qp, viol, dnorm, xnorm) {
            return end;
        }
        let Some(xn) = self.line_search(st, &qp) else {
            return self.line_search_failed(st, viol, gscale);
        };
        self.accept(st, xn, nr);
        None
    }

    /// The elastic penalty must beat the objective's pull: raised ×10 (and the
    /// iteration ended, `Break(None)`) while the QP keeps the whole violation in
    /// its slacks or a multiplier sits at the penalty (then `ρ` is no exact
    /// penalty); `Break(Some(Infeasible))` when the linearised constraints cannot
    /// be met, no step reduces their violation and `ρ` is at its cap of 1e10.
    fn elastic_penalty(
        &self,
        st: &mut SqpState<P>,
        qp: &QpStep,
        viol: f64,
        dnorm: f64,
        xnorm: f64,
    ) -> ControlFlow<Option<SqpStatus>> {
        let set = &self.settings;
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
            return ControlFlow::Break(None);
        }
        if qp.slack > set.feasibility_tolerance && dnorm <= 1e-9 * (1.0 + xnorm) {
            // the linearised constraints cannot be met and no step reduces their violation
            if st.rho < 1e10 {
                st.rho *= 10.0;
                return ControlFlow::Break(None);
            }
            return ControlFlow::Break(Some(SqpStatus::Infeasible { violation: viol }));
        }
        ControlFlow::Continue(())
    }

    /// After a failed line search: retry with the elastic subproblem (after the
    /// active-set one), then once with the quasi-Newton model reset; then the
    /// solve ends, acceptable when feasible and KKT to 1000 × the tolerance.
    fn line_search_failed(
        &self,
        st: &mut SqpState<P>,
        viol: f64,
        gscale: f64,
    ) -> Option<SqpStatus> {
        let set = &self.settings;
        let n = st.x.len();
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
        Some(
            if viol <= set.feasibility_tolerance && st.kkt <= 1e3 * set.kkt_tolerance * gscale {
                // stalled at a point that is KKT to a looser tolerance
                SqpStatus::Acceptable {
                    kkt_residual: st.kkt / st.scale,
                }
            } else {
                SqpStatus::LineSearchFailure
            },
        )
    }

    /// Moves the iterate to the accepted point `xn`: its values and derivatives,
    /// the structured secant term (least squares with
    /// [`SqpSettings::structured_hessian`]) and the damped BFGS update.
    fn accept(&self, st: &mut SqpState<P>, xn: Vec<f64>, nr: usize) {
        let n = st.x.len();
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
}

/// A numerical failure when the objective, its gradient or a constraint at the
/// iterate is not finite.
fn non_finite_point<P: NlpProblem>(st: &SqpState<P>) -> Option<SqpStatus> {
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
    None
}

/// The Hessian model of a least-squares objective: Gauss-Newton, plus the
/// structured secant term while the sum stays positive definite (the QP needs
/// it; otherwise the term is dropped).
fn structured_hessian_model<P: NlpProblem>(st: &mut SqpState<P>, nr: usize) {
    let n = st.x.len();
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

/// The QP's multipliers as the iterate's, and the KKT residual of the NLP at
/// `x` with them (the bounds with their own).
fn take_multipliers<P: NlpProblem>(st: &mut SqpState<P>, qp: &QpStep) {
    let n = st.x.len();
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
}
