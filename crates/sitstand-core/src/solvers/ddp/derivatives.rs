//! The knot expansions: dynamics Jacobians and the Gauss-Newton cost gradient and
//! Hessian, by the problem's own derivatives or by dual numbers.

use super::autodiff::{self, D};
use super::{Ddp, Lagrangian, OptimalControlProblem};
use rayon::prelude::*;

/// The expansion of one knot: dynamics Jacobians and the Gauss-Newton cost
/// gradient and Hessian (row-major).
#[derive(Clone, Debug)]
pub struct KnotDerivs {
    /// ∂f/∂x, `nx × nx`.
    pub fx: Vec<f64>,
    /// ∂f/∂u, `nx × nu`.
    pub fu: Vec<f64>,
    /// ∂ℓ/∂x, `nx`: the Gauss-Newton gradient `2 J_xᵀ W r` (with the augmented-Lagrangian rows).
    pub lx: Vec<f64>,
    /// ∂ℓ/∂u, `nu` (zero at the terminal knot).
    pub lu: Vec<f64>,
    /// ∂²ℓ/∂x², `nx × nx`: `2 J_xᵀ W J_x`.
    pub lxx: Vec<f64>,
    /// ∂²ℓ/∂u², `nu × nu`: `2 J_uᵀ W J_u`.
    pub luu: Vec<f64>,
    /// ∂²ℓ/∂u∂x, `nu × nx`.
    pub lux: Vec<f64>,
}

impl KnotDerivs {
    pub(super) fn new(nx: usize, nu: usize) -> Self {
        KnotDerivs {
            fx: vec![0.0; nx * nx],
            fu: vec![0.0; nx * nu],
            lx: vec![0.0; nx],
            lu: vec![0.0; nu],
            lxx: vec![0.0; nx * nx],
            luu: vec![0.0; nu * nu],
            lux: vec![0.0; nu * nx],
        }
    }
}

/// Per-thread scratch of the derivative pass.
struct DerivScratch<P: OptimalControlProblem> {
    s: P::Scratch<D>,
    /// The knot's inputs `z = [x, u]`, as values and as seeded duals.
    z: Vec<f64>,
    zd: Vec<D>,
    /// Outputs `[x_{k+1}, r, g]` as duals, their values and their Jacobian (rows of `nz`).
    out: Vec<D>,
    val: Vec<f64>,
    jac: Vec<f64>,
    w: Vec<f64>,
}

