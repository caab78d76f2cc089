//! Box-constrained QPs `min ½ xᵀHx + gᵀx, lower ≤ x ≤ upper` by projected Newton
//! (Bertsekas 1982), as in the control-limited DDP of Tassa, Mansard & Todorov
//! (2014): Newton steps on the free variables, a projected Armijo line search, and
//! at the end the Cholesky factor of `H` on the free set, which the DDP backward
//! pass reuses for its feedback gains.
//!
//! Sizes are runtime (a DDP's control dimension) and small; the workspace is
//! allocated once and a solve allocates nothing.

use crate::dynamics::linalg;

/// How a box-QP solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxQpStatus {
    /// Every variable is clamped with its gradient pointing out of the box.
    AllClamped,
    /// The projected gradient is below tolerance.
    Converged,
    /// The relative improvement of a step is below tolerance.
    SmallImprovement,
    /// The iteration cap was reached.
    IterationLimit,
    /// `H` restricted to the free variables is not positive definite.
    NotPositiveDefinite,
    /// The line search found no decrease.
    NoDescent,
}

impl BoxQpStatus {
    /// Whether `x` is a minimiser (to tolerance).
    pub fn is_solution(self) -> bool {
        matches!(
            self,
            BoxQpStatus::AllClamped | BoxQpStatus::Converged | BoxQpStatus::SmallImprovement
        )
    }
}

/// Reusable workspace for problems of size `n`.
#[derive(Clone, Debug)]
pub struct BoxQp {
    n: usize,
    grad: Vec<f64>,
    search: Vec<f64>,
    trial: Vec<f64>,
    tmp: Vec<f64>,
    /// The free set `chol` was computed for.
    factored: Vec<bool>,
    /// Which variables are free (not clamped) at the solution.
    pub free: Vec<bool>,
    /// Indices of the free variables, `n_free` of them.
    pub free_index: Vec<usize>,
    /// How many variables are free: the first `n_free` entries of `free_index`, and the order of `chol`.
    pub n_free: usize,
    /// Cholesky factor (row-major, `n_free × n_free`, lower) of `H` on the free set.
    pub chol: Vec<f64>,
    /// Cap on projected Newton iterations per solve.
    pub max_iterations: usize,
    /// Stop when the free gradient's norm is below this.
    pub gradient_tolerance: f64,
    /// Stop when a step improves the value by less than this, relatively.
    pub relative_improvement_tolerance: f64,
    /// Iterations of the last solve.
    pub iterations: usize,
}

impl BoxQp {
    /// A workspace for problems of `n` variables, with the default tolerances (gradient 1e-10, relative improvement 1e-14, 100 iterations).
    pub fn new(n: usize) -> Self {
        BoxQp {
            n,
            grad: vec![0.0; n],
            search: vec![0.0; n],
            trial: vec![0.0; n],
            tmp: vec![0.0; n],
            factored: vec![false; n],
            free: vec![true; n],
            free_index: vec![0; n],
            n_free: 0,
            chol: vec![0.0; n * n],
            max_iterations: 100,
            gradient_tolerance: 1e-10,
            relative_improvement_tolerance: 1e-14,
            iterations: 0,
        }
    }

    fn value(h: &[f64], g: &[f64], x: &[f64], n: usize) -> f64 {
        let mut v = 0.0;
        for i in 0..n {
            let mut hx = 0.0;
            for j in 0..n {
                hx += h[i * n + j] * x[j];
            }
            v += x[i] * (0.5 * hx + g[i]);
        }
        v
    }

    /// Factor `H` on the current free set into `chol`; false if not positive definite.
    fn factor_free(&mut self, h: &[f64]) -> bool {
        let n = self.n;
        let mut m = 0;
        for i in 0..n {
            if self.free[i] {
                self.free_index[m] = i;
                m += 1;
            }
        }
        self.n_free = m;
        for a in 0..m {
            for b in 0..m {
                self.chol[a * m + b] = h[self.free_index[a] * n + self.free_index[b]];
            }
        }
        linalg::cholesky_in_place(&mut self.chol[..m * m], m)
    }

    /// Solve in place: `x` holds the warm start on entry, the solution on exit.
    /// `h` is row-major `n × n`, symmetric. Bounds may be infinite.
    pub fn solve(
        &mut self,
        h: &[f64],
        g: &[f64],
        lower: &[f64],
        upper: &[f64],
        x: &mut [f64],
    ) -> BoxQpStatus {
        let n = self.n;
        debug_assert!(h.len() == n * n && g.len() == n && x.len() == n);
        clamp_into_box(n, x, lower, upper);
        let qp = QpData { h, g, lower, upper };
        let mut value = Self::value(h, g, x, n);
        let mut has_factor = false;
        let mut status = BoxQpStatus::IterationLimit;
        self.iterations = 0;
        for it in 0..self.max_iterations {
            self.iterations = it + 1;
            self.gradient(&qp, x);
            let changed = self.update_free_set(&qp, x);
            let changed = changed || !has_factor;
            if self.free.iter().all(|f| !f) {
                self.n_free = 0;
                status = BoxQpStatus::AllClamped;
                break;
            }
            if changed {
                if !self.factor_free(h) {
                    return BoxQpStatus::NotPositiveDefinite;
                }
                self.factored.copy_from_slice(&self.free);
                has_factor = true;
            }
            if self.free_gradient_norm() < self.gradient_tolerance {
                status = BoxQpStatus::Converged;
                break;
            }
            let sdotg = self.newton_search(&qp, x);
            if !(sdotg < 0.0) {
                // already at the free minimiser
                status = BoxQpStatus::Converged;
                break;
            }
            let Some(vt) = self.projected_line_search(&qp, x, value, sdotg) else {
                status = BoxQpStatus::NoDescent;
                break;
            };
            x.copy_from_slice(&self.trial);
            let improvement = value - vt;
            value = vt;
            if improvement < self.relative_improvement_tolerance * value.abs().max(1e-300) {
                status = BoxQpStatus::SmallImprovement;
                break;
            }
        }
        // the factor must belong to the final free set
        if self.free.iter().any(|f| *f)
            && !(has_factor && self.factored == self.free)
            && !self.factor_free(h)
        {
            return BoxQpStatus::NotPositiveDefinite;
        }
        status
    }

