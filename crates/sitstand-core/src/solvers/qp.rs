//! Small dense strictly convex QPs with equality constraints and bounds,
//!
//! ```text
//! min ½ xᵀ H x + cᵀ x   subject to   A x = b,   lb ≤ x ≤ ub,
//! ```
//!
//! solved exactly by the dual active-set method of Goldfarb & Idnani (1983), the
//! method of `quadprog`. It starts from the unconstrained minimum, adds the
//! equalities, then adds the most violated bound and drops bounds whose multipliers
//! would turn negative, until no bound is violated. Every iterate is dual feasible,
//! so the method ends in finitely many steps, and a violated bound that no step can
//! satisfy proves the problem infeasible.
//!
//! Sizes are fixed at compile time (`N` variables) and nothing is allocated: this is
//! the control-allocation QP that runs thousands of times per simulated second.
//! Directions are recomputed from the active set at each step (`O(N³)`, tiny for the
//! sizes this is for) rather than updated, which keeps the method easy to check.

use crate::dynamics::linalg;

/// How a QP solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// The KKT conditions hold: this is the minimiser.
    Optimal,
    /// No point satisfies the constraints.
    Infeasible,
    /// The iteration cap was reached (degenerate cycling; not seen in tests).
    IterationLimit,
}

/// A constraint of the active set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActiveConstraint {
    /// Row `i` of `A x = b`.
    Equality(usize),
    /// `x_j ≥ lb_j`.
    Lower(usize),
    /// `x_j ≤ ub_j`.
    Upper(usize),
}

/// The result of a solve.
#[derive(Clone, Copy, Debug)]
pub struct QpSolution<const N: usize> {
    /// How the solve ended.
    pub status: QpStatus,
    /// The minimiser (the last iterate unless `Optimal`).
    pub x: [f64; N],
    /// `½ xᵀ H x + cᵀ x` at `x`.
    pub objective: f64,
    /// Constraints added or dropped.
    pub iterations: usize,
    /// Largest `|A x − b|` and bound violation at `x`.
    pub residual: f64,
    /// Multipliers of the bounds (`≥ 0`; lower minus upper, so `H x + c = Aᵀλ + μ`).
    pub bound_multipliers: [f64; N],
    /// Multipliers λ of the equalities (the first `M` entries are used).
    pub equality_multipliers: [f64; N],
}

/// A QP with a fixed Hessian, factored once and solved for many `(c, A, b, lb, ub)`.
#[derive(Clone, Debug)]
pub struct DenseQp<const N: usize> {
    h: [[f64; N]; N],
    /// Lower Cholesky factor of `H`, row-major.
    l: [[f64; N]; N],
    /// `1/√h_ii` when `H` is diagonal: the triangular solves become scalings.
    diag_inv_sqrt: Option<[f64; N]>,
    /// Cap on added plus dropped constraints.
    pub max_iterations: usize,
    /// Relative feasibility tolerance of bounds and equalities.
    pub tolerance: f64,
}

