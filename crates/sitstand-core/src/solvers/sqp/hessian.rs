//! The Hessian model of the Lagrangian: Gauss-Newton for least squares, damped
//! BFGS, and the structured secant term.

use super::Point;

/// The Gauss-Newton Hessian `2 JᵀJ` of a least-squares objective into `b`, lightly
/// damped (1e-9 of its largest diagonal) so that the QP stays strictly convex.
pub(super) fn gauss_newton_hessian(pt: &Point, nr: usize, n: usize, b: &mut [f64]) {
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
pub(super) fn reset_hessian(b: &mut [f64], n: usize) {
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
pub(super) fn bfgs_update(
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
pub(super) fn structured_update(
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
pub(super) fn lagrangian_gradient(q: &Point, lam_e: &[f64], lam_i: &[f64]) -> Vec<f64> {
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
