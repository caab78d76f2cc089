//! Seed 003's sit-to-stand optimal control problem (eq. 6 and Appendix A), as an
//! [`OptimalControlProblem`] for the DDP solver.
//!
//! State `x = [q, q̇, τ₋, (q̈₋)]`: joint angles and rates, the torque applied at the
//! previous knot (so that the torque change `(τ − τ₋)/Δt` is a function of the knot
//! and the torque limits stay exact box limits on the control), and, for the true
//! jerk, the previous acceleration. Control `u = [τ, F]`: human joint torques and,
//! when assisted, the assistive wrench `(F_x, F_y, M_z)` at a point of the body.
//!
//! Every term is a weighted squared residual, the running ones times Δt (eq. 9).
//! Where the paper is loose this is what is built (docs/reproduction.md gives why):
//! the ZMP window is a one-sided hinge, zero inside the base of support; the ZMP is
//! that of a foot welded to the floor, from the whole body's ground reaction with
//! the foot's weight and the assistive wrench; C2 is `|q̈|²` as printed or, as an
//! option, the true jerk; joint limits are hinges (W5) and, optionally, hard
//! constraints for the augmented-Lagrangian loop.

use crate::dynamics::{self, Data, ExternalForce};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::solvers::ddp::OptimalControlProblem;

/// Time discretisation of `M q̈ + h = τ + Jᵀ F` over one knot, control held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// `q⁺ = q + Δt q̇`, `q̇⁺ = q̇ + Δt q̈` (the paper's).
    Euler,
    /// `q̇⁺ = q̇ + Δt q̈`, `q⁺ = q + Δt q̇⁺` (symplectic).
    SemiImplicitEuler,
    /// Classical Runge-Kutta, four forward dynamics per knot.
    Rk4,
}

/// What C2 penalises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothnessTerm {
    /// `|q̈|²`, as the paper prints it (it calls it jerk).
    Acceleration,
    /// The true jerk `|(q̈ − q̈₋)/Δt|²`.
    Jerk,
}

/// An assistive wrench applied to one body at one point, world axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Assist {
    pub body: usize,
    /// Point of application in the body frame (m).
    pub point: [f64; 2],
    /// W6 for `(F_x, F_y, M_z)`.
    pub weights: [f64; 3],
    pub lower: [f64; 3],
    pub upper: [f64; 3],
}

/// A box a point of a body must stay in (world axes): the reachable handle
/// positions of an assistive robot, for the hands that hold its handles.
#[derive(Clone, Debug, PartialEq)]
pub struct Workspace {
    pub body: usize,
    pub point: [f64; 2],
    pub lower: [f64; 2],
    pub upper: [f64; 2],
}

/// Every setting of the problem.
#[derive(Clone, Debug)]
pub struct StsProblem {
    pub model: Model,
    pub dt: f64,
    pub knots: usize,
    pub integrator: Integrator,
    pub smoothness: SmoothnessTerm,
    /// Floor height `y` (m) and the ZMP window `[p_min, p_max]` along x (m).
    pub ground_y: f64,
    pub zmp_window: [f64; 2],
    /// CoM target `p_com^tar` (m).
    pub com_target: [f64; 2],
    /// W1 (ZMP), W2, W3, W4 (per joint), W5 (limits), W_f1, W_f2.
    pub w_zmp: f64,
    pub w_smooth: Vec<f64>,
    pub w_torque_rate: Vec<f64>,
    pub w_effort: Vec<f64>,
    pub w_limits: f64,
    pub w_final_com: f64,
    pub w_final_velocity: f64,
    /// Quadratic regularisation of `q` toward `q_ref` (running and terminal) and of `τ`.
    pub q_ref: Vec<f64>,
    pub w_q_ref: f64,
    pub w_q_ref_final: f64,
    pub w_tau_reg: f64,
    /// Joint limits (rad, rad/s).
    pub q_min: Vec<f64>,
    pub q_max: Vec<f64>,
    pub v_min: Vec<f64>,
    pub v_max: Vec<f64>,
    /// Also impose the joint limits as hard constraints (augmented Lagrangian).
    pub hard_limits: bool,
    pub tau_min: Vec<f64>,
    pub tau_max: Vec<f64>,
    /// Whether the torque change at the first knot is penalised (τ(0) fixed to the
    /// `τ₋` of the initial state) or free.
    pub penalise_first_torque_change: bool,
    pub assist: Option<Assist>,
    /// Hard constraint (augmented Lagrangian) keeping a point inside a box.
    pub workspace: Option<Workspace>,
    /// Smallest vertical ground force (N) used in the ZMP quotient: when the floor
    /// barely carries the body (a lift), the ZMP is taken with this force instead.
    pub min_vertical_force: f64,
}

