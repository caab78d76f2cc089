//! Seed 002's actuation (Narváez-Aroche et al.): on the three-link model (ankle,
//! knee, hip) the inputs are `u = [τ₁, τ₂, F_x, F_y]`, the hip torque of the
//! orthosis (or stimulation), the shoulder torque, and the force the arms push on
//! the crutches with, at the shoulder. A pin at the shoulder: the crutch carries a
//! force, no moment, and pushes (`F_y ≥ 0`). They enter the dynamics as
//! `A_τ(θ) u` (`dynamics::three_link`); the controller allocates them
//! (`control::feedback_linearization`).

use super::{
    ActuatedJoint, Actuation, Closure, Device, FromTable, Parametric, Placement, PointMotion,
};
use crate::model::JointType;
use crate::ocp::terms::Args;

/// The inputs' names, in the order of `u`.
pub const INPUTS: [&str; 4] = ["tau_hip", "tau_shoulder", "f_x", "f_y"];

/// Seed 002's actuation with its allocation's default bounds and weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Orthosis {
    /// Lower bounds on `u` = [τ_hip, τ_shoulder, F_x, F_y] (N·m, N·m, N, N): by
    /// default the crutch only pushes, `F_y ≥ 0`, the rest unbounded.
    pub lower: [f64; 4],
    /// Upper bounds on `u`, same units; by default none (`inf`).
    pub upper: [f64; 4],
    /// Diagonal of W in the allocation's `½‖W u‖²`: by default `diag(1, 1, 10, 1)`,
    /// a horizontal crutch force ten times dearer than the rest.
    pub weights: [f64; 4],
}

impl Default for Orthosis {
    fn default() -> Self {
        Orthosis {
            lower: [f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0],
            upper: [f64::INFINITY; 4],
            weights: [1.0, 1.0, 10.0, 1.0],
        }
    }
}

impl Orthosis {
    /// The generalised forces of the inputs, `A_τ(θ) u` (N·m on the three joints).
    pub fn generalized_forces(a_tau: &[[f64; 4]; 3], u: &[f64; 4]) -> [f64; 3] {
        let mut r = [0.0; 3];
        for i in 0..3 {
            r[i] = a_tau[i].iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
        r
    }
}

impl Parametric for Orthosis {}

impl Device for Orthosis {
    fn name(&self) -> &'static str {
        "orthosis"
    }
    /// A pin at the shoulder, the end of the chain's last body (the trunk: the
    /// default attachment).
    fn closure(&self) -> Closure {
        Closure::Pin
    }
    /// The crutch's force within the allocation's bounds on `(F_x, F_y)` (by
    /// default pushing only, `F_y ≥ 0`); a pin bears no moment. Held freely it
    /// imposes nothing on the shoulder (the default [`Device::hold`], no rows).
    fn wrench_bounds(&self) -> ([f64; 3], [f64; 3]) {
        (
            [self.lower[2], self.lower[3], 0.0],
            [self.upper[2], self.upper[3], 0.0],
        )
    }
    /// The crutch: its two force components are what the arms push (the
    /// interaction force itself); a pin bears no moment. The hip and shoulder
    /// torques act at joints, not at the attachment: the allocation decides them.
    fn actuator_wrenches(&self, path: &PointMotion, w: [f64; 3]) -> Actuation {
        let crutch = |name, q, force| ActuatedJoint {
            name,
            joint: JointType::Prismatic,
            q,
            force,
        };
        Actuation {
            joints: vec![
                crutch("f_x", path.p[0], w[0]),
                crutch("f_y", path.p[1], w[1]),
            ],
            moment: 0.0,
            closure: 0.0,
            printed: None,
        }
    }
}

impl FromTable for Orthosis {
    /// `lower`, `upper` (bounds of `u` = [τ_hip, τ_shoulder, F_x, F_y], N·m and
    /// N; `inf` for none) and `weights` (the allocation's W diagonal), four
    /// values each, defaulting to [`Orthosis::default`]'s.
    fn from_args(args: &mut Args, _place: &Placement) -> Result<Self, String> {
        let d = Orthosis::default();
        let four = |args: &mut Args, key: &str, dflt: [f64; 4]| -> Result<[f64; 4], String> {
            Ok(args
                .vec_of(key, 4)?
                .map_or(dflt, |v| [v[0], v[1], v[2], v[3]]))
        };
        let lower = four(args, "lower", d.lower)?;
        let upper = four(args, "upper", d.upper)?;
        let weights = four(args, "weights", d.weights)?;
        for i in 0..4 {
            if lower[i] > upper[i] {
                return Err(format!(
                    "upper[{i}]: must be at or above lower[{i}] ({}), found {}",
                    lower[i], upper[i]
                ));
            }
            if !(weights[i].is_finite() && weights[i] > 0.0) {
                return Err(format!(
                    "weights[{i}]: must be a finite weight > 0, found {}",
                    weights[i]
                ));
            }
        }
        Ok(Orthosis {
            lower,
            upper,
            weights,
        })
    }
}
