//! Models: descriptions of bodies and joints, kept apart from the scratch space
//! of the algorithms (`Data`, in the `dynamics` module), as Pinocchio keeps
//! `Model` apart from `Data`. Nothing here depends on the algorithms: `dynamics`
//! reads models, never the other way round.
//!
//! Conventions (SI units and radians everywhere in sitstand):
//! * the sagittal plane is x (forward) - y (up); angles are counter-clockwise about z;
//! * every body has its own frame whose origin is its joint (the proximal end)
//!   and whose x axis points along the segment towards its distal end;
//! * a revolute joint rotates the body frame by `q` about z relative to the joint
//!   frame; a prismatic joint translates it by `q` along the joint frame's x axis;
//!   a fixed joint welds it (a foot on the ground).

pub mod anthropometry;
pub mod chair;
pub mod human;
pub mod human3d;
pub mod limits;
pub mod model3;
pub mod presets;
pub mod ranges;

use crate::error::{Error, Result};
use serde::Serialize;

/// The kind of joint that connects a body to its parent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointType {
    /// One rotation about the z axis (normal to the sagittal plane).
    Revolute,
    /// One translation along the joint frame's x axis.
    Prismatic,
    /// No motion: the body is welded to its parent.
    Fixed,
}

/// Where a joint frame sits in its parent's body frame (or the world, for a root).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Placement {
    /// Joint frame origin along the parent's x axis (m).
    pub x: f64,
    /// Joint frame origin along the parent's y axis (m).
    pub y: f64,
    /// Rotation of the joint frame from the parent's (rad, counter-clockwise).
    pub angle: f64,
}

impl Placement {
    /// The parent's own frame: no offset, no rotation.
    pub const ORIGIN: Placement = Placement {
        x: 0.0,
        y: 0.0,
        angle: 0.0,
    };
    /// A joint frame at `(x, y)` (m) in the parent's frame, not rotated.
    pub fn at(x: f64, y: f64) -> Self {
        Placement { x, y, angle: 0.0 }
    }
}

/// One rigid body and the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Body {
    /// Segment name, e.g. `shank`.
    pub name: String,
    /// Joint name, e.g. `ankle`; trajectory columns are named after it (`q_ankle`).
    pub joint_name: String,
    /// Index of the parent body; `None` for a body attached to the world.
    pub parent: Option<usize>,
    /// How the body moves relative to its joint frame.
    pub joint: JointType,
    /// Joint frame in the parent's body frame.
    pub placement: Placement,
    /// Segment length: the distal end is at `(length, 0)` in the body frame.
    pub length: f64,
    /// Mass (kg), >= 0.
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: [f64; 2],
    /// Moment of inertia about the centre of mass, about z.
    pub inertia: f64,
}

/// A tree of rigid bodies in the sagittal plane.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Model {
    /// Model name (a preset's, or built from the subject: `threelink_male_70kg_1.75m`).
    pub name: String,
    /// The bodies, every parent before its children.
    pub bodies: Vec<Body>,
    /// Gravitational acceleration (m/s²), acting along -y.
    pub gravity: f64,
    /// For each body, the index of its coordinate in `q`, if its joint moves.
    #[serde(skip)]
    pub q_index: Vec<Option<usize>>,
    /// For each body, the moving bodies from the root down to it (inclusive).
    #[serde(skip)]
    pub support: Vec<Vec<usize>>,
    /// Number of coordinates (moving joints).
    pub nq: usize,
}

/// Standard gravity as used by the seeds (002 states g = 9.81 m/s²).
pub const GRAVITY: f64 = 9.81;

