//! What a term sees at one point of a trajectory: the state, the control, the
//! accelerations and the model's scratch, with the kinematics and the inverse
//! dynamics computed once, on the first term that asks for them (Crocoddyl's
//! shared `DataCollectorMultibody`).

use crate::dynamics::{self, Data, ExternalForce, GroundReaction, JointWrench};
use crate::model::Model;
use crate::scalar::Scalar;

/// One knot (DDP) or collocation point (B-spline transcription).
///
/// `tau` holds the joint torques: the control of a shooting problem, the inverse
/// dynamics of a transcription. Quantities a transcription does not have are empty
/// slices (`qdd` at the terminal knot, `tau_prev` outside a shooting problem with
/// torque memory); a term that needs one says so in [`Needs`](super::Needs) and the
/// cost refuses to be built where it is missing.
pub struct Knot<'a, T> {
    /// The planar chain the knot belongs to.
    pub model: &'a Model,
    /// The model's scratch: body poses and joint wrenches once computed.
    pub data: &'a mut Data<T>,
    /// Knot index and time from the start of the horizon (s).
    pub k: usize,
    /// See `k`.
    pub time: f64,
    /// Joint angles, rates and accelerations (rad, rad/s, rad/s²).
    pub q: &'a [T],
    /// See `q`.
    pub v: &'a [T],
    /// See `q`; empty at the terminal knot.
    pub qdd: &'a [T],
    /// Joint torques (N·m) and, in a shooting problem, those of the previous knot.
    pub tau: &'a [T],
    /// See `tau`; empty outside a shooting problem with torque memory.
    pub tau_prev: &'a [T],
    /// Joint accelerations at the previous knot (for the true jerk).
    pub qdd_prev: &'a [T],
    /// Time step between knots (s); the jerk and torque-change terms divide by it.
    pub dt: f64,
    /// The assistive wrench `(F_x, F_y, M_z)` and where it acts, when there is one.
    pub assist: Option<ExternalForce<T>>,
    /// The seat's force on the body, while a seat carries it: part of the inverse
    /// dynamics, so that the ground reaction is the feet's alone.
    pub seat: Option<ExternalForce<T>>,
    kinematics_done: bool,
    dynamics_done: bool,
}

impl<'a, T: Scalar> Knot<'a, T> {
    /// A knot with position, rate and acceleration; the rest empty until set.
    pub fn new(model: &'a Model, data: &'a mut Data<T>, q: &'a [T], v: &'a [T]) -> Self {
        Knot {
            model,
            data,
            k: 0,
            time: 0.0,
            q,
            v,
            qdd: &[],
            tau: &[],
            tau_prev: &[],
            qdd_prev: &[],
            dt: 0.0,
            assist: None,
            seat: None,
            kinematics_done: false,
            dynamics_done: false,
        }
    }

    /// Declares that `data` already holds the kinematics of `q` (and, with
    /// `dynamics`, the inverse dynamics of `(q, v, qdd)` with the assist), so that
    /// terms reuse them.
    pub fn with_computed(mut self, kinematics: bool, dynamics: bool) -> Self {
        self.kinematics_done = kinematics || dynamics;
        self.dynamics_done = dynamics;
        self
    }

    /// Body poses of `q`.
    pub fn kinematics(&mut self) -> &Data<T> {
        if !self.kinematics_done {
            dynamics::forward_kinematics(self.model, self.data, self.q);
            self.kinematics_done = true;
        }
        self.data
    }

    /// Inverse dynamics of `(q, v, qdd)` with the assistive wrench: afterwards the
    /// joint wrenches and the ground reaction are in `data`.
    pub fn inverse_dynamics(&mut self) -> &Data<T> {
        if !self.dynamics_done {
            let mut f = [ExternalForce::none(); 2];
            let mut k = 0;
            for e in [self.assist, self.seat].into_iter().flatten() {
                f[k] = e;
                k += 1;
            }
            dynamics::rnea_with_fext(self.model, self.data, self.q, self.v, self.qdd, &f[..k]);
            self.dynamics_done = true;
            self.kinematics_done = true;
        }
        self.data
    }

    /// Whole-body centre of mass (world x, y; m).
    pub fn com(&mut self) -> [T; 2] {
        let model = self.model;
        dynamics::center_of_mass(model, self.kinematics())
    }

    /// World position of a point fixed in a body (body frame, m).
    pub fn point(&mut self, body: usize, point: [f64; 2]) -> [T; 2] {
        dynamics::point_position(self.kinematics(), body, point)
    }

    /// The wrench the world applies through the root joints (feet on the floor).
    pub fn ground_reaction(&mut self) -> GroundReaction<T> {
        let model = self.model;
        dynamics::ground_reaction(model, self.inverse_dynamics())
    }

    /// The reaction a body receives from its parent through its joint.
    pub fn joint_reaction(&mut self, body: usize) -> JointWrench<T> {
        let model = self.model;
        dynamics::joint_wrench(model, self.inverse_dynamics(), body)
    }
}
