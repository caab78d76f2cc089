//! Seed 003's mobility-assistance robot (Geravand et al., Sec. 4.2.1): a 2-DOF
//! arm standing in front of the person, whose handles the hands hold. Its frame:
//! x toward the person (+x world: the robot stands at −x facing +x), y down from
//! the arm's stretched upright position. The paper bounds the handles to a box,
//! `0 < x < 0.5 m`, `0 < y < 0.6 m`, and the joints to `0 < θ₁ < 49°`,
//! `0 < θ₂ < 91°`; it gives the links' lengths, not their masses, so the arm is
//! massless here and its inverse dynamics is statics: τ = Jᵀ F.

use super::{
    ActuatedJoint, Actuation, Device, FromTable, Parameter, Parametric, Placement, PointMotion,
    pair,
};
use crate::model::JointType;
use crate::ocp::terms::Args;
use crate::scalar::Scalar;
use std::f64::consts::PI;

/// Seed 003's joint limits: `0 < θ₁ < 49°`, `0 < θ₂ < 91°`.
pub const ROBOT_THETA_MAX: [f64; 2] = [49.0 * PI / 180.0, 91.0 * PI / 180.0];
/// Seed 003's reachable box of the handles, `0 < x < 0.5 m`, `0 < y < 0.6 m`.
pub const ROBOT_BOX: [f64; 2] = [0.5, 0.6];
/// The arm's link lengths (m) where the scenario gives none.
pub const ROBOT_LINKS: [f64; 2] = [0.285, 0.285];
/// How far inside each joint range (rad) the hands hold the robot's handles when
/// it is held freely ([`Device::hold`]): the co-design's default margin, 1°.
pub const HOLD_MARGIN: f64 = PI / 180.0;

/// The robot: where its frame's origin is (the handles at the stretched upright
/// position, world frame, m) and its two links' lengths (m).
#[derive(Clone, Debug, PartialEq)]
pub struct HandleRobot {
    /// The robot frame's origin: the handles with the arm stretched upright
    /// (world frame, m).
    pub origin: [f64; 2],
    /// Lengths l₁, l₂ of the arm's two links (m), from its base up.
    pub links: [f64; 2],
}

impl HandleRobot {
    /// A handle at world point `p` in the robot frame.
    pub fn robot_frame<T: Scalar>(&self, p: [T; 2]) -> [T; 2] {
        [p[0] - self.origin[0], -p[1] + self.origin[1]]
    }
    /// The handle path on the DDP's knots (`[x, y, vx, vy]`, world) and its checks
    /// against the robot's limits.
    pub fn report(&self, hands: &[[f64; 4]]) -> HandleReport {
        handle_report(hands, self.origin, self.links)
    }
}

impl HandleRobot {
    /// The robot with its arm's base (the shoulder joint, world frame, m) at
    /// `base` and links `links`: the stretched-upright handle is `l₁ + l₂` above it.
    pub fn from_base(base: [f64; 2], links: [f64; 2]) -> HandleRobot {
        HandleRobot {
            origin: [base[0], base[1] + links[0] + links[1]],
            links,
        }
    }
    /// The arm's base (world frame, m).
    pub fn base(&self) -> [f64; 2] {
        let [l1, l2] = self.links;
        [self.origin[0], self.origin[1] - l1 - l2]
    }
}

