//! [`StsProblem`] as an [`OptimalControlProblem`] for the DDP solver: the knot
//! dynamics, the running and terminal residuals with their weights, the
//! constraints and the control bounds.

use super::*;

impl OptimalControlProblem for StsProblem {
    type Scratch<T: Scalar> = StsScratch<T>;

    fn scratch<T: Scalar>(&self) -> StsScratch<T> {
        let n = self.nq();
        let z = || vec![T::c(0.0); n];
        StsScratch {
            data: Data::new(&self.model),
            qdd: z(),
            rk4: Rk4Stages::new(n),
            fd: None,
        }
    }
    fn state_dim(&self) -> usize {
        self.motion_dim() + self.design_dim()
    }
    fn control_dim(&self) -> usize {
        self.nq() + self.nf() + self.design_dim()
    }
    fn knots(&self) -> usize {
        self.knots
    }
    fn running_dim(&self) -> usize {
        self.cost.running.dim() + self.design_dim()
    }
    fn terminal_dim(&self) -> usize {
        self.cost.terminal.dim()
    }
    fn constraint_dim(&self) -> usize {
        self.cost.constraints.dim() + self.robot_rows() + self.held_rows()
    }

    fn dynamics<T: Scalar>(
        &self,
        s: &mut StsScratch<T>,
        _k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
    ) {
        let n = self.nq();
        let h = self.dt;
        let (q, v) = (&x[..n], &x[n..2 * n]);
        match self.integrator {
            Integrator::Euler => {
                self.accel(s, x, u);
                for j in 0..n {
                    next[j] = q[j] + v[j] * h;
                    next[n + j] = v[j] + s.qdd[j] * h;
                }
            }
            Integrator::SemiImplicitEuler => {
                self.accel(s, x, u);
                for j in 0..n {
                    next[n + j] = v[j] + s.qdd[j] * h;
                    next[j] = q[j] + next[n + j] * h;
                }
            }
            Integrator::Rk4 => {
                // the control held over the step; the stages live in the scratch
                let mut stages = std::mem::take(&mut s.rk4);
                let par = self.spring_params(x, u);
                let (data, fd) = (&mut s.data, &mut s.fd);
                let (qn, vn) = next[..2 * n].split_at_mut(n);
                let step = |qs: &[T], vs: &[T], a: &mut [T]| {
                    match fd.as_deref_mut().filter(|f| f.on) {
                        Some(f) => self.accel_by_jacobian(f, qs, vs, u, a),
                        None => self.accel_into(data, qs, vs, u, &par, a),
                    }
                    Ok::<(), ()>(())
                };
                let _ = rk4_second_order(h, q, v, &mut stages, step, qn, vn);
                // the acceleration at the knot itself, for the running cost and
                // the jerk memory
                s.qdd.copy_from_slice(stages.acceleration(0));
                s.rk4 = stages;
            }
        }
        // memory: the torque applied now, and the acceleration at the knot
        next[2 * n..3 * n].copy_from_slice(&u[..n]);
        if self.jerk() {
            next[3 * n..4 * n].copy_from_slice(&s.qdd);
        }
        let (ox, ou) = (self.motion_dim(), n + self.nf());
        for j in 0..self.design_dim() {
            next[ox + j] = x[ox + j] + u[ou + j];
        }
    }

    fn running<T: Scalar>(&self, s: &mut StsScratch<T>, k: usize, x: &[T], u: &[T], r: &mut [T]) {
        self.accel(s, x, u);
        self.running_at_qdd(s, k, x, u, r);
    }

    fn dynamics_and_running<T: Scalar>(
        &self,
        s: &mut StsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
        r: &mut [T],
    ) {
        // the dynamics leave q̈ at the knot in s.qdd: one forward dynamics for both
        self.dynamics(s, k, x, u, next);
        self.running_at_qdd(s, k, x, u, r);
    }

    fn running_weights(&self, k: usize, w: &mut [f64]) {
        let d = self.cost.running.dim();
        self.cost.running.weights(k, self.dt, &mut w[..d]);
        if let Some(f) = &self.design.free {
            let wk = if k == 0 { f.weight } else { 0.0 };
            w[d..].iter_mut().for_each(|v| *v = wk);
        }
    }

    fn terminal<T: Scalar>(&self, s: &mut StsScratch<T>, x: &[T], r: &mut [T]) {
        let n = self.nq();
        let mut knot = Knot::new(&self.model, &mut s.data, &x[..n], &x[n..2 * n]);
        knot.k = self.knots;
        knot.time = self.knots as f64 * self.dt;
        knot.dt = self.dt;
        self.cost.terminal.residuals(&mut knot, r);
    }

    fn terminal_weights(&self, w: &mut [f64]) {
        self.cost.terminal.weights(self.knots, 1.0, w);
    }

    fn constraints<T: Scalar>(&self, s: &mut StsScratch<T>, k: usize, x: &[T], g: &mut [T]) {
        let n = self.nq();
        let mut knot = Knot::new(&self.model, &mut s.data, &x[..n], &x[n..2 * n]);
        knot.k = k;
        knot.time = k as f64 * self.dt;
        knot.dt = self.dt;
        let d = self.cost.constraints.dim();
        self.cost.constraints.values(&mut knot, &mut g[..d]);
        let r = d + self.robot_rows();
        self.robot_constraints(&mut knot, x, &mut g[d..r]);
        self.held_constraints(&mut knot, &mut g[r..]);
    }

    /// The dual pass with the forward dynamics from their exact Jacobians
    /// ([`StsProblem::knot_derivatives_exact_dynamics`]) where
    /// [`StsProblem::uses_exact_dynamics_jacobians`]; the dual path elsewhere.
    fn knot_derivatives(
        &self,
        s: &mut StsScratch<D>,
        k: usize,
        z: &[f64],
        val: &mut [f64],
        jac: &mut [f64],
    ) -> bool {
        self.uses_exact_dynamics_jacobians()
            && self.knot_derivatives_exact_dynamics(s, k, z, val, jac)
    }

    fn control_bounds(&self, k: usize, lower: &mut [f64], upper: &mut [f64]) {
        let n = self.nq();
        lower[..n].copy_from_slice(&self.tau_min);
        upper[..n].copy_from_slice(&self.tau_max);
        if let Some(a) = &self.assist {
            lower[n..n + 3].copy_from_slice(&a.lower);
            upper[n..n + 3].copy_from_slice(&a.upper);
        }
        // the design moves at knot 0 only, within its bounds
        if self.design.free.is_some() {
            let o = n + self.nf();
            let s0 = self.design.scaled(&self.design.values());
            for j in 0..s0.len() {
                let (lo, hi) = if k == 0 {
                    (-s0[j], 1.0 - s0[j])
                } else {
                    (0.0, 0.0)
                };
                lower[o + j] = lo;
                upper[o + j] = hi;
            }
        }
    }
}
