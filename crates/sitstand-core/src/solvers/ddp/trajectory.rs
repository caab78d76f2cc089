//! Rollouts, gaps, costs and constraint violation of whole trajectories.

use super::{Ddp, Lagrangian, OptimalControlProblem};

impl<P: OptimalControlProblem> Ddp<'_, P> {
    /// Roll out `u` from `x0`; returns the states. Fails on a non-finite state.
    pub fn rollout(&self, x0: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        let (nx, nu) = (self.nx, self.nu);
        let mut s = self.problem.scratch::<f64>();
        let mut x = vec![0.0; (self.n + 1) * nx];
        x[..nx].copy_from_slice(x0);
        for k in 0..self.n {
            let (cur, rest) = x.split_at_mut((k + 1) * nx);
            self.problem.dynamics(
                &mut s,
                k,
                &cur[k * nx..],
                &u[k * nu..(k + 1) * nu],
                &mut rest[..nx],
            );
            if rest[..nx].iter().any(|v| !v.is_finite()) {
                return Err(format!("the state became non-finite at knot {}", k + 1));
            }
        }
        Ok(x)
    }

    /// The gaps `f(x_{k−1}, u_{k−1}) − x_k` of a trajectory, `(N + 1) × nx`, the
    /// first zero. Fails on a non-finite state.
    pub(super) fn defects(&self, x: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        let (nx, nu) = (self.nx, self.nu);
        let mut s = self.problem.scratch::<f64>();
        let mut g = vec![0.0; (self.n + 1) * nx];
        for k in 0..self.n {
            let next = &mut g[(k + 1) * nx..(k + 2) * nx];
            self.problem.dynamics(
                &mut s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                next,
            );
            for (i, v) in next.iter_mut().enumerate() {
                *v -= x[(k + 1) * nx + i];
            }
            if next.iter().any(|v| !v.is_finite()) {
                return Err(format!("the state became non-finite at knot {}", k + 1));
            }
        }
        Ok(g)
    }

    /// The cost (without augmented-Lagrangian terms) of rolling `u` out from
    /// `x0`: what a solution's `cost` is, for any controls. At an optimum, its
    /// change with a parameter of the problem at fixed `u` is the optimal cost's
    /// (the envelope theorem; the control bounds are fixed).
    pub fn trajectory_cost(&self, x0: &[f64], u: &[f64]) -> Result<f64, String> {
        let x = self.rollout(x0, u)?;
        let al = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let (plain, _) = self.cost(&x, u, &al);
        Ok(plain)
    }

    /// The cost of a trajectory: (plain cost, augmented-Lagrangian terms).
    pub(super) fn cost(&self, x: &[f64], u: &[f64], al: &Lagrangian) -> (f64, f64) {
        let (nx, nu, p) = (self.nx, self.nu, self.problem);
        let mut s = p.scratch::<f64>();
        let mut r = vec![0.0; self.nr];
        let mut w = vec![0.0; self.nr];
        let mut running = 0.0;
        for k in 0..self.n {
            p.running(
                &mut s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                &mut r,
            );
            p.running_weights(k, &mut w);
            running += (0..self.nr).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        }
        let (fin, aug) = self.final_and_constraint_cost(&mut s, x, al);
        (running + fin, aug)
    }

    /// Terminal cost and augmented-Lagrangian terms of a trajectory.
    pub(super) fn final_and_constraint_cost(
        &self,
        s: &mut P::Scratch<f64>,
        x: &[f64],
        al: &Lagrangian,
    ) -> (f64, f64) {
        let (nx, p) = (self.nx, self.problem);
        let mut r = vec![0.0; self.nt];
        let mut w = vec![0.0; self.nt];
        p.terminal(s, &x[self.n * nx..], &mut r);
        p.terminal_weights(&mut w);
        let fin = (0..self.nt).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        let mut aug = 0.0;
        if self.ng > 0 {
            let mut g = vec![0.0; self.ng];
            for k in 1..=self.n {
                p.constraints(s, k, &x[k * nx..(k + 1) * nx], &mut g);
                for i in 0..self.ng {
                    let lam = al.lambda[k * self.ng + i];
                    let a = (g[i] + lam / al.mu).max(0.0);
                    aug += 0.5 * al.mu * a * a - lam * lam / (2.0 * al.mu);
                }
            }
        }
        (fin, aug)
    }

    /// Largest constraint violation along a trajectory.
    pub fn violation(&self, x: &[f64]) -> f64 {
        if self.ng == 0 {
            return 0.0;
        }
        let mut s = self.problem.scratch::<f64>();
        let mut g = vec![0.0; self.ng];
        let mut v = 0.0f64;
        for k in 1..=self.n {
            self.problem
                .constraints(&mut s, k, &x[k * self.nx..(k + 1) * self.nx], &mut g);
            v = g.iter().fold(v, |a, b| a.max(*b));
        }
        v.max(0.0)
    }
}
