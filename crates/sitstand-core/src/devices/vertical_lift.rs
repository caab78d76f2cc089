//! Seed 000's vertical lift (Rakshit & Akella, Sec. IV): a grab bar that moves only
//! vertically, at the sitting grip's horizontal position. With the forearm held
//! horizontal, the guide fixes the upper arm: θ₄ is solved from it at every point
//! (exact), or the guide is imposed only at the spline's interior knots and every
//! angle is a free spline (what the paper's "rises almost vertically" suggests; the
//! hand drifts between the knots). The lift has no rotary joint: its slide carries
//! the hand's vertical force, its structure the grip's moment.

use super::{
    ActuatedJoint, Actuation, Device, FromTable, HOLD_BAND, Parametric, Placement, PointMotion,
    finite,
};
use crate::io::scenario::LiftGuide;
use crate::model::{JointType, Model};
use crate::ocp::terms::Args;
use crate::scalar::Scalar;
use serde_json::{Map, Value, json};
use std::f64::consts::PI;

/// The lift: its guide's horizontal position and how the guide holds the hand.
#[derive(Clone, Debug, PartialEq)]
pub struct VerticalLift {
    /// The guide's x (m, world frame).
    pub x: f64,
    /// `exact` (the angle θ₄ solved from the guide at every point) or `knots`
    /// (the guide imposed at the interior knots only).
    pub guide: LiftGuide,
}

impl Parametric for VerticalLift {}

impl Device for VerticalLift {
    fn name(&self) -> &'static str {
        "vertical_lift"
    }
    /// Exact: the arm must reach the guide (the closure's residual).
    fn n_path(&self) -> usize {
        match self.guide {
            LiftGuide::Exact => 1,
            LiftGuide::Knots => 0,
        }
    }
    fn path<T: Scalar>(&self, _p: [T; 2], closure: T, out: &mut [T]) {
        if self.guide == LiftGuide::Exact {
            out[0] = closure;
        }
    }
    /// At the knots: the hand on the guide.
    fn n_knot(&self) -> usize {
        match self.guide {
            LiftGuide::Exact => 0,
            LiftGuide::Knots => 1,
        }
    }
    fn knot<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        if self.guide == LiftGuide::Knots {
            out[0] = p[0] - self.x;
        }
    }
    /// Held freely, whatever the guide's mode: the hand on the guide,
    /// `|p_x − x| ≤` [`HOLD_BAND`] (two rows). Not the default: the exact guide's
    /// path row is its closure, which a free person does not solve.
    fn n_hold(&self) -> usize {
        2
    }
    fn hold<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        out[0] = p[0] - self.x - HOLD_BAND;
        out[1] = -p[0] + self.x - HOLD_BAND;
    }
    fn dependent_angles(&self) -> usize {
        match self.guide {
            LiftGuide::Exact => 1,
            LiftGuide::Knots => 0,
        }
    }
    /// θ₄ from the guide: hand_x = Σ_{j≤4} l_j cos θ_j − l₅ = X, so
    /// cos θ₄ = (X + l₅ − g)/l₄ with g = Σ_{j≤3} l_j cos θ_j; its rates by
    /// differentiating that identity. Returns |cos θ₄| − 1 (≤ 0 where the arm reaches).
    fn close<T: Scalar>(
        &self,
        human: &Model,
        th: &mut [T; 5],
        thd: &mut [T; 5],
        thdd: &mut [T; 5],
    ) -> T {
        if self.guide == LiftGuide::Knots {
            return T::c(0.0);
        }
        let b = &human.bodies;
        let l = [
            b[0].length,
            b[1].length,
            b[2].length,
            b[3].length,
            b[4].length,
        ];
        let mut g = T::c(0.0);
        let mut gd = T::c(0.0);
        let mut gdd = T::c(0.0);
        for j in 0..3 {
            let (s, co) = (th[j].sin(), th[j].cos());
            g += co * l[j];
            gd -= s * thd[j] * l[j];
            gdd -= (co * thd[j] * thd[j] + s * thdd[j]) * l[j];
        }
        let arg = (-g + self.x + l[4]) / l[3];
        let reach = arg.abs() - 1.0;
        let a = if arg.val() > 1.0 - 1e-12 {
            T::c(1.0 - 1e-12)
        } else if arg.val() < -1.0 + 1e-12 {
            T::c(-1.0 + 1e-12)
        } else {
            arg
        };
        // the arm hangs below the shoulder: θ₄ in (π, 2π), sin θ₄ < 0
        th[3] = -a.acos() + 2.0 * PI;
        let s4 = th[3].sin();
        thd[3] = gd / (s4 * l[3]);
        thdd[3] = (gdd - th[3].cos() * thd[3] * thd[3] * l[3]) / (s4 * l[3]);
        reach
    }
    /// At the knots the standing arm must meet the guide too: θ₄ from it there
    /// (exact: θ₄ is solved everywhere, the pose's own is not used).
    fn end_pose(&self, human: &Model, pose: &mut [f64; 4]) -> Result<(), String> {
        if self.guide == LiftGuide::Exact {
            return Ok(());
        }
        let b = &human.bodies;
        let g: f64 = (0..3).map(|j| b[j].length * pose[j].cos()).sum();
        let arg = (self.x + b[4].length - g) / b[3].length;
        if arg.abs() > 1.0 {
            return Err("the standing arm cannot reach the lift's grab bar".into());
        }
        pose[3] = 2.0 * PI - arg.acos();
        Ok(())
    }
    /// The hand's largest horizontal departure from the guide, and the guide's mode.
    fn summary(&self, closure: f64, metrics: &mut Map<String, Value>) {
        metrics.insert("guide_drift_m".into(), json!(closure));
        metrics.insert("lift_guide".into(), json!(self.guide));
    }
    /// A massless slide: its force is the hand's vertical force; the grip's moment
    /// is borne by the guide.
    fn actuator_wrenches(&self, path: &PointMotion, w: [f64; 3]) -> Actuation {
        Actuation {
            joints: vec![ActuatedJoint {
                name: "lift",
                joint: JointType::Prismatic,
                q: path.p[1],
                force: w[1],
            }],
            moment: w[2],
            closure: (path.p[0] - self.x).abs(),
            printed: None,
        }
    }
}

impl FromTable for VerticalLift {
    /// `guide` (`exact` or `knots`, default `exact`) and `x`, the guide's
    /// position (default the sitting grip's x, m).
    fn from_args(args: &mut Args, place: &Placement) -> Result<Self, String> {
        let guide = match args.string("guide")? {
            None => LiftGuide::Exact,
            Some(g) => LiftGuide::from_name(&g).ok_or_else(|| {
                format!(
                    "guide: unknown guide `{g}` (known: {})",
                    LiftGuide::NAMES.join(", ")
                )
            })?,
        };
        let x = finite(args, "x", place.grip[0])?;
        Ok(VerticalLift { x, guide })
    }
}
