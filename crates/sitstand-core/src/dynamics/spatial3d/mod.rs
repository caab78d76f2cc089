//! Rigid-body dynamics in three dimensions (seed 001), beside the planar core and
//! on its design: a [`Model3`] describes bodies and joints, a [`Data3`] created once
//! from it holds every scratch array, and the algorithms are free functions generic
//! over the scalar, with the planar core's names and arguments (`model, data, q, v,
//! a`, `tau`): [`rnea`], [`crba`], [`forward_dynamics`].
//!
//! Spatial vectors are written in world axes about the world origin (the
//! fixed-frame form of Featherstone's algebra, Featherstone 2008, §2): a twist is
//! `(ω, v_O)`, the angular velocity (rad/s) and the velocity of the body point at
//! the origin (m/s); a wrench is `(n_O, f)` (N m, N). Joints are revolute about an
//! axis fixed in the parent's frame, or fixed; a spherical joint is three revolutes
//! on massless bodies, as seed 001 parameterises it (its singularity is that of the
//! chosen Euler sequence: the first and third axes aligned).

mod algebra;
mod crba;
mod kinematics;
mod rnea;

pub use algebra::{Inertia3, Spatial, axis_angle};
pub use crba::{crba, mass_matrix};
pub use kinematics::{
    forward_kinematics, frame_jacobian, kinetic_energy, point_bias_acceleration,
    point_force_generalised, point_position,
};
pub use rnea::{base_wrench, bias_forces, forward_dynamics, gravity_torques, rnea, rnea_with_fext};

pub use crate::model::model3::{Body3, Joint3, Model3};

use crate::scalar::Scalar;
use algebra::{M3, V3};

/// Scratch space for the algorithms, sized once from a [`Model3`]: the hot paths
/// (`rnea`, `crba`, `forward_dynamics`) write into it and never allocate.
#[derive(Clone, Debug)]
pub struct Data3<T> {
    /// World rotation of every body frame (maps body to world axes).
    pub rotation: Vec<M3<T>>,
    /// World position of every body frame's origin (m).
    pub origin: Vec<V3<T>>,
    /// World motion subspace of every joint (zero for fixed joints).
    pub s: Vec<Spatial<T>>,
    /// Body twists.
    pub v: Vec<Spatial<T>>,
    /// Body spatial accelerations (gravity as an upward acceleration of the base
    /// after `rnea`).
    pub a: Vec<Spatial<T>>,
    /// Spatial force each body receives from its parent through its joint.
    pub f: Vec<Spatial<T>>,
    /// Composite inertias (CRBA).
    pub ic: Vec<Inertia3<T>>,
    /// Joint forces from the last `rnea` (N m).
    pub tau: Vec<T>,
    /// Joint-space mass matrix, row-major `nq × nq`, from the last `crba`.
    pub m: Vec<T>,
    /// Joint accelerations from the last forward dynamics (rad/s²).
    pub qdd: Vec<T>,
    /// Cholesky factor scratch.
    pub chol: Vec<T>,
    pub(crate) zero_qdd: Vec<T>,
}

impl<T: Scalar> Data3<T> {
    /// Scratch sized once for `model`.
    pub fn new(model: &Model3) -> Self {
        let nb = model.bodies.len();
        let n = model.nq;
        Data3 {
            rotation: vec![[[T::c(0.0); 3]; 3]; nb],
            origin: vec![[T::c(0.0); 3]; nb],
            s: vec![Spatial::zero(); nb],
            v: vec![Spatial::zero(); nb],
            a: vec![Spatial::zero(); nb],
            f: vec![Spatial::zero(); nb],
            ic: vec![Inertia3::zero(); nb],
            tau: vec![T::c(0.0); n],
            m: vec![T::c(0.0); n * n],
            qdd: vec![T::c(0.0); n],
            chol: vec![T::c(0.0); n * n],
            zero_qdd: vec![T::c(0.0); n],
        }
    }
}

/// An external wrench on a body: force (N, world axes) at a point of the body
/// frame (m), and a moment (N m, world axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench3<T> {
    /// The body it acts on.
    pub body: usize,
    /// Point of application in the body frame (m).
    pub point: [f64; 3],
    /// Force in world axes (N).
    pub force: [T; 3],
    /// Pure moment in world axes (N m).
    pub moment: [T; 3],
}
