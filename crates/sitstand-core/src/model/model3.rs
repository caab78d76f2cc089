//! The description of a spatial (3D) rigid-body tree, seed 001's: bodies, the
//! joints that hang them on their parents, and gravity. Like the planar [`Model`]
//! it holds no scratch space; the algorithms that read it and their scratch
//! (`Data3`) live in the `dynamics::spatial3d` module, which re-exports these types.
//!
//! Frames as the algorithms use them: every body has a frame whose origin is its
//! joint; a joint frame is placed in the parent's body frame by a rotation and an
//! origin (m); a revolute joint turns the body frame by `q` (rad, right-handed)
//! about a unit axis fixed in the joint frame.
//!
//! [`Model`]: super::Model

use crate::error::{Error, Result};

/// How a body hangs on its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Joint3 {
    /// Rotation about a unit axis of the joint frame (its coordinate in radians,
    /// positive counter-clockwise about the axis, right-handed).
    Revolute {
        /// The rotation axis in the joint frame; must be a unit vector.
        axis: [f64; 3],
    },
    /// No motion: the body is welded to its parent (no coordinate).
    Fixed,
}

/// A body of a spatial tree and the joint that hangs it on its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Body3 {
    /// Body name, e.g. `r_shank`; massless bodies that only carry one revolute of
    /// a multi-axis joint are named after that axis (`r_hip_x`).
    pub name: String,
    /// Index of the parent body; `None` for a body hung on the world.
    pub parent: Option<usize>,
    /// The joint between the parent and this body.
    pub joint: Joint3,
    /// Rotation of the joint frame relative to the parent's frame: it maps
    /// joint-frame coordinates to parent-frame ones (its columns are the joint
    /// frame's axes in parent axes).
    pub placement_rotation: [[f64; 3]; 3],
    /// Origin of the joint frame in the parent's frame (m).
    pub placement: [f64; 3],
    /// Mass (kg), >= 0; zero for the bodies that only carry a joint axis.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body axes (kg m²).
    pub inertia: [[f64; 3]; 3],
}

/// A spatial tree, bodies ordered parents first, with its gravity.
#[derive(Clone, Debug, PartialEq)]
pub struct Model3 {
    /// The bodies, every parent before its children.
    pub bodies: Vec<Body3>,
    /// Gravitational acceleration in world axes (m/s²), e.g. `[0, -g, 0]` with y up.
    pub gravity: [f64; 3],
    /// Number of coordinates (revolute joints).
    pub nq: usize,
    /// For each body, the index of its coordinate in `q`, if its joint moves.
    pub(crate) q_index: Vec<Option<usize>>,
}

impl Model3 {
    /// Build a tree, checking that parents come first, that masses are finite
    /// and non-negative and that revolute axes are unit vectors; numbers the
    /// coordinates in body order.
    pub fn new(bodies: Vec<Body3>, gravity: [f64; 3]) -> Result<Self> {
        let mut q_index = vec![];
        let mut nq = 0;
        for (i, b) in bodies.iter().enumerate() {
            if b.parent.is_some_and(|p| p >= i) {
                return Err(Error::Model(format!(
                    "body {i} `{}`: its parent must come before it",
                    b.name
                )));
            }
            if !(b.mass >= 0.0 && b.mass.is_finite()) {
                return Err(Error::Model(format!(
                    "body `{}`: mass must be >= 0",
                    b.name
                )));
            }
            match b.joint {
                Joint3::Revolute { axis } => {
                    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                    if (n - 1.0).abs() > 1e-9 {
                        return Err(Error::Model(format!(
                            "body `{}`: joint axis must be a unit vector",
                            b.name
                        )));
                    }
                    q_index.push(Some(nq));
                    nq += 1;
                }
                Joint3::Fixed => q_index.push(None),
            }
        }
        Ok(Model3 {
            bodies,
            gravity,
            nq,
            q_index,
        })
    }

    /// Sum of the body masses (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
}
