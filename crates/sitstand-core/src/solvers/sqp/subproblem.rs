//! The QP subproblem of an iteration: the elastic (Sℓ₁QP) QP by clarabel, or the
//! dense dual active set without slacks.

use super::{NlpProblem, Point, Sqp};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as QpStatus,
    SupportedConeT, ZeroConeT,
};

impl<P: NlpProblem> Sqp<'_, P> {
    /// The elastic QP at `pt`. An ill-conditioned QP the interior point cannot
    /// finish is tried again with the Hessian damped (Levenberg-Marquardt), 1e-6
    /// then 1e-4 and 1e-2 of its largest diagonal: a shorter step, not a wrong one.
    pub(super) fn subproblem(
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

    /// The elastic QP: min ½dᵀBd + gᵀd + ρ Σ(v + w + t) s.t. c_E + J_E d = v − w,
    /// c_I + J_I d ≤ t, l ≤ x + d ≤ u, v, w, t ≥ 0.
    pub(super) fn qp(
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
        let (pm, q) = elastic_objective(pt, b, nz, rho);
        let rows = elastic_rows(pt, x, lo, hi, nz);
        let am = csc(rows.count, nz, rows.a);
        let mut cones: Vec<SupportedConeT<f64>> = vec![];
        if me > 0 {
            cones.push(ZeroConeT(me));
        }
        if rows.count > me {
            cones.push(NonnegativeConeT(rows.count - me));
        }
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let mut s = DefaultSolver::new(&pm, &q, &am, &rows.rhs, &cones, settings).ok()?;
        s.solve();
        if !matches!(s.solution.status, QpStatus::Solved | QpStatus::AlmostSolved) {
            return None;
        }
        Some(elastic_step(pt, &s.solution.x, &s.solution.z, rows.bounds))
    }
}

/// The elastic QP's objective over `z = [d (n), v (me), w (me), t (mi)]`: `P`
/// the upper triangle of the symmetrised `B` and a tiny weight 1e-10 on the
/// slacks, `q = [g, ρ, …, ρ]`.
fn elastic_objective(pt: &Point, b: &[f64], nz: usize, rho: f64) -> (CscMatrix<f64>, Vec<f64>) {
    let n = pt.g.len();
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
    (pm, q)
}

/// The constraint rows of the elastic QP in clarabel's form `A z + s = b`.
struct ElasticRows {
    /// Triplets of `A`, its row count and `b`.
    a: Vec<(usize, usize, f64)>,
    count: usize,
    rhs: Vec<f64>,
    /// The bound rows `(row, variable, ±1)` (+1 upper, −1 lower), whose duals are
    /// the bound multipliers.
    bounds: Vec<(usize, usize, f64)>,
}

/// Rows: the equalities (zero cone), then the inequalities, the finite bounds
/// on `x + d` and the slacks' signs (nonnegative cone: `b − A z ≥ 0`).
fn elastic_rows(pt: &Point, x: &[f64], lo: &[f64], hi: &[f64], nz: usize) -> ElasticRows {
    let (n, me, mi) = (pt.g.len(), pt.ce.len(), pt.ci.len());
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
    ElasticRows {
        a,
        count: row,
        rhs,
        bounds: bound_rows,
    }
}

/// The step of a solved elastic QP from its primal `z` and dual `y`: `d`, the
/// multipliers, the slack left and its ratio to the ℓ₁ violation at `x`.
fn elastic_step(pt: &Point, z: &[f64], y: &[f64], bound_rows: Vec<(usize, usize, f64)>) -> QpStep {
    let (n, me, mi) = (pt.g.len(), pt.ce.len(), pt.ci.len());
    let slack: f64 = z[n..].iter().map(|v| v.max(0.0)).sum();
    let l1 =
        pt.ce.iter().map(|c| c.abs()).sum::<f64>() + pt.ci.iter().map(|c| c.max(0.0)).sum::<f64>();
    let mut lam_bound = vec![0.0; n];
    for (r, j, sign) in bound_rows {
        lam_bound[j] += sign * y[r];
    }
    QpStep {
        d: z[..n].to_vec(),
        lam_e: y[..me].to_vec(),
        lam_i: y[me..me + mi].to_vec(),
        lam_bound,
        slack,
        slack_ratio: if l1 > 0.0 { (slack / l1).min(1.0) } else { 0.0 },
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
    let qp = crate::solvers::dense_qp::DenseQp {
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

/// The solution of a QP subproblem.
pub(super) struct QpStep {
    /// The step `d` in `x`.
    pub(super) d: Vec<f64>,
    /// Multipliers of the linearised equalities and inequalities.
    pub(super) lam_e: Vec<f64>,
    pub(super) lam_i: Vec<f64>,
    /// Multipliers of the variable bounds, signed: positive at an upper bound.
    pub(super) lam_bound: Vec<f64>,
    /// `Σ (v + w + t)`, the violation the linearisation keeps in its slacks.
    pub(super) slack: f64,
    /// That slack over the ℓ₁ violation at `x`, in `[0, 1]` (0 without violation):
    /// 1 when the step does nothing for feasibility.
    pub(super) slack_ratio: f64,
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
