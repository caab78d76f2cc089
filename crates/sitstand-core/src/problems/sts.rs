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

use crate::devices::handle_robot::workspace_constraints;
use crate::devices::{HandleRobot, JointSpring};
use crate::dynamics::{self, Data, ExternalForce, SeatContact};
use crate::integrators::{Rk4Stages, rk4_second_order};
use crate::model::Model;
use crate::ocp::terms::{
    Acceleration, AssistWrench, Com, Effort, GroundForce, Jerk, JointAngles, JointSpeeds, Point,
    TorqueChange, Zmp,
};
use crate::ocp::{Activation, ConstraintManager, CostSum, CostTerm, Knot, Needs, Stage, Term};
use crate::scalar::Scalar;
use crate::solvers::autodiff::{self, D, W};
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

/// The handle robot's joint ranges and reach as hard constraints on a point of a
/// body (the hands that hold its handles), `margin` (rad) inside each range.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotWorkspace {
    pub body: usize,
    pub point: [f64; 2],
    pub robot: HandleRobot,
    pub margin: f64,
}

/// Device parts in the problem and, for co-design, their parameters as decision
/// variables. The parameter vector is every spring's `[k, q_rest]`, then the
/// robot's `[l₁, l₂, base_x, base_y]`; the default (no parts) is seed 003's
/// problem unchanged.
#[derive(Clone, Debug, Default)]
pub struct StsDesign {
    /// Passive springs in the torque balance: `M q̈ + h = τ_human + τ_spring`.
    pub springs: Vec<JointSpring>,
    pub robot: Option<RobotWorkspace>,
    /// When given, the parameters are decision variables of the same DDP as the
    /// motion (see [`FreeDesign`]).
    pub free: Option<FreeDesign>,
}

/// The parameters as states that the control sets once: the state carries
/// `s = (p − lower)/(upper − lower)` (scaled to `[0, 1]`) with `s⁺ = s + Δs`,
/// the control `Δs` is bounded to `[−s₀, 1 − s₀]` at knot 0 and to zero after,
/// so that the whole horizon sees one design `p = lower + (upper − lower)(s₀ + Δs₀)`,
/// chosen with the motion. `weight` is a small quadratic cost on `Δs₀` that keeps
/// the control Hessian positive definite where the cost is flat in the design
/// (a robot whose parameters only enter constraints). A parameter with
/// `lower == upper` is held.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeDesign {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub weight: f64,
}