impl<P: OptimalControlProblem> Ddp<'_, P> {
    fn new_deriv_scratch(&self) -> DerivScratch<P> {
        let nz = self.nx + self.nu;
        let rows = self.nx + self.nr.max(self.nt) + self.ng;
        DerivScratch {
            s: self.problem.scratch::<D>(),
            z: vec![0.0; nz],
            zd: vec![D::from_re(0.0); nz],
            out: vec![D::from_re(0.0); rows],
            val: vec![0.0; rows],
            jac: vec![0.0; rows * nz],
            w: vec![0.0; rows],
        }
    }

    /// The shape of knot `k`'s expansion (`k = N`: terminal).
    #[inline]
    fn knot_shape(&self, k: usize) -> KnotShape {
        let terminal = k == self.n;
        let nuk = if terminal { 0 } else { self.nu };
        KnotShape {
            terminal,
            nuk,
            nz: self.nx + nuk,
            nres: if terminal { self.nt } else { self.nr },
            nc: if k > 0 { self.ng } else { 0 },
            // outputs: the next state (none at the terminal knot), residuals, constraints
            nd: if terminal { 0 } else { self.nx },
        }
    }

    /// Dynamics Jacobians and the Gauss-Newton cost expansion at knot `k`
    /// (`k = N`: terminal, `u` empty).
    fn differentiate(
        &self,
        ds: &mut DerivScratch<P>,
        k: usize,
        x: &[f64],
        u: &[f64],
        al: &Lagrangian,
        out: &mut KnotDerivs,
    ) {
        let (nx, nu) = (self.nx, self.nu);
        let sh = self.knot_shape(k);
        let m = sh.outputs();
        self.knot_values_and_jacobian(ds, k, &sh, x, u);
        let (val, jac) = (&mut ds.val[..m], &mut ds.jac[..m * sh.nz]);
        dynamics_jacobians(nx, nu, &sh, jac, out);
        self.augmented_rows(k, &sh, al, val, jac);
        self.residual_weights(k, &sh, al, &mut ds.w);
        gauss_newton(nx, nu, &sh, val, jac, &ds.w, out);
    }

    /// The values of the knot's outputs `[x_{k+1}, r, g]` at `z = [x, u]` into
    /// `ds.val` and their Jacobian into `ds.jac`: the problem's own derivatives
    /// where it has them, else dual numbers.
    #[inline]
    fn knot_values_and_jacobian(
        &self,
        ds: &mut DerivScratch<P>,
        k: usize,
        sh: &KnotShape,
        x: &[f64],
        u: &[f64],
    ) {
        let (nx, p) = (self.nx, self.problem);
        let KnotShape {
            terminal,
            nuk,
            nz,
            nres,
            nc,
            nd,
        } = *sh;
        let m = sh.outputs();
        let DerivScratch {
            s,
            z,
            zd,
            out: od,
            val,
            jac,
            ..
        } = ds;
        z[..nx].copy_from_slice(x);
        z[nx..nz].copy_from_slice(&u[..nuk]);
        let (val, jac) = (&mut val[..m], &mut jac[..m * nz]);
        // the problem's own derivatives where it has them, else dual numbers
        let by_problem = !terminal && p.knot_derivatives(s, k, &z[..nz], val, jac);
        if !by_problem {
            autodiff::jacobian(&z[..nz], &mut zd[..nz], &mut od[..m], val, jac, |zd, o| {
                let (xd, ud) = zd.split_at(nx);
                let (next, rest) = o.split_at_mut(nd);
                let (r, g) = rest.split_at_mut(nres);
                if terminal {
                    p.terminal(s, xd, r);
                } else {
                    p.dynamics_and_running(s, k, xd, ud, next, r);
                }
                if nc > 0 {
                    p.constraints(s, k, xd, g);
                }
            });
        }
    }

    /// The constraint rows as augmented-Lagrangian residuals `max(0, g + λ/μ)`:
    /// the state enters only while a row is active, the control never.
    #[inline]
    fn augmented_rows(
        &self,
        k: usize,
        sh: &KnotShape,
        al: &Lagrangian,
        val: &mut [f64],
        jac: &mut [f64],
    ) {
        let (nx, nz) = (self.nx, sh.nz);
        for i in 0..sh.nc {
            // AL residual max(0, g + λ/μ), weight μ/2; the state enters only while active
            let lam = al.lambda[k * self.ng + i];
            let row = sh.nd + sh.nres + i;
            let a = val[row] + lam / al.mu;
            val[row] = a.max(0.0);
            for z in 0..nz {
                if !(a > 0.0 && z < nx) {
                    jac[row * nz + z] = 0.0;
                }
            }
        }
    }

    /// The weights of the knot's cost rows into `w`: the problem's residual
    /// weights, then `μ/2` for every augmented-Lagrangian row.
    #[inline]
    fn residual_weights(&self, k: usize, sh: &KnotShape, al: &Lagrangian, w: &mut [f64]) {
        let (p, nres) = (self.problem, sh.nres);
        if sh.terminal {
            p.terminal_weights(&mut w[..nres]);
        } else {
            p.running_weights(k, &mut w[..nres]);
        }
        for i in 0..sh.nc {
            w[nres + i] = 0.5 * al.mu;
        }
    }

    pub(super) fn differentiate_all(
        &self,
        x: &[f64],
        u: &[f64],
        al: &Lagrangian,
        d: &mut [KnotDerivs],
    ) {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        let work = |ds: &mut DerivScratch<P>, (k, out): (usize, &mut KnotDerivs)| {
            let uk = if k < n {
                &u[k * nu..(k + 1) * nu]
            } else {
                &u[..0]
            };
            self.differentiate(ds, k, &x[k * nx..(k + 1) * nx], uk, al, out);
        };
        if self.settings.parallel {
            d.par_iter_mut()
                .enumerate()
                .for_each_init(|| self.new_deriv_scratch(), work);
        } else {
            let mut ds = self.new_deriv_scratch();
            d.iter_mut()
                .enumerate()
                .for_each(|item| work(&mut ds, item));
        }
    }

    /// The expansion at knot `k` (`k = N`: terminal): what the backward pass sees,
    /// with the constraint terms at multipliers 0 and penalty 1.
    pub fn expansion(&self, k: usize, x: &[f64], u: &[f64]) -> KnotDerivs {
        let mut ds = self.new_deriv_scratch();
        let al = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let mut out = KnotDerivs::new(self.nx, self.nu);
        self.differentiate(&mut ds, k, x, u, &al, &mut out);
        out
    }
}

