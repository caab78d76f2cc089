//! Seed 000's device D (Rakshit & Akella, Sec. IV): a rotary base and a telescopic
//! shaft whose end is the grab bar the hand holds. Link I (hollow cylinder) turns
//! about the base by θ_D from +x; link II (solid cylinder) slides along it, its
//! proximal end at x_D from the base. Its actuator torque T_D and force F_D come
//! from the general inverse dynamics of this two-body model with the human's wrench
//! on the grab bar (the paper's eqs. 13-15).

use super::{
    ActuatedJoint, Actuation, Device, FromTable, Parameter, Parametric, PointMotion, pair, positive,
};
use crate::dynamics::{self, Data, ExternalForce};
use crate::error::Result;
use crate::model::{Body, GRAVITY, JointType, Model, Placement};
use crate::ocp::terms::Args;
use crate::scalar::Scalar;

/// Device D: where its base stands, its links' masses and lengths, and its model.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceD {
    /// The rotary joint (m, world frame).
    pub base: [f64; 2],
    /// Mass of link I, the hollow cylinder turning about the base (kg).
    pub m_i: f64,
    /// Length of link I (m): x_D, link II's proximal end from the base, runs
    /// along it.
    pub l_i: f64,
    /// Mass of link II, the solid cylinder sliding along link I (kg).
    pub m_ii: f64,
    /// Length of link II (m): the grab bar is its distal end, `x_D + l_ii`
    /// from the base.
    pub l_ii: f64,
    model: Model,
}

impl DeviceD {
    /// Device D with its rotary base at `base` (m, world) and links I and II of
    /// masses `m_i`, `m_ii` (kg) and lengths `l_i`, `l_ii` (m); an error where
    /// its model is not valid.
    pub fn new(base: [f64; 2], m_i: f64, l_i: f64, m_ii: f64, l_ii: f64) -> Result<DeviceD> {
        Ok(DeviceD {
            base,
            m_i,
            l_i,
            m_ii,
            l_ii,
            model: device_d_model(base, m_i, l_i, m_ii, l_ii)?,
        })
    }

    /// θ_D, x_D and their rates and accelerations from the grab bar's motion.
    pub fn configuration(&self, path: &PointMotion) -> ([f64; 2], [f64; 2], [f64; 2]) {
        device_d_configuration(self.base, self.l_ii, path.p, path.v, path.a)
    }

    /// Eqs. 14-15 of seed 000 as printed: `(F_D, T_D)`. `w = (F_xcl, F_ycl, T_c)` is
    /// the wrench the human applies to the device: eq. 13 adds it to the human's
    /// torques, which makes it the reaction to the device's wrench on the hand.
    pub fn printed_eq14_15(
        &self,
        q: [f64; 2],
        v: [f64; 2],
        a: [f64; 2],
        w: [f64; 3],
    ) -> (f64, f64) {
        let (m_i, l_i, m_ii, l_ii) = (self.m_i, self.l_i, self.m_ii, self.l_ii);
        let g = GRAVITY;
        let (th, xd) = (q[0], q[1]);
        let (c, s) = (th.cos(), th.sin());
        let (r_i, r_ii) = (0.5 * l_i, 0.5 * l_ii);
        let i_i = m_i * l_i * l_i / 12.0;
        let f_d = m_ii * a[1] + m_ii * g - w[0] * c - w[1] * s;
        let t_d = (i_i + m_i * r_i * r_i) * a[0]
            + m_ii * (xd + r_ii).powi(2) * a[0]
            + 2.0 * m_ii * (xd + r_ii) * v[1] * v[0]
            + (m_i * r_i + m_ii * (xd + r_ii)) * g * c
            + (xd + l_ii) * (-w[1] * s + w[0] * c)
            + w[2];
        (f_d, t_d)
    }