impl StsDesign {
    /// How many parameters the parts have.
    pub fn len(&self) -> usize {
        2 * self.springs.len() + if self.robot.is_some() { 4 } else { 0 }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The parts' parameter values (physical units), in the vector's order.
    pub fn values(&self) -> Vec<f64> {
        let mut p = vec![];
        for s in &self.springs {
            p.extend([s.stiffness, s.rest]);
        }
        if let Some(r) = &self.robot {
            let b = r.robot.base();
            p.extend([r.robot.links[0], r.robot.links[1], b[0], b[1]]);
        }
        p
    }
    /// Sets the parts' parameters from a vector in that order.
    pub fn set_values(&mut self, p: &[f64]) {
        for (i, s) in self.springs.iter_mut().enumerate() {
            s.stiffness = p[2 * i];
            s.rest = p[2 * i + 1];
        }
        let o = 2 * self.springs.len();
        if let Some(r) = &mut self.robot {
            r.robot = HandleRobot::from_base([p[o + 2], p[o + 3]], [p[o], p[o + 1]]);
        }
    }
    /// The scaled value `s` of each parameter (0 for a held one).
    pub fn scaled(&self, p: &[f64]) -> Vec<f64> {
        let f = self.free.as_ref().expect("a free design");
        (0..p.len())
            .map(|j| {
                let w = f.upper[j] - f.lower[j];
                if w > 0.0 {
                    (p[j] - f.lower[j]) / w
                } else {
                    0.0
                }
            })
            .collect()
    }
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
    /// A seat the person starts on: a compliant contact pushing on the hips
    /// (`dynamics::SeatContact`), part of the dynamics, so that seat-off is where
    /// its force vanishes.
    pub seat: Option<SeatContact>,
    /// Smallest vertical ground force (N) used in the ZMP quotient: when the floor
    /// barely carries the body (a lift), the ZMP is taken with this force instead.
    pub min_vertical_force: f64,
    /// Terms a user adds to (or, with `replace_default_cost`, puts in place of)
    /// the seed's cost, running or terminal.
    pub extra_terms: Vec<(Stage, CostTerm)>,
    pub replace_default_cost: bool,
    /// The cost and constraints the settings above describe, composed by
    /// [`StsProblem::build_cost`]: call it again after changing a setting.
    pub cost: StsCost,
    /// Device parts (springs, the robot's workspace) and their parameters for
    /// co-design; none by default.
    pub design: StsDesign,
}

/// Seed 003's cost as composed terms: running (times Δt), terminal, and the
/// hard constraints on the states.
#[derive(Clone, Debug, Default)]
pub struct StsCost {
    pub running: CostSum,
    pub terminal: CostSum,
    pub constraints: ConstraintManager,
}

/// Per-thread scratch.
pub struct StsScratch<T> {
    data: Data<T>,
    qdd: Vec<T>,
    /// RK4 stages (the shared integrator's, allocated once).
    rk4: Rk4Stages<T>,
    /// The forward dynamics' exact Jacobians for a knot's dual pass
    /// ([`StsProblem::jacobian_with_exact_dynamics`]); created on first use.
    fd: Option<Box<FdJacobians>>,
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
    /// The motion's part of the state: `[q, q̇, τ₋, (q̈₋)]`.
    fn motion_dim(&self) -> usize {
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
    fn params<T: Scalar>(&self, x: &[T], u: Option<&[T]>) -> Vec<T> {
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

    fn add_springs<T: Scalar>(&self, q: &[T], par: &[T], tau: &mut [T]) {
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

    fn fext<T: Scalar>(&self, u: &[T]) -> Option<ExternalForce<T>> {
        let n = self.nq();
        self.assist.as_ref().map(|a| ExternalForce {
            body: a.body,
            point: a.point,
            force: [u[n], u[n + 1]],
            moment: u[n + 2],
        })
    }

    /// `q̈` at state `x` under control `u`, into `s.qdd`.
    fn accel<T: Scalar>(&self, s: &mut StsScratch<T>, x: &[T], u: &[T]) {
        let n = self.nq();
        let par = self.spring_params(x, u);
        let (q, v) = (&x[..n], &x[n..2 * n]);
        match s.fd.as_deref_mut().filter(|f| f.on) {
            Some(f) => self.accel_by_jacobian(f, q, v, u, &mut s.qdd),
            None => self.accel_into(&mut s.data, q, v, u, &par, &mut s.qdd),
        }
    }

    /// The parameters the springs need (none without springs: the seed's
    /// problem allocates nothing more).
    fn spring_params<T: Scalar>(&self, x: &[T], u: &[T]) -> Vec<T> {
        if self.design.springs.is_empty() {
            vec![]
        } else {
            self.params(x, Some(u))
        }
    }

    /// The seat's force at `(q, v)`, when there is a seat.
    pub fn seat_force<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
    ) -> Option<ExternalForce<T>> {
        self.seat
            .as_ref()
            .map(|s| s.external(&self.model, data, q, v))
    }

    /// The external forces at `(q, v)` under control `u`: the assist, then the
    /// seat; `(forces, how many)`, on the stack.
    fn externals<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
        u: &[T],
    ) -> ([ExternalForce<T>; 2], usize) {
        let mut f = [ExternalForce::none(); 2];
        let mut k = 0;
        for e in [self.fext(u), self.seat_force(data, q, v)]
            .into_iter()
            .flatten()
        {
            f[k] = e;
            k += 1;
        }
        (f, k)
    }

    /// `q̈` into `out`; NaN where the mass matrix is singular, so that the
    /// solver's line search rejects the step instead of the problem panicking.
    /// (During a knot's dual pass with [`StsProblem::jacobian_with_exact_dynamics`] the
    /// callers take `accel_by_jacobian` instead.)
    fn accel_into<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
        u: &[T],
        par: &[T],
        out: &mut [T],
    ) {
        let n = self.nq();
        let (f, k) = self.externals(data, q, v, u);
        let fext = &f[..k];
        let with_springs;
        let tau = if self.design.springs.is_empty() {
            &u[..n]
        } else {
            let mut t = u[..n].to_vec();
            self.add_springs(q, par, &mut t);
            with_springs = t;
            &with_springs[..]
        };
        match dynamics::forward_dynamics(&self.model, data, q, v, tau, fext) {
            Ok(a) => out.copy_from_slice(a),
            Err(_) => out.iter_mut().for_each(|a| *a = T::c(f64::NAN)),
        }
    }

    /// Centre of mass of pose `q`.
    pub fn com<T: Scalar>(&self, s: &mut StsScratch<T>, q: &[T]) -> [T; 2] {
        dynamics::forward_kinematics(&self.model, &mut s.data, q);
        dynamics::center_of_mass(&self.model, &s.data)
    }

    /// What a running knot of this problem provides to its terms.
    pub fn running_provides(&self) -> Needs {
        Needs {
            acceleration: true,
            torque: true,
            torque_memory: true,
            acceleration_memory: self.jerk(),
            assist: self.assist.is_some(),
        }
    }

