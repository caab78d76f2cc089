//! `model.osim`: the planar model as an OpenSim 4 model, so that `motion.mot`
//! drives it and OpenSim's inverse dynamics reproduces `forces.sto`.
//!
//! Frames. sitstand's person faces −x with z out of the page; OpenSim's faces +x.
//! The OpenSim ground is sitstand's world turned by 180° about y (x → −x, z → −z)
//! and lifted so that its origin lies on the floor under the ankle; each body's
//! OpenSim frame is its sitstand frame turned the same way, so a body-fixed point
//! `(x, y)` is `(−x, y, 0)` in OpenSim and a rotation `θ` about sitstand's z is a
//! rotation `−θ` about OpenSim's. Every moving joint is a `CustomJoint` whose one
//! coordinate is the standard one of [`crate::io::opensim::COORDINATES`]
//! (`q_osim = sign · q + offset`): the rotation axis `(0, 0, −sign)` and the parent
//! frame's orientation `−placement + sign · offset` make the joint's motion exactly
//! sitstand's, the models thus have the same mass matrix and the generalised forces
//! are `sign · tau`. Inertias are the sagittal ones, put on all three axes (only
//! z matters for a planar motion).

use crate::io::opensim::osim_coordinate;
use crate::model::human::Human;
use crate::model::{Body, JointType};
use std::fmt::Write;

/// A chair seat to draw (it takes no part in the dynamics): the top of the seat
/// at `height` above the floor, centred at `x` (sitstand's world x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chair {
    /// The seat's centre along sitstand's world x (m; the person faces −x, so a
    /// seat behind the person is at x > 0).
    pub x: f64,
    /// The top of the seat above the floor (m); drawn at least 2 cm high.
    pub height: f64,
}

/// OpenSim's name for a sitstand segment (the lumped left and right sides).
fn body_name(segment: &str) -> String {
    match segment {
        "foot" => "foot",
        "shank" => "tibia",
        "thigh" => "femur",
        "trunk" => "torso",
        "upper_arm" => "humerus",
        "forearm" => "forearm_hand",
        s => s,
    }
    .to_string()
}

fn v3(v: [f64; 3]) -> String {
    // OpenSim reads plain decimal numbers; `{:?}` keeps them exact
    format!("{:?} {:?} {:?}", v[0] + 0.0, v[1] + 0.0, v[2] + 0.0)
}

fn offset_frame(s: &mut String, name: &str, parent: &str, translation: [f64; 3], angle_z: f64) {
    let _ = write!(
        s,
        "\t\t\t\t\t\t<PhysicalOffsetFrame name=\"{name}\">\n\
         \t\t\t\t\t\t\t<socket_parent>{parent}</socket_parent>\n\
         \t\t\t\t\t\t\t<translation>{}</translation>\n\
         \t\t\t\t\t\t\t<orientation>{}</orientation>\n\
         \t\t\t\t\t\t</PhysicalOffsetFrame>\n",
        v3(translation),
        v3([0.0, 0.0, angle_z])
    );
}

fn axis(s: &mut String, name: &str, dir: [f64; 3], coordinate: Option<&str>) {
    let function = match coordinate {
        Some(_) => {
            "<LinearFunction name=\"function\"><coefficients> 1 0</coefficients></LinearFunction>"
                .to_string()
        }
        None => "<Constant name=\"function\"><value>0</value></Constant>".to_string(),
    };
    let _ = write!(
        s,
        "\t\t\t\t\t\t<TransformAxis name=\"{name}\">\n\
         \t\t\t\t\t\t\t<coordinates>{}</coordinates>\n\
         \t\t\t\t\t\t\t<axis>{}</axis>\n\
         \t\t\t\t\t\t\t{function}\n\
         \t\t\t\t\t\t</TransformAxis>\n",
        coordinate.unwrap_or(""),
        v3(dir)
    );
}