    /// `(F_D, T_D)` derived by hand from free-body balances of links I and II (`w`
    /// = the human's wrench on the device, at the grab bar): what eqs. 14-15 should
    /// read. Radial balance of link II, moments about the base of both links.
    pub fn derived_eq14_15(
        &self,
        q: [f64; 2],
        v: [f64; 2],
        a: [f64; 2],
        w: [f64; 3],
    ) -> (f64, f64) {
        let (m_i, l_i, m_ii, l_ii) = (self.m_i, self.l_i, self.m_ii, self.l_ii);
        let g = GRAVITY;
        let (th, xd) = (q[0], q[1]);
        let (c, s) = (th.cos(), th.sin());
        let (r_i, r_ii) = (0.5 * l_i, 0.5 * l_ii);
        let (i_i, i_ii) = (m_i * l_i * l_i / 12.0, m_ii * l_ii * l_ii / 12.0);
        let rr = xd + r_ii;
        let f_d = m_ii * (a[1] - rr * v[0] * v[0]) + m_ii * g * s - (w[0] * c + w[1] * s);
        let t_d = (i_i + m_i * r_i * r_i + i_ii + m_ii * rr * rr) * a[0]
            + 2.0 * m_ii * rr * v[1] * v[0]
            + (m_i * r_i + m_ii * rr) * g * c
            - (xd + l_ii) * (w[1] * c - w[0] * s)
            - w[2];
        (f_d, t_d)
    }
}

impl Parametric for DeviceD {
    /// Link I's and link II's lengths and the rotary base's position; the
    /// masses stay (a design changes the geometry, not the material).
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("l_i", self.l_i, "m"),
            Parameter::new("l_ii", self.l_ii, "m"),
            Parameter::new("base_x", self.base[0], "m"),
            Parameter::new("base_y", self.base[1], "m"),
        ]
    }
    /// Lengths that are not positive leave the device as it was.
    fn set_parameters(&mut self, p: &[f64]) {
        if let Ok(d) = DeviceD::new([p[2], p[3]], self.m_i, p[0], self.m_ii, p[1]) {
            *self = d;
        }
    }
}

impl Device for DeviceD {
    fn name(&self) -> &'static str {
        "d"
    }
    fn model(&self) -> Option<&Model> {
        Some(&self.model)
    }
    /// The reach: `l_II ≤ |p − base| ≤ l_I + l_II` (the shaft fully retracted,
    /// fully extended). It is also what holding the device freely imposes (the
    /// default [`Device::hold`]: these rows, no closure solved).
    fn n_path(&self) -> usize {
        2
    }
    fn path<T: Scalar>(&self, p: [T; 2], _closure: T, out: &mut [T]) {
        let (dx, dy) = (p[0] - self.base[0], p[1] - self.base[1]);
        let d = (dx * dx + dy * dy).sqrt();
        out[0] = -d + self.l_ii;
        out[1] = d - (self.l_i + self.l_ii);
    }
    /// The same reach with `design = [l_I, l_II, base_x, base_y]` as variables
    /// (kept apart from [`Device::path`] so that the fixed design's arithmetic,
    /// and so its optimum, stays exactly what it was).
    fn path_designed<T: Scalar>(&self, p: [T; 2], _closure: T, design: &[T], out: &mut [T]) {
        let (dx, dy) = (p[0] - design[2], p[1] - design[3]);
        let d = (dx * dx + dy * dy).sqrt();
        out[0] = -d + design[1];
        out[1] = d - (design[0] + design[1]);
    }
    /// Any hand path within its reach: the lift's vertical one too.
    fn starts_from_lift(&self) -> bool {
        true
    }
    fn actuator_wrenches(&self, path: &PointMotion, w: [f64; 3]) -> Actuation {
        let l_ii = self.l_ii;
        let (cq, cv, ca) = self.configuration(path);
        // the human's wrench on the device: the reaction to the device's on the hand
        let f = ExternalForce {
            body: 1,
            point: [l_ii, 0.0],
            force: [-w[0], -w[1]],
            moment: -w[2],
        };
        let mut data = Data::new(&self.model);
        let act = dynamics::rnea_with_fext(&self.model, &mut data, &cq, &cv, &ca, &[f]).to_vec();
        let end = dynamics::point_position(&data, 1, [l_ii, 0.0]);
        let hand = path.p;
        // the paper's F_xcl, F_ycl, T_c are the human's wrench on the device (eq. 13)
        let (pf, pt) = self.printed_eq14_15(cq, cv, ca, [-w[0], -w[1], -w[2]]);
        Actuation {
            joints: vec![
                ActuatedJoint {
                    name: "device_rotation",
                    joint: JointType::Revolute,
                    q: cq[0],
                    force: act[0],
                },
                ActuatedJoint {
                    name: "device_extension",
                    joint: JointType::Prismatic,
                    q: cq[1],
                    force: act[1],
                },
            ],
            moment: act[0],
            closure: ((end[0] - hand[0]).powi(2) + (end[1] - hand[1]).powi(2)).sqrt(),
            printed: Some([pt, pf]),
        }
    }
}

