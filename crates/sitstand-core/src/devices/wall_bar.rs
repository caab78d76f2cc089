//! A wall bar (docs/extending.md): a fixed horizontal rail at height `y` that the
//! hand grips and slides along between `x_min` and `x_max`, the simplest grab rail.
//!
//! Under seed 000's direct transcription the forearm stays horizontal, so the
//! hand's height is the chain's `Σ_{j≤4} l_j sin θ_j`: the rail fixes the upper
//! arm, θ₄ is solved from it at every point (as the exact lift solves it from its
//! guide) with the arm reaching forward, and only the rail's ends remain path
//! inequalities. Held in a shooting method (the DDP) the person is free and the
//! rail is what [`Device::hold`] imposes on the hand: its height to a millimetre
//! and its ends. The rail is rigid and passive: it bears the whole wrench.

use super::{
    ActuatedJoint, Actuation, Device, FromTable, HOLD_BAND, Parametric, Placement, PointMotion,
    finite,
};
use crate::model::{JointType, Model};
use crate::ocp::terms::Args;
use crate::scalar::Scalar;
use std::f64::consts::PI;

/// Half the rail's length (m) on either side of the sitting grip where the
/// scenario gives no ends.
pub const HALF_LENGTH: f64 = 0.3;

/// How far from straight up or down the upper arm stays under the direct
/// method's closure: `|sin θ₄| ≤ 1 − REACH_MARGIN`. At a locked arm the rail's
/// θ̇₄ = −ġ/(l₄ cos θ₄) is singular; a point just out of reach, clamped there,
/// would give the SQP torques of 10¹⁷ N·m instead of a reach row to repair.
/// Within the margin the closure is exact (cos θ₄ ≥ 0.045).
pub const REACH_MARGIN: f64 = 1e-3;

/// The rail at height `y` (m), from `x_min` to `x_max` (m), world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct WallBar {
    /// The rail's height (world y, m).
    pub y: f64,
    /// Its end nearer −x (world x, m).
    pub x_min: f64,
    /// Its end nearer +x (world x, m), above `x_min`.
    pub x_max: f64,
}

impl WallBar {
    /// `sin θ₄` that puts the hand on the rail given the chain below the arm,
    /// `g = Σ_{j≤3} l_j sin θ_j` (m), for an upper arm of length `l4`.
    fn arm_sine<T: Scalar>(&self, g: T, l4: f64) -> T {
        (-g + self.y) / l4
    }
}

impl Parametric for WallBar {}