impl<const N: usize> DenseQp<N> {
    /// `h` must be symmetric positive definite; `None` if it is not.
    pub fn new(h: [[f64; N]; N]) -> Option<Self> {
        let mut flat = vec![0.0; N * N];
        for i in 0..N {
            for j in 0..N {
                if (h[i][j] - h[j][i]).abs() > 1e-12 * (h[i][j].abs() + h[j][i].abs() + 1.0)
                    || !h[i][j].is_finite()
                {
                    return None;
                }
                flat[i * N + j] = h[i][j];
            }
        }
        if !linalg::cholesky_in_place(&mut flat, N) {
            return None;
        }
        let mut l = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..=i {
                l[i][j] = flat[i * N + j];
            }
        }
        let diagonal = (0..N).all(|i| (0..N).all(|j| i == j || h[i][j] == 0.0));
        let diag_inv_sqrt = diagonal.then(|| std::array::from_fn(|i| 1.0 / l[i][i]));
        Some(DenseQp {
            h,
            l,
            diag_inv_sqrt,
            max_iterations: 10 * N + 20,
            tolerance: 1e-12,
        })
    }

    /// A diagonal Hessian `diag(w)²`: the weighted least-squares `½‖W x‖²`.
    pub fn weighted_least_squares(w: [f64; N]) -> Option<Self> {
        let mut h = [[0.0; N]; N];
        for i in 0..N {
            h[i][i] = w[i] * w[i];
        }
        Self::new(h)
    }

    /// `L y = r`.
    #[inline]
    fn forward(&self, r: &[f64; N]) -> [f64; N] {
        if let Some(d) = &self.diag_inv_sqrt {
            return std::array::from_fn(|i| r[i] * d[i]);
        }
        let mut y = [0.0; N];
        for i in 0..N {
            let mut s = r[i];
            for k in 0..i {
                s -= self.l[i][k] * y[k];
            }
            y[i] = s / self.l[i][i];
        }
        y
    }

    /// `Lᵀ y = r`.
    #[inline]
    fn backward(&self, r: &[f64; N]) -> [f64; N] {
        if let Some(d) = &self.diag_inv_sqrt {
            return std::array::from_fn(|i| r[i] * d[i]);
        }
        let mut y = [0.0; N];
        for i in (0..N).rev() {
            let mut s = r[i];
            for k in i + 1..N {
                s -= self.l[k][i] * y[k];
            }
            y[i] = s / self.l[i][i];
        }
        y
    }

    /// Solve with equality rows `a` (at most `N`, with right-hand sides `b`).
    /// Infinite bounds are absent bounds.
    pub fn solve(
        &self,
        c: &[f64; N],
        a: &[[f64; N]],
        b: &[f64],
        lb: &[f64; N],
        ub: &[f64; N],
    ) -> QpSolution<N> {
        assert!(
            a.len() == b.len() && a.len() <= N,
            "DenseQp: A has {} rows, b has {}, N = {N}",
            a.len(),
            b.len()
        );
        let ws = Workspace::<N> {
            normals: [[0.0; N]; N],
            kinds: [ActiveConstraint::Equality(0); N],
            u: [0.0; N],
            len: 0,
        };
        let mut x = self.backward(&self.forward(c));
        x.iter_mut().for_each(|v| *v = -*v);
        let mut it = Iterate {
            x,
            ws,
            iterations: 0,
            status: QpStatus::Optimal,
        };
        let pending = if self.equalities_at_once(a, b, &mut it) {
            a.len()..a.len()
        } else {
            0..a.len()
        };
        self.equalities_one_by_one(a, b, pending, &mut it);
        self.bounds(lb, ub, &mut it);
        self.solution(c, a, b, lb, ub, it)
    }

    /// The tolerance on a constraint whose right-hand side is `v`.
    fn scale(&self, v: f64) -> f64 {
        self.tolerance * (1.0 + v.abs())
    }

    /// The equalities first, all at once when their rows are independent:
    /// `x = −H⁻¹c + H⁻¹Aᵀλ` with `(A H⁻¹ Aᵀ) λ = b + A H⁻¹ c`, every row active.
    /// False (and `it` untouched) when there are none or they are not independent
    /// enough for the Cholesky factor of `A H⁻¹ Aᵀ`.
    fn equalities_at_once(&self, a: &[[f64; N]], b: &[f64], it: &mut Iterate<N>) -> bool {
        let m = a.len();
        if m == 0 {
            return false;
        }
        let mut s = [[0.0; N]; N];
        let mut la = [[0.0; N]; N];
        for i in 0..m {
            la[i] = self.forward(&a[i]);
        }
        let mut lam = [0.0; N];
        for i in 0..m {
            for j in 0..=i {
                s[i][j] = dot(&la[i], &la[j]);
            }
            lam[i] = b[i] - dot(&a[i], &it.x);
        }
        if !(cholesky(&mut s, m) && (0..m).all(|i| s[i][i] > 1e-7 * norm(&la[i]))) {
            return false;
        }
        cholesky_solve(&s, m, &mut lam);
        let mut w = [0.0; N];
        for i in 0..m {
            for k in 0..N {
                w[k] += la[i][k] * lam[i];
            }
            it.ws.push(la[i], ActiveConstraint::Equality(i), lam[i]);
        }
        let dx = self.backward(&w);
        for k in 0..N {
            it.x[k] += dx[k];
        }
        it.iterations += m;
        true
    }

    /// The equality rows `pending` one by one: full steps, multipliers of either
    /// sign, rows that depend on the active ones skipped when consistent with
    /// them (infeasible otherwise).
    fn equalities_one_by_one(
        &self,
        a: &[[f64; N]],
        b: &[f64],
        pending: std::ops::Range<usize>,
        it: &mut Iterate<N>,
    ) {
        for i in pending {
            let row = &a[i];
            let s = dot(row, &it.x) - b[i];
            let (z, r, dependent) = self.directions(&it.ws, row);
            let zn = dot(&z, row);
            it.iterations += 1;
            if dependent {
                // the row depends on those already active
                if s.abs() <= self.scale(b[i]) * (1.0 + norm(row)) {
                    continue;
                }
                it.status = QpStatus::Infeasible;
                return;
            }
            let t = -s / zn;
            for k in 0..N {
                it.x[k] += t * z[k];
            }
            for k in 0..it.ws.len {
                it.ws.u[k] -= t * r[k];
            }
            it.ws
                .push(self.forward(row), ActiveConstraint::Equality(i), t);
        }
    }

    /// Then the bounds: the most violated one not in the active set is added, by
    /// dual steps that drop bounds whose multipliers would turn negative and a
    /// primal step once it can be met, until none is violated (or the iteration
    /// cap, or a bound no step can meet).
    fn bounds(&self, lb: &[f64; N], ub: &[f64; N], it: &mut Iterate<N>) {
        let Iterate {
            x,
            ws,
            iterations,
            status,
        } = it;
        while *status == QpStatus::Optimal {
            // the most violated bound not in the active set
            let mut worst: Option<(ActiveConstraint, f64)> = None;
            for j in 0..N {
                for (kind, s, bound) in [
                    (ActiveConstraint::Lower(j), x[j] - lb[j], lb[j]),
                    (ActiveConstraint::Upper(j), ub[j] - x[j], ub[j]),
                ] {
                    if s < -self.scale(bound) && !ws.contains(kind) && worst.is_none_or(|w| s < w.1)
                    {
                        worst = Some((kind, s));
                    }
                }
            }
            let Some((p, mut sp)) = worst else { break };
            if *iterations >= self.max_iterations {
                *status = QpStatus::IterationLimit;
                break;
            }
            let np = bound_normal::<N>(p);
            let mut up = 0.0;
            loop {
                *iterations += 1;
                if *iterations > self.max_iterations {
                    *status = QpStatus::IterationLimit;
                    break;
                }
                let (z, r, dependent) = self.directions(ws, &np);
                // t1: largest dual step keeping active bound multipliers ≥ 0
                let mut t1 = f64::INFINITY;
                let mut drop = None;
                for k in 0..ws.len {
                    if !matches!(ws.kinds[k], ActiveConstraint::Equality(_)) && r[k] > 1e-14 {
                        let t = ws.u[k] / r[k];
                        if t < t1 {
                            t1 = t;
                            drop = Some(k);
                        }
                    }
                }
                let zn = dot(&z, &np);
                let t2 = if dependent { f64::INFINITY } else { -sp / zn };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    *status = QpStatus::Infeasible;
                    break;
                }
                for k in 0..ws.len {
                    ws.u[k] -= t * r[k];
                }
                up += t;
                if t2 == f64::INFINITY {
                    // a pure dual step: p depends on the active set
                    ws.remove(drop.expect("t1 finite"));
                    continue;
                }
                for k in 0..N {
                    x[k] += t * z[k];
                }
                sp += t * zn;
                if t2 <= t1 {
                    ws.push(self.forward(&np), p, up);
                    break;
                }
                ws.remove(drop.expect("t1 finite"));
            }
        }
    }

    /// The solution from the final iterate: active bounds set exactly (rounding
    /// would otherwise leave 1e-16 violations), the objective, the largest
    /// constraint residual, and the multipliers by constraint.
    fn solution(
        &self,
        c: &[f64; N],
        a: &[[f64; N]],
        b: &[f64],
        lb: &[f64; N],
        ub: &[f64; N],
        it: Iterate<N>,
    ) -> QpSolution<N> {
        let Iterate {
            mut x,
            ws,
            iterations,
            status,
        } = it;
        if status == QpStatus::Optimal {
            for k in 0..ws.len {
                match ws.kinds[k] {
                    ActiveConstraint::Lower(j) => x[j] = lb[j],
                    ActiveConstraint::Upper(j) => x[j] = ub[j],
                    ActiveConstraint::Equality(_) => {}
                }
            }
        }
        let mut hx = [0.0; N];
        for i in 0..N {
            for j in 0..N {
                hx[i] += self.h[i][j] * x[j];
            }
        }
        let objective = 0.5 * dot(&hx, &x) + dot(c, &x);
        let mut residual = 0.0f64;
        for (i, row) in a.iter().enumerate() {
            residual = residual.max((dot(row, &x) - b[i]).abs());
        }
        for j in 0..N {
            residual = residual.max(lb[j] - x[j]).max(x[j] - ub[j]);
        }
        let mut bound_multipliers = [0.0; N];
        let mut equality_multipliers = [0.0; N];
        for k in 0..ws.len {
            match ws.kinds[k] {
                ActiveConstraint::Equality(i) => equality_multipliers[i] = ws.u[k],
                ActiveConstraint::Lower(j) => bound_multipliers[j] += ws.u[k],
                ActiveConstraint::Upper(j) => bound_multipliers[j] -= ws.u[k],
            }
        }
        QpSolution {
            status,
            x,
            objective,
            iterations,
            residual,
            bound_multipliers,
            equality_multipliers,
        }
    }

    /// Primal direction `z = H⁻¹(n − N r)` and dual direction
    /// `r = (Nᵀ H⁻¹ N)⁻¹ Nᵀ H⁻¹ n` for adding normal `n` to active normals `N`, and
    /// whether `n` depends on `N` (then `z = 0`). In the metric of `H`, `z` is the
    /// part of `L⁻¹n` orthogonal to the active normals; it is taken as zero below
    /// 1e-9 of `L⁻¹n`, so that rounding never passes for a direction.
    #[inline]
    fn directions(&self, ws: &Workspace<N>, n: &[f64; N]) -> ([f64; N], [f64; N], bool) {
        let d = self.forward(n);
        let k = ws.len;
        let bcols = &ws.normals;
        let mut r = [0.0; N];
        if k > 0 {
            let mut s = [[0.0; N]; N];
            for i in 0..k {
                for j in 0..=i {
                    s[i][j] = dot(&bcols[i], &bcols[j]);
                }
                r[i] = dot(&bcols[i], &d);
            }
            if !cholesky(&mut s, k) {
                r = [0.0; N];
            } else {
                cholesky_solve(&s, k, &mut r);
            }
        }
        let mut e = d;
        for c in 0..k {
            for i in 0..N {
                e[i] -= bcols[c][i] * r[c];
            }
        }
        let dependent = k == N || dot(&e, &e) <= 1e-18 * dot(&d, &d);
        if dependent {
            e = [0.0; N];
        }
        (self.backward(&e), r, dependent)
    }
}

