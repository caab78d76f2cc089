//! The sensitivity LQ problem: its Riccati factorisation on the free controls,
//! shared by every parameter, and its solution for one linear term.

use super::Regularised;
use super::second_order::KnotSecond;
use crate::dynamics::linalg::{cholesky_in_place, cholesky_solve};

/// The Riccati factorisation of the sensitivity LQ problem, per knot: the
/// feedback on the free controls and what the linear recursion needs.
pub(crate) struct Factor {
    free: Vec<usize>,
    /// Cholesky factor of `Q_uu` on the free set (`m × m`).
    chol: Vec<f64>,
    /// `K` (`nu × nx`), zero on held rows.
    pub gain: Vec<f64>,
}

/// `Q` blocks at knot `k` from the next value Hessian `P`:
/// `(Q_xx, Q_uu, Q_ux)` with `Q = H_k + [A B]ᵀ P [A B]`.
fn q_blocks(d: &KnotSecond, pm: &[f64], nx: usize, nu: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nz = nx + nu;
    // AB = [A B] (nx × nz), P AB (nx × nz)
    let ab = |i: usize, c: usize| {
        if c < nx {
            d.fx[i * nx + c]
        } else {
            d.fu[i * nu + c - nx]
        }
    };
    let mut pab = vec![0.0; nx * nz];
    for i in 0..nx {
        for c in 0..nz {
            pab[i * nz + c] = (0..nx).map(|m| pm[i * nx + m] * ab(m, c)).sum();
        }
    }
    let mut q = d.hess.clone();
    for a in 0..nz {
        for b in 0..nz {
            q[a * nz + b] += (0..nx).map(|m| ab(m, a) * pab[m * nz + b]).sum::<f64>();
        }
    }
    let mut qxx = vec![0.0; nx * nx];
    let mut quu = vec![0.0; nu * nu];
    let mut qux = vec![0.0; nu * nx];
    for i in 0..nx {
        for j in 0..nx {
            qxx[i * nx + j] = q[i * nz + j];
        }
    }
    for a in 0..nu {
        for b in 0..nu {
            quu[a * nu + b] = q[(nx + a) * nz + nx + b];
        }
        for j in 0..nx {
            qux[a * nx + j] = q[(nx + a) * nz + j];
        }
    }
    (qxx, quu, qux)
}

/// The Riccati factorisation, terminal knot down, controls at a bound held.
pub(super) fn factorise(
    data: &[KnotSecond],
    held: &[bool],
    nx: usize,
    nu: usize,
) -> Result<(Vec<Factor>, Regularised), String> {
    factorise_shifted(data, held, nx, nu, 0.0)
}