    /// The gradient `H x + g` into `grad`.
    #[inline]
    fn gradient(&mut self, qp: &QpData<'_>, x: &[f64]) {
        let (n, h, g) = (self.n, qp.h, qp.g);
        for i in 0..n {
            let mut s = g[i];
            for j in 0..n {
                s += h[i * n + j] * x[j];
            }
            self.grad[i] = s;
        }
    }

    /// The free set at `x`: clamped are the variables at a bound whose gradient
    /// points out of the box. Whether it changed.
    #[inline]
    fn update_free_set(&mut self, qp: &QpData<'_>, x: &[f64]) -> bool {
        let (lower, upper) = (qp.lower, qp.upper);
        let mut changed = false;
        for i in 0..self.n {
            let clamped = (x[i] <= lower[i] && self.grad[i] > 0.0)
                || (x[i] >= upper[i] && self.grad[i] < 0.0);
            if self.free[i] == clamped {
                changed = true;
            }
            self.free[i] = !clamped;
        }
        changed
    }

    /// The Euclidean norm of the gradient on the free set.
    #[inline]
    fn free_gradient_norm(&self) -> f64 {
        (0..self.n)
            .filter(|&i| self.free[i])
            .map(|i| self.grad[i] * self.grad[i])
            .sum::<f64>()
            .sqrt()
    }

    /// The Newton step on the free set, `H_ff (x_f + s_f) = −(g + H_fc x_c)_f`
    /// (zero on the clamped variables), into `search`; its slope `sᵀ ∇` along
    /// the gradient.
    #[inline]
    fn newton_search(&mut self, qp: &QpData<'_>, x: &[f64]) -> f64 {
        let (n, h, g) = (self.n, qp.h, qp.g);
        // Newton step on the free set: H_ff (x_f + s_f) = −(g + H_fc x_c)_f
        let m = self.n_free;
        for a in 0..m {
            let i = self.free_index[a];
            let mut s = g[i];
            for j in 0..n {
                if !self.free[j] {
                    s += h[i * n + j] * x[j];
                }
            }
            self.tmp[a] = -s;
        }
        linalg::cholesky_solve(&self.chol[..m * m], m, &mut self.tmp[..m]);
        self.search.iter_mut().for_each(|s| *s = 0.0);
        for a in 0..m {
            let i = self.free_index[a];
            self.search[i] = self.tmp[a] - x[i];
        }
        (0..n).map(|i| self.search[i] * self.grad[i]).sum()
    }

    /// The projected Armijo line search along `search` from `x` (value
    /// `value`, slope `sdotg`), steps `0.6^k`: the first trial in the box,
    /// left in `trial`, whose decrease is above 0.1 × the linear one; its value,
    /// or none down to a step of 1e-20.
    #[inline]
    fn projected_line_search(
        &mut self,
        qp: &QpData<'_>,
        x: &[f64],
        value: f64,
        sdotg: f64,
    ) -> Option<f64> {
        let (n, lower, upper) = (self.n, qp.lower, qp.upper);
        // projected Armijo line search
        let mut step = 1.0;
        while step > 1e-20 {
            for i in 0..n {
                self.trial[i] = (x[i] + step * self.search[i]).clamp(lower[i], upper[i]);
            }
            let vt = Self::value(qp.h, qp.g, &self.trial, n);
            if (vt - value) / (step * sdotg) > 0.1 {
                return Some(vt);
            }
            step *= 0.6;
        }
        None
    }
}

/// The data of one box QP: `H` (row-major `n × n`), `g` and the bounds.
struct QpData<'a> {
    h: &'a [f64],
    g: &'a [f64],
    lower: &'a [f64],
    upper: &'a [f64],
}

/// The first `n` entries of the warm start clamped into the box; a non-finite entry becomes 0 clamped.
#[inline]
fn clamp_into_box(n: usize, x: &mut [f64], lower: &[f64], upper: &[f64]) {
    for i in 0..n {
        x[i] = x[i].clamp(lower[i], upper[i]);
        if !x[i].is_finite() {
            x[i] = 0.0f64.clamp(lower[i], upper[i]);
        }
    }
}