/// Today's `[device]` defaults (seed 000's device): the base 1.2 m behind the
/// ankle on its level, link I 0.85 m and 12 kg, link II 0.8 m and 6 kg.
const DEFAULT_BASE: [f64; 2] = [-1.2, 0.0];

impl FromTable for DeviceD {
    /// `base` (`[x, y]`, m, default `[-1.2, 0]`), `l_i`, `l_ii` (m, default
    /// 0.85, 0.8), `m_i`, `m_ii` (kg, default 12, 6): today's `[device]` keys
    /// and defaults. The scene's place is not used (the base is the device's own).
    fn from_args(args: &mut Args, _place: &super::Placement) -> std::result::Result<Self, String> {
        let base = pair(args, "base")?.unwrap_or(DEFAULT_BASE);
        for (i, b) in base.iter().enumerate() {
            if !b.is_finite() {
                return Err(format!("base[{i}]: must be finite, found {b}"));
            }
        }
        // the keys read in a fixed order, so the first bad one is the one named
        let l_i = positive(args, "l_i", 0.85)?;
        let l_ii = positive(args, "l_ii", 0.8)?;
        let m_i = positive(args, "m_i", 12.0)?;
        let m_ii = positive(args, "m_ii", 6.0)?;
        DeviceD::new(base, m_i, l_i, m_ii, l_ii).map_err(|e| e.to_string())
    }
}

/// Device D as a multibody model: link I (hollow cylinder, revolute at the base,
/// angle θ_D from +x) and link II (solid cylinder, prismatic along link I, its
/// proximal end at x_D from the base). Both slender: I = m l²/12 about the CoM.
pub fn device_d_model(base: [f64; 2], m_i: f64, l_i: f64, m_ii: f64, l_ii: f64) -> Result<Model> {
    let bodies = vec![
        Body {
            name: "link_I".into(),
            joint_name: "device_rotation".into(),
            parent: None,
            joint: JointType::Revolute,
            placement: Placement::at(base[0], base[1]),
            length: l_i,
            mass: m_i,
            com: [0.5 * l_i, 0.0],
            inertia: m_i * l_i * l_i / 12.0,
        },
        Body {
            name: "link_II".into(),
            joint_name: "device_extension".into(),
            parent: Some(0),
            joint: JointType::Prismatic,
            placement: Placement::ORIGIN,
            length: l_ii,
            mass: m_ii,
            com: [0.5 * l_ii, 0.0],
            inertia: m_ii * l_ii * l_ii / 12.0,
        },
    ];
    Model::new("device_d", bodies, GRAVITY)
}

/// θ_D, x_D and their rates and accelerations from the grab bar's position,
/// velocity and acceleration (polar coordinates about the base).
pub fn device_d_configuration(
    base: [f64; 2],
    l_ii: f64,
    p: [f64; 2],
    v: [f64; 2],
    a: [f64; 2],
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (dx, dy) = (p[0] - base[0], p[1] - base[1]);
    let d2 = dx * dx + dy * dy;
    let d = d2.sqrt();
    let th = dy.atan2(dx);
    let dd = (dx * v[0] + dy * v[1]) / d;
    let thd = (dx * v[1] - dy * v[0]) / d2;
    let ddd = (v[0] * v[0] + v[1] * v[1] + dx * a[0] + dy * a[1]) / d - dd * dd / d;
    let thdd = (dx * a[1] - dy * a[0]) / d2 - 2.0 * dd * thd / d;
    ([th, d - l_ii], [thd, dd], [thdd, ddd])
}
