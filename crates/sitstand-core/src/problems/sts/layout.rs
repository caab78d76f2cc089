//! The state and control layout of seed 003's shooting problem, the design
//! parameters carried in the state, and the initial guesses (rest torques, a
//! standing still start).

use super::*;

impl StsProblem {
    /// Number of joint coordinates of the model.
    pub fn nq(&self) -> usize {
        self.model.nq
    }
    pub(super) fn nf(&self) -> usize {
        if self.assist.is_some() { 3 } else { 0 }
    }
    pub(super) fn jerk(&self) -> bool {
        self.smoothness == SmoothnessTerm::Jerk
    }
    /// The motion's part of the state: `[q, q̇, τ₋, (q̈₋)]`.
    pub(super) fn motion_dim(&self) -> usize {
        self.nq() * if self.jerk() { 4 } else { 3 }
    }
    /// How many design parameters are decision variables (states and controls).
    pub fn design_dim(&self) -> usize {
        if self.design.free.is_some() {
            self.design.len()
        } else {
            0
        }
    }

    /// The design's parameters (physical units) at state `x`, with the design
    /// control `u`'s step added when given: the value the knot's dynamics use.
    pub(super) fn params<T: Scalar>(&self, x: &[T], u: Option<&[T]>) -> Vec<T> {
        match &self.design.free {
            None => self.design.values().into_iter().map(T::c).collect(),
            Some(f) => {
                let (ox, ou) = (self.motion_dim(), self.nq() + self.nf());
                (0..self.design.len())
                    .map(|j| {
                        let s = x[ox + j] + u.map_or(T::c(0.0), |u| u[ou + j]);
                        s * (f.upper[j] - f.lower[j]) + f.lower[j]
                    })
                    .collect()
            }
        }
    }

    /// The design a state holds (physical units): read at the last knot, it is
    /// the design the solution chose.
    pub fn design_at(&self, x: &[f64]) -> Vec<f64> {
        self.params(x, None)
    }

    /// The torque balance's joint torques: the human's `u[..n]` plus the
    /// springs' at the state `x` (the design control's step included).
    pub fn joint_torques(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        let n = self.nq();
        let mut tau = u[..n].to_vec();
        if !self.design.springs.is_empty() {
            let par = self.params(x, Some(u));
            self.add_springs(&x[..n], &par, &mut tau);
        }
        tau
    }

    pub(super) fn add_springs<T: Scalar>(&self, q: &[T], par: &[T], tau: &mut [T]) {
        for (i, s) in self.design.springs.iter().enumerate() {
            tau[s.joint] += JointSpring::torque(q[s.joint], par[2 * i], par[2 * i + 1]);
        }
    }

    /// Layout of the state: `(q, v, τ₋, q̈₋)` offsets.
    pub fn state_layout(&self) -> [usize; 4] {
        let n = self.nq();
        [0, n, 2 * n, 3 * n]
    }

    /// The initial state: at rest in pose `q0`, with `τ₋` the torques that hold it.
    pub fn initial_state(&self, q0: &[f64]) -> Vec<f64> {
        self.initial_state_moving(q0, &vec![0.0; self.nq()])
    }

    /// The initial state in pose `q0` with joint rates `v0`, `τ₋` the torques
    /// that would hold the pose at rest.
    pub fn initial_state_moving(&self, q0: &[f64], v0: &[f64]) -> Vec<f64> {
        let n = self.nq();
        let (g, _) = self.rest_torques(q0);
        let mut x = vec![0.0; self.state_dim()];
        x[..n].copy_from_slice(q0);
        x[n..2 * n].copy_from_slice(v0);
        x[2 * n..3 * n].copy_from_slice(&g);
        if self.design.free.is_some() {
            let m = self.motion_dim();
            x[m..].copy_from_slice(&self.design.scaled(&self.design.values()));
        }
        x
    }

