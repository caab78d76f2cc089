//! The derivatives this problem gives the SQP itself: a 16-direction dual pass
//! per grid point over its local inputs (free angles, rates, accelerations and
//! wrench there), scattered through the B-spline basis into the rows of the
//! Jacobians, and a four-direction pass for the design columns in co-design.

use super::*;

impl DeviceStsProblem {
    /// The outputs at one time from its local inputs: the cost residuals (`r`,
    /// grid point `k`) and inequalities (`ci`, with the device's `design` where
    /// it is a variable), or the device's knot equalities (`ce`), whichever
    /// slices are non-empty. Returns the hand and the closure's reach residual
    /// there (what the path inequalities read).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn local_outputs<T: Scalar>(
        &self,
        data: &mut Data<T>,
        z: &[T],
        k: usize,
        design: &[T],
        r: &mut [T],
        ci: &mut [T],
        ce: &mut [T],
    ) -> ([T; 2], T) {
        let st = self.state_from_local(data, z);
        if !ci.is_empty() {
            self.point_inequalities(data, &st, design, ci);
        }
        if !ce.is_empty() {
            self.device.knot(st.hand, ce);
        }
        if !r.is_empty() {
            self.cost_residuals(data, &st, k, r);
        }
        (st.hand, st.reach)
    }

    /// Every output of the problem at `x` (any scalar): residuals, equalities,
    /// inequalities; `design` the device's parameters where they are variables
    /// (empty: the device's own).
    pub(super) fn all_outputs<T: Scalar>(
        &self,
        data: &mut Data<T>,
        x: &[T],
        design: &[T],
        r: &mut [T],
        ce: &mut [T],
        ci: &mut [T],
    ) {
        let (nr, ni, nk) = (self.cost.dim(), self.per_point(), self.device.n_knot());
        let mut z = vec![T::c(0.0); self.n_local()];
        for (k, &t) in self.grid.iter().enumerate() {
            self.local_inputs(x, &self.spline.basis(t, 2), &mut z);
            let rk: &mut [T] = if r.is_empty() {
                &mut []
            } else {
                &mut r[nr * k..nr * (k + 1)]
            };
            let cik: &mut [T] = if ci.is_empty() {
                &mut []
            } else {
                &mut ci[ni * k..ni * (k + 1)]
            };
            self.local_outputs(data, &z, k, design, rk, cik, &mut []);
        }
        if nk > 0 && !ce.is_empty() {
            for (e, t) in self.interior_knots().into_iter().enumerate() {
                self.local_inputs(x, &self.spline.basis(t, 2), &mut z);
                let cee = &mut ce[nk * e..nk * (e + 1)];
                self.local_outputs(data, &z, 0, design, &mut [], &mut [], cee);
            }
        }
        let nw = 3 * self.nc();
        if r.len() > nr * self.grid.len() {
            let o = self.wrench_offset();
            let w = self.wrench_regularisation.sqrt();
            let base = nr * self.grid.len();
            for i in 0..nw {
                r[base + i] = x[o + i] * w;
            }
        }
    }

    /// Adds the local Jacobian row `dz` (derivatives by the local inputs) of one
    /// output, chained with the spline basis at that time, into `row` (`n` wide).
    pub(super) fn scatter(&self, basis: &(usize, Vec<Vec<f64>>), dz: &[f64], row: &mut [f64]) {
        let (i0, ders) = basis;
        let (nf, nc, f) = (self.free_angles(), self.nc(), self.free_per_angle());
        let o = self.wrench_offset();
        for (b, _) in ders[0].iter().enumerate() {
            let c = i0 + b;
            if c >= 3 && c < nc - 3 {
                for j in 0..nf {
                    let v: f64 = (0..3).map(|d| dz[d * nf + j] * ders[d][b]).sum();
                    row[j * f + c - 3] += v;
                }
            }
            for k in 0..3 {
                row[o + k * nc + c] += dz[3 * nf + k] * ders[0][b];
            }
        }
    }

    /// One local dual pass at a time with basis `basis`: values and local
    /// Jacobians of its outputs, chained into the rows of `jr`, `ji`, `je` from
    /// the given first rows. `x` is the whole variable vector (its length the
    /// rows' width); with `design` (the device's parameters, the last entries
    /// of `x`) the path rows get their design columns too.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn local_pass(
        &self,
        data: &mut Data<Dl>,
        x: &[f64],
        design: &[f64],
        basis: &(usize, Vec<Vec<f64>>),
        k: usize,
        sizes: [usize; 3],
        out: &mut Derivatives,
        rows: [usize; 3],
    ) {
        let n = x.len();
        let nl = self.n_local();
        let mut z = vec![0.0; nl];
        self.local_inputs(x, basis, &mut z);
        let zd: Vec<Dl> = (0..nl).map(|i| Dl::from_re(z[i]).derivative(i)).collect();
        let zero = Dl::from_re(0.0);
        let [nr, ni, ne] = sizes;
        let (mut r, mut ci, mut ce) = (vec![zero; nr], vec![zero; ni], vec![zero; ne]);
        // the design enters as constants here: its columns come below
        let dc: Vec<Dl> = design.iter().map(|v| Dl::from_re(*v)).collect();
        let (hand, reach) = self.local_outputs(data, &zd, k, &dc, &mut r, &mut ci, &mut ce);
        let mut dz = vec![0.0; nl];
        let mut put = |vals: &[Dl], dst: &mut [f64], jac: &mut [f64], first: usize| {
            for (i, v) in vals.iter().enumerate() {
                dst[first + i] = v.re;
                let e = v.eps.unwrap_generic(nalgebra::Const::<LOCAL>, nalgebra::U1);
                dz.copy_from_slice(&e.as_slice()[..nl]);
                self.scatter(basis, &dz, &mut jac[(first + i) * n..(first + i + 1) * n]);
            }
        };
        put(&r, &mut out.r, &mut out.jr, rows[0]);
        put(&ci, &mut out.ci, &mut out.ji, rows[1]);
        put(&ce, &mut out.ce, &mut out.je, rows[2]);
        if !design.is_empty() && ni > 0 {
            let first = rows[1] + Self::PATH_ROW;
            self.design_columns([hand[0].re, hand[1].re], reach.re, design, first, out);
        }
    }

    /// The design columns of the path inequalities at one time (rows from
    /// `first`): a dual pass over the parameters alone, the hand held (the
    /// device's geometry enters nothing else: the wrench on the hand is a
    /// variable, so the human's dynamics do not see the device).
    pub(super) fn design_columns(
        &self,
        hand: [f64; 2],
        reach: f64,
        design: &[f64],
        first: usize,
        out: &mut Derivatives,
    ) {
        let (nd, np) = (design.len(), self.device.n_path());
        let n = out.g.len();
        let c = Dp::from_re;
        let dd: Vec<Dp> = (0..nd)
            .map(|i| Dp::from_re(design[i]).derivative(i))
            .collect();
        let mut vals = vec![c(0.0); np];
        self.device
            .path_designed([c(hand[0]), c(hand[1])], c(reach), &dd, &mut vals);
        for (i, v) in vals.iter().enumerate() {
            let e = v
                .eps
                .unwrap_generic(nalgebra::Const::<DESIGN>, nalgebra::U1);
            let row = &mut out.ji[(first + i) * n..(first + i + 1) * n];
            row[n - nd..].copy_from_slice(&e.as_slice()[..nd]);
        }
    }

    /// [`NlpProblem::derivatives`] with the device's `nd` design parameters as
    /// the last entries of `x` (none: `nd = 0`) and `extra` residuals after this
    /// problem's (left zero, for the caller).
    pub(super) fn derivatives_with(
        &self,
        x: &[f64],
        nd: usize,
        extra: usize,
    ) -> Option<Derivatives> {
        if self.n_local() > LOCAL || nd > DESIGN {
            return None;
        }
        let (n, me, mi, nres) = (
            x.len(),
            self.n_eq(),
            self.n_ineq(),
            self.n_residuals() + extra,
        );
        let design = &x[x.len() - nd..];
        let mut out = Derivatives::zeros(n, me, mi, nres);
        let mut data = Data::<Dl>::new(&self.model);
        let (nr, ni, nk) = (self.cost.dim(), self.per_point(), self.device.n_knot());
        for (k, &t) in self.grid.iter().enumerate() {
            let basis = self.spline.basis(t, 2);
            self.local_pass(
                &mut data,
                x,
                design,
                &basis,
                k,
                [nr, ni, 0],
                &mut out,
                [nr * k, ni * k, 0],
            );
        }
        for (e, t) in self.interior_knots().into_iter().enumerate() {
            let basis = self.spline.basis(t, 2);
            self.local_pass(
                &mut data,
                x,
                design,
                &basis,
                0,
                [0, 0, nk],
                &mut out,
                [0, 0, nk * e],
            );
        }
        // the wrench regularisation: linear residuals √w·x
        let (o, w, base) = (
            self.wrench_offset(),
            self.wrench_regularisation.sqrt(),
            nr * self.grid.len(),
        );
        for i in 0..3 * self.nc() {
            out.r[base + i] = x[o + i] * w;
            out.jr[(base + i) * n + o + i] = w;
        }
        if extra == 0 {
            out.finish_least_squares();
        }
        Some(out)
    }
}
