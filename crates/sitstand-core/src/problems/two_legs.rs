//! Two legs in one sagittal plane, each with its own actuators (issue 19).
//!
//! With both feet on the floor side by side and one pelvis, the planar chains
//! ankle → knee → hip of the left and the right leg join the same two points;
//! with equal segment lengths and the knees bending the same way, their angles
//! are then equal at every instant (a two-link chain between two fixed points
//! has one configuration per knee branch). So the kinematics and the inertia
//! are the lumped model's (de Leva's and seed 003's legs are both legs
//! together), and what two legs add is the load sharing of the closed loop:
//! each lumped joint torque is the sum of a left and a right one, each bounded
//! by its own leg's limits. The split is decided by the effort: seed 003's
//! effort and torque regularisation on the lumped torque `w τ²` become
//! `2 w (τ_L² + τ_R²)` per leg joint, which equals `w τ²` at an even split, so
//! a symmetric person has the lumped optimum (tested) and an asymmetric one
//! shifts the load to the stronger leg.
//!
//! Controls: `[τ_left (legs), τ_right (legs), the lumped problem's other
//! controls]`, `legs` the number of leg joints (the first joints of the chain).

use super::sts::{StsProblem, StsScratch};
use crate::scalar::Scalar;
use crate::solvers::autodiff::D;
use crate::solvers::ddp::{DdpSolution, OptimalControlProblem};
use std::ops::Range;

/// The lumped problem with the leg torques split into a left and a right leg.
pub struct TwoLegs<'a> {
    /// The lumped (one-leg) problem whose leg torques are split.
    pub inner: &'a StsProblem,
    /// Leg joints: the first `legs` joints (ankle, knee, hip).
    pub legs: usize,
    /// Torque limits (N·m) of the leg joints, `[left, right]`.
    pub lower: [Vec<f64>; 2],
    /// See `lower`.
    pub upper: [Vec<f64>; 2],
    /// The lumped cost's residuals on the leg torques that the per-leg ones replace.
    replaced: Vec<Range<usize>>,
}

/// Per-thread scratch: the lumped problem's, and the lumped control the two legs sum to.
pub struct TwoLegsScratch<T> {
    inner: StsScratch<T>,
    u: Vec<T>,
}

/// The terms on the torques themselves, which the legs share.
const SHARED: [&str; 2] = ["effort", "torque_regularisation"];

impl<'a> TwoLegs<'a> {
    /// The split problem with per-leg torque limits `lower`, `upper` (N·m, one per
    /// leg joint, the first joints of the chain); errors when their lengths disagree.
    pub fn new(
        inner: &'a StsProblem,
        lower: [Vec<f64>; 2],
        upper: [Vec<f64>; 2],
    ) -> Result<Self, String> {
        let legs = lower[0].len();
        if legs == 0
            || legs > inner.nq()
            || [&lower[1], &upper[0], &upper[1]]
                .iter()
                .any(|v| v.len() != legs)
        {
            return Err(format!(
                "two legs: one limit per leg joint, the first joints of the chain (at most {})",
                inner.nq()
            ));
        }
        let replaced = inner
            .cost
            .running
            .ranges()
            .into_iter()
            .filter(|(name, _)| SHARED.contains(name))
            .map(|(_, r)| r.start..r.start + legs)
            .collect();
        Ok(TwoLegs {
            inner,
            legs,
            lower,
            upper,
            replaced,
        })
    }

