//! The forward dynamics' exact Jacobians for the DDP's knot derivatives: the
//! dual-number pass through RNEA and the mass matrix's Cholesky factor instead of
//! differentiating through the solve, and the finite-difference cross-check.

use super::*;

/// The forward dynamics `q̈ = FD(q, v, τ, F)` of one stage, its value and exact
/// Jacobian with respect to `(q, v, τ, F)` (`nq × (3 nq + nf)`, row-major).
pub(super) struct StageJacobian {
    /// The real inputs it was taken at, `[q, v, τ, F]`.
    at: Vec<f64>,
    a: Vec<f64>,
    da: Vec<f64>,
    /// False where the mass matrix is singular: the stage's q̈ is NaN.
    ok: bool,
}

/// What a knot's dual pass needs to take the forward dynamics from their
/// Jacobians (Carpentier & Mansard 2018, eq. 5): `∂q̈/∂y = −M⁻¹ ∂ID/∂y` at
/// `q̈ = FD(y)`, with `ID(q, v, q̈, F) − τ` the inverse dynamics' residual. The
/// inverse dynamics are differentiated in `(q, v)` by one dual pass of RNEA (no
/// mass matrix, no Cholesky factor in dual numbers; the seat's force, a function
/// of `(q, v)`, inside it), in `τ` (−I) and the assistive wrench (`−Jᵀ` of its
/// point) in closed form; `M⁻¹` is the Cholesky factor of the `f64` forward
/// dynamics. The knot's functions then run in dual numbers as before, every
/// forward dynamics replaced by `q̈ + (∂q̈/∂y) dy`: the chain rule, exact, at a
/// fraction of the cost of differentiating through CRBA and the factorisation.
pub(super) struct FdJacobians {
    /// Switched on only for the dual pass of [`StsProblem::jacobian_with_exact_dynamics`].
    pub(super) on: bool,
    data: Data<f64>,
    dual: Data<D>,
    qd: Vec<D>,
    vd: Vec<D>,
    ad: Vec<D>,
    ud: Vec<D>,
    /// Point Jacobian of the assist, `3 × nq`, and one column of `∂ID/∂y`.
    jac: Vec<f64>,
    /// `∂ID/∂q`, `∂ID/∂v` in closed form, and their scratch (a force per body).
    dq: Vec<f64>,
    dv: Vec<f64>,
    df: Vec<crate::spatial::Force<f64>>,
    col: Vec<f64>,
    /// The stages of the current knot (one, four for RK4), computed on the
    /// first of its dual passes and reused by the next ones (same real inputs).
    stages: Vec<StageJacobian>,
    /// The knot's dual inputs and outputs.
    zd: Vec<D>,
    out: Vec<D>,
}

impl FdJacobians {
    fn new(p: &StsProblem) -> Self {
        let n = p.nq();
        let zero = || vec![D::from_re(0.0); n];
        FdJacobians {
            on: false,
            data: Data::new(&p.model),
            dual: Data::new(&p.model),
            qd: zero(),
            vd: zero(),
            ad: zero(),
            ud: vec![D::from_re(0.0); n + p.nf()],
            jac: vec![0.0; 3 * n],
            dq: vec![0.0; n * n],
            dv: vec![0.0; n * n],
            df: vec![crate::spatial::Force::zero(); p.model.nbodies()],
            col: vec![0.0; n],
            stages: Vec::with_capacity(4),
            zd: vec![],
            out: vec![],
        }
    }
}

impl StsProblem {
    /// Values and Jacobian (row-major, `out.len() × z.len()`) of `f(z)`, as
    /// [`autodiff::jacobian`] gives them, with every forward dynamics inside `f`
    /// taken from its exact Jacobian (`FdJacobians`). `inner` finds this
    /// problem's scratch in `s` (a wrapping problem's scratch holds it). False,
    /// and nothing written, where this path does not apply: springs in the
    /// torque balance (their design parameters enter the dynamics, which the
    /// Jacobian does not cover).
    pub fn jacobian_with_exact_dynamics<S>(
        &self,
        s: &mut S,
        inner: fn(&mut S) -> &mut StsScratch<D>,
        z: &[f64],
        val: &mut [f64],
        jac: &mut [f64],
        mut f: impl FnMut(&mut S, &[D], &mut [D]),
    ) -> bool {
        if !self.design.springs.is_empty() {
            return false;
        }
        let fd = inner(s)
            .fd
            .get_or_insert_with(|| Box::new(FdJacobians::new(self)));
        fd.on = true;
        fd.stages.clear();
        let (mut zd, mut out) = (std::mem::take(&mut fd.zd), std::mem::take(&mut fd.out));
        zd.resize(z.len(), D::from_re(0.0));
        out.resize(val.len(), D::from_re(0.0));
        autodiff::jacobian(z, &mut zd, &mut out, val, jac, |zd, o| f(s, zd, o));
        let fd = inner(s).fd.as_deref_mut().expect("created above");
        fd.on = false;
        (fd.zd, fd.out) = (zd, out);
        true
    }

