//! The exact first- and second-order data of every knot at a solution: dynamics
//! Jacobians, cost gradients, the Hessians of `ℓ_k + λ_{k+1}ᵀ f_k` by hyper-dual
//! numbers, the costates of the adjoint recursion, and the mixed derivatives in
//! the weights.

use super::At;
use crate::solvers::autodiff;
use crate::solvers::ddp::OptimalControlProblem;
use num_dual::HyperDualVec;
use rayon::prelude::*;

/// Width of a hyper-dual block: one pass gives a `B × B` block of a Hessian.
const B: usize = 6;
type H = HyperDualVec<f64, nalgebra::Const<B>, nalgebra::Const<B>>;

/// The exact second-order data at one knot.
pub(crate) struct KnotSecond {
    /// `∂f/∂x` (`nx × nx`) and `∂f/∂u` (`nx × nu`), row-major.
    pub fx: Vec<f64>,
    pub fu: Vec<f64>,
    /// `∇_z ℓ` (`nz`), `z = [x, u]`.
    pub grad: Vec<f64>,
    /// `∇²_z (ℓ + λᵀ f)` (`nz × nz`).
    pub hess: Vec<f64>,
    /// Residual values and Jacobian (`nres × nz`), for the mixed derivatives.
    r: Vec<f64>,
    jr: Vec<f64>,
}

/// The knot, the costate `λ_{k+1}` that multiplies its dynamics (empty at the
/// terminal knot) and its residual weights.
#[derive(Clone, Copy)]
struct Local<'a> {
    k: usize,
    costate: &'a [f64],
    w: &'a [f64],
}

/// `max(0, a)`, on any scalar.
fn pos<T: crate::scalar::Scalar>(a: T) -> T {
    if a.val() > 0.0 { a } else { T::c(0.0) }
}

/// The scalar `ℓ_k(z) + costᵀ f_k(z)` (with the knot's augmented-Lagrangian
/// terms) on hyper-dual numbers.
fn knot_scalar<P: OptimalControlProblem>(
    p: &P,
    s: &mut P::Scratch<H>,
    z: &[H],
    local: &Local<'_>,
    at: &At<'_>,
    buf: &mut [H],
) -> H {
    let Local { k, costate, w } = *local;
    let (nx, n, ng) = (p.state_dim(), p.knots(), p.constraint_dim());
    let terminal = k == n;
    let (xd, ud) = z.split_at(nx);
    let nres = if terminal {
        p.terminal_dim()
    } else {
        p.running_dim()
    };
    let (next, rest) = buf.split_at_mut(if terminal { 0 } else { nx });
    let (r, g) = rest.split_at_mut(nres);
    if terminal {
        p.terminal(s, xd, r);
    } else {
        p.dynamics_and_running(s, k, xd, ud, next, r);
    }
    let mut phi = H::from_re(0.0);
    for i in 0..nres {
        if w[i] != 0.0 {
            phi += r[i] * r[i] * w[i];
        }
    }
    for j in 0..next.len() {
        phi += next[j] * costate[j];
    }
    if k > 0 && ng > 0 {
        p.constraints(s, k, xd, &mut g[..ng]);
        for i in 0..ng {
            let a = pos(g[i] + at.lambda[k * ng + i] / at.mu);
            phi += a * a * (0.5 * at.mu);
        }
    }
    phi
}

/// The exact Hessian of [`knot_scalar`] in `z`, one `B × B` block per pass.
fn knot_hessian<P: OptimalControlProblem>(
    p: &P,
    z: &[f64],
    local: &Local<'_>,
    at: &At<'_>,
    hess: &mut [f64],
) {
    let nz = z.len();
    let nx = p.state_dim();
    let rows = nx + p.running_dim().max(p.terminal_dim()) + p.constraint_dim();
    let mut s = p.scratch::<H>();
    let mut zd = vec![H::from_re(0.0); nz];
    let mut buf = vec![H::from_re(0.0); rows];
    let blocks = nz.div_ceil(B);
    for bi in 0..blocks {
        for bj in bi..blocks {
            for i in 0..nz {
                let mut v = H::from_re(z[i]);
                if i / B == bi {
                    v = v.derivative1(i % B);
                }
                if i / B == bj {
                    v = v.derivative2(i % B);
                }
                zd[i] = v;
            }
            let phi = knot_scalar(p, &mut s, &zd, local, at, &mut buf);
            let m = phi
                .eps1eps2
                .unwrap_generic(nalgebra::Const::<B>, nalgebra::Const::<B>);
            for a in 0..B.min(nz - bi * B) {
                for b in 0..B.min(nz - bj * B) {
                    let (i, j) = (bi * B + a, bj * B + b);
                    hess[i * nz + j] = m[(a, b)];
                    hess[j * nz + i] = m[(a, b)];
                }
            }
        }
    }
}

