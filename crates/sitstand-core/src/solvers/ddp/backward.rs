//! The backward pass: the `Q` expansion of every knot, its box-QP policy and the
//! value function carried from knot to knot (Tassa et al. 2014), with the gap
//! terms of multiple shooting (Mastalli et al. 2020).

use super::box_qp::BoxQp;
use super::{Ddp, KnotDerivs, OptimalControlProblem, SolveState};

/// The nominal controls `ū` and their box bounds, over the horizon or at one
/// knot: what the backward pass clamps the feedforward step against.
struct ControlBox<'a> {
    u: &'a [f64],
    lo: &'a [f64],
    hi: &'a [f64],
}

/// The policy the backward pass writes, over the horizon or at one knot: the
/// feedforward steps `k` (`nu` per knot) and the feedback gains `K` (`nu × nx`
/// per knot, row-major).
struct Policy<'a> {
    kff: &'a mut [f64],
    gains: &'a mut [f64],
}

/// Multiple shooting's share of a backward pass: the gaps it shifts the value
/// function by, where it keeps every `V_xx`, and the gap terms of the expected
/// improvement it sums.
struct GapPass<'a> {
    f: &'a [f64],
    vxx: &'a mut [f64],
    terms: &'a mut [f64; 2],
}

/// Working memory of the backward pass, allocated once per solve: the value
/// function `V_x`, `V_xx` carried from knot to knot, the `Q` expansion of the
/// current knot (Tassa et al. 2014, eq. 5) and the box-QP workspace.
pub(super) struct BackwardScratch {
    vx: Vec<f64>,
    vxx: Vec<f64>,
    qx: Vec<f64>,
    qu: Vec<f64>,
    qxx: Vec<f64>,
    quu: Vec<f64>,
    quu_reg: Vec<f64>,
    qux: Vec<f64>,
    /// `V_xx f_x` and `V_xx f_u`.
    vfx: Vec<f64>,
    vfu: Vec<f64>,
    du: Vec<f64>,
    /// `Q_uu k`.
    quu_k: Vec<f64>,
    /// `V_xx f` of a gap.
    vf: Vec<f64>,
    /// Bounds of the feedforward step, `lower − ū` and `upper − ū`.
    lo_k: Vec<f64>,
    hi_k: Vec<f64>,
    qp: BoxQp,
}

impl BackwardScratch {
    pub(super) fn new(nx: usize, nu: usize) -> Self {
        BackwardScratch {
            vx: vec![0.0; nx],
            vxx: vec![0.0; nx * nx],
            qx: vec![0.0; nx],
            qu: vec![0.0; nu],
            qxx: vec![0.0; nx * nx],
            quu: vec![0.0; nu * nu],
            quu_reg: vec![0.0; nu * nu],
            qux: vec![0.0; nu * nx],
            vfx: vec![0.0; nx * nx],
            vfu: vec![0.0; nx * nu],
            du: vec![0.0; nu],
            quu_k: vec![0.0; nu],
            vf: vec![0.0; nx],
            lo_k: vec![0.0; nu],
            hi_k: vec![0.0; nu],
            qp: BoxQp::new(nu),
        }
    }
}