    /// Composes [`StsProblem::cost`] from the settings: seed 003's eq. 6 (unless
    /// `replace_default_cost`), then the user's terms. The terms are stacked in a
    /// fixed order, so the residual vector, and with it every sum the solver
    /// forms, is the same on every run.
    pub fn build_cost(&mut self) -> Result<(), String> {
        let mut cost = StsCost::default();
        if !self.replace_default_cost {
            self.default_running(&mut cost.running)?;
            self.default_terminal(&mut cost.terminal)?;
        }
        for (stage, term) in &self.extra_terms {
            match stage {
                Stage::Running => cost.running.add(term.clone())?,
                Stage::Terminal => cost.terminal.add(term.clone())?,
            }
        }
        cost.running
            .check_needs(self.running_provides(), "running")?;
        cost.terminal.check_needs(Needs::STATE, "terminal")?;
        self.constraints(&mut cost.constraints)?;
        self.cost = cost;
        Ok(())
    }

    fn limit_terms(&self) -> [(&'static str, Term, Activation); 2] {
        let n = self.nq();
        [
            (
                "joint_limits",
                Term::JointAngles(JointAngles {
                    reference: vec![0.0; n],
                }),
                Activation::Box {
                    lower: self.q_min.clone(),
                    upper: self.q_max.clone(),
                },
            ),
            (
                "speed_limits",
                Term::JointSpeeds(JointSpeeds { nq: n }),
                Activation::Box {
                    lower: self.v_min.clone(),
                    upper: self.v_max.clone(),
                },
            ),
        ]
    }

    fn default_running(&self, c: &mut CostSum) -> Result<(), String> {
        let n = self.nq();
        let zmp = Term::Zmp(Zmp {
            ground_y: self.ground_y,
            min_vertical_force: self.min_vertical_force,
        });
        let window = Activation::Box {
            lower: vec![self.zmp_window[0]],
            upper: vec![self.zmp_window[1]],
        };
        c.add(CostTerm::new("zmp", zmp, self.w_zmp).with_activation(window))?;
        let smooth = if self.jerk() {
            Term::Jerk(Jerk { nq: n })
        } else {
            Term::Acceleration(Acceleration { nq: n })
        };
        let first = usize::from(self.jerk());
        c.add(
            CostTerm::new("smoothness", smooth, 1.0)
                .with_element_weights(self.w_smooth.clone())
                .from_knot(first),
        )?;
        let first = usize::from(!self.penalise_first_torque_change);
        c.add(
            CostTerm::new(
                "torque_change",
                Term::TorqueChange(TorqueChange { nq: n }),
                1.0,
            )
            .with_element_weights(self.w_torque_rate.clone())
            .from_knot(first),
        )?;
        c.add(
            CostTerm::new("effort", Term::Effort(Effort { nq: n }), 1.0)
                .with_element_weights(self.w_effort.clone()),
        )?;
        for (name, term, bound) in self.limit_terms() {
            c.add(CostTerm::new(name, term, self.w_limits).with_activation(bound))?;
        }
        if let Some(a) = &self.assist {
            c.add(
                CostTerm::new("assist", Term::AssistWrench(AssistWrench), 1.0)
                    .with_element_weights(a.weights.to_vec()),
            )?;
        }
        let posture = Term::JointAngles(JointAngles {
            reference: self.q_ref.clone(),
        });
        c.add(CostTerm::new("posture", posture, self.w_q_ref))?;
        let reg = Term::Effort(Effort { nq: n });
        c.add(CostTerm::new("torque_regularisation", reg, self.w_tau_reg))?;
        if self.seat.is_some() {
            self.seated_balance(c)?;
        }
        Ok(())
    }

    /// Balance where the motion starts on a seat: the seed's W1 is a preference,
    /// set for a start already over the feet; from a chair it lets the optimum
    /// rise with the ZMP far behind the heel (the welded foot pulling on the
    /// floor). Here the support is a limit, weighted like the joint limits (W5):
    /// the ZMP inside the foot's window, and the floor pushing, never pulling.
    fn seated_balance(&self, c: &mut CostSum) -> Result<(), String> {
        let zmp = Term::Zmp(Zmp {
            ground_y: self.ground_y,
            min_vertical_force: self.min_vertical_force,
        });
        let window = Activation::Box {
            lower: vec![self.zmp_window[0]],
            upper: vec![self.zmp_window[1]],
        };
        c.add(CostTerm::new("support_zmp", zmp, self.w_limits * 100.0).with_activation(window))?;
        let body_weight = self.model.total_mass() * self.model.gravity;
        let push = Term::GroundForce(GroundForce {
            share: 0.0,
            body_weight,
        });
        c.add(
            CostTerm::new("support_push", push, self.w_limits * 100.0)
                .with_activation(Activation::HingeBelow(vec![0.0])),
        )
    }

    fn default_terminal(&self, c: &mut CostSum) -> Result<(), String> {
        let n = self.nq();
        let com = Term::Com(Com {
            target: self.com_target,
        });
        c.add(CostTerm::new("final_com", com, self.w_final_com))?;
        let rest = Term::JointSpeeds(JointSpeeds { nq: n });
        c.add(CostTerm::new("final_velocity", rest, self.w_final_velocity))?;
        for (name, term, bound) in self.limit_terms() {
            c.add(CostTerm::new(name, term, self.w_limits).with_activation(bound))?;
        }
        let posture = Term::JointAngles(JointAngles {
            reference: self.q_ref.clone(),
        });
        c.add(CostTerm::new("posture", posture, self.w_q_ref_final))
    }

    fn constraints(&self, c: &mut ConstraintManager) -> Result<(), String> {
        if self.hard_limits {
            for (name, term, bound) in self.limit_terms() {
                c.add(name, term, bound)?;
            }
        }
        if let Some(w) = &self.workspace {
            // one box per axis, x then y, so that each coordinate's two bounds
            // are neighbours in g
            for (axis, name) in ["workspace_x", "workspace_y"].into_iter().enumerate() {
                let p = Term::Point(Point {
                    body: w.body,
                    point: w.point,
                    target: [0.0, 0.0],
                    axis: Some(axis),
                });
                let bound = Activation::Box {
                    lower: vec![w.lower[axis]],
                    upper: vec![w.upper[axis]],
                };
                c.add(name, p, bound)?;
            }
        }
        Ok(())
    }

    /// The running residuals once `s.qdd` holds q̈ at this knot.
    fn running_at_qdd<T: Scalar>(
        &self,
        s: &mut StsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        r: &mut [T],
    ) {
        let n = self.nq();
        let mut knot = Knot::new(&self.model, &mut s.data, &x[..n], &x[n..2 * n]);
        knot.k = k;
        knot.time = k as f64 * self.dt;
        knot.dt = self.dt;
        knot.qdd = &s.qdd;
        knot.tau = &u[..n];
        knot.tau_prev = &x[2 * n..3 * n];
        if self.jerk() {
            knot.qdd_prev = &x[3 * n..4 * n];
        }
        knot.assist = self.fext(u);
        knot.seat = self.seat_force(knot.data, &x[..n], &x[n..2 * n]);
        let d = self.cost.running.dim();
        self.cost.running.residuals(&mut knot, &mut r[..d]);
        // the design's step, weighted at knot 0 only (zero after by its bounds)
        let (o, m) = (n + self.nf(), self.design_dim());
        r[d..d + m].copy_from_slice(&u[o..o + m]);
    }

    /// The robot's workspace rows at state `x` into `g`: inactive (−1) at knot 0
    /// of a free design, whose state there still holds the start design (the
    /// design control acts from knot 0 on; knot 1 holds the same pose under the
    /// explicit Euler step from rest).
    fn robot_constraints<T: Scalar>(&self, knot: &mut Knot<T>, x: &[T], g: &mut [T]) {
        let Some(w) = &self.design.robot else {
            return;
        };
        if knot.k == 0 && self.design.free.is_some() {
            g.iter_mut().for_each(|v| *v = T::c(-1.0));
            return;
        }
        let par = self.params(x, None);
        let o = 2 * self.design.springs.len();
        let p = knot.point(w.body, w.point);
        let l = [par[o], par[o + 1]];
        let base = [par[o + 2], par[o + 3]];
        workspace_constraints(p, l, base, w.margin, g);
    }
}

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
        self.cost.constraints.dim() + if self.design.robot.is_some() { 4 } else { 0 }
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
        self.robot_constraints(&mut knot, x, &mut g[d..]);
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

/// The forward dynamics `q̈ = FD(q, v, τ, F)` of one stage, its value and exact
/// Jacobian with respect to `(q, v, τ, F)` (`nq × (3 nq + nf)`, row-major).
struct StageJacobian {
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
struct FdJacobians {
    /// Switched on only for the dual pass of [`StsProblem::jacobian_with_exact_dynamics`].
    on: bool,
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
    /// taken from its exact Jacobian ([`FdJacobians`]). `inner` finds this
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
    fn accel_by_jacobian<T: Scalar>(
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
    fn accel_by_jacobian_wide<T: Scalar>(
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
    fn stage_jacobian(&self, f: &mut FdJacobians, at: Vec<f64>) -> StageJacobian {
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
    fn rnea_derivatives_at(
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
    fn dual_rnea_derivatives(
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
    fn finish_stage_jacobian(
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
