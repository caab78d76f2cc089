//! The dense strictly convex QP of an SQP step with general inequalities,
//!
//! ```text
//! min ½ dᵀ B d + gᵀ d   subject to   E d = e,   A d ≤ b,
//! ```
//!
//! by the dual active-set method of Goldfarb & Idnani (1983). It starts from the
//! unconstrained minimum with the equalities added at once, then adds the most
//! violated inequality and drops those whose multipliers would turn negative,
//! until none is violated. Every iterate is dual feasible, so a violated
//! inequality that no step can satisfy proves the QP infeasible.
//!
//! Why beside clarabel: an SQP step of seed 000's device problem has some 30
//! variables and 500 inequalities of which a dozen are active. An interior point
//! factors a sparse KKT system of all 500 rows (and the elastic slacks) twenty
//! times per QP; the dual active set touches the inactive rows only to find the
//! most violated one, and works in the space of the few active ones. The SQP
//! falls back to its elastic clarabel QP when this one reports infeasible (the
//! linearised constraints cannot all hold: the slacks must say by how much).
//!
//! Work is in the Cholesky-transformed space: with `B = L Lᵀ`, each active
//! constraint's normal `n` is kept as `v = L⁻¹ n`, so `Nᵀ B⁻¹ N = Vᵀ V`.

use crate::dynamics::linalg;

/// How a solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum DenseQpFailure {
    /// `B` is not positive definite, or the equalities are dependent.
    Singular,
    /// No `d` satisfies the constraints.
    Infeasible,
    /// The cap on added and dropped constraints was reached.
    IterationLimit,
}

/// The minimiser and its multipliers: `B d + g + Eᵀ λ_E + Aᵀ λ_I = 0`, `λ_I ≥ 0`.
#[derive(Clone, Debug)]
pub struct DenseQpSolution {
    /// The minimiser `d`.
    pub d: Vec<f64>,
    /// Multipliers `λ_E` of `E d = e` (either sign).
    pub lam_e: Vec<f64>,
    /// Multipliers `λ_I ≥ 0` of `A d ≤ b`, zero on the inactive rows.
    pub lam_i: Vec<f64>,
    /// Constraints added or dropped.
    pub iterations: usize,
}

/// One active constraint: its index (equalities first, then inequalities), the
/// transformed normal `L⁻¹ n` and its multiplier. Normals are `n = −row` so that
/// a constraint reads `nᵀ d ≥ −rhs` and stationarity `B d + g = Σ u n`.
struct Active {
    index: usize,
    v: Vec<f64>,
    u: f64,
}

/// `L y = r` in place (`l` lower triangular, row-major, `n × n`).
fn forward(l: &[f64], n: usize, r: &mut [f64]) {
    for i in 0..n {
        let mut s = r[i];
        for k in 0..i {
            s -= l[i * n + k] * r[k];
        }
        r[i] = s / l[i * n + i];
    }
}

/// `Lᵀ y = r` in place.
fn backward(l: &[f64], n: usize, r: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = r[i];
        for k in i + 1..n {
            s -= l[k * n + i] * r[k];
        }
        r[i] = s / l[i * n + i];
    }
}

/// The working state of the dual active-set method: the primal iterate, the
/// active constraints and the constraints added or dropped so far.
struct DualState {
    d: Vec<f64>,
    active: Vec<Active>,
    iterations: usize,
}

/// `aᵀ b`.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The QP's data, row-major: `b` (`n × n`), `je` (`me × n`), `ai` (`mi × n`).
pub struct DenseQp<'a> {
    /// The number of variables.
    pub n: usize,
    /// `B`, `n × n`, symmetric positive definite.
    pub b: &'a [f64],
    /// `g`, `n`.
    pub g: &'a [f64],
    /// `E`, `me × n`.
    pub je: &'a [f64],
    /// `e`, `me`.
    pub e: &'a [f64],
    /// `A`, `mi × n`.
    pub ai: &'a [f64],
    /// `b`, `mi`.
    pub bi: &'a [f64],
}