/// Per-thread scratch.
pub struct StsScratch<T> {
    data: Data<T>,
    q: Vec<T>,
    v: Vec<T>,
    qdd: Vec<T>,
    /// RK4 stage accelerations and velocities.
    ka: [Vec<T>; 4],
    kv: [Vec<T>; 4],
}

impl StsProblem {
    pub fn nq(&self) -> usize {
        self.model.nq
    }
    fn nf(&self) -> usize {
        if self.assist.is_some() { 3 } else { 0 }
    }
    fn jerk(&self) -> bool {
        self.smoothness == SmoothnessTerm::Jerk
    }

    /// Layout of the state: `(q, v, τ₋, q̈₋)` offsets.
    pub fn state_layout(&self) -> [usize; 4] {
        let n = self.nq();
        [0, n, 2 * n, 3 * n]
    }

    /// The initial state: at rest in pose `q0`, with `τ₋` gravity compensation.
    pub fn initial_state(&self, q0: &[f64]) -> Vec<f64> {
        let n = self.nq();
        let mut data = Data::new(&self.model);
        let g = dynamics::gravity_torques(&self.model, &mut data, q0).to_vec();
        let mut x = vec![0.0; self.state_dim()];
        x[..n].copy_from_slice(q0);
        x[2 * n..3 * n].copy_from_slice(&g);
        x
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
        let g = dynamics::gravity_torques(&self.model, &mut data, q0).to_vec();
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

    fn fext<T: Scalar>(&self, u: &[T]) -> Option<ExternalForce<T>> {
        let n = self.nq();
        self.assist.as_ref().map(|a| ExternalForce {
            body: a.body,
            point: a.point,
            force: [u[n], u[n + 1]],
            moment: u[n + 2],
        })
    }

    /// `q̈` at `(q, v)` under control `u`, into `s.qdd`.
    fn accel<T: Scalar>(&self, s: &mut StsScratch<T>, q: &[T], v: &[T], u: &[T]) {
        let n = self.nq();
        let f = self.fext(u);
        let fext: &[ExternalForce<T>] = match &f {
            Some(f) => std::slice::from_ref(f),
            None => &[],
        };
        match dynamics::forward_dynamics(&self.model, &mut s.data, q, v, &u[..n], fext) {
            Ok(a) => s.qdd.copy_from_slice(a),
            Err(_) => s.qdd.iter_mut().for_each(|a| *a = T::c(f64::NAN)),
        }
    }

    /// The ZMP x at `(q, v, q̈)` with the control's wrench (after `accel`).
    pub fn zmp_of<T: Scalar>(&self, s: &mut StsScratch<T>, q: &[T], v: &[T], u: &[T]) -> T {
        let f = self.fext(u);
        let fext: &[ExternalForce<T>] = match &f {
            Some(f) => std::slice::from_ref(f),
            None => &[],
        };
        let qdd = std::mem::take(&mut s.qdd);
        dynamics::rnea_with_fext(&self.model, &mut s.data, q, v, &qdd, fext);
        s.qdd = qdd;
        let g = dynamics::ground_reaction(&self.model, &s.data);
        let fy = if g.fy.val() < self.min_vertical_force {
            T::c(self.min_vertical_force)
        } else {
            g.fy
        };
        (g.n + g.fx * self.ground_y) / fy
    }

    /// Centre of mass of pose `q`.
    pub fn com<T: Scalar>(&self, s: &mut StsScratch<T>, q: &[T]) -> [T; 2] {
        dynamics::forward_kinematics(&self.model, &mut s.data, q);
        dynamics::center_of_mass(&self.model, &s.data)
    }

    /// Index ranges of the running residuals, for reporting each term's share.
    pub fn running_terms(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        let n = self.nq();
        let mut o = 0;
        let mut t = vec![];
        for (name, len) in [
            ("zmp", 2),
            ("smoothness", n),
            ("torque_change", n),
            ("effort", n),
            ("joint_limits", 4 * n),
            ("assist", self.nf()),
            ("regularisation", n + n),
        ] {
            t.push((name, o..o + len));
            o += len;
        }
        t
    }

    /// Index ranges of the terminal residuals.
    pub fn terminal_terms(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        let n = self.nq();
        vec![
            ("final_com", 0..2),
            ("final_velocity", 2..2 + n),
            ("joint_limits", 2 + n..2 + 5 * n),
            ("regularisation", 2 + 5 * n..2 + 6 * n),
        ]
    }

    /// The running residuals once `s.qdd` holds q̈ at this knot.
    fn running_at_qdd<T: Scalar>(&self, s: &mut StsScratch<T>, x: &[T], u: &[T], r: &mut [T]) {
        let n = self.nq();
        let (q, v) = (&x[..n], &x[n..2 * n]);
        let p = self.zmp_of(s, q, v, u);
        let hinge = |e: T| if e.val() > 0.0 { e } else { T::c(0.0) };
        r[0] = hinge(p - self.zmp_window[1]);
        r[1] = hinge(-p + self.zmp_window[0]);
        let mut o = 2;
        for j in 0..n {
            r[o + j] = if self.jerk() {
                (s.qdd[j] - x[3 * n + j]) / self.dt
            } else {
                s.qdd[j]
            };
        }
        o += n;
        for j in 0..n {
            r[o + j] = (u[j] - x[2 * n + j]) / self.dt;
        }
        o += n;
        r[o..o + n].copy_from_slice(&u[..n]);
        o += n;
        self.limit_residuals(q, v, &mut r[o..o + 4 * n]);
        o += 4 * n;
        let nf = self.nf();
        r[o..o + nf].copy_from_slice(&u[n..n + nf]);
        o += self.nf();
        for j in 0..n {
            r[o + j] = q[j] - self.q_ref[j];
            r[o + n + j] = u[j];
        }
    }

    fn limit_residuals<T: Scalar>(&self, q: &[T], v: &[T], r: &mut [T]) {
        let n = self.nq();
        let hinge = |e: T| if e.val() > 0.0 { e } else { T::c(0.0) };
        for j in 0..n {
            r[j] = hinge(q[j] - self.q_max[j]);
            r[n + j] = hinge(-q[j] + self.q_min[j]);
            r[2 * n + j] = hinge(v[j] - self.v_max[j]);
            r[3 * n + j] = hinge(-v[j] + self.v_min[j]);
        }
    }
}

impl OptimalControlProblem for StsProblem {
    type Scratch<T: Scalar> = StsScratch<T>;

