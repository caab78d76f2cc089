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
use crate::devices::{Actuation, AnyDevice, Device, HandleRobot, JointSpring, PointMotion};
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

mod cost;
mod forward;
mod held;
mod jacobians;
mod layout;
mod ocp;
mod weights;

pub(crate) use weights::StsWeights;

use jacobians::FdJacobians;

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
    /// The body the wrench acts on (index in the model).
    pub body: usize,
    /// Point of application in the body frame (m).
    pub point: [f64; 2],
    /// W6 for `(F_x, F_y, M_z)`.
    pub weights: [f64; 3],
    /// Bounds of `(F_x, F_y, M_z)` (N, N, N·m): box limits on the control.
    pub lower: [f64; 3],
    /// See `lower`.
    pub upper: [f64; 3],
}

/// A box a point of a body must stay in (world axes): the reachable handle
/// positions of an assistive robot, for the hands that hold its handles.
#[derive(Clone, Debug, PartialEq)]
pub struct Workspace {
    /// The body holding the point (index in the model).
    pub body: usize,
    /// The point in that body's frame (m).
    pub point: [f64; 2],
    /// Lower corner of the box (world x, y, m).
    pub lower: [f64; 2],
    /// Upper corner of the box (world x, y, m).
    pub upper: [f64; 2],
}

/// The handle robot's joint ranges and reach as hard constraints on a point of a
/// body (the hands that hold its handles), `margin` (rad) inside each range.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotWorkspace {
    /// The body holding the handle (index in the model).
    pub body: usize,
    /// The handle point in that body's frame (m).
    pub point: [f64; 2],
    /// The robot: its two links and base, whose reach bounds the point.
    pub robot: HandleRobot,
    /// How far inside each joint range the constraint holds (rad).
    pub margin: f64,
}

/// A device the person holds (any [`AnyDevice`]): the interaction wrench at its
/// attachment is in the control (the problem's [`Assist`], set by
/// [`StsProblem::hold_device`]), and its [`Device::hold`] rows on the attachment
/// point are hard constraints at every knot.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldDevice {
    /// The device.
    pub device: AnyDevice,
    /// The human body holding it (index in the model).
    pub body: usize,
    /// The attachment point in that body's frame (m).
    pub point: [f64; 2],
}

/// Device parts in the problem and, for co-design, their parameters as decision
/// variables. The parameter vector is every spring's `[k, q_rest]`, then the
/// robot's `[l₁, l₂, base_x, base_y]` (a held device's are not in it: it is
/// held as given); the default (no parts) is seed 003's problem unchanged.
#[derive(Clone, Debug, Default)]
pub struct StsDesign {
    /// Passive springs in the torque balance: `M q̈ + h = τ_human + τ_spring`.
    pub springs: Vec<JointSpring>,
    /// The handle robot whose workspace constrains the hands, if any.
    pub robot: Option<RobotWorkspace>,
    /// The device the person holds, if any ([`StsProblem::hold_device`]).
    pub held: Option<HeldDevice>,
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
    /// Lower bound of each parameter (physical units, the vector's order).
    pub lower: Vec<f64>,
    /// Upper bound of each parameter; equal to `lower` holds it.
    pub upper: Vec<f64>,
    /// Weight of the quadratic cost on the knot-0 step `Δs₀`.
    pub weight: f64,
}

impl StsDesign {
    /// How many parameters the parts have.
    pub fn len(&self) -> usize {
        2 * self.springs.len() + if self.robot.is_some() { 4 } else { 0 }
    }
    /// True when there are no parts: seed 003's problem as printed.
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
    /// The planar human (and device) chain rooted at the ankle.
    pub model: Model,
    /// Time step between knots Δt (s).
    pub dt: f64,
    /// Number of running knots N; the horizon is N Δt.
    pub knots: usize,
    /// How the dynamics are integrated over one knot.
    pub integrator: Integrator,
    /// What C2 penalises: the printed `|q̈|²` or the true jerk.
    pub smoothness: SmoothnessTerm,
    /// Floor height `y` (m) and the ZMP window `[p_min, p_max]` along x (m).
    pub ground_y: f64,
    /// See `ground_y`: the window the cost keeps the ZMP in, the base of
    /// support less any stated balance margin.
    pub zmp_window: [f64; 2],
    /// The base of support `[p_min, p_max]` along x (m): the foot (or
    /// `ddp.zmp_window`), against which the balance margin is measured.
    pub support: [f64; 2],
    /// CoM target `p_com^tar` (m).
    pub com_target: [f64; 2],
    /// The weights seed 003's cost is composed with (W1…W5, W_f1, W_f2, the
    /// posture and torque regularisations), set up once; read and change them by
    /// Table 2's names with [`StsProblem::weight`] and [`StsProblem::set_weight`].
    pub(crate) weights: StsWeights,
    /// Quadratic regularisation of `q` toward `q_ref` (running and terminal) and of `τ`.
    pub q_ref: Vec<f64>,
    /// Joint limits (rad, rad/s).
    pub q_min: Vec<f64>,
    /// Upper joint-angle limits (rad); `q_min` the lower.
    pub q_max: Vec<f64>,
    /// Lower joint-rate limits (rad/s).
    pub v_min: Vec<f64>,
    /// Upper joint-rate limits (rad/s).
    pub v_max: Vec<f64>,
    /// Also impose the joint limits as hard constraints (augmented Lagrangian).
    pub hard_limits: bool,
    /// Lower torque limits (N·m): box bounds on the control, exact in DDP.
    pub tau_min: Vec<f64>,
    /// Upper torque limits (N·m).
    pub tau_max: Vec<f64>,
    /// Whether the torque change at the first knot is penalised (τ(0) fixed to the
    /// `τ₋` of the initial state) or free.
    pub penalise_first_torque_change: bool,
    /// The assistive wrench in the control, when assisted (seed 003 C6).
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
    /// Drop the seed's eq. 6 and keep only `extra_terms`.
    pub replace_default_cost: bool,
    /// The cost and constraints the settings above describe, composed by
    /// [`StsProblem::build_cost`]: call it again after changing a setting other
    /// than a weight (a weight changes in place, [`StsProblem::set_weight`]).
    pub cost: StsCost,
    /// Device parts (springs, the robot's workspace) and their parameters for
    /// co-design; none by default.
    pub design: StsDesign,
}

/// Seed 003's cost as composed terms: running (times Δt), terminal, and the
/// hard constraints on the states.
#[derive(Clone, Debug, Default)]
pub struct StsCost {
    /// Running terms, evaluated at knots `0..N` and weighted by Δt.
    pub running: CostSum,
    /// Terminal terms, at the final state only.
    pub terminal: CostSum,
    /// Hard inequalities on the states (hard limits, workspace), for the
    /// augmented Lagrangian; the robot's and a held device's rows follow them.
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