/// The robot's workspace as inequalities `g ≤ 0` on a handle at `p` (world),
/// for links `l` and base `base`, `margin` (rad) inside every joint range:
/// `[cos θ₂ − cos m, cos(91° − m) − cos θ₂, m − θ₁, θ₁ − (49° − m)]`. `cos θ₂`
/// from the law of cosines carries the reach (beyond it `cos θ₂ > 1`), θ₁ the
/// elbow-up inverse kinematics of [`robot_arm_ik`]; generic over the scalar so
/// that the DDP differentiates them in the hand's position and the design.
pub fn workspace_constraints<T: Scalar>(
    p: [T; 2],
    l: [T; 2],
    base: [T; 2],
    margin: f64,
    g: &mut [T],
) {
    // relative to the arm's base: a toward the person (+x world), b up
    let a = p[0] - base[0];
    let b = p[1] - base[1];
    let r2 = a * a + b * b;
    let c2 = (r2 - l[0] * l[0] - l[1] * l[1]) / (l[0] * l[1] * 2.0);
    g[0] = c2 - margin.cos();
    g[1] = T::c((ROBOT_THETA_MAX[1] - margin).cos()) - c2;
    // beyond reach sin θ₂ is taken as 0 (the stretched arm): θ₁ stays
    // continuous there, and the reach row says what is wrong
    let s2sq = T::c(1.0) - c2 * c2;
    let s2 = if s2sq.val() > 1e-12 {
        s2sq.sqrt()
    } else {
        T::c(1e-6)
    };
    let t1 = a.atan2(b) - (l[1] * s2).atan2(l[0] + l[1] * c2);
    g[2] = T::c(margin) - t1;
    g[3] = t1 - T::c(ROBOT_THETA_MAX[0] - margin);
}

impl Parametric for HandleRobot {
    /// The two link lengths and the base position.
    fn parameters(&self) -> Vec<Parameter> {
        let b = self.base();
        vec![
            Parameter::new("link_1", self.links[0], "m"),
            Parameter::new("link_2", self.links[1], "m"),
            Parameter::new("base_x", b[0], "m"),
            Parameter::new("base_y", b[1], "m"),
        ]
    }
    fn set_parameters(&mut self, p: &[f64]) {
        *self = HandleRobot::from_base([p[2], p[3]], [p[0], p[1]]);
    }
}

impl Device for HandleRobot {
    fn name(&self) -> &'static str {
        "handle_robot"
    }
    /// The box, in the robot frame: `0 < x < 0.5 m`, `0 < y < 0.6 m`.
    fn n_path(&self) -> usize {
        4
    }
    fn path<T: Scalar>(&self, p: [T; 2], _closure: T, out: &mut [T]) {
        let [x, y] = self.robot_frame(p);
        out[0] = -x;
        out[1] = x - ROBOT_BOX[0];
        out[2] = -y;
        out[3] = y - ROBOT_BOX[1];
    }
    /// Held freely: the arm's reach and joint ranges, [`HOLD_MARGIN`] inside
    /// each ([`workspace_constraints`], what the DDP's handle-robot co-design
    /// imposes), not the paper's box of [`Device::path`].
    fn n_hold(&self) -> usize {
        4
    }
    fn hold<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        let b = self.base();
        let l = [T::c(self.links[0]), T::c(self.links[1])];
        workspace_constraints(p, l, [T::c(b[0]), T::c(b[1])], HOLD_MARGIN, out);
    }
    /// The massless arm holding the handle still against `w`: with the handle at
    /// `(a, b)` from the arm's base (horizontal, vertical up), a = l₁ sin θ₁ +
    /// l₂ sin(θ₁+θ₂), b = l₁ cos θ₁ + l₂ cos(θ₁+θ₂), and the angles turning
    /// clockwise, τ = Jᵀ (F_x, F_y) − (T_c, T_c). Unreachable: NaN torques and the
    /// distance beyond the arm's reach as the closure residual.
    fn actuator_wrenches(&self, path: &PointMotion, w: [f64; 3]) -> Actuation {
        let [l1, l2] = self.links;
        let [x, y] = self.robot_frame(path.p);
        let (a, b) = (x, l1 + l2 - y);
        let (q, tau, closure) = match robot_arm_ik(x, y, l1, l2) {
            Some((t1, t2)) => {
                let (c12, s12) = ((t1 + t2).cos(), (t1 + t2).sin());
                let tau = [
                    b * w[0] - a * w[1] - w[2],
                    l2 * c12 * w[0] - l2 * s12 * w[1] - w[2],
                ];
                ([t1, t2], tau, 0.0)
            }
            None => {
                let r = (a * a + b * b).sqrt();
                let out = (r - (l1 + l2)).max((l1 - l2).abs() - r).max(0.0);
                ([f64::NAN; 2], [f64::NAN; 2], out)
            }
        };
        Actuation {
            joints: vec![
                ActuatedJoint {
                    name: "robot_theta1",
                    joint: JointType::Revolute,
                    q: q[0],
                    force: tau[0],
                },
                ActuatedJoint {
                    name: "robot_theta2",
                    joint: JointType::Revolute,
                    q: q[1],
                    force: tau[1],
                },
            ],
            moment: tau[0],
            closure,
            printed: None,
        }
    }
}