    /// The joint torques that hold pose `q0` at rest, and the seat's vertical
    /// force: gravity compensation without a seat; on a seat, the split of the
    /// weight between seat and joints with the least squared torques (the seat
    /// carries what it can, never pulling), at the seat force the pose's
    /// compression gives no say in: the pose is built for that load.
    pub fn rest_torques(&self, q0: &[f64]) -> (Vec<f64>, f64) {
        let n = self.nq();
        let mut data = Data::new(&self.model);
        let mut g = dynamics::gravity_torques(&self.model, &mut data, q0).to_vec();
        let Some(seat) = &self.seat else {
            return (g, 0.0);
        };
        dynamics::forward_kinematics(&self.model, &mut data, q0);
        let mut jac = vec![0.0; 3 * n];
        dynamics::point_jacobian(&self.model, &data, seat.body, seat.point, &mut jac);
        // g = τ + J_yᵀ F_y: the F_y that minimises |τ|²
        let jy = &jac[2 * n..3 * n];
        let jj: f64 = jy.iter().map(|a| a * a).sum();
        let fy = if jj > 0.0 {
            (jy.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>() / jj).max(0.0)
        } else {
            0.0
        };
        for j in 0..n {
            g[j] -= jy[j] * fy;
        }
        (g, fy)
    }

    /// The paper's first guess: gravity compensation of the initial pose at every
    /// knot. With torque limits the human supplies what the limits allow and, when
    /// assisted, the wrench supplies the rest in the least-squares sense (so that the
    /// first rollout starts by holding the pose, not by collapsing); without
    /// assistance the torques are clamped.
    pub fn initial_controls(&self, q0: &[f64]) -> Vec<f64> {
        let n = self.nq();
        let nu = self.control_dim();
        let mut data = Data::new(&self.model);
        let (mut g, _) = self.rest_torques(q0);
        // a spring holds part of the pose: the human's share is the rest
        if !self.design.springs.is_empty() {
            let mut ts = vec![0.0; n];
            self.add_springs(q0, &self.design.values(), &mut ts);
            for j in 0..n {
                g[j] -= ts[j];
            }
        }
        let mut tau: Vec<f64> = (0..n)
            .map(|j| g[j].clamp(self.tau_min[j], self.tau_max[j]))
            .collect();
        let mut wrench = [0.0; 3];
        if let Some(a) = &self.assist {
            dynamics::forward_kinematics(&self.model, &mut data, q0);
            let mut jac = vec![0.0; 3 * n];
            dynamics::point_jacobian(&self.model, &data, a.body, a.point, &mut jac);
            // columns of the wrench's generalised force: (Fx, Fy, Mz) ↦ J_xᵀ, J_yᵀ, J_ωᵀ
            let col = |c: usize, j: usize| match c {
                0 => jac[n + j],
                1 => jac[2 * n + j],
                _ => jac[j],
            };
            for _ in 0..20 {
                // the joints whose compensation torque is beyond the limits, and by how much
                let ext = |j: usize, w: &[f64; 3]| (0..3).map(|c| col(c, j) * w[c]).sum::<f64>();
                let rows: Vec<(usize, f64)> = (0..n)
                    .filter_map(|j| {
                        let need = g[j] - ext(j, &wrench);
                        let d = need - need.clamp(self.tau_min[j], self.tau_max[j]);
                        (d.abs() > 1e-9).then_some((j, d))
                    })
                    .collect();
                if rows.is_empty() {
                    break;
                }
                // least-squares wrench increment on those rows, lightly regularised
                let mut ata = [0.0; 9];
                let mut atd = [0.0; 3];
                for a_ in 0..3 {
                    for b in 0..3 {
                        ata[a_ * 3 + b] = rows.iter().map(|&(j, _)| col(a_, j) * col(b, j)).sum();
                    }
                    ata[a_ * 3 + a_] += 1e-6;
                    atd[a_] = rows.iter().map(|&(j, d)| col(a_, j) * d).sum();
                }
                let mut f = atd;
                if !crate::dynamics::linalg::lu_solve(&mut ata, 3, &mut f, 1e-14) {
                    break;
                }
                for c in 0..3 {
                    wrench[c] = (wrench[c] + f[c]).clamp(a.lower[c], a.upper[c]);
                }
            }
            tau = (0..n)
                .map(|j| {
                    let ext: f64 = (0..3).map(|c| col(c, j) * wrench[c]).sum();
                    (g[j] - ext).clamp(self.tau_min[j], self.tau_max[j])
                })
                .collect();
        }
        let mut u = vec![0.0; self.knots * nu];
        for k in 0..self.knots {
            u[k * nu..k * nu + n].copy_from_slice(&tau);
            if self.assist.is_some() {
                u[k * nu + n..k * nu + n + 3].copy_from_slice(&wrench);
            }
        }
        u
    }
}
