//! Forward-mode automatic differentiation with vector dual numbers, shared by the
//! DDP and SQP solvers.
//!
//! A problem function is written once, generic over [`crate::scalar::Scalar`]; here
//! it runs on `DualSVec64<W>`, each input carrying a unit derivative in one of `W`
//! directions, so that one evaluation gives `W` columns of the Jacobian exactly
//! (no truncation error, unlike finite differences). An `n`-input function takes
//! `⌈n / W⌉` evaluations. `W = 8` trades the cost of one dual operation (it grows
//! with `W`) against the number of passes; it suits the 8 to 30 inputs of a knot.

use num_dual::DualSVec64;

/// Directions per dual pass.
pub const W: usize = 8;
/// The dual number of a pass: a value and `W` directional derivatives.
pub type D = DualSVec64<W>;

/// `v` as a dual number, with a unit derivative in direction `dir` (none: a constant).
#[inline]
pub fn seeded(v: f64, dir: Option<usize>) -> D {
    match dir {
        Some(d) => D::from_re(v).derivative(d),
        None => D::from_re(v),
    }
}

/// The derivative of `v` in direction `d`.
#[inline]
pub fn eps(v: &D, d: usize) -> f64 {
    v.eps.unwrap_generic(nalgebra::Const::<W>, nalgebra::U1)[d]
}

/// Values and Jacobian of `out = f(z)` at `z`, `W` seeded directions per evaluation.
///
/// `zd` (`n` = `z.len()`) and `out` (`m`) are the caller's dual scratch; `f` writes
/// every entry of `out`. On return `val` holds the `m` values and `jac` the `m × n`
/// row-major Jacobian. `f` runs at least once, also when `n = 0`, so that `val` is
/// always set. Allocation-free: the solvers call it once per knot and iteration.
pub fn jacobian<F>(
    z: &[f64],
    zd: &mut [D],
    out: &mut [D],
    val: &mut [f64],
    jac: &mut [f64],
    mut f: F,
) where
    F: FnMut(&[D], &mut [D]),
{
    let (n, m) = (z.len(), out.len());
    debug_assert!(zd.len() == n && val.len() == m && jac.len() == m * n);
    let mut c0 = 0;
    while c0 < n.max(1) {
        for i in 0..n {
            let d = (i >= c0 && i < c0 + W).then(|| i - c0);
            zd[i] = seeded(z[i], d);
        }
        let width = W.min(n.saturating_sub(c0));
        f(zd, out);
        for i in 0..m {
            val[i] = out[i].re;
            // the derivative part once per output (it is an optional vector:
            // unwrapping it per direction rebuilt it W times)
            let e = out[i]
                .eps
                .unwrap_generic(nalgebra::Const::<W>, nalgebra::U1);
            jac[i * n + c0..i * n + c0 + width].copy_from_slice(&e.as_slice()[..width]);
        }
        c0 += W;
    }
}
