//! Rigid-body dynamics algorithms for planar trees, as free functions named as in
//! the literature (`rnea`, `crba`, `forward_dynamics`), generic over the scalar.
//!
//! Every function takes the immutable [`Model`] and a mutable [`Data`] created once
//! from it; the hot paths write into `Data` and never allocate.

mod constraints;
mod contact;
mod crba;
mod derivatives;
mod energy;
mod kinematics;
pub mod linalg;
mod rnea;
mod rnea_derivatives;
pub mod spatial3d;
pub mod three_link;
mod zmp;

pub use constraints::{
    Constraint, ConstraintData, ConstraintSet, DynamicsInputs, constrained_forward_dynamics,
};
pub use contact::SeatContact;
pub use crba::{crba, mass_matrix};
pub use derivatives::{DynamicsDerivatives, fd_jacobian};
pub use energy::{kinetic_energy, mechanical_energy, potential_energy};
pub use kinematics::{
    center_of_mass, com_acceleration, com_jacobian, com_velocity, forward_kinematics,
    point_acceleration, point_jacobian, point_position, point_velocity, update_kinematics,
};
pub use rnea::{
    JointWrench, bias_forces, forward_dynamics, gravity_torques, joint_wrench, rnea, rnea_with_fext,
};
pub use rnea_derivatives::rnea_derivatives;
pub use zmp::{GroundReaction, ground_reaction, zmp};

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion, Pose};

/// Scratch space for the algorithms, sized once from a [`Model`].
#[derive(Clone, Debug)]
pub struct Data<T> {
    /// World pose of every body frame.
    pub pose: Vec<Pose<T>>,
    /// World motion subspace of every body's joint (zero for fixed joints).
    pub s: Vec<Motion<T>>,
    /// Body twists.
    pub v: Vec<Motion<T>>,
    /// Body spatial accelerations, without gravity.
    pub a: Vec<Motion<T>>,
    /// Spatial force each body receives from its parent through its joint.
    pub f: Vec<Force<T>>,
    /// Body inertias about the world origin.
    pub inertia: Vec<Inertia<T>>,
    /// Composite inertias (CRBA).
    pub ic: Vec<Inertia<T>>,
    /// Joint forces from the last `rnea`.
    pub tau: Vec<T>,
    /// Joint-space mass matrix, row-major `nq × nq`.
    pub m: Vec<T>,
    /// Joint accelerations from the last forward dynamics.
    pub qdd: Vec<T>,
    /// Cholesky factor scratch.
    pub chol: Vec<T>,
    pub(crate) zero_qdd: Vec<T>,
}

impl<T: Scalar> Data<T> {
    /// Scratch sized once for `model`; the algorithms then never allocate.
    pub fn new(model: &Model) -> Self {
        let nb = model.nbodies();
        let n = model.nq;
        Data {
            pose: vec![Pose::identity(); nb],
            s: vec![Motion::zero(); nb],
            v: vec![Motion::zero(); nb],
            a: vec![Motion::zero(); nb],
            f: vec![Force::zero(); nb],
            inertia: vec![Inertia::zero(); nb],
            ic: vec![Inertia::zero(); nb],
            tau: vec![T::zero(); n],
            m: vec![T::zero(); n * n],
            qdd: vec![T::zero(); n],
            chol: vec![T::zero(); n * n],
            zero_qdd: vec![T::zero(); n],
        }
    }
}

/// An external force applied to a body: a force `f` (world axes) at a point given in
/// the body frame, plus a pure moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalForce<T> {
    /// The body it acts on.
    pub body: usize,
    /// Point of application in the body frame (m).
    pub point: [f64; 2],
    /// Force in world axes (N).
    pub force: [T; 2],
    /// Pure moment about z (N m, counter-clockwise positive).
    pub moment: T,
}

impl<T: Scalar> ExternalForce<T> {
    /// No force (on body 0), to fill fixed-size lists.
    pub fn none() -> Self {
        ExternalForce {
            body: 0,
            point: [0.0, 0.0],
            force: [T::zero(), T::zero()],
            moment: T::zero(),
        }
    }
}