    fn scratch<T: Scalar>(&self) -> StsScratch<T> {
        let n = self.nq();
        let z = || vec![T::c(0.0); n];
        StsScratch {
            data: Data::new(&self.model),
            q: z(),
            v: z(),
            qdd: z(),
            ka: [z(), z(), z(), z()],
            kv: [z(), z(), z(), z()],
        }
    }
    fn state_dim(&self) -> usize {
        self.nq() * if self.jerk() { 4 } else { 3 }
    }
    fn control_dim(&self) -> usize {
        self.nq() + self.nf()
    }
    fn knots(&self) -> usize {
        self.knots
    }
    fn running_dim(&self) -> usize {
        let n = self.nq();
        2 + 3 * n + 4 * n + self.nf() + 2 * n
    }
    fn terminal_dim(&self) -> usize {
        2 + 6 * self.nq()
    }
    fn constraint_dim(&self) -> usize {
        let limits = if self.hard_limits { 4 * self.nq() } else { 0 };
        limits + if self.workspace.is_some() { 4 } else { 0 }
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
        self.accel(s, q, v, u);
        match self.integrator {
            Integrator::Euler => {
                for j in 0..n {
                    next[j] = q[j] + v[j] * h;
                    next[n + j] = v[j] + s.qdd[j] * h;
                }
            }
            Integrator::SemiImplicitEuler => {
                for j in 0..n {
                    next[n + j] = v[j] + s.qdd[j] * h;
                    next[j] = q[j] + next[n + j] * h;
                }
            }
            Integrator::Rk4 => {
                // stages with the control held; s.q, s.v hold the stage point
                s.ka[0].copy_from_slice(&s.qdd);
                s.kv[0].copy_from_slice(v);
                for stage in 1..4 {
                    let c = if stage == 3 { h } else { 0.5 * h };
                    for j in 0..n {
                        s.q[j] = q[j] + s.kv[stage - 1][j] * c;
                        s.v[j] = v[j] + s.ka[stage - 1][j] * c;
                    }
                    let (qs, vs) = (std::mem::take(&mut s.q), std::mem::take(&mut s.v));
                    self.accel(s, &qs, &vs, u);
                    s.ka[stage].copy_from_slice(&s.qdd);
                    s.kv[stage].copy_from_slice(&vs);
                    (s.q, s.v) = (qs, vs);
                }
                for j in 0..n {
                    let kv = &s.kv;
                    let ka = &s.ka;
                    next[j] =
                        q[j] + (kv[0][j] + kv[1][j] * 2.0 + kv[2][j] * 2.0 + kv[3][j]) * (h / 6.0);
                    next[n + j] =
                        v[j] + (ka[0][j] + ka[1][j] * 2.0 + ka[2][j] * 2.0 + ka[3][j]) * (h / 6.0);
                }
                // the acceleration at the knot itself, for the jerk memory
                let a0 = std::mem::take(&mut s.ka[0]);
                s.qdd.copy_from_slice(&a0);
                s.ka[0] = a0;
            }
        }
        // memory: the torque applied now, and the acceleration at the knot
        next[2 * n..3 * n].copy_from_slice(&u[..n]);
        if self.jerk() {
            next[3 * n..4 * n].copy_from_slice(&s.qdd);
        }
    }

