//! A passive spring at a joint of an orthosis or exoskeleton (the knee, or the
//! hip): `τ_s = −k (q_j − q_rest)`, added to the human's torque in the torque
//! balance, `M q̈ + h = τ_human + τ_s`. It has no attachment of its own (it acts
//! across the joint it spans), so it is a part of the sit-to-stand problem rather
//! than a [`super::Device`] with a closure: its design parameters are exposed the
//! same way ([`super::Parametric`]), so that co-design treats both alike.

use super::{Parameter, Parametric};
use crate::scalar::Scalar;

/// A linear torsional spring across joint `joint` (index in the human model).
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpring {
    /// Index of the spanned joint in the human model (its coordinate's index).
    pub joint: usize,
    /// Stiffness k (N·m/rad); zero is no spring.
    pub stiffness: f64,
    /// Rest angle q_rest (rad, the joint's own coordinate).
    pub rest: f64,
}

impl JointSpring {
    /// Its torque on the joint at angle `q` with stiffness `k` and rest angle
    /// `rest` (generic so that co-design can differentiate through them).
    pub fn torque<T: Scalar>(q: T, k: T, rest: T) -> T {
        -(k * (q - rest))
    }
}

impl Parametric for JointSpring {
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("stiffness", self.stiffness, "N·m/rad"),
            Parameter::new("rest", self.rest, "rad"),
        ]
    }
    fn set_parameters(&mut self, p: &[f64]) {
        self.stiffness = p[0];
        self.rest = p[1];
    }
}