/// The dual active-set method's iterate: the primal point, the active set with
/// its multipliers, the steps taken and how the solve stands.
struct Iterate<const N: usize> {
    x: [f64; N],
    ws: Workspace<N>,
    iterations: usize,
    status: QpStatus,
}

struct Workspace<const N: usize> {
    /// `L⁻¹ n` of every active normal `n`.
    normals: [[f64; N]; N],
    kinds: [ActiveConstraint; N],
    u: [f64; N],
    len: usize,
}

impl<const N: usize> Workspace<N> {
    fn push(&mut self, n: [f64; N], kind: ActiveConstraint, u: f64) {
        // at most N linearly independent normals can be active
        if self.len < N {
            self.normals[self.len] = n;
            self.kinds[self.len] = kind;
            self.u[self.len] = u;
            self.len += 1;
        }
    }
    fn remove(&mut self, k: usize) {
        for i in k..self.len - 1 {
            self.normals[i] = self.normals[i + 1];
            self.kinds[i] = self.kinds[i + 1];
            self.u[i] = self.u[i + 1];
        }
        self.len -= 1;
    }
    fn contains(&self, kind: ActiveConstraint) -> bool {
        self.kinds[..self.len].contains(&kind)
    }
}

/// Normal of a bound written as `nᵀx ≥ β`.
fn bound_normal<const N: usize>(c: ActiveConstraint) -> [f64; N] {
    let mut n = [0.0; N];
    match c {
        ActiveConstraint::Lower(j) => n[j] = 1.0,
        ActiveConstraint::Upper(j) => n[j] = -1.0,
        ActiveConstraint::Equality(_) => unreachable!("equalities have rows of A"),
    }
    n
}

/// Cholesky of the leading `k × k` block (lower triangle, as filled), in place.
#[inline]
fn cholesky<const N: usize>(s: &mut [[f64; N]; N], k: usize) -> bool {
    for j in 0..k {
        let mut d = s[j][j];
        for p in 0..j {
            d -= s[j][p] * s[j][p];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        s[j][j] = d;
        for i in j + 1..k {
            let mut v = s[i][j];
            for p in 0..j {
                v -= s[i][p] * s[j][p];
            }
            s[i][j] = v / d;
        }
    }
    true
}

/// Solve `L Lᵀ y = r` on the leading `k` entries, with `L` from [`cholesky`].
#[inline]
fn cholesky_solve<const N: usize>(l: &[[f64; N]; N], k: usize, r: &mut [f64; N]) {
    for i in 0..k {
        let mut v = r[i];
        for p in 0..i {
            v -= l[i][p] * r[p];
        }
        r[i] = v / l[i][i];
    }
    for i in (0..k).rev() {
        let mut v = r[i];
        for p in i + 1..k {
            v -= l[p][i] * r[p];
        }
        r[i] = v / l[i][i];
    }
}

#[inline]
fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm<const N: usize>(a: &[f64; N]) -> f64 {
    dot(a, a).sqrt()
}