/// [`factorise`] with `shift` added to every `Q_uu`'s diagonal first (a
/// Levenberg-Marquardt step); the knots listed as regularised needed more.
pub(crate) fn factorise_shifted(
    data: &[KnotSecond],
    held: &[bool],
    nx: usize,
    nu: usize,
    shift: f64,
) -> Result<(Vec<Factor>, Regularised), String> {
    let n = data.len() - 1;
    let mut reg = (vec![], 0.0f64);
    let mut pm = data[n].hess.clone();
    let mut out: Vec<Factor> = Vec::with_capacity(n);
    for k in (0..n).rev() {
        let (qxx, quu, qux) = q_blocks(&data[k], &pm, nx, nu);
        let free: Vec<usize> = (0..nu).filter(|a| !held[k * nu + a]).collect();
        let m = free.len();
        let fill = |rho: f64| {
            let mut c = vec![0.0; m * m];
            for (i, &a) in free.iter().enumerate() {
                for (j, &b) in free.iter().enumerate() {
                    c[i * m + j] = quu[a * nu + b];
                }
                c[i * m + i] += rho;
            }
            c
        };
        let mut chol = fill(shift);
        if !cholesky_in_place(&mut chol, m) {
            // not a strict local minimum in the exact Hessian here (a kink of the
            // seat contact or a hinge, or a saddle of the true Lagrangian that
            // Gauss-Newton cannot see): regularise as Levenberg-Marquardt does,
            // from a millionth of the diagonal up, and count the knot
            let scale = (0..m)
                .map(|i| chol_diag(&quu, nu, &free, i))
                .fold(0.0, f64::max);
            let mut rho = 1e-6 * scale.max(1e-12);
            loop {
                chol = fill(shift + rho);
                if cholesky_in_place(&mut chol, m) {
                    break;
                }
                rho *= 10.0;
                if !(rho < 1e6 * scale.max(1.0)) {
                    return Err(format!(
                        "the reduced Hessian Q_uu at knot {k} is not positive definite \
                         even regularised by {rho:.1e}"
                    ));
                }
            }
            reg.0.push(k);
            reg.1 = reg.1.max(rho);
        }
        let mut gain = vec![0.0; nu * nx];
        let mut col = vec![0.0; m];
        for j in 0..nx {
            for (i, &a) in free.iter().enumerate() {
                col[i] = -qux[a * nx + j];
            }
            cholesky_solve(&chol, m, &mut col);
            for (i, &a) in free.iter().enumerate() {
                gain[a * nx + j] = col[i];
            }
        }
        // P = Q_xx + Q_uxᵀ K (K optimal on the free set: Kᵀ Q_uu K + Kᵀ Q_ux = 0)
        for i in 0..nx {
            for j in 0..nx {
                pm[i * nx + j] = qxx[i * nx + j]
                    + (0..nu)
                        .map(|a| qux[a * nx + i] * gain[a * nx + j])
                        .sum::<f64>();
            }
        }
        // symmetrise against rounding
        for i in 0..nx {
            for j in 0..i {
                let v = 0.5 * (pm[i * nx + j] + pm[j * nx + i]);
                pm[i * nx + j] = v;
                pm[j * nx + i] = v;
            }
        }
        out.push(Factor { free, chol, gain });
    }
    out.reverse();
    reg.0.reverse();
    Ok((out, reg))
}

/// `|Q_uu|` on the diagonal of free control `i`.
fn chol_diag(quu: &[f64], nu: usize, free: &[usize], i: usize) -> f64 {
    quu[free[i] * nu + free[i]].abs()
}

/// The LQ problem's solution for one linear term (terminal `g_N`, running
/// `g_k(k)`): the linear backward recursion on the shared factorisation, then
/// the forward rollout from `δx_0 = 0`.
pub(crate) fn lq_solve(
    data: &[KnotSecond],
    factors: &[Factor],
    terminal: Vec<f64>,
    running: &dyn Fn(usize) -> Vec<f64>,
    nx: usize,
    nu: usize,
) -> (Vec<f64>, Vec<f64>) {
    let n = data.len() - 1;
    let nz = nx + nu;
    let mut pv = terminal;
    let mut kff = vec![0.0; n * nu];
    for k in (0..n).rev() {
        let d = &data[k];
        // q = g + [A B]ᵀ p
        let mut q = running(k);
        for c in 0..nz {
            for i in 0..nx {
                let ab = if c < nx {
                    d.fx[i * nx + c]
                } else {
                    d.fu[i * nu + c - nx]
                };
                q[c] += ab * pv[i];
            }
        }
        let f = &factors[k];
        let m = f.free.len();
        let mut col: Vec<f64> = f.free.iter().map(|&a| -q[nx + a]).collect();
        cholesky_solve(&f.chol, m, &mut col[..m]);
        for (i, &a) in f.free.iter().enumerate() {
            kff[k * nu + a] = col[i];
        }
        // p = q_x + Kᵀ q_u (the terms in k cancel with K optimal)
        for i in 0..nx {
            pv[i] = q[i] + (0..nu).map(|a| f.gain[a * nx + i] * q[nx + a]).sum::<f64>();
        }
    }
    let mut dx = vec![0.0; (n + 1) * nx];
    let mut du = vec![0.0; n * nu];
    for k in 0..n {
        let f = &factors[k];
        for a in 0..nu {
            let mut v = kff[k * nu + a];
            for j in 0..nx {
                v += f.gain[a * nx + j] * dx[k * nx + j];
            }
            du[k * nu + a] = v;
        }
        let d = &data[k];
        for i in 0..nx {
            let mut v = 0.0;
            for j in 0..nx {
                v += d.fx[i * nx + j] * dx[k * nx + j];
            }
            for a in 0..nu {
                v += d.fu[i * nu + a] * du[k * nu + a];
            }
            dx[(k + 1) * nx + i] = v;
        }
    }
    (dx, du)
}