/// The OpenSim 4 model (`.osim` XML) of a human, with a chair if given.
pub fn model_osim(human: &Human, chair: Option<Chair>) -> String {
    let model = &human.model;
    let mut s = String::new();
    let _ = write!(
        s,
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n\
         <OpenSimDocument Version=\"40000\">\n\
         \t<Model name=\"{}\">\n\
         \t\t<credits>written by sitstand from {}</credits>\n\
         \t\t<length_units>meters</length_units>\n\
         \t\t<force_units>N</force_units>\n\
         \t\t<gravity>{}</gravity>\n\
         \t\t<BodySet name=\"bodyset\">\n\t\t\t<objects>\n",
        xml(&model.name),
        xml(&human.source),
        v3([0.0, -model.gravity, 0.0])
    );
    let names: Vec<String> = model.bodies.iter().map(|b| body_name(&b.name)).collect();
    for (b, name) in model.bodies.iter().zip(&names) {
        push_body(&mut s, b, name);
    }
    if let Some(c) = chair {
        push_chair_body(&mut s, c);
    }
    s += "\t\t\t</objects>\n\t\t</BodySet>\n\t\t<JointSet name=\"jointset\">\n\t\t\t<objects>\n";
    for (k, b) in model.bodies.iter().enumerate() {
        push_joint(&mut s, b, &names, k, human.foot.ankle_height);
    }
    if let Some(c) = chair {
        push_chair_joint(&mut s, c);
    }
    s += "\t\t\t</objects>\n\t\t</JointSet>\n\t</Model>\n</OpenSimDocument>\n";
    s
}

/// A segment as an OpenSim `Body`: mass (kg), centre of mass in the body's
/// OpenSim frame (x mirrored) and the sagittal inertia (kg·m², about the CoM) on
/// all three axes.
fn push_body(s: &mut String, b: &Body, name: &str) {
    let i = b.inertia;
    let _ = write!(
        s,
        "\t\t\t\t<Body name=\"{name}\">\n\
         \t\t\t\t\t<mass>{:?}</mass>\n\
         \t\t\t\t\t<mass_center>{}</mass_center>\n\
         \t\t\t\t\t<inertia>{} 0 0 0</inertia>\n\
         \t\t\t\t</Body>\n",
        b.mass,
        v3([-b.com[0], b.com[1], 0.0]),
        v3([i, i, i])
    );
}

/// The chair as a nominal body (1 kg, drawn as a brick the height of the seat).
fn push_chair_body(s: &mut String, c: Chair) {
    let _ = write!(
        s,
        "\t\t\t\t<Body name=\"chair\">\n\
         \t\t\t\t\t<mass>1</mass>\n\
         \t\t\t\t\t<mass_center>0 0 0</mass_center>\n\
         \t\t\t\t\t<inertia>0.01 0.01 0.01 0 0 0</inertia>\n\
         \t\t\t\t\t<attached_geometry>\n\
         \t\t\t\t\t\t<Brick name=\"seat\"><half_lengths>0.2 {:?} 0.2</half_lengths></Brick>\n\
         \t\t\t\t\t</attached_geometry>\n\
         \t\t\t\t</Body>\n",
        0.5 * c.height.max(0.02)
    );
}

/// The joint of body `k` to its parent (or, for the root, to the ground, lifted
/// by the ankle height `h` (m)): a `WeldJoint` for a fixed joint, else a
/// `CustomJoint` with the standard OpenSim coordinate, its axis and the parent
/// frame turned so that the joint's motion is sitstand's (see the module docs).
fn push_joint(s: &mut String, b: &Body, names: &[String], k: usize, h: f64) {
    let (parent_path, base) = match b.parent {
        Some(p) => (format!("/bodyset/{}", names[p]), [0.0, 0.0, 0.0]),
        None => ("/ground".to_string(), [0.0, h, 0.0]),
    };
    let translation = [base[0] - b.placement.x, base[1] + b.placement.y, 0.0];
    let parent_frame = format!(
        "{}_offset",
        b.parent.map_or("ground", |p| names[p].as_str())
    );
    let child_frame = format!("{}_offset", names[k]);
    let child_path = format!("/bodyset/{}", names[k]);
    let (kind, coordinate) = match b.joint {
        JointType::Fixed => ("WeldJoint", None),
        JointType::Revolute | JointType::Prismatic => {
            ("CustomJoint", Some(osim_coordinate(&b.joint_name)))
        }
    };
    let (sign, offset) = match (&coordinate, b.joint) {
        (Some((_, sign, off)), JointType::Revolute) => (*sign, *off),
        _ => (1.0, 0.0),
    };
    let _ = write!(
        s,
        "\t\t\t\t<{kind} name=\"{}\">\n\
         \t\t\t\t\t<socket_parent_frame>{parent_frame}</socket_parent_frame>\n\
         \t\t\t\t\t<socket_child_frame>{child_frame}</socket_child_frame>\n",
        xml(&b.joint_name)
    );
    if let Some((cname, _, _)) = &coordinate {
        push_coordinate(s, cname, b.joint);
        push_spatial_transform(s, cname, b.joint == JointType::Prismatic, sign);
    }
    *s += "\t\t\t\t\t<frames>\n";
    offset_frame(
        s,
        &parent_frame,
        &parent_path,
        translation,
        -b.placement.angle + sign * offset,
    );
    offset_frame(s, &child_frame, &child_path, [0.0; 3], 0.0);
    let _ = write!(s, "\t\t\t\t\t</frames>\n\t\t\t\t</{kind}>\n");
}