    fn running<T: Scalar>(&self, s: &mut StsScratch<T>, _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        let n = self.nq();
        self.accel(s, &x[..n], &x[n..2 * n], u);
        self.running_at_qdd(s, x, u, r);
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
        self.running_at_qdd(s, x, u, r);
    }

    fn running_weights(&self, k: usize, w: &mut [f64]) {
        let n = self.nq();
        let dt = self.dt;
        w[0] = self.w_zmp * dt;
        w[1] = self.w_zmp * dt;
        let mut o = 2;
        for j in 0..n {
            // the true jerk needs q̈ of the previous knot: none at the first
            w[o + j] = if self.jerk() && k == 0 {
                0.0
            } else {
                self.w_smooth[j] * dt
            };
            w[o + n + j] = if k == 0 && !self.penalise_first_torque_change {
                0.0
            } else {
                self.w_torque_rate[j] * dt
            };
            w[o + 2 * n + j] = self.w_effort[j] * dt;
        }
        o += 3 * n;
        for i in 0..4 * n {
            w[o + i] = self.w_limits * dt;
        }
        o += 4 * n;
        if let Some(a) = &self.assist {
            for j in 0..3 {
                w[o + j] = a.weights[j] * dt;
            }
            o += 3;
        }
        for j in 0..n {
            w[o + j] = self.w_q_ref * dt;
            w[o + n + j] = self.w_tau_reg * dt;
        }
    }

    fn terminal<T: Scalar>(&self, s: &mut StsScratch<T>, x: &[T], r: &mut [T]) {
        let n = self.nq();
        let (q, v) = (&x[..n], &x[n..2 * n]);
        let c = self.com(s, q);
        r[0] = c[0] - self.com_target[0];
        r[1] = c[1] - self.com_target[1];
        r[2..2 + n].copy_from_slice(v);
        self.limit_residuals(q, v, &mut r[2 + n..2 + 5 * n]);
        for j in 0..n {
            r[2 + 5 * n + j] = q[j] - self.q_ref[j];
        }
    }

    fn terminal_weights(&self, w: &mut [f64]) {
        let n = self.nq();
        w[0] = self.w_final_com;
        w[1] = self.w_final_com;
        for j in 0..n {
            w[2 + j] = self.w_final_velocity;
            w[2 + 5 * n + j] = self.w_q_ref_final;
        }
        for i in 0..4 * n {
            w[2 + n + i] = self.w_limits;
        }
    }

    fn constraints<T: Scalar>(&self, s: &mut StsScratch<T>, _k: usize, x: &[T], g: &mut [T]) {
        let n = self.nq();
        let mut o = 0;
        if self.hard_limits {
            for j in 0..n {
                let (q, v) = (x[j], x[n + j]);
                g[j] = q - self.q_max[j];
                g[n + j] = -q + self.q_min[j];
                g[2 * n + j] = v - self.v_max[j];
                g[3 * n + j] = -v + self.v_min[j];
            }
            o = 4 * n;
        }
        if let Some(w) = &self.workspace {
            dynamics::forward_kinematics(&self.model, &mut s.data, &x[..n]);
            let p = dynamics::point_position(&s.data, w.body, w.point);
            g[o] = p[0] - w.upper[0];
            g[o + 1] = -p[0] + w.lower[0];
            g[o + 2] = p[1] - w.upper[1];
            g[o + 3] = -p[1] + w.lower[1];
        }
    }

    fn control_bounds(&self, _k: usize, lower: &mut [f64], upper: &mut [f64]) {
        let n = self.nq();
        lower[..n].copy_from_slice(&self.tau_min);
        upper[..n].copy_from_slice(&self.tau_max);
        if let Some(a) = &self.assist {
            lower[n..n + 3].copy_from_slice(&a.lower);
            upper[n..n + 3].copy_from_slice(&a.upper);
        }
    }
}