    /// Whether the solver's hook takes [`StsProblem::knot_derivatives_exact_dynamics`].
    /// Not on a seat, nor with device parts (a design, fixed or free): those
    /// solves amplify round-off (a seated rise runs 1,000 to 1,700 iterations
    /// through the contact's switch; the handle robot's augmented-Lagrangian
    /// loop on its reach turns on which constraints are active), so that the
    /// other, equally exact, arithmetic moved their outcomes: the optimum by
    /// 2e-6 relative (chair rise, the weak knee) and 5e-4 (two legs), and the
    /// handle robot's co-design ended infeasible instead of converged. They
    /// keep the results they had; every other shipped DDP example moved by
    /// less than 1e-11.
    pub fn uses_exact_dynamics_jacobians(&self) -> bool {
        self.seat.is_none() && self.design.is_empty()
    }

    /// The knot derivatives of [`OptimalControlProblem::knot_derivatives`] by
    /// [`StsProblem::jacobian_with_exact_dynamics`], also where the trait's hook keeps the
    /// dual path (a seat); false where the path does not apply (springs).
    pub fn knot_derivatives_exact_dynamics(
        &self,
        s: &mut StsScratch<D>,
        k: usize,
        z: &[f64],
        val: &mut [f64],
        jac: &mut [f64],
    ) -> bool {
        let (nx, nr) = (self.state_dim(), self.running_dim());
        let with_g = val.len() > nx + nr;
        self.jacobian_with_exact_dynamics(
            s,
            |s| s,
            z,
            val,
            jac,
            |s, zd, o| {
                let (xd, ud) = zd.split_at(nx);
                let (next, rest) = o.split_at_mut(nx);
                let (r, g) = rest.split_at_mut(nr);
                self.dynamics_and_running(s, k, xd, ud, next, r);
                if with_g {
                    OptimalControlProblem::constraints(self, s, k, xd, g);
                }
            },
        )
    }

    /// `q̈` at dual `(q, v, u)` from the stage's value and Jacobian (computed
    /// on first sight of these real inputs): `q̈ + Σⱼ (∂q̈/∂yⱼ)(yⱼ − re yⱼ)`.
    pub(super) fn accel_by_jacobian<T: Scalar>(
        &self,
        f: &mut FdJacobians,
        q: &[T],
        v: &[T],
        u: &[T],
        out: &mut [T],
    ) {
        let n = self.nq();
        let m = n + self.nf();
        let input = |j: usize| match j {
            j if j < n => q[j],
            j if j < 2 * n => v[j - n],
            j => u[j - 2 * n],
        };
        let cols = 2 * n + m;
        let found = f
            .stages
            .iter()
            .position(|st| (0..cols).all(|j| st.at[j].to_bits() == input(j).val().to_bits()));
        let i = match found {
            Some(i) => i,
            None => {
                let at: Vec<f64> = (0..cols).map(|j| input(j).val()).collect();
                let st = self.stage_jacobian(f, at);
                f.stages.push(st);
                f.stages.len() - 1
            }
        };
        let st = &f.stages[i];
        if !st.ok {
            out.iter_mut().for_each(|a| *a = T::c(f64::NAN));
            return;
        }
        // the inputs' derivative parts once (zero real parts), then the rows
        let mut dy = [T::zero(); 32];
        let dy = if cols <= 32 {
            &mut dy[..cols]
        } else {
            return self.accel_by_jacobian_wide(st, &input, cols, out);
        };
        for (j, d) in dy.iter_mut().enumerate() {
            let y = input(j);
            *d = y - T::c(y.val());
        }
        for (r, o) in out.iter_mut().enumerate() {
            let mut a = T::c(st.a[r]);
            for (j, d) in dy.iter().enumerate() {
                let c = st.da[r * cols + j];
                if c != 0.0 {
                    a += *d * c;
                }
            }
            *o = a;
        }
    }

    /// [`Self::accel_by_jacobian`]'s rows for a chain of more than 32 inputs.
    pub(super) fn accel_by_jacobian_wide<T: Scalar>(
        &self,
        st: &StageJacobian,
        input: &dyn Fn(usize) -> T,
        cols: usize,
        out: &mut [T],
    ) {
        for (r, o) in out.iter_mut().enumerate() {
            let mut a = T::c(st.a[r]);
            for j in 0..cols {
                let c = st.da[r * cols + j];
                if c != 0.0 {
                    let y = input(j);
                    a += (y - T::c(y.val())) * c;
                }
            }
            *o = a;
        }
    }