/// First-order data at knot `k`: dynamics Jacobians, residuals and their
/// Jacobian, and `∇_z ℓ` (with the augmented-Lagrangian terms).
fn knot_first<P: OptimalControlProblem>(
    p: &P,
    k: usize,
    z: &[f64],
    at: &At<'_>,
    w: &[f64],
    out: &mut KnotSecond,
) {
    let (nx, n, ng) = (p.state_dim(), p.knots(), p.constraint_dim());
    let terminal = k == n;
    let nz = z.len();
    let nd = if terminal { 0 } else { nx };
    let nres = if terminal {
        p.terminal_dim()
    } else {
        p.running_dim()
    };
    let nc = if k > 0 { ng } else { 0 };
    let m = nd + nres + nc;
    let mut s = p.scratch::<autodiff::D>();
    let mut zd = vec![autodiff::D::from_re(0.0); nz];
    let mut od = vec![autodiff::D::from_re(0.0); m];
    let mut val = vec![0.0; m];
    let mut jac = vec![0.0; m * nz];
    autodiff::jacobian(z, &mut zd, &mut od, &mut val, &mut jac, |zd, o| {
        let (xd, ud) = zd.split_at(nx);
        let (next, rest) = o.split_at_mut(nd);
        let (r, g) = rest.split_at_mut(nres);
        if terminal {
            p.terminal(&mut s, xd, r);
        } else {
            p.dynamics_and_running(&mut s, k, xd, ud, next, r);
        }
        if nc > 0 {
            p.constraints(&mut s, k, xd, g);
        }
    });
    let nu = nz - nx;
    for i in 0..nd {
        out.fx[i * nx..(i + 1) * nx].copy_from_slice(&jac[i * nz..i * nz + nx]);
        out.fu[i * nu..(i + 1) * nu].copy_from_slice(&jac[i * nz + nx..(i + 1) * nz]);
    }
    out.r = val[nd..nd + nres].to_vec();
    out.jr = jac[nd * nz..(nd + nres) * nz].to_vec();
    out.grad.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..nres {
        let c = 2.0 * w[i] * val[nd + i];
        for a in 0..nz {
            out.grad[a] += c * jac[(nd + i) * nz + a];
        }
    }
    for i in 0..nc {
        let a = val[nd + nres + i] + at.lambda[k * ng + i] / at.mu;
        if a > 0.0 {
            for b in 0..nx {
                out.grad[b] += at.mu * a * jac[(nd + nres + i) * nz + b];
            }
        }
    }
}

/// The exact Hessians `∇²_z (ℓ_k + λ_{k+1}ᵀ f_k)` of every knot into `data`, in
/// parallel: the knots are independent given the costates.
pub(super) fn exact_hessians<P: OptimalControlProblem>(
    p: &P,
    at: &At<'_>,
    costates: &[f64],
    data: &mut [KnotSecond],
) {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt) = (p.running_dim(), p.terminal_dim());
    data.par_iter_mut().enumerate().for_each(|(k, d)| {
        let nuk = if k == n { 0 } else { nu };
        let mut z = at.x[k * nx..(k + 1) * nx].to_vec();
        z.extend_from_slice(&at.u[k * nu..k * nu + nuk]);
        let mut w = vec![0.0; nr.max(nt)];
        weights_at(p, k, &mut w);
        let lam: &[f64] = if k < n {
            &costates[(k + 1) * nx..(k + 2) * nx]
        } else {
            &[]
        };
        let local = Local {
            k,
            costate: lam,
            w: &w,
        };
        knot_hessian(p, &z, &local, at, &mut d.hess);
    });
}

