//! Small dense linear algebra, generic over the scalar so that dual numbers pass
//! through. Sizes here are a handful of coordinates: no allocation, no blocking.

use crate::scalar::Scalar;

/// In-place Cholesky `A = L Lᵀ` of a row-major `n × n` matrix (lower triangle kept).
/// Returns false if `A` is not positive definite.
pub fn cholesky_in_place<T: Scalar>(a: &mut [T], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d.val() > 0.0) || !d.val().is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    true
}

/// Solve `L Lᵀ x = b` in place, with `L` from [`cholesky_in_place`].
pub fn cholesky_solve<T: Scalar>(l: &[T], n: usize, b: &mut [T]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solve a general square system `A x = b` in place by Gaussian elimination with
/// partial pivoting (on the real part). `a` is destroyed. Returns false if singular
/// to within `tol` relative to the largest pivot.
pub fn lu_solve<T: Scalar>(a: &mut [T], n: usize, b: &mut [T], tol: f64) -> bool {
    let scale = a
        .iter()
        .map(|x| x.val().abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    for k in 0..n {
        let (mut p, mut best) = (k, a[k * n + k].val().abs());
        for i in k + 1..n {
            let v = a[i * n + k].val().abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > tol * scale) {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        let piv = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / piv;
            if f.val() == 0.0 {
                continue;
            }
            for j in k..n {
                let t = a[k * n + j];
                a[i * n + j] -= f * t;
            }
            let t = b[k];
            b[i] -= f * t;
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
    true
}