    /// The forward dynamics and their Jacobian at real inputs `at = [q, v, τ, F]`.
    pub(super) fn stage_jacobian(&self, f: &mut FdJacobians, at: Vec<f64>) -> StageJacobian {
        let n = self.nq();
        let m = n + self.nf();
        let cols = 2 * n + m;
        let (q, v, u) = (&at[..n], &at[n..2 * n], &at[2 * n..]);
        let mut a = vec![0.0; n];
        self.accel_into(&mut f.data, q, v, u, &[], &mut a);
        let mut da = vec![0.0; n * cols];
        if !a.iter().all(|x| x.is_finite()) {
            return StageJacobian {
                at,
                a,
                da,
                ok: false,
            };
        }
        // ∂ID/∂(q, v) at the stage's q̈: in closed form, or (a seat, whose
        // force is a function of (q, v)) by dual RNEA
        if self.seat.is_none() && self.rnea_derivatives_at(f, q, v, u, &a) {
            for r in 0..n {
                for c in 0..n {
                    da[r * cols + c] = f.dq[r * n + c];
                    da[r * cols + n + c] = f.dv[r * n + c];
                }
            }
        } else {
            self.dual_rnea_derivatives(f, q, v, u, &a, &mut da);
        }
        self.finish_stage_jacobian(f, at, a, da)
    }

    /// `∂ID/∂(q, v)` in closed form (`dynamics::rnea_derivatives`) into
    /// `f.dq`, `f.dv`, with the assist as the external force; false where the
    /// model has a joint the closed form does not cover.
    pub(super) fn rnea_derivatives_at(
        &self,
        f: &mut FdJacobians,
        q: &[f64],
        v: &[f64],
        u: &[f64],
        a: &[f64],
    ) -> bool {
        let fe = self.fext(u);
        let fe = fe.as_slice();
        dynamics::rnea_with_fext(&self.model, &mut f.data, q, v, a, fe);
        dynamics::rnea_derivatives(&self.model, &f.data, fe, &mut f.dq, &mut f.dv, &mut f.df)
    }

    /// `∂ID/∂(q, v)` by dual RNEA, `W` directions at a time, into the first
    /// `2 nq` columns of `da`.
    pub(super) fn dual_rnea_derivatives(
        &self,
        f: &mut FdJacobians,
        q: &[f64],
        v: &[f64],
        u: &[f64],
        a: &[f64],
        da: &mut [f64],
    ) {
        let n = self.nq();
        let m = n + self.nf();
        let cols = 2 * n + m;
        for j in 0..n {
            f.ad[j] = D::from_re(a[j]);
        }
        for j in 0..m {
            f.ud[j] = D::from_re(u[j]);
        }
        let mut c0 = 0;
        while c0 < 2 * n {
            let dir = |j: usize| (j >= c0 && j < c0 + W).then(|| j - c0);
            for j in 0..n {
                f.qd[j] = autodiff::seeded(q[j], dir(j));
                f.vd[j] = autodiff::seeded(v[j], dir(n + j));
            }
            let (fe, k) = self.externals(&mut f.dual, &f.qd, &f.vd, &f.ud);
            let tau =
                dynamics::rnea_with_fext(&self.model, &mut f.dual, &f.qd, &f.vd, &f.ad, &fe[..k]);
            for r in 0..n {
                for d in 0..W.min(2 * n - c0) {
                    da[r * cols + c0 + d] = autodiff::eps(&tau[r], d);
                }
            }
            c0 += W;
        }
    }

    /// The stage's Jacobian from `∂ID/∂(q, v)` in `da`: the control columns,
    /// then `∂q̈/∂y = −M⁻¹ ∂(ID − τ)/∂y`.
    pub(super) fn finish_stage_jacobian(
        &self,
        f: &mut FdJacobians,
        at: Vec<f64>,
        a: Vec<f64>,
        mut da: Vec<f64>,
    ) -> StageJacobian {
        let n = self.nq();
        let cols = 2 * n + n + self.nf();
        // ∂(ID − τ)/∂τ = −I; the assist's generalised force is Jᵀ (M_z, F_x, F_y)
        for r in 0..n {
            da[r * cols + 2 * n + r] = -1.0;
        }
        if let Some(asst) = &self.assist {
            dynamics::point_jacobian(&self.model, &f.data, asst.body, asst.point, &mut f.jac);
            for (c, row) in [1, 2, 0].into_iter().enumerate() {
                for r in 0..n {
                    da[r * cols + 3 * n + c] = -f.jac[row * n + r];
                }
            }
        }
        // ∂q̈/∂y = −M⁻¹ ∂(ID − τ)/∂y, column by column
        for j in 0..cols {
            for r in 0..n {
                f.col[r] = -da[r * cols + j];
            }
            dynamics::linalg::cholesky_solve(&f.data.chol, n, &mut f.col);
            for r in 0..n {
                da[r * cols + j] = f.col[r];
            }
        }
        StageJacobian {
            at,
            a,
            da,
            ok: true,
        }
    }
}