    /// The lumped problem's forward dynamics from their exact Jacobians
    /// ([`StsProblem::jacobian_with_exact_dynamics`]), the leg split in dual numbers
    /// around them; false where that path does not apply.
    pub fn knot_derivatives_exact_dynamics(
        &self,
        s: &mut TwoLegsScratch<D>,
        k: usize,
        z: &[f64],
        val: &mut [f64],
        jac: &mut [f64],
    ) -> bool {
        let (nx, nr) = (self.state_dim(), self.running_dim());
        let with_g = val.len() > nx + nr;
        self.inner.jacobian_with_exact_dynamics(
            s,
            |s| &mut s.inner,
            z,
            val,
            jac,
            |s, zd, o| {
                let (xd, ud) = zd.split_at(nx);
                let (next, rest) = o.split_at_mut(nx);
                let (r, g) = rest.split_at_mut(nr);
                self.dynamics_and_running(s, k, xd, ud, next, r);
                if with_g {
                    self.constraints(s, k, xd, g);
                }
            },
        )
    }

    /// The lumped controls of two-leg controls.
    pub fn lumped<T: Scalar>(&self, u: &[T], out: &mut [T]) {
        let l = self.legs;
        for j in 0..l {
            out[j] = u[j] + u[l + j];
        }
        out[l..].copy_from_slice(&u[2 * l..]);
    }

    /// Two-leg controls from lumped ones: the leg torques split evenly where
    /// both legs can give half, otherwise the stronger leg gives what the weaker
    /// cannot, so that the sum (the first guess's rollout) is kept where the
    /// limits allow it.
    pub fn split(&self, lumped: &[f64]) -> Vec<f64> {
        let (l, nu) = (self.legs, self.inner.control_dim());
        let n = lumped.len() / nu;
        let mut u = Vec::with_capacity(n * (nu + l));
        let clamp =
            |v: f64, side: usize, j: usize| v.clamp(self.lower[side][j], self.upper[side][j]);
        for k in 0..n {
            let v = &lumped[k * nu..(k + 1) * nu];
            let mut both = vec![0.0; 2 * l];
            for j in 0..l {
                let left = clamp(0.5 * v[j], 0, j);
                let right = clamp(v[j] - left, 1, j);
                both[j] = clamp(v[j] - right, 0, j);
                both[l + j] = right;
            }
            u.extend_from_slice(&both);
            u.extend_from_slice(&v[l..]);
        }
        u
    }

    /// The solution in the lumped problem's controls (torques summed, gains and
    /// feedforward terms mapped the same way), for the lumped problem's report;
    /// the per-leg torques, `N × 2 legs`, beside it.
    pub fn to_lumped(&self, sol: &DdpSolution) -> (DdpSolution, Vec<f64>) {
        let (l, nu, nx) = (self.legs, self.inner.control_dim(), self.inner.state_dim());
        let nu2 = nu + l;
        let n = sol.u.len() / nu2;
        let mut out = sol.clone();
        out.u = vec![0.0; n * nu];
        out.feedforward = vec![0.0; n * nu];
        out.gains = vec![0.0; n * nu * nx];
        let mut legs = Vec::with_capacity(n * 2 * l);
        for k in 0..n {
            self.lumped(
                &sol.u[k * nu2..(k + 1) * nu2],
                &mut out.u[k * nu..(k + 1) * nu],
            );
            if sol.feedforward.len() == n * nu2 {
                let (src, dst) = (
                    &sol.feedforward[k * nu2..(k + 1) * nu2],
                    &mut out.feedforward[k * nu..(k + 1) * nu],
                );
                self.lumped(src, dst);
            }
            if sol.gains.len() == n * nu2 * nx {
                for i in 0..nu {
                    // row i of the lumped gain: the sum of the rows it adds up
                    let rows: Vec<usize> = if i < l { vec![i, l + i] } else { vec![l + i] };
                    for j in 0..nx {
                        out.gains[(k * nu + i) * nx + j] = rows
                            .iter()
                            .map(|&r| sol.gains[(k * nu2 + r) * nx + j])
                            .sum();
                    }
                }
            }
            legs.extend_from_slice(&sol.u[k * nu2..k * nu2 + 2 * l]);
        }
        (out, legs)
    }
}