impl<P: OptimalControlProblem> Ddp<'_, P> {
    /// The backward pass, raising the regularisation until every `Q_uu + ρI` is
    /// positive definite on its free set (Tassa et al. 2014, Sec. II-F). Leaves the
    /// gains, feedforward terms and expected improvement in `st`; false when `ρ`
    /// passed its cap.
    pub(super) fn backward_pass(&self, st: &mut SolveState<P>) -> bool {
        // while gaps remain the policy is the unconstrained one (Box-FDDP): the
        // box QP's clamped rows would drop the feedback that closes them
        let gapped = !st.feasible;
        loop {
            let (lo, hi) = if gapped {
                (&st.free_lo[..], &st.free_hi[..])
            } else {
                (&st.lo[..], &st.hi[..])
            };
            let gaps = gapped.then(|| GapPass {
                f: &st.gaps,
                vxx: &mut st.vxx_all,
                terms: &mut st.gap_terms,
            });
            let sweep = self.backward_sweep(
                &st.derivs,
                ControlBox { u: &st.u, lo, hi },
                st.rho,
                Policy {
                    kff: &mut st.kff,
                    gains: &mut st.gains,
                },
                gaps,
                &mut st.bw,
            );
            if let Some(dv) = sweep {
                st.dv = dv;
                return true;
            }
            if !self.increase_regularization(&mut st.rho, &mut st.drho) {
                return false;
            }
        }
    }

    /// One backward sweep at regularisation `rho`, from the terminal knot down:
    /// the expected improvement `[Σ kᵀQ_u, ½ Σ kᵀQ_uu k]`, or none when a box QP
    /// failed (`Q_uu + ρI` not positive definite).
    fn backward_sweep(
        &self,
        derivs: &[KnotDerivs],
        controls: ControlBox<'_>,
        rho: f64,
        policy: Policy<'_>,
        mut gaps: Option<GapPass<'_>>,
        bw: &mut BackwardScratch,
    ) -> Option<[f64; 2]> {
        let (nx, nu) = (self.nx, self.nu);
        let ControlBox { u, lo, hi } = controls;
        let Policy { kff, gains } = policy;
        let t = &derivs[self.n];
        bw.vx.copy_from_slice(&t.lx);
        bw.vxx.copy_from_slice(&t.lxx);
        let mut dv = [0.0; 2];
        if let Some(g) = gaps.as_mut() {
            *g.terms = [0.0; 2];
            shift_by_gap(nx, self.n, g, bw);
        }
        for k in (0..self.n).rev() {
            q_expansion(nx, nu, &derivs[k], bw);
            let (ku, kg) = (k * nu..(k + 1) * nu, k * nu * nx..(k + 1) * nu * nx);
            let controls = ControlBox {
                u: &u[ku.clone()],
                lo: &lo[ku.clone()],
                hi: &hi[ku.clone()],
            };
            let policy = Policy {
                kff: &mut kff[ku.clone()],
                gains: &mut gains[kg.clone()],
            };
            if !knot_policy(nx, nu, rho, controls, policy, bw) {
                return None;
            }
            value_update(nx, nu, &kff[ku], &gains[kg], bw, &mut dv);
            if let Some(g) = gaps.as_mut() {
                shift_by_gap(nx, k, g, bw);
            }
        }
        Some(dv)
    }
}

/// The `Q` expansion at a knot from its derivatives and the value function of the
/// next one (Tassa et al. 2014, eq. 5, first-order dynamics):
/// `Q_x = ℓ_x + f_xᵀV_x`, `Q_u = ℓ_u + f_uᵀV_x`, `Q_xx = ℓ_xx + f_xᵀV_xx f_x`,
/// `Q_uu = ℓ_uu + f_uᵀV_xx f_u`, `Q_ux = ℓ_ux + f_uᵀV_xx f_x`.
fn q_expansion(nx: usize, nu: usize, d: &KnotDerivs, bw: &mut BackwardScratch) {
    let BackwardScratch {
        vx,
        vxx,
        qx,
        qu,
        qxx,
        quu,
        qux,
        vfx,
        vfu,
        ..
    } = bw;
    for i in 0..nx {
        let mut s = d.lx[i];
        for j in 0..nx {
            s += d.fx[j * nx + i] * vx[j];
        }
        qx[i] = s;
    }
    for i in 0..nu {
        let mut s = d.lu[i];
        for j in 0..nx {
            s += d.fu[j * nu + i] * vx[j];
        }
        qu[i] = s;
    }
    // V fx, V fu
    for i in 0..nx {
        for j in 0..nx {
            let mut s = 0.0;
            for m in 0..nx {
                s += vxx[i * nx + m] * d.fx[m * nx + j];
            }
            vfx[i * nx + j] = s;
        }
        for j in 0..nu {
            let mut s = 0.0;
            for m in 0..nx {
                s += vxx[i * nx + m] * d.fu[m * nu + j];
            }
            vfu[i * nu + j] = s;
        }
    }
    for i in 0..nx {
        for j in i..nx {
            let mut s = d.lxx[i * nx + j];
            for m in 0..nx {
                s += d.fx[m * nx + i] * vfx[m * nx + j];
            }
            qxx[i * nx + j] = s;
            qxx[j * nx + i] = s;
        }
    }
    for i in 0..nu {
        for j in i..nu {
            let mut s = d.luu[i * nu + j];
            for m in 0..nx {
                s += d.fu[m * nu + i] * vfu[m * nu + j];
            }
            quu[i * nu + j] = s;
            quu[j * nu + i] = s;
        }
        for j in 0..nx {
            let mut s = d.lux[i * nx + j];
            for m in 0..nx {
                s += d.fu[m * nu + i] * vfx[m * nx + j];
            }
            qux[i * nx + j] = s;
        }
    }
}