/// The sizes of one knot's expansion: its inputs `z = [x, u]` and its output
/// rows `[x_{k+1}, r, g]`.
#[derive(Clone, Copy)]
struct KnotShape {
    /// The terminal knot `k = N`: no control, no dynamics.
    terminal: bool,
    /// Controls at the knot (0 at the terminal one) and `nz = nx + nuk`.
    nuk: usize,
    nz: usize,
    /// Residual rows (running or terminal) and constraint rows (none at `k = 0`,
    /// where `x_0` is given).
    nres: usize,
    nc: usize,
    /// Next-state rows: `nx`, none at the terminal knot.
    nd: usize,
}

impl KnotShape {
    /// All output rows: next state, residuals, constraints.
    #[inline]
    fn outputs(&self) -> usize {
        self.nd + self.nres + self.nc
    }
}

/// The dynamics Jacobians `∂f/∂x`, `∂f/∂u` from the first `nd` rows of `jac`.
#[inline]
fn dynamics_jacobians(nx: usize, nu: usize, sh: &KnotShape, jac: &[f64], out: &mut KnotDerivs) {
    let nz = sh.nz;
    for i in 0..sh.nd {
        out.fx[i * nx..(i + 1) * nx].copy_from_slice(&jac[i * nz..i * nz + nx]);
        out.fu[i * nu..(i + 1) * nu].copy_from_slice(&jac[i * nz + nx..(i + 1) * nz]);
    }
}

/// The Gauss-Newton cost expansion of the weighted rows (residuals and
/// augmented-Lagrangian rows, after the `nd` dynamics rows):
/// `ℓ_z = 2 Jᵀ W r`, `ℓ_zz = 2 Jᵀ W J`, split into the `x` and `u` blocks.
#[inline]
fn gauss_newton(
    nx: usize,
    nu: usize,
    sh: &KnotShape,
    val: &[f64],
    jac: &[f64],
    w: &[f64],
    out: &mut KnotDerivs,
) {
    let (nz, nd, nuk) = (sh.nz, sh.nd, sh.nuk);
    let rows = sh.nres + sh.nc;
    // Gauss-Newton: ℓ_z = 2 Jᵀ W r, ℓ_zz = 2 Jᵀ W J
    out.lx.iter_mut().for_each(|v| *v = 0.0);
    out.lu.iter_mut().for_each(|v| *v = 0.0);
    out.lxx.iter_mut().for_each(|v| *v = 0.0);
    out.luu.iter_mut().for_each(|v| *v = 0.0);
    out.lux.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..rows {
        let wr = 2.0 * w[i];
        if wr == 0.0 {
            continue;
        }
        let row = &jac[(nd + i) * nz..(nd + i + 1) * nz];
        let r = val[nd + i];
        for a in 0..nz {
            let ja = row[a];
            if ja == 0.0 {
                continue;
            }
            let wja = wr * ja;
            if a < nx {
                out.lx[a] += wja * r;
                for b in 0..nx {
                    out.lxx[a * nx + b] += wja * row[b];
                }
            } else {
                let au = a - nx;
                out.lu[au] += wja * r;
                for b in 0..nuk {
                    out.luu[au * nu + b] += wja * row[nx + b];
                }
                for b in 0..nx {
                    out.lux[au * nx + b] += wja * row[b];
                }
            }
        }
    }
}