impl Model {
    /// Build a model, checking every parameter. Bodies must come after their parents.
    pub fn new(name: impl Into<String>, bodies: Vec<Body>, gravity: f64) -> Result<Model> {
        let name = name.into();
        if bodies.is_empty() {
            return Err(Error::Model(format!("model `{name}` has no bodies")));
        }
        if !gravity.is_finite() || gravity < 0.0 {
            return Err(Error::Model(format!(
                "gravity must be finite and >= 0, got {gravity}"
            )));
        }
        let mut q_index = Vec::with_capacity(bodies.len());
        let mut support: Vec<Vec<usize>> = Vec::with_capacity(bodies.len());
        let mut nq = 0;
        for (i, b) in bodies.iter().enumerate() {
            let place = format!("body `{}`", b.name);
            let finite = [
                b.length,
                b.mass,
                b.com[0],
                b.com[1],
                b.inertia,
                b.placement.x,
                b.placement.y,
                b.placement.angle,
            ];
            if finite.iter().any(|v| !v.is_finite()) {
                return Err(Error::Model(format!(
                    "{place}: parameters must be finite numbers"
                )));
            }
            if b.mass < 0.0 {
                return Err(Error::Model(format!(
                    "{place}: mass must be >= 0 kg, got {}",
                    b.mass
                )));
            }
            if b.inertia < 0.0 {
                return Err(Error::Model(format!(
                    "{place}: inertia must be >= 0 kg m^2, got {}",
                    b.inertia
                )));
            }
            if b.length < 0.0 {
                return Err(Error::Model(format!(
                    "{place}: length must be >= 0 m, got {}",
                    b.length
                )));
            }
            if let Some(p) = b.parent
                && p >= i
            {
                return Err(Error::Model(format!(
                    "{place}: parent index {p} must refer to an earlier body"
                )));
            }
            if bodies[..i].iter().any(|o| o.name == b.name) {
                return Err(Error::Model(format!("{place}: duplicate body name")));
            }
            let mut s = b.parent.map(|p| support[p].clone()).unwrap_or_default();
            if b.joint == JointType::Fixed {
                q_index.push(None);
            } else {
                if bodies[..i]
                    .iter()
                    .any(|o| o.joint != JointType::Fixed && o.joint_name == b.joint_name)
                {
                    return Err(Error::Model(format!(
                        "{place}: duplicate joint name `{}`",
                        b.joint_name
                    )));
                }
                q_index.push(Some(nq));
                nq += 1;
                s.push(i);
            }
            support.push(s);
        }
        let total: f64 = bodies.iter().map(|b| b.mass).sum();
        if total <= 0.0 {
            return Err(Error::Model(format!("model `{name}` has zero total mass")));
        }
        Ok(Model {
            name,
            bodies,
            gravity,
            q_index,
            support,
            nq,
        })
    }

