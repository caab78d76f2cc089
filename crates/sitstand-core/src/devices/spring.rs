//! A passive spring at a joint of an orthosis or exoskeleton (the knee, or the
//! hip): `τ_s = −k (q_j − q_rest)`, added to the human's torque in the torque
//! balance, `M q̈ + h = τ_human + τ_s`. It has no attachment of its own (it acts
//! across the joint it spans), so it is a part of the sit-to-stand problem rather
//! than a [`super::Device`] with a closure: its design parameters are exposed the
//! same way ([`super::Parametric`]), so that co-design treats both alike.

use super::{Parameter, Parametric};
use crate::model::Model;
use crate::ocp::terms::Args;
use crate::scalar::Scalar;

/// The scene's joint devices: `[device]` kinds that act across a joint instead
/// of being held (scenario name, the joint they span, what they are). A method
/// adds them to the torque balance; adding a kind here is all it takes.
pub const JOINT_DEVICES: [(&str, &str, &str); 2] = [
    (
        "knee_spring",
        "knee",
        "a passive torsional spring across the knee",
    ),
    (
        "hip_spring",
        "hip",
        "a passive torsional spring across the hip",
    ),
];

/// Stiffest spring (N·m/rad) a `[device]` may state: a knee orthosis's springs
/// are tens to hundreds of N·m/rad; beyond 10⁴ the joint is a weld.
pub const MAX_STIFFNESS: f64 = 1.0e4;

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
    /// The spring a `[device]` of joint-device `kind` states on `model`:
    /// `stiffness` (N·m/rad, 0 to [`MAX_STIFFNESS`], required) and `rest`
    /// (rad, the joint's own coordinate as docs/models.md gives it, 0 if absent);
    /// `None` for a kind that is not a joint device.
    pub fn from_table(
        kind: &str,
        table: toml::Table,
        model: &Model,
    ) -> Option<Result<JointSpring, String>> {
        let (_, joint, _) = JOINT_DEVICES.iter().find(|d| d.0 == kind)?;
        Some((|| {
            let index = model
                .joint_names()
                .iter()
                .position(|j| j == joint)
                .ok_or_else(|| format!("kind: the model has no `{joint}` joint for the {kind}"))?;
            let mut args = Args::new(table);
            let stiffness = args.required_f64("stiffness")?;
            if !(0.0..=MAX_STIFFNESS).contains(&stiffness) {
                return Err(format!(
                    "stiffness: {stiffness} is not between 0 and {MAX_STIFFNESS} N·m/rad"
                ));
            }
            let rest = args.f64("rest")?.unwrap_or(0.0);
            if !(rest.is_finite() && rest.abs() <= std::f64::consts::TAU) {
                return Err(format!("rest: {rest} is not an angle (rad, within ±2π)"));
            }
            args.finish_for(&format!("device `{kind}`"))?;
            Ok(JointSpring {
                joint: index,
                stiffness,
                rest,
            })
        })())
    }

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
