//! Open uniform B-splines for trajectory transcription (seeds 000 and 001): the
//! curve is `s(t) = Σ_i N_{i,p}(t) c_i`, linear in its control points `c`, so
//! boundary conditions and bounds are linear constraints on `c`.
//!
//! Knots are clamped (end multiplicity `p + 1`) and uniform inside, over `[t0, t1]`.
//! Basis values and derivatives come from the Cox-de Boor recursion (Piegl &
//! Tiller, *The NURBS Book*, algorithms A2.1-A2.3). By the convex-hull property,
//! `lo ≤ c_i ≤ hi` for all `i` bounds the curve everywhere.

use crate::error::{Error, Result};
use crate::scalar::Scalar;

/// An open uniform B-spline basis: degree `p`, `n` control points, on `[t0, t1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BSpline {
    /// Polynomial degree `p` of every piece (3 for cubic).
    pub degree: usize,
    /// Number of control points `n` (at least `p + 1`).
    pub n_ctrl: usize,
    /// The clamped knot vector, `n + p + 1` knots: `t0` and `t1` repeated `p + 1`
    /// times, uniform between.
    pub knots: Vec<f64>,
    /// Start of the interval (s, or whatever the parameter is).
    pub t0: f64,
    /// End of the interval, `> t0`.
    pub t1: f64,
}

impl BSpline {
    /// The basis of degree `degree` with `n_ctrl` control points on `[t0, t1]`;
    /// fails if there are fewer than `degree + 1` points or the interval is empty.
    pub fn new(degree: usize, n_ctrl: usize, t0: f64, t1: f64) -> Result<Self> {
        if n_ctrl < degree + 1 {
            return Err(Error::Numerical(format!(
                "a degree-{degree} B-spline needs at least {} control points, got {n_ctrl}",
                degree + 1
            )));
        }
        if !(t1 > t0) || !t0.is_finite() || !t1.is_finite() {
            return Err(Error::Numerical(format!(
                "B-spline interval [{t0}, {t1}] is empty"
            )));
        }
        let inner = n_ctrl - degree; // number of knot spans
        let mut knots = vec![t0; degree + 1];
        for k in 1..inner {
            knots.push(t0 + (t1 - t0) * k as f64 / inner as f64);
        }
        knots.extend(std::iter::repeat_n(t1, degree + 1));
        Ok(BSpline {
            degree,
            n_ctrl,
            knots,
            t0,
            t1,
        })
    }

    /// The distinct knots (span boundaries), `t0` to `t1`.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.knots[self.degree..=self.n_ctrl].to_vec();
        b.dedup();
        b
    }

    /// Index of the knot span holding `t` (clamped to the interval).
    fn span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.n_ctrl;
        if t >= self.knots[n] {
            return n - 1;
        }
        if t <= self.knots[p] {
            return p;
        }
        let (mut lo, mut hi) = (p, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if t < self.knots[mid] {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    }

    /// Nonzero basis functions and their derivatives up to order `d` at `t`:
    /// returns the first control-point index `i0` and `ders[k][j] = d^k N_{i0+j}/dt^k`
    /// for `j = 0..=p`.
    pub fn basis(&self, t: f64, d: usize) -> (usize, Vec<Vec<f64>>) {
        let p = self.degree;
        let u = &self.knots;
        let t = t.clamp(self.t0, self.t1);
        let s = self.span(t);
        // A2.3: ndu holds the basis functions and knot differences
        let mut ndu = vec![vec![0.0; p + 1]; p + 1];
        let mut left = vec![0.0; p + 1];
        let mut right = vec![0.0; p + 1];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = t - u[s + 1 - j];
            right[j] = u[s + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = vec![vec![0.0; p + 1]; d + 1];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = vec![vec![0.0; p + 1]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=d.min(p) {
                let mut dv = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    dv = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    dv += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    dv += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = dv;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut f = p as f64;
        for k in 1..=d.min(p) {
            for j in 0..=p {
                ders[k][j] *= f;
            }
            f *= (p - k) as f64;
        }
        (s - p, ders)
    }

    /// The `d`-th derivative at `t` of the curve with control points `c` (any scalar).
    pub fn eval<T: Scalar>(&self, c: &[T], t: f64, d: usize) -> T {
        debug_assert_eq!(c.len(), self.n_ctrl);
        if d > self.degree {
            return T::c(0.0);
        }
        let (i0, ders) = self.basis(t, d);
        let mut s = T::c(0.0);
        for (j, w) in ders[d].iter().enumerate() {
            s += c[i0 + j] * *w;
        }
        s
    }

    /// The dense row `r` with `s^(d)(t) = r · c`.
    pub fn row(&self, t: f64, d: usize) -> Vec<f64> {
        let mut r = vec![0.0; self.n_ctrl];
        if d > self.degree {
            return r;
        }
        let (i0, ders) = self.basis(t, d);
        for (j, w) in ders[d].iter().enumerate() {
            r[i0 + j] = *w;
        }
        r
    }

    /// Control points that make the curve take `start = [s, ṡ, s̈, ...]` at `t0` and
    /// `end` likewise at `t1` (up to order `degree − 1` at each end) with the free
    /// interior points set to `interior` (linear, and exact: the first and last
    /// `k` points are fixed by the first `k` derivatives, `Piegl & Tiller` eq. 3.5).
    pub fn clamp_ends(&self, c: &mut [f64], start: &[f64], end: &[f64]) -> Result<()> {
        let n = self.n_ctrl;
        if start.len() + end.len() > n || start.len() > self.degree || end.len() > self.degree {
            return Err(Error::Numerical(format!(
                "{} start and {} end conditions do not fit {n} control points of degree {}",
                start.len(),
                end.len(),
                self.degree
            )));
        }
        // solve the triangular systems row by row: derivative k at t0 involves c_0..c_k
        for (k, want) in start.iter().enumerate() {
            let r = self.row(self.t0, k);
            let rest: f64 = (0..k).map(|i| r[i] * c[i]).sum();
            c[k] = (want - rest) / r[k];
        }
        for (k, want) in end.iter().enumerate() {
            let r = self.row(self.t1, k);
            let i = n - 1 - k;
            let rest: f64 = (i + 1..n).map(|j| r[j] * c[j]).sum();
            c[i] = (want - rest) / r[i];
        }
        Ok(())
    }
}