    /// Number of bodies, moving or welded.
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }

    /// Sum of the body masses (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Body index by segment name.
    pub fn body(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Whether the root body is welded to the world (a foot on the floor).
    pub fn welded_root(&self) -> bool {
        self.bodies
            .first()
            .is_some_and(|b| b.joint == JointType::Fixed)
    }

    /// Names of the moving joints, in coordinate order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.bodies
            .iter()
            .zip(&self.q_index)
            .filter(|(_, q)| q.is_some())
            .map(|(b, _)| b.joint_name.as_str())
            .collect()
    }

    /// Coordinate index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.bodies
            .iter()
            .zip(&self.q_index)
            .find(|(b, q)| q.is_some() && b.joint_name == name)
            .and_then(|(_, q)| *q)
    }

    /// Body index driven by coordinate `k`.
    pub fn body_of_coordinate(&self, k: usize) -> usize {
        self.q_index
            .iter()
            .position(|q| *q == Some(k))
            .expect("coordinate index out of range")
    }

    /// The model as JSON: per body its name, parent, joint type and axis, length,
    /// mass, centre-of-mass offset and inertia about the centre of mass.
    pub fn to_json(&self) -> serde_json::Value {
        let bodies: Vec<_> = self
            .bodies
            .iter()
            .map(|b| {
                let axis = match b.joint {
                    JointType::Revolute => serde_json::json!([0.0, 0.0, 1.0]),
                    JointType::Prismatic => {
                        serde_json::json!([b.placement.angle.cos(), b.placement.angle.sin(), 0.0])
                    }
                    JointType::Fixed => serde_json::Value::Null,
                };
                serde_json::json!({
                    "name": b.name,
                    "joint": b.joint_name,
                    "parent": b.parent.map(|p| self.bodies[p].name.clone()),
                    "joint_type": b.joint,
                    "joint_axis": axis,
                    "placement": [b.placement.x, b.placement.y, b.placement.angle],
                    "length_m": b.length,
                    "mass_kg": b.mass,
                    "com_m": b.com,
                    "inertia_com_kgm2": b.inertia,
                })
            })
            .collect();
        serde_json::json!({
            "name": self.name,
            "units": "SI (m, kg, s, N), radians",
            "gravity_mps2": self.gravity,
            "nq": self.nq,
            "joints": self.joint_names(),
            "total_mass_kg": self.total_mass(),
            "bodies": bodies,
        })
    }

    /// The model back from [`Model::to_json`] (what `model.json` holds); `origin`
    /// names the file in errors.
    pub fn from_json(v: &serde_json::Value, origin: &str) -> Result<Model> {
        let bad = |what: &str| Error::input(origin, format!("model.json: {what}"));
        let name = v["name"].as_str().ok_or_else(|| bad("no `name`"))?;
        let gravity = v["gravity_mps2"]
            .as_f64()
            .ok_or_else(|| bad("no `gravity_mps2`"))?;
        let list = v["bodies"]
            .as_array()
            .ok_or_else(|| bad("no `bodies` list"))?;
        let names: Vec<&str> = list
            .iter()
            .map(|b| b["name"].as_str().unwrap_or(""))
            .collect();
        let mut bodies = Vec::with_capacity(list.len());
        for (i, b) in list.iter().enumerate() {
            let f = |k: &str| {
                b[k].as_f64()
                    .ok_or_else(|| bad(&format!("body {i}: `{k}` is not a number")))
            };
            let pair = |k: &str, n: usize| -> Result<Vec<f64>> {
                let a = b[k]
                    .as_array()
                    .filter(|a| a.len() == n)
                    .ok_or_else(|| bad(&format!("body {i}: `{k}` needs {n} numbers")))?;
                a.iter()
                    .map(|x| x.as_f64().ok_or_else(|| bad(&format!("body {i}: `{k}`"))))
                    .collect()
            };
            let joint = match b["joint_type"].as_str() {
                Some("revolute") => JointType::Revolute,
                Some("prismatic") => JointType::Prismatic,
                Some("fixed") => JointType::Fixed,
                _ => return Err(bad(&format!("body {i}: unknown `joint_type`"))),
            };
            let parent = match &b["parent"] {
                serde_json::Value::Null => None,
                p => {
                    let pn = p
                        .as_str()
                        .ok_or_else(|| bad(&format!("body {i}: `parent`")))?;
                    Some(
                        names
                            .iter()
                            .position(|n| *n == pn)
                            .ok_or_else(|| bad(&format!("body {i}: unknown parent `{pn}`")))?,
                    )
                }
            };
            let pl = pair("placement", 3)?;
            let com = pair("com_m", 2)?;
            bodies.push(Body {
                name: names[i].to_string(),
                joint_name: b["joint"].as_str().unwrap_or("").to_string(),
                parent,
                joint,
                placement: Placement {
                    x: pl[0],
                    y: pl[1],
                    angle: pl[2],
                },
                length: f("length_m")?,
                mass: f("mass_kg")?,
                com: [com[0], com[1]],
                inertia: f("inertia_com_kgm2")?,
            });
        }
        Model::new(name, bodies, gravity)
    }

    /// A readable table of the bodies.
    pub fn table(&self) -> String {
        let mut s = format!(
            "model {} ({} bodies, {} coordinates, {:.3} kg)\n",
            self.name,
            self.nbodies(),
            self.nq,
            self.total_mass()
        );
        s += &format!(
            "{:<12} {:<10} {:<12} {:<9} {:>8} {:>8} {:>16} {:>10}\n",
            "body", "joint", "parent", "type", "len m", "mass kg", "com m (x, y)", "I kgm2"
        );
        for b in &self.bodies {
            let parent = b
                .parent
                .map(|p| self.bodies[p].name.as_str())
                .unwrap_or("world");
            let ty = match b.joint {
                JointType::Revolute => "revolute",
                JointType::Prismatic => "prismatic",
                JointType::Fixed => "fixed",
            };
            s += &format!(
                "{:<12} {:<10} {:<12} {:<9} {:>8.4} {:>8.3} {:>7.4}, {:>7.4} {:>10.4}\n",
                b.name, b.joint_name, parent, ty, b.length, b.mass, b.com[0], b.com[1], b.inertia
            );
        }
        s
    }
}

/// Convenience for building serial chains: each body attached at the distal end of the previous one.
pub struct ChainLink<'a> {
    /// Body (segment) name.
    pub name: &'a str,
    /// Name of the revolute joint at its proximal end.
    pub joint: &'a str,
    /// Length (m), proximal to distal joint.
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Distance of the centre of mass from the proximal joint, along the segment.
    pub com: f64,
    /// Moment of inertia about the centre of mass, about z (kg m²).
    pub inertia: f64,
}

/// A serial chain of revolute joints, the first hinged at `base` in the world,
/// each next joint at the distal end of the previous link.
pub fn serial_chain(name: &str, base: Placement, links: &[ChainLink]) -> Result<Model> {
    let bodies = links
        .iter()
        .enumerate()
        .map(|(i, l)| Body {
            name: l.name.into(),
            joint_name: l.joint.into(),
            parent: if i == 0 { None } else { Some(i - 1) },
            joint: JointType::Revolute,
            placement: if i == 0 {
                base
            } else {
                Placement::at(links[i - 1].length, 0.0)
            },
            length: l.length,
            mass: l.mass,
            com: [l.com, 0.0],
            inertia: l.inertia,
        })
        .collect();
    Model::new(name, bodies, GRAVITY)
}
