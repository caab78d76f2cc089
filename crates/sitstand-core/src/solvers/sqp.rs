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

use crate::scalar::Scalar;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as QpStatus,
    SupportedConeT, ZeroConeT,
};
use num_dual::DualSVec64;
use std::time::Instant;

const W: usize = 8;
type D = DualSVec64<W>;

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

/// Values and first derivatives at a point.
struct Point {
    f: f64,
    g: Vec<f64>,
    ce: Vec<f64>,
    ci: Vec<f64>,
    je: Vec<f64>, // n_eq × n, row-major
    ji: Vec<f64>, // n_ineq × n
    jr: Vec<f64>, // n_residuals × n
}

pub struct Sqp<'a, P: NlpProblem> {
    pub problem: &'a P,
    pub settings: SqpSettings,
}

impl<'a, P: NlpProblem> Sqp<'a, P> {
    pub fn new(problem: &'a P, settings: SqpSettings) -> Self {
        Sqp { problem, settings }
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
        let (n, me, mi) = (p.n(), p.n_eq(), p.n_ineq());
        let mut pt = Point {
            f: 0.0,
            g: vec![0.0; n],
            ce: vec![0.0; me],
            ci: vec![0.0; mi],
            je: vec![0.0; me * n],
            ji: vec![0.0; mi * n],
            jr: vec![0.0; p.n_residuals() * n],
        };
        let nr = p.n_residuals();
        let mut rd = vec![D::from_re(0.0); nr];
        let mut xd = vec![D::from_re(0.0); n];
        let mut ce = vec![D::from_re(0.0); me];
        let mut ci = vec![D::from_re(0.0); mi];
        let eps = |v: &D, d: usize| v.eps.unwrap_generic(nalgebra::Const::<W>, nalgebra::U1)[d];
        let mut c0 = 0;
        while c0 < n.max(1) {
            for i in 0..n {
                xd[i] = if i >= c0 && i < c0 + W {
                    D::from_re(x[i]).derivative(i - c0)
                } else {
                    D::from_re(x[i])
                };
            }
            let width = W.min(n.saturating_sub(c0));
            // least squares: f = Σ r², ∇f = 2 Jᵀr from the residuals, the
            // constraints on their own
            let f = if nr > 0 {
                p.residuals(s, &xd, &mut rd);
                p.constraints(s, &xd, &mut ce, &mut ci);
                for d in 0..width {
                    for r in 0..nr {
                        pt.jr[r * n + c0 + d] = eps(&rd[r], d);
                    }
                }
                rd.iter().fold(D::from_re(0.0), |a, v| a + *v * *v)
            } else {
                p.evaluate(s, &xd, &mut ce, &mut ci)
            };
            pt.f = f.re;
            for d in 0..width {
                pt.g[c0 + d] = eps(&f, d);
                for r in 0..me {
                    pt.je[r * n + c0 + d] = eps(&ce[r], d);
                }
                for r in 0..mi {
                    pt.ji[r * n + c0 + d] = eps(&ci[r], d);
                }
            }
            for r in 0..me {
                pt.ce[r] = ce[r].re;
            }
            for r in 0..mi {
                pt.ci[r] = ci[r].re;
            }
            c0 += W;
        }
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

    pub fn solve(&self, x0: &[f64]) -> SqpSolution {
        let start = Instant::now();
        let p = self.problem;
        let set = &self.settings;
        let (n, me, mi) = (p.n(), p.n_eq(), p.n_ineq());
        let nr = p.n_residuals();
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        p.bounds(&mut lo, &mut hi);
        let mut x: Vec<f64> = (0..n).map(|i| x0[i].clamp(lo[i], hi[i])).collect();
        let mut sd = p.scratch::<D>();
        let mut sf = p.scratch::<f64>();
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
        let mut lam_e = vec![0.0; me];
        let mut lam_i = vec![0.0; mi];
        let mut kkt = f64::INFINITY;
        let mut rho = set.elastic_penalty;
        let mut nu = 1.0f64; // merit penalty
        let mut status = SqpStatus::IterationLimit;
        let mut iterations = 0;
        let mut reset_done = false;
        let mut history: Vec<f64> = vec![];
        for it in 0..set.max_iterations {
            iterations = it + 1;
            if !pt.f.is_finite()
                || pt
                    .g
                    .iter()
                    .chain(&pt.ce)
                    .chain(&pt.ci)
                    .any(|v| !v.is_finite())
            {
                status = SqpStatus::NumericalFailure(format!(
                    "non-finite function or derivative at iteration {iterations}"
                ));
                break;
            }
            if nr > 0 {
                // Gauss-Newton: 2 JᵀJ, lightly damped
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
            // elastic QP over z = [d (n), v (me), w (me), t (mi)] ≥ slacks
            // an ill-conditioned QP the interior point cannot finish is tried again
            // with the Hessian damped (Levenberg-Marquardt), 1e-6 then 1e-4 and 1e-2
            // of its largest diagonal: a shorter step, not a wrong one
            let mut qp = self.qp(&pt, &b, &x, &lo, &hi, rho);
            let big = (0..n)
                .map(|i| b[i * n + i])
                .fold(0.0f64, f64::max)
                .max(1e-12);
            for damping in [1e-6, 1e-4, 1e-2] {
                if qp.is_some() {
                    break;
                }
                let mut damped = b.clone();
                for i in 0..n {
                    damped[i * n + i] += damping * big;
                }
                qp = self.qp(&pt, &damped, &x, &lo, &hi, rho);
            }
            let Some(qp) = qp else {
                status = SqpStatus::NumericalFailure("the QP subproblem failed".into());
                break;
            };
            let d = &qp.d;
            lam_e.copy_from_slice(&qp.lam_e);
            lam_i.copy_from_slice(&qp.lam_i);
            // KKT residual of the NLP at x with the QP's multipliers (bounds: their own)
            kkt = {
                let mut r = lagrangian_gradient(&pt, &lam_e, &lam_i);
                for j in 0..n {
                    r[j] += qp.lam_bound[j];
                }
                r.iter().fold(0.0f64, |a, v| a.max(v.abs()))
            };
            let viol = self.violation(&pt.ce, &pt.ci, &x, &lo, &hi);
            let gscale = 1.0 + pt.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let dnorm = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let xnorm = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if viol <= set.feasibility_tolerance
                && (kkt <= set.kkt_tolerance * gscale
                    || dnorm <= set.step_tolerance * (1.0 + xnorm))
            {
                status = SqpStatus::Converged;
                break;
            }
            // acceptable (as IPOPT's "solved to acceptable level"): fifteen iterations
            // in a row feasible, KKT within 1000 × the tolerance and the objective
            // still to 1e-6, while the ℓ₁ merit admits only short steps
            if viol <= set.feasibility_tolerance && kkt <= 1e3 * set.kkt_tolerance * gscale {
                history.push(pt.f);
            } else {
                history.clear();
            }
            if history.len() >= 15
                && history[history.len() - 15..]
                    .iter()
                    .all(|f| (f - pt.f).abs() <= 1e-6 * pt.f.abs().max(1e-12))
            {
                status = SqpStatus::Acceptable {
                    kkt_residual: kkt / scale,
                };
                break;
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
                && (qp.slack_ratio > 0.99 || lcap > 0.99 * rho)
                && rho < 1e10
                && dnorm > 1e-9 * (1.0 + xnorm)
            {
                rho *= 10.0;
                continue;
            }
            if qp.slack > set.feasibility_tolerance && dnorm <= 1e-9 * (1.0 + xnorm) {
                // the linearised constraints cannot be met and no step reduces their violation
                if rho < 1e10 {
                    rho *= 10.0;
                    continue;
                }
                status = SqpStatus::Infeasible { violation: viol };
                break;
            }
            // merit penalty above the multipliers
            let lmax = lam_e
                .iter()
                .chain(&lam_i)
                .fold(0.0f64, |a, v| a.max(v.abs()));
            // (Powell's rule, letting ν follow the multipliers down, was tried: it
            // took the 3D amputee 145 iterations instead of 93)
            nu = nu.max(1.1 * lmax).max(1e-8);
            let merit = |f: f64, ce: &[f64], ci: &[f64]| f + nu * self.l1(ce, ci);
            let m0 = merit(pt.f, &pt.ce, &pt.ci);
            let gd: f64 = (0..n).map(|j| pt.g[j] * d[j]).sum();
            // directional derivative of the ℓ₁ merit along a step that fixes the linearisation
            let dir = gd - nu * self.l1(&pt.ce, &pt.ci) * (1.0 - qp.slack_ratio);
            let mut alpha = 1.0;
            let mut accepted = None;
            let try_point = |xt: &[f64], sf: &mut P::Scratch<f64>, alpha: f64| {
                let (f, ce, ci) = self.values(sf, xt, scale);
                let mt = merit(f, &ce, &ci);
                (
                    mt.is_finite() && mt <= m0 + 1e-4 * alpha * dir.min(0.0),
                    ce,
                    ci,
                )
            };
            // the full step, then (Maratos effect) a second-order correction that
            // re-linearises the constraints at x + d, then backtracking
            let full: Vec<f64> = (0..n).map(|j| (x[j] + d[j]).clamp(lo[j], hi[j])).collect();
            let (ok, ce_full, ci_full) = try_point(&full, &mut sf, 1.0);
            if ok {
                accepted = Some(full);
            } else {
                let mut shifted = Point {
                    f: pt.f,
                    g: pt.g.clone(),
                    ce: pt.ce.clone(),
                    ci: pt.ci.clone(),
                    je: pt.je.clone(),
                    ji: pt.ji.clone(),
                    jr: vec![],
                };
                for k in 0..me {
                    shifted.ce[k] =
                        ce_full[k] - (0..n).map(|j| pt.je[k * n + j] * d[j]).sum::<f64>();
                }
                for k in 0..mi {
                    shifted.ci[k] =
                        ci_full[k] - (0..n).map(|j| pt.ji[k * n + j] * d[j]).sum::<f64>();
                }
                if let Some(soc) = self.qp(&shifted, &b, &x, &lo, &hi, rho) {
                    let xt: Vec<f64> = (0..n)
                        .map(|j| (x[j] + soc.d[j]).clamp(lo[j], hi[j]))
                        .collect();
                    if try_point(&xt, &mut sf, 1.0).0 {
                        accepted = Some(xt);
                    }
                }
                alpha = 0.5;
            }
            while accepted.is_none() && alpha > 1e-10 {
                let xt: Vec<f64> = (0..n)
                    .map(|j| (x[j] + alpha * d[j]).clamp(lo[j], hi[j]))
                    .collect();
                if try_point(&xt, &mut sf, alpha).0 {
                    accepted = Some(xt);
                    break;
                }
                alpha *= 0.5;
            }
            let Some(xn) = accepted else {
                // a stale quasi-Newton model: start it again once before giving up
                if !reset_done {
                    reset_done = true;
                    let scale = b
                        .iter()
                        .step_by(n + 1)
                        .fold(0.0f64, |a, v| a.max(v.abs()))
                        .max(1.0);
                    b.iter_mut().for_each(|v| *v = 0.0);
                    for i in 0..n {
                        b[i * n + i] = scale;
                    }
                    continue;
                }
                status = if viol <= set.feasibility_tolerance
                    && kkt <= 1e3 * set.kkt_tolerance * gscale
                {
                    // stalled at a point that is KKT to a looser tolerance
                    SqpStatus::Acceptable {
                        kkt_residual: kkt / scale,
                    }
                } else {
                    SqpStatus::LineSearchFailure
                };
                break;
            };
            let new = self.point(&mut sd, &xn, scale);
            // damped BFGS on the Lagrangian gradient
            let s_: Vec<f64> = (0..n).map(|j| xn[j] - x[j]).collect();
            let (g1, g0) = (
                lagrangian_gradient(&new, &lam_e, &lam_i),
                lagrangian_gradient(&pt, &lam_e, &lam_i),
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
            x = xn;
            pt = new;
            reset_done = false;
        }
        let (f, ce, ci) = self.values(&mut sf, &x, 1.0);
        lam_e
            .iter_mut()
            .chain(lam_i.iter_mut())
            .for_each(|v| *v /= scale);
        SqpSolution {
            status,
            constraint_violation: self.violation(&ce, &ci, &x, &lo, &hi),
            objective: f,
            x,
            iterations,
            kkt_residual: kkt / scale,
            multipliers_eq: lam_e,
            multipliers_ineq: lam_i,
            seconds: start.elapsed().as_secs_f64(),
        }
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

struct QpStep {
    d: Vec<f64>,
    lam_e: Vec<f64>,
    lam_i: Vec<f64>,
    lam_bound: Vec<f64>,
    slack: f64,
    slack_ratio: f64,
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
