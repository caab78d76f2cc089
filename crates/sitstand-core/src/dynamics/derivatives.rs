//! Exact derivatives of the dynamics by forward-mode dual numbers, one direction
//! per coordinate (the sizes here are a handful of joints). Checked against
//! central finite differences in the tests.

use super::{Data, forward_dynamics, rnea};
use crate::error::Result;
use crate::model::Model;
use num_dual::Dual64;

/// Workspace for the derivatives of RNEA and forward dynamics.
#[derive(Clone, Debug)]
pub struct DynamicsDerivatives {
    data: Data<Dual64>,
    q: Vec<Dual64>,
    v: Vec<Dual64>,
    w: Vec<Dual64>,
    /// `∂τ/∂q` or `∂q̈/∂q`, `nq × nq` row-major.
    pub d_dq: Vec<f64>,
    /// `∂τ/∂v` or `∂q̈/∂v`.
    pub d_dv: Vec<f64>,
    /// `∂q̈/∂τ` (`M⁻¹`), filled by forward-dynamics derivatives only.
    pub d_dtau: Vec<f64>,
    /// The value itself (τ or q̈).
    pub value: Vec<f64>,
}

impl DynamicsDerivatives {
    /// Scratch (dual-number data and the output matrices) sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nq;
        DynamicsDerivatives {
            data: Data::new(model),
            q: vec![Dual64::from(0.0); n],
            v: vec![Dual64::from(0.0); n],
            w: vec![Dual64::from(0.0); n],
            d_dq: vec![0.0; n * n],
            d_dv: vec![0.0; n * n],
            d_dtau: vec![0.0; n * n],
            value: vec![0.0; n],
        }
    }

    fn load(&mut self, q: &[f64], v: &[f64], w: &[f64]) {
        for k in 0..q.len() {
            self.q[k] = Dual64::from(q[k]);
            self.v[k] = Dual64::from(v[k]);
            self.w[k] = Dual64::from(w[k]);
        }
    }

    /// `∂τ/∂q` and `∂τ/∂v` of `rnea(q, v, a)` (`∂τ/∂a` is the mass matrix).
    pub fn rnea(&mut self, model: &Model, q: &[f64], v: &[f64], a: &[f64]) {
        let n = model.nq;
        self.load(q, v, a);
        for dir in 0..2 * n {
            let (k, is_q) = if dir < n {
                (dir, true)
            } else {
                (dir - n, false)
            };
            let slot = if is_q { &mut self.q[k] } else { &mut self.v[k] };
            slot.eps = 1.0;
            let tau = rnea(model, &mut self.data, &self.q, &self.v, &self.w);
            let out = if is_q { &mut self.d_dq } else { &mut self.d_dv };
            for i in 0..n {
                out[i * n + k] = tau[i].eps;
                self.value[i] = tau[i].re;
            }
            let slot = if is_q { &mut self.q[k] } else { &mut self.v[k] };
            slot.eps = 0.0;
        }
    }

    /// `∂q̈/∂q`, `∂q̈/∂v`, `∂q̈/∂τ` of `forward_dynamics(q, v, τ)` with no external force.
    pub fn forward_dynamics(
        &mut self,
        model: &Model,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Result<()> {
        let n = model.nq;
        self.load(q, v, tau);
        for dir in 0..3 * n {
            let (k, which) = (dir % n, dir / n);
            let seed = |s: &mut Self, e: f64| match which {
                0 => s.q[k].eps = e,
                1 => s.v[k].eps = e,
                _ => s.w[k].eps = e,
            };
            seed(self, 1.0);
            let qdd = forward_dynamics(model, &mut self.data, &self.q, &self.v, &self.w, &[])?;
            let out = match which {
                0 => &mut self.d_dq,
                1 => &mut self.d_dv,
                _ => &mut self.d_dtau,
            };
            for i in 0..n {
                out[i * n + k] = qdd[i].eps;
                self.value[i] = qdd[i].re;
            }
            seed(self, 0.0);
        }
        Ok(())
    }
}

/// Central finite-difference Jacobian of `f: Rⁿ → Rᵐ`, `m × n` row-major.
pub fn fd_jacobian(mut f: impl FnMut(&[f64]) -> Vec<f64>, x: &[f64], h: f64) -> Vec<f64> {
    let n = x.len();
    let mut xp = x.to_vec();
    let mut cols = Vec::with_capacity(n);
    for k in 0..n {
        xp[k] = x[k] + h;
        let fp = f(&xp);
        xp[k] = x[k] - h;
        let fm = f(&xp);
        xp[k] = x[k];
        cols.push(
            fp.iter()
                .zip(&fm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect::<Vec<_>>(),
        );
    }
    let m = cols.first().map_or(0, |c| c.len());
    let mut out = vec![0.0; m * n];
    for (k, c) in cols.iter().enumerate() {
        for i in 0..m {
            out[i * n + k] = c[i];
        }
    }
    out
}