fn weights_at<P: OptimalControlProblem>(p: &P, k: usize, w: &mut [f64]) {
    if k == p.knots() {
        p.terminal_weights(&mut w[..p.terminal_dim()]);
    } else {
        p.running_weights(k, &mut w[..p.running_dim()]);
    }
}

/// First-order data of every knot, then the costates by the adjoint recursion.
pub(super) fn first_and_costates<P: OptimalControlProblem>(
    p: &P,
    at: &At<'_>,
) -> Result<(Vec<KnotSecond>, Vec<f64>), String> {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let (nr, nt) = (p.running_dim(), p.terminal_dim());
    let mut data: Vec<KnotSecond> = (0..=n)
        .map(|k| {
            let nz = nx + if k == n { 0 } else { nu };
            KnotSecond {
                fx: vec![0.0; nx * nx],
                fu: vec![0.0; nx * nu],
                grad: vec![0.0; nz],
                hess: vec![0.0; nz * nz],
                r: vec![],
                jr: vec![],
            }
        })
        .collect();
    data.par_iter_mut().enumerate().for_each(|(k, d)| {
        let nuk = if k == n { 0 } else { nu };
        let mut z = at.x[k * nx..(k + 1) * nx].to_vec();
        z.extend_from_slice(&at.u[k * nu..k * nu + nuk]);
        let mut w = vec![0.0; nr.max(nt)];
        weights_at(p, k, &mut w);
        knot_first(p, k, &z, at, &w, d);
    });
    if data.iter().any(|d| {
        d.grad
            .iter()
            .chain(&d.fx)
            .chain(&d.fu)
            .any(|v| !v.is_finite())
    }) {
        return Err("non-finite derivatives at the solution".into());
    }
    let mut lam = vec![0.0; (n + 1) * nx];
    lam[n * nx..].copy_from_slice(&data[n].grad[..nx]);
    for k in (1..n).rev() {
        for i in 0..nx {
            let mut s = data[k].grad[i];
            for j in 0..nx {
                s += data[k].fx[j * nx + i] * lam[(k + 1) * nx + j];
            }
            lam[k * nx + i] = s;
        }
    }
    Ok((data, lam))
}

/// `dJ/du` of control `i` (knot-major): `∇_u ℓ_k + f_uᵀ λ_{k+1}`.
pub(crate) fn control_gradient(
    data: &[KnotSecond],
    lam: &[f64],
    i: usize,
    nx: usize,
    nu: usize,
) -> f64 {
    let (k, a) = (i / nu, i % nu);
    let mut s = data[k].grad[nx + a];
    for j in 0..nx {
        s += data[k].fu[j * nu + a] * lam[(k + 1) * nx + j];
    }
    s
}

/// Largest `|∇_u ℓ_k + f_uᵀ λ_{k+1}|` over the free controls, and its knot.
pub(super) fn stationarity(
    data: &[KnotSecond],
    lam: &[f64],
    held: &[bool],
    nx: usize,
    nu: usize,
) -> (f64, usize) {
    let n = data.len() - 1;
    let mut worst = (0.0f64, 0);
    for k in 0..n {
        for a in 0..nu {
            if held[k * nu + a] {
                continue;
            }
            let mut s = data[k].grad[nx + a];
            for j in 0..nx {
                s += data[k].fu[j * nu + a] * lam[(k + 1) * nx + j];
            }
            if s.abs() > worst.0 {
                worst = (s.abs(), k);
            }
        }
    }
    worst
}

/// `2 Jᵀ diag(dw) r` at a knot: the mixed derivative `∂∇_z ℓ/∂θ`.
pub(super) fn mixed(d: &KnotSecond, dw: &[f64], nz: usize) -> Vec<f64> {
    let mut g = vec![0.0; nz];
    for i in 0..d.r.len() {
        let c = 2.0 * dw[i] * d.r[i];
        if c != 0.0 {
            for a in 0..nz {
                g[a] += c * d.jr[i * nz + a];
            }
        }
    }
    g
}