impl FromTable for HandleRobot {
    /// `origin` (`[x, y]`, m, the handle with the arm stretched upright; needed)
    /// and `link_lengths` (`[l₁, l₂]`, m, default [`ROBOT_LINKS`]), the keys of
    /// today's `[ddp.handles]`.
    fn from_args(args: &mut Args, _place: &Placement) -> Result<Self, String> {
        let origin = pair(args, "origin")?.ok_or("origin: missing")?;
        if let Some(i) = origin.iter().position(|v| !v.is_finite()) {
            return Err(format!("origin[{i}]: must be finite"));
        }
        let links = pair(args, "link_lengths")?.unwrap_or(ROBOT_LINKS);
        if let Some(i) = links.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(format!(
                "link_lengths[{i}]: must be a finite length > 0 m, found {}",
                links[i]
            ));
        }
        Ok(HandleRobot { origin, links })
    }
}

/// Inverse kinematics of the robot's 2-DOF arm (seed 003, Sec. 4.2.1): handle at
/// `(x, y)` in the robot frame (x toward the person, y down from the stretched
/// upright position); returns `(θ₁, θ₂)` with the elbow on the `θ₂ ≥ 0` side.
pub fn robot_arm_ik(x: f64, y: f64, l1: f64, l2: f64) -> Option<(f64, f64)> {
    // relative to the arm's base, horizontal and vertical-up
    let (a, b) = (x, l1 + l2 - y);
    let c = (a * a + b * b - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(c.abs() <= 1.0) {
        return None;
    }
    let t2 = c.acos();
    let t1 = a.atan2(b) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
    Some((t1, t2))
}

/// The handle path and its checks against the robot's limits.
#[derive(Clone, Debug, Default)]
pub struct HandleReport {
    /// Per knot: handle position and velocity in the robot frame, arm angles (NaN if unreachable).
    pub rows: Vec<[f64; 6]>,
    /// Knots where the handle is outside seed 003's box [`ROBOT_BOX`].
    pub outside_box: usize,
    /// Knots where the handle is beyond the arm's reach (no inverse kinematics).
    pub unreachable: usize,
    /// Reachable knots whose arm angles leave [`ROBOT_THETA_MAX`]'s ranges.
    pub joint_limit: usize,
}

/// The handle path `[x, y, vx, vy]` (world) against the robot at `origin` with
/// links `l`: the box, the reach, the joint limits, per knot.
pub fn handle_report(hands: &[[f64; 4]], origin: [f64; 2], l: [f64; 2]) -> HandleReport {
    let mut r = HandleReport::default();
    for h in hands {
        // robot frame: x toward the person (+x world: the robot stands at −x facing +x), y down
        let (x, y) = (h[0] - origin[0], origin[1] - h[1]);
        let (vx, vy) = (h[2], -h[3]);
        let ik = robot_arm_ik(x, y, l[0], l[1]);
        if !(x > 0.0 && x < ROBOT_BOX[0] && y > 0.0 && y < ROBOT_BOX[1]) {
            r.outside_box += 1;
        }
        let (t1, t2) = match ik {
            Some(t) => t,
            None => {
                r.unreachable += 1;
                (f64::NAN, f64::NAN)
            }
        };
        if ik.is_some()
            && !((0.0..=ROBOT_THETA_MAX[0]).contains(&t1)
                && (0.0..=ROBOT_THETA_MAX[1]).contains(&t2))
        {
            r.joint_limit += 1;
        }
        r.rows.push([x, y, vx, vy, t1, t2]);
    }
    r
}