impl DenseQp<'_> {
    /// Row `k` of the constraints (equalities first) and its right-hand side.
    fn row(&self, k: usize) -> (&[f64], f64) {
        let (n, me) = (self.n, self.e.len());
        if k < me {
            (&self.je[k * n..(k + 1) * n], self.e[k])
        } else {
            let i = k - me;
            (&self.ai[i * n..(i + 1) * n], self.bi[i])
        }
    }

    /// `L⁻¹ n` of constraint `k` (`n = −row`).
    fn transformed(&self, l: &[f64], k: usize) -> Vec<f64> {
        let mut v: Vec<f64> = self.row(k).0.iter().map(|x| -x).collect();
        forward(l, self.n, &mut v);
        v
    }

    /// The primal step direction `z = B⁻¹ n_p − B⁻¹ N r`, the dual one `r`
    /// (`(Nᵀ B⁻¹ N) r = Nᵀ B⁻¹ n_p`) and the curvature `n_pᵀ z = ‖w‖²` along it
    /// (`w = vp − V r`, the part of the transformed normal `vp` the active ones
    /// do not span, of which it is computed directly: never negative), for adding
    /// the constraint `vp`; `None` if the active normals are dependent. A `w`
    /// below 1e-9 of `vp` counts as zero: `n_p` is in the span of the active
    /// normals (rounding would otherwise give a huge, meaningless step).
    fn directions(
        &self,
        l: &[f64],
        active: &[Active],
        vp: &[f64],
    ) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let (n, k) = (self.n, active.len());
        let mut m = vec![0.0; k * k];
        let mut r = vec![0.0; k];
        for a in 0..k {
            for c in 0..=a {
                let v = dot(&active[a].v, &active[c].v);
                m[a * k + c] = v;
                m[c * k + a] = v;
            }
            r[a] = dot(&active[a].v, vp);
        }
        if k > 0 && !linalg::cholesky_in_place(&mut m, k) {
            return None;
        }
        forward(&m, k, &mut r);
        backward(&m, k, &mut r);
        let mut z = vp.to_vec();
        for (a, act) in active.iter().enumerate() {
            for i in 0..n {
                z[i] -= act.v[i] * r[a];
            }
        }
        let ww = dot(&z, &z);
        let curvature = if ww <= 1e-18 * dot(vp, vp) { 0.0 } else { ww };
        backward(l, n, &mut z);
        Some((z, r, curvature))
    }

    /// Solve. At most `max_iterations` constraints are added or dropped.
    pub fn solve(&self, max_iterations: usize) -> Result<DenseQpSolution, DenseQpFailure> {
        let n = self.n;
        let mut l = self.b.to_vec();
        if !linalg::cholesky_in_place(&mut l, n) {
            return Err(DenseQpFailure::Singular);
        }
        let mut st = DualState {
            d: self.unconstrained_minimum(&l),
            active: vec![],
            iterations: 0,
        };
        self.add_equalities(&l, &mut st)?;
        while let Some(p) = self.most_violated(&st) {
            self.add_inequality(&l, p, &mut st, max_iterations)?;
        }
        let (lam_e, lam_i) = self.multipliers(&st.active);
        Ok(DenseQpSolution {
            d: st.d,
            lam_e,
            lam_i,
            iterations: st.iterations,
        })
    }

    /// The unconstrained minimum `−B⁻¹ g`, from the Cholesky factor `l` of `B`.
    fn unconstrained_minimum(&self, l: &[f64]) -> Vec<f64> {
        let n = self.n;
        // the unconstrained minimum
        let mut d: Vec<f64> = self.g.iter().map(|v| -v).collect();
        forward(l, n, &mut d);
        backward(l, n, &mut d);
        d
    }

    /// The equalities, one at a time by full steps (never dropped, either sign).
    fn add_equalities(&self, l: &[f64], st: &mut DualState) -> Result<(), DenseQpFailure> {
        let (n, me) = (self.n, self.e.len());
        let DualState {
            d,
            active,
            iterations,
        } = st;
        // the equalities, one at a time by full steps (never dropped, either sign)
        for k in 0..me {
            let vp = self.transformed(l, k);
            let (z, r, zn) = self
                .directions(l, active, &vp)
                .ok_or(DenseQpFailure::Singular)?;
            let (row, rhs) = self.row(k);
            if zn == 0.0 {
                return Err(DenseQpFailure::Singular);
            }
            // nᵀ(d + t z) = −rhs with n = −row
            let t = (dot(row, d) - rhs) / zn;
            for i in 0..n {
                d[i] += t * z[i];
            }
            for (a, act) in active.iter_mut().enumerate() {
                act.u -= t * r[a];
            }
            active.push(Active {
                index: k,
                v: vp,
                u: t,
            });
            *iterations += 1;
        }
        Ok(())
    }

    /// The most violated inactive inequality at `st.d`, its violation scaled by
    /// its row's norm; none when every inequality holds (to 1e-10 relative).
    fn most_violated(&self, st: &DualState) -> Option<usize> {
        let (me, mi) = (self.e.len(), self.bi.len());
        let (d, active) = (&st.d, &st.active);
        // the most violated inequality, scaled by its row's norm
        let mut worst: Option<(usize, f64)> = None;
        for i in 0..mi {
            let (row, rhs) = self.row(me + i);
            let v = dot(row, d) - rhs;
            let norm = dot(row, row).sqrt();
            if v > 1e-10 * (1.0 + rhs.abs())
                && norm > 0.0
                && !active.iter().any(|a| a.index == me + i)
            {
                let s = v / norm;
                if worst.is_none_or(|(_, w)| s > w) {
                    worst = Some((me + i, s));
                }
            }
        }
        worst.map(|(p, _)| p)
    }

    /// Adds the violated inequality `p` (Goldfarb & Idnani's step): partial
    /// steps that drop the active inequality whose multiplier would turn
    /// negative first, until a full step makes `p` active. Infeasible when no
    /// step can satisfy it.
    fn add_inequality(
        &self,
        l: &[f64],
        p: usize,
        st: &mut DualState,
        max_iterations: usize,
    ) -> Result<(), DenseQpFailure> {
        let (n, me) = (self.n, self.e.len());
        let DualState {
            d,
            active,
            iterations,
        } = st;
        let vp = self.transformed(l, p);
        let mut up = 0.0;
        loop {
            *iterations += 1;
            if *iterations > max_iterations {
                return Err(DenseQpFailure::IterationLimit);
            }
            let (z, r, zn) = self
                .directions(l, active, &vp)
                .ok_or(DenseQpFailure::Singular)?;
            // the dual step that keeps the inequality multipliers ≥ 0
            let mut t1 = f64::INFINITY;
            let mut drop = None;
            for (a, act) in active.iter().enumerate() {
                if act.index >= me && r[a] > 1e-14 && act.u / r[a] < t1 {
                    t1 = act.u / r[a];
                    drop = Some(a);
                }
            }
            let (row, rhs) = self.row(p);
            let viol = dot(row, d) - rhs;
            let full = zn > 0.0;
            if !full && drop.is_none() {
                return Err(DenseQpFailure::Infeasible);
            }
            let t2 = if full { viol / zn } else { f64::INFINITY };
            let t = t1.min(t2);
            if full {
                for i in 0..n {
                    d[i] += t * z[i];
                }
            }
            for (a, act) in active.iter_mut().enumerate() {
                act.u -= t * r[a];
            }
            up += t;
            if t2 <= t1 {
                active.push(Active {
                    index: p,
                    v: vp,
                    u: up,
                });
                return Ok(());
            }
            active.remove(drop.expect("a constraint to drop"));
        }
    }

    /// The multipliers of the equalities and inequalities from the active set
    /// (zero for the inactive ones, the inequalities' clipped at 0).
    fn multipliers(&self, active: &[Active]) -> (Vec<f64>, Vec<f64>) {
        let (me, mi) = (self.e.len(), self.bi.len());
        let mut lam_e = vec![0.0; me];
        let mut lam_i = vec![0.0; mi];
        for a in active {
            if a.index < me {
                lam_e[a.index] = a.u;
            } else {
                lam_i[a.index - me] = a.u.max(0.0);
            }
        }
        (lam_e, lam_i)
    }
}