impl Device for WallBar {
    fn name(&self) -> &'static str {
        "wall_bar"
    }
    /// The arm must reach the rail (the closure's residual), and the hand stays
    /// between the rail's ends.
    fn n_path(&self) -> usize {
        3
    }
    fn path<T: Scalar>(&self, p: [T; 2], closure: T, out: &mut [T]) {
        out[0] = closure;
        out[1] = -p[0] + self.x_min;
        out[2] = p[0] - self.x_max;
    }
    /// Held freely: the rail's height (two sides of `|p_y − y| ≤` [`HOLD_BAND`])
    /// and its ends. Not the default: the direct method's path leaves the height
    /// to the closure, which a free person does not solve.
    fn n_hold(&self) -> usize {
        4
    }
    fn hold<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        out[0] = p[1] - self.y - HOLD_BAND;
        out[1] = -p[1] + self.y - HOLD_BAND;
        out[2] = -p[0] + self.x_min;
        out[3] = p[0] - self.x_max;
    }
    fn dependent_angles(&self) -> usize {
        1
    }
    /// θ₄ from the rail: hand_y = g + l₄ sin θ₄ = y with g = Σ_{j≤3} l_j sin θ_j
    /// (θ₅ = π adds no height), the arm reaching forward (−x, cos θ₄ < 0):
    /// θ₄ = π − asin((y − g)/l₄). Its rates from differentiating
    /// l₄ sin θ₄ = y − g: θ̇₄ = −ġ/(l₄ cos θ₄), θ̈₄ = (−g̈ + l₄ sin θ₄ θ̇₄²)/(l₄ cos θ₄).
    /// Returns |sin θ₄| − (1 − [`REACH_MARGIN`]) (≤ 0 where the arm reaches
    /// without locking straight).
    fn close<T: Scalar>(
        &self,
        human: &Model,
        th: &mut [T; 5],
        thd: &mut [T; 5],
        thdd: &mut [T; 5],
    ) -> T {
        let b = &human.bodies;
        let l4 = b[3].length;
        let mut g = T::c(0.0);
        let mut gd = T::c(0.0);
        let mut gdd = T::c(0.0);
        for j in 0..3 {
            let (s, c) = (th[j].sin(), th[j].cos());
            g += s * b[j].length;
            gd += c * thd[j] * b[j].length;
            gdd += (c * thdd[j] - s * thd[j] * thd[j]) * b[j].length;
        }
        let arg = self.arm_sine(g, l4);
        let lim = 1.0 - REACH_MARGIN;
        let reach = arg.abs() - lim;
        // beyond reach the arm is taken at the margin (the reach row says it is
        // out): the clamp keeps cos θ₄ off zero, where the rates are singular
        let s = if arg.val() > lim {
            T::c(lim)
        } else if arg.val() < -lim {
            T::c(-lim)
        } else {
            arg
        };
        th[3] = -s.asin() + PI;
        let c4 = th[3].cos();
        thd[3] = -gd / (c4 * l4);
        thdd[3] = (-gdd + th[3].sin() * thd[3] * thd[3] * l4) / (c4 * l4);
        reach
    }
    /// The standing arm must reach the rail, and the hand be between its ends
    /// there: θ₄ from the rail (the solve takes it from the closure anyway).
    fn end_pose(&self, human: &Model, pose: &mut [f64; 4]) -> Result<(), String> {
        let b = &human.bodies;
        let g: f64 = (0..3).map(|j| b[j].length * pose[j].sin()).sum();
        let s = self.arm_sine(g, b[3].length);
        if s.abs() > 1.0 - REACH_MARGIN {
            return Err(format!(
                "the standing arm cannot reach the wall bar at y = {} m (the shoulder is {:.3} m from it, the upper arm {:.3} m long)",
                self.y,
                (self.y - g).abs(),
                b[3].length
            ));
        }
        pose[3] = PI - s.asin();
        // the forearm horizontal, pointing −x (θ₅ = π)
        let x: f64 = (0..4).map(|j| b[j].length * pose[j].cos()).sum::<f64>() - b[4].length;
        if x < self.x_min || x > self.x_max {
            return Err(format!(
                "the standing hand is at x = {x:.3} m, off the wall bar ({} to {} m)",
                self.x_min, self.x_max
            ));
        }
        Ok(())
    }
    /// A rigid rail: no actuator, it bears the whole wrench. Reported as one
    /// prismatic joint along the rail, its coordinate the hand's x and its
    /// "force" the vertical load the rail carries (what a fixing must hold); the
    /// moment is the grip's, the closure the hand's height off the rail.
    fn actuator_wrenches(&self, path: &PointMotion, w: [f64; 3]) -> Actuation {
        Actuation {
            joints: vec![ActuatedJoint {
                name: "rail",
                joint: JointType::Prismatic,
                q: path.p[0],
                force: w[1],
            }],
            moment: w[2],
            closure: (path.p[1] - self.y).abs(),
            printed: None,
        }
    }
}

impl FromTable for WallBar {
    /// `y` (default the sitting grip's height), `x_min`, `x_max` (default the
    /// grip's x ∓ [`HALF_LENGTH`]), m.
    fn from_args(args: &mut Args, place: &Placement) -> Result<Self, String> {
        let y = finite(args, "y", place.grip[1])?;
        let x_min = finite(args, "x_min", place.grip[0] - HALF_LENGTH)?;
        let x_max = finite(args, "x_max", place.grip[0] + HALF_LENGTH)?;
        if x_max <= x_min {
            return Err(format!(
                "x_max: must be above x_min ({x_min} m), found {x_max} m"
            ));
        }
        Ok(WallBar { y, x_min, x_max })
    }
}