impl OptimalControlProblem for TwoLegs<'_> {
    type Scratch<T: Scalar> = TwoLegsScratch<T>;

    fn scratch<T: Scalar>(&self) -> TwoLegsScratch<T> {
        TwoLegsScratch {
            inner: self.inner.scratch(),
            u: vec![T::c(0.0); self.inner.control_dim()],
        }
    }
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim() + self.legs
    }
    fn knots(&self) -> usize {
        self.inner.knots()
    }
    fn running_dim(&self) -> usize {
        self.inner.running_dim() + 2 * self.legs
    }
    fn terminal_dim(&self) -> usize {
        self.inner.terminal_dim()
    }
    fn constraint_dim(&self) -> usize {
        self.inner.constraint_dim()
    }
    fn dynamics<T: Scalar>(
        &self,
        s: &mut TwoLegsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
    ) {
        self.lumped(u, &mut s.u);
        self.inner.dynamics(&mut s.inner, k, x, &s.u, next);
    }
    fn running<T: Scalar>(
        &self,
        s: &mut TwoLegsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        r: &mut [T],
    ) {
        self.lumped(u, &mut s.u);
        let nr = self.inner.running_dim();
        self.inner.running(&mut s.inner, k, x, &s.u, &mut r[..nr]);
        r[nr..].copy_from_slice(&u[..2 * self.legs]);
    }
    fn dynamics_and_running<T: Scalar>(
        &self,
        s: &mut TwoLegsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
        r: &mut [T],
    ) {
        self.lumped(u, &mut s.u);
        let nr = self.inner.running_dim();
        self.inner
            .dynamics_and_running(&mut s.inner, k, x, &s.u, next, &mut r[..nr]);
        r[nr..].copy_from_slice(&u[..2 * self.legs]);
    }
    fn running_weights(&self, k: usize, w: &mut [f64]) {
        let nr = self.inner.running_dim();
        self.inner.running_weights(k, &mut w[..nr]);
        let l = self.legs;
        // 2 w per leg: an even split costs what the lumped torque did
        let mut per_leg = vec![0.0; l];
        for r in &self.replaced {
            for (j, i) in r.clone().enumerate() {
                per_leg[j] += 2.0 * w[i];
                w[i] = 0.0;
            }
        }
        for side in 0..2 {
            w[nr + side * l..nr + (side + 1) * l].copy_from_slice(&per_leg);
        }
    }
    fn terminal<T: Scalar>(&self, s: &mut TwoLegsScratch<T>, x: &[T], r: &mut [T]) {
        self.inner.terminal(&mut s.inner, x, r);
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        self.inner.terminal_weights(w);
    }
    fn constraints<T: Scalar>(&self, s: &mut TwoLegsScratch<T>, k: usize, x: &[T], g: &mut [T]) {
        self.inner.constraints(&mut s.inner, k, x, g);
    }
    /// The lumped problem's path, where it takes it
    /// ([`StsProblem::uses_exact_dynamics_jacobians`]).
    fn knot_derivatives(
        &self,
        s: &mut TwoLegsScratch<D>,
        k: usize,
        z: &[f64],
        val: &mut [f64],
        jac: &mut [f64],
    ) -> bool {
        self.inner.uses_exact_dynamics_jacobians()
            && self.knot_derivatives_exact_dynamics(s, k, z, val, jac)
    }
    fn control_bounds(&self, k: usize, lower: &mut [f64], upper: &mut [f64]) {
        let (l, nu) = (self.legs, self.inner.control_dim());
        let (mut lo, mut hi) = (vec![0.0; nu], vec![0.0; nu]);
        self.inner.control_bounds(k, &mut lo, &mut hi);
        for side in 0..2 {
            lower[side * l..(side + 1) * l].copy_from_slice(&self.lower[side]);
            upper[side * l..(side + 1) * l].copy_from_slice(&self.upper[side]);
        }
        lower[2 * l..].copy_from_slice(&lo[l..]);
        upper[2 * l..].copy_from_slice(&hi[l..]);
    }
}