/// The policy at a knot (Tassa et al. 2014, Sec. III): the feedforward `kk` by
/// the box QP `min ½ δuᵀ(Q_uu + ρI)δu + Q_uᵀδu` within the bounds less `u`
/// (warm-started from `kk`), and the feedback `gk = −Q_uu,ff⁻¹ Q_ux,f` on the
/// free set, zero on the clamped rows. False when the box QP failed.
fn knot_policy(
    nx: usize,
    nu: usize,
    rho: f64,
    controls: ControlBox<'_>,
    policy: Policy<'_>,
    bw: &mut BackwardScratch,
) -> bool {
    let ControlBox { u, lo, hi } = controls;
    let Policy { kff: kk, gains: gk } = policy;
    bw.quu_reg.copy_from_slice(&bw.quu);
    for i in 0..nu {
        bw.quu_reg[i * nu + i] += rho;
    }
    for i in 0..nu {
        let uk = u[i];
        bw.lo_k[i] = lo[i] - uk;
        bw.hi_k[i] = hi[i] - uk;
    }
    let qp = &mut bw.qp;
    let st = qp.solve(&bw.quu_reg, &bw.qu, &bw.lo_k, &bw.hi_k, kk);
    if !st.is_solution() && st != super::box_qp::BoxQpStatus::IterationLimit {
        return false;
    }
    gk.iter_mut().for_each(|v| *v = 0.0);
    let m = qp.n_free;
    if m > 0 {
        let du = &mut bw.du;
        for j in 0..nx {
            for a in 0..m {
                du[a] = -bw.qux[qp.free_index[a] * nx + j];
            }
            crate::dynamics::linalg::cholesky_solve(&qp.chol[..m * m], m, &mut du[..m]);
            for a in 0..m {
                gk[qp.free_index[a] * nx + j] = du[a];
            }
        }
    }
    true
}

/// Multiple shooting at knot `k`, after its value update: keeps `V_xx`, moves the
/// gradient to where the gap lands, `V̂_x = V_x + V_xx f_k` (what the knot before
/// sees: its step reaches `x_k + f_k` before the gap is closed), and adds
/// `−V̂_xᵀf_k` and `f_kᵀV_xx f_k` to the gap terms (Mastalli et al. 2020, as
/// Crocoddyl's FDDP).
fn shift_by_gap(nx: usize, k: usize, g: &mut GapPass<'_>, bw: &mut BackwardScratch) {
    let f = &g.f[k * nx..(k + 1) * nx];
    g.vxx[k * nx * nx..(k + 1) * nx * nx].copy_from_slice(&bw.vxx);
    for i in 0..nx {
        bw.vf[i] = (0..nx).map(|j| bw.vxx[i * nx + j] * f[j]).sum();
    }
    for i in 0..nx {
        bw.vx[i] += bw.vf[i];
        g.terms[0] -= bw.vx[i] * f[i];
        g.terms[1] += f[i] * bw.vf[i];
    }
}

/// The expected improvement of the knot's policy, added to `dv`, and the value
/// function at the knot into `bw.vx`, `bw.vxx` (Tassa et al. 2014, eq. 11):
/// `V_x = Q_x + Kᵀ Q_uu k + Kᵀ Q_u + Q_uxᵀ k`,
/// `V_xx = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K`.
fn value_update(
    nx: usize,
    nu: usize,
    kk: &[f64],
    gk: &[f64],
    bw: &mut BackwardScratch,
    dv: &mut [f64; 2],
) {
    let BackwardScratch {
        vx,
        vxx,
        qx,
        qu,
        qxx,
        quu,
        qux,
        quu_k,
        ..
    } = bw;
    for i in 0..nu {
        quu_k[i] = (0..nu).map(|j| quu[i * nu + j] * kk[j]).sum();
    }
    dv[0] += (0..nu).map(|i| kk[i] * qu[i]).sum::<f64>();
    dv[1] += 0.5 * (0..nu).map(|i| kk[i] * quu_k[i]).sum::<f64>();
    for i in 0..nx {
        let mut s = qx[i];
        for a in 0..nu {
            s += gk[a * nx + i] * (quu_k[a] + qu[a]) + qux[a * nx + i] * kk[a];
        }
        vx[i] = s;
    }
    for i in 0..nx {
        for j in i..nx {
            let mut s = qxx[i * nx + j];
            for a in 0..nu {
                let mut kq = 0.0; // (Kᵀ Q_uu K)_ij
                for b in 0..nu {
                    kq += quu[a * nu + b] * gk[b * nx + j];
                }
                s += gk[a * nx + i] * kq
                    + gk[a * nx + i] * qux[a * nx + j]
                    + qux[a * nx + i] * gk[a * nx + j];
            }
            vxx[i * nx + j] = s;
            vxx[j * nx + i] = s;
        }
    }
}
