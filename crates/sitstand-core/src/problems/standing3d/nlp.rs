//! [`Standing3dProblem`] as an [`NlpProblem`] for the SQP: seed 001's cost as
//! named terms over the grid, the closure at the collocation points (or the
//! dependent coordinates' bounds), the torque limits and the joint bounds.

use super::*;
use crate::ocp::{ConstraintManager, CostSum, CostTerm, Knot3d, Term3d};

/// The name of C₂'s torque-rate term, which the first grid point lacks.
const TORQUE_RATE: &str = "torque_rate";

impl Standing3dProblem {
    /// Seed 001's cost functional as named terms, in the order of its residual
    /// rows at a grid point: `effort` (C₁'s τᵀE_ττ), `ankle_load` (C₁'s
    /// λ_LᵀE_λλ_L), `ankle_load_rate` (T²C₂'s λ̇_LᵀD_λλ̇_L), `leg_symmetry` (C₃,
    /// intact only) and `torque_rate` (T²C₂'s τ̇ᵀD_ττ̇, from the second grid point).
    /// Table 2's diagonal weights are the element weights and T² the rate terms'
    /// weight; the transcription scales each grid point by Δt/T. A λ weight
    /// missing from `weights` counts as zero.
    pub fn cost(&self) -> CostSum<Term3d> {
        let w = &self.weights;
        let n = self.left_ankle.n_components();
        let tt = self.spline.t1 - self.spline.t0;
        let padded = |v: &[f64]| (0..n).map(|k| v.get(k).copied().unwrap_or(0.0)).collect();
        let mut terms = vec![
            CostTerm::new("effort", Term3d::JointTorques, 1.0)
                .with_element_weights(w.e_tau.to_vec()),
            CostTerm::new("ankle_load", Term3d::AnkleLoad { n }, 1.0)
                .with_element_weights(padded(&w.e_lambda)),
            CostTerm::new("ankle_load_rate", Term3d::AnkleLoadRate { n }, tt * tt)
                .with_element_weights(padded(&w.d_lambda)),
        ];
        if n == 6 {
            terms.push(
                CostTerm::new("leg_symmetry", Term3d::LegSymmetry, 1.0)
                    .with_element_weights(w.s.to_vec()),
            );
        }
        terms.push(
            CostTerm::new(TORQUE_RATE, Term3d::TorqueRate, tt * tt)
                .with_element_weights(w.d_tau.to_vec()),
        );
        let mut cost = CostSum::new();
        for t in terms {
            // Table 2's weights (eqs. 4-11) are finite and not negative
            if let Err(e) = cost.add(t) {
                panic!("standing3d cost: {e}");
            }
        }
        cost
    }

    /// The closure c(q) = 0 of eq. 3 as a named equality, `ankle_closure`: the left
    /// ankle at [`Self::left_ankle_world`]. [`Closure::Collocation`] imposes it at
    /// the collocation points; [`Closure::Exact`] solves it inside [`Self::state`].
    pub fn closure_constraints(&self) -> ConstraintManager<Term3d> {
        let mut c = ConstraintManager::new();
        let target = self.left_ankle_world;
        if let Err(e) = c.add_equality("ankle_closure", Term3d::AnkleClosure { target }) {
            panic!("standing3d closure: {e}");
        }
        c
    }
}

impl NlpProblem for Standing3dProblem {
    type Scratch<T: Scalar> = Data3<T>;
    fn scratch<T: Scalar>(&self) -> Data3<T> {
        Data3::new(&self.chain.model)
    }
    fn n(&self) -> usize {
        self.lambda_offset() + self.left_ankle.n_components() * self.lambda_free()
    }
    fn n_eq(&self) -> usize {
        match self.closure {
            Closure::Collocation => 3 * self.collocation.len(),
            Closure::Exact => 0,
        }
    }
    fn n_ineq(&self) -> usize {
        self.n_ineq_closure() + 2 * self.limited().len() * self.grid.len()
    }
    /// The joint bounds on the control points: a B-spline lies in the convex hull
    /// of its control points, so q(t) keeps them at every t, not only on the grid.
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        let f = self.free();
        for (k, j) in self.splined().into_iter().enumerate() {
            for i in 0..f {
                lo[k * f + i] = self.q_min[j];
                hi[k * f + i] = self.q_max[j];
            }
        }
    }
    fn evaluate<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut r = vec![T::c(0.0); self.n_residuals()];
        self.residuals(d, x, &mut r);
        self.constraints(d, x, ce, ci);
        r.iter().fold(T::c(0.0), |a, v| a + *v * *v)
    }
    fn constraints<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        let (ci, ci_tau) = ci.split_at_mut(self.n_ineq_closure());
        self.torque_rows(d, x, ci_tau);
        if self.closure == Closure::Exact {
            for (k, &t) in self.grid.iter().enumerate() {
                let ([q, ..], _) = self.state(x, t);
                for (i, &j) in DEPENDENT.iter().enumerate() {
                    ci[6 * k + 2 * i] = q[j] - self.q_max[j];
                    ci[6 * k + 2 * i + 1] = -q[j] + self.q_min[j];
                }
            }
            return;
        }
        let closure = self.closure_constraints();
        for (k, &t) in self.collocation.iter().enumerate() {
            let ([q, ..], _) = self.state(x, t);
            let mut knot = Knot3d::new(&self.chain, d, &q);
            knot.k = k;
            let row = &mut ce[3 * k..3 * k + 3];
            closure.equality_values(&mut knot, row);
            // scaled by the free control points' share of q(t) there: near the
            // fixed ends the closure moves little with them, and unscaled rows would
            // take huge multipliers (and a merit function that refuses every step)
            let wk = self.free_share(t);
            let sc = if wk > 1e-6 { 1.0 / wk } else { 1.0 };
            for v in row {
                *v *= sc;
            }
        }
    }
    fn n_residuals(&self) -> usize {
        // the first grid point has no torque rate (no previous point)
        let mut cost = self.cost();
        let all = cost.dim();
        cost.set_active(TORQUE_RATE, false);
        cost.dim() + (self.grid.len() - 1) * all
    }
    fn residuals<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], r: &mut [T]) {
        let g = self.grid.len();
        let tt = self.spline.t1 - self.spline.t0;
        let dt = tt / (g - 1) as f64;
        let nl = self.left_ankle.n_components();
        let mut cost = self.cost();
        let mut prev: Option<[T; 11]> = None;
        let mut o = 0;
        for (k, &t) in self.grid.iter().enumerate() {
            let (qs, [l, ld]) = self.state(x, t);
            let sm = self.dynamics_of(d, &qs, &l);
            cost.set_active(TORQUE_RATE, prev.is_some());
            let mut knot = Knot3d::new(&self.chain, d, &qs[0]);
            knot.k = k;
            knot.dt = dt;
            knot.tau = &sm.tau;
            knot.tau_prev = prev.as_ref().map_or(&[], |p| &p[..]);
            knot.lambda = &l[..nl];
            knot.lambda_rate = &ld[..nl];
            knot.lambda_l = &sm.lambda_l;
            knot.lambda_r = &sm.lambda_r;
            // the grid's quadrature of (1/T)∫: every point weighs Δt/T
            let m = cost.dim();
            cost.weighted_residuals(&mut knot, dt / tt, &mut r[o..o + m]);
            o += m;
            prev = Some(sm.tau);
        }
    }
}