/// The joint's one `Coordinate`: a translation within ±10 m or a rotation within
/// ±2π, free (neither clamped nor locked), 0 by default.
fn push_coordinate(s: &mut String, cname: &str, joint: JointType) {
    let (motion, range) = match joint {
        JointType::Prismatic => ("translational", "-10 10"),
        _ => ("rotational", "-6.2831853071795862 6.2831853071795862"),
    };
    let _ = write!(
        s,
        "\t\t\t\t\t<coordinates>\n\
         \t\t\t\t\t\t<Coordinate name=\"{}\">\n\
         \t\t\t\t\t\t\t<!-- {motion} -->\n\
         \t\t\t\t\t\t\t<default_value>0</default_value>\n\
         \t\t\t\t\t\t\t<range>{range}</range>\n\
         \t\t\t\t\t\t\t<clamped>false</clamped>\n\
         \t\t\t\t\t\t\t<locked>false</locked>\n\
         \t\t\t\t\t\t</Coordinate>\n\
         \t\t\t\t\t</coordinates>\n",
        xml(cname)
    );
}

/// The `SpatialTransform` of a one-coordinate joint: a revolute turns about
/// `(0, 0, −sign)`, a prismatic slides along OpenSim's −x (sitstand's +x); the
/// other four axes are constant zero.
fn push_spatial_transform(s: &mut String, cname: &str, prismatic: bool, sign: f64) {
    *s += "\t\t\t\t\t<SpatialTransform>\n";
    let c = Some(cname);
    axis(s, "rotation1", [0.0, 0.0, -sign], c.filter(|_| !prismatic));
    axis(s, "rotation2", [1.0, 0.0, 0.0], None);
    axis(s, "rotation3", [0.0, 1.0, 0.0], None);
    axis(s, "translation1", [-1.0, 0.0, 0.0], c.filter(|_| prismatic));
    axis(s, "translation2", [0.0, 1.0, 0.0], None);
    axis(s, "translation3", [0.0, 0.0, 1.0], None);
    *s += "\t\t\t\t\t</SpatialTransform>\n";
}

/// The chair welded to the ground, the centre of its brick half the seat height
/// up, at sitstand's `x`.
fn push_chair_joint(s: &mut String, c: Chair) {
    *s += "\t\t\t\t<WeldJoint name=\"ground_chair\">\n\
          \t\t\t\t\t<socket_parent_frame>ground_chair_offset</socket_parent_frame>\n\
          \t\t\t\t\t<socket_child_frame>chair_offset</socket_child_frame>\n\
          \t\t\t\t\t<frames>\n";
    offset_frame(
        s,
        "ground_chair_offset",
        "/ground",
        [-c.x, 0.5 * c.height.max(0.02), 0.0],
        0.0,
    );
    offset_frame(s, "chair_offset", "/bodyset/chair", [0.0; 3], 0.0);
    *s += "\t\t\t\t\t</frames>\n\t\t\t\t</WeldJoint>\n";
}

fn xml(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
