//! Seed 001's five-segment human in three dimensions: an open chain from the right
//! ankle through the right shank, right thigh, head-arms-trunk (the body `trunk`,
//! as in every model), left thigh to the left shank, 11 degrees of freedom (3-DOF
//! ankles and hips as three revolutes on massless bodies, 1-DOF knees), de Leva
//! (1996) inertias about all three axes.
//!
//! Frames: world y up, the person faces −x, z lateral (the right leg at +z). Every
//! segment's long axis is its local y, from the joint nearer the right ankle to the
//! farther one: the right shank and thigh point up, the left thigh and shank down
//! (their joint frames are turned by π about x; with the chain running down the
//! left leg the two sign flips cancel, so equal angles flex both legs alike and
//! keep the left ankle at the right's mirror). Revolute order along the chain, as
//! seed 001 numbers its eleven coordinates: right ankle and right hip z (flexion),
//! x (ab/adduction), y (axial rotation); left hip y, x, z. Singular when an x angle
//! is ±90°. At q = 0 the subject stands upright with the feet under the hips; the left
//! ankle is the chain's free end, at (0, 0, −w).

use super::anthropometry::{Anthropometry, Segment, Sex};
use super::model3::{Body3, Joint3, Model3};
use crate::error::Result;

/// The five-segment chain and the points that matter.
#[derive(Clone, Debug)]
pub struct FiveSegment3d {
    /// The chain, rooted at the right ankle.
    pub model: Model3,
    /// Half the distance between the hip joint centres (m): the ankles are at z = ±w.
    pub half_hip_width: f64,
    /// Index of the body holding the left ankle (the left shank, the free end).
    pub left_shank: usize,
    /// The left ankle in the left shank's frame (m).
    pub left_ankle: [f64; 3],
    /// Indices of the eleven coordinates, by name.
    pub coordinates: Vec<String>,
}

/// The eleven coordinates in chain order, as seed 001 numbers them.
pub const COORDINATES: [&str; 11] = [
    "r_ankle_flexion",
    "r_ankle_adduction",
    "r_ankle_rotation",
    "r_knee",
    "r_hip_flexion",
    "r_hip_adduction",
    "r_hip_rotation",
    "l_hip_rotation",
    "l_hip_adduction",
    "l_hip_flexion",
    "l_knee",
];

/// The base of support of one foot, about its ankle, in the ground plane: the
/// feet are not bodies of the chain (their mass is left out), but each ankle
/// stands on one, and its centre of pressure must lie on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foot3d {
    /// Height of the ankle above the sole (m).
    pub ankle_height: f64,
    /// Heel, behind the ankle (x > 0, m: the person faces −x).
    pub heel_x: f64,
    /// Toe tip, in front of the ankle (x < 0, m).
    pub toe_x: f64,
    /// Half the foot's breadth (m), about the ankle in z.
    pub half_width: f64,
}

/// The feet of a subject: de Leva's foot length and ankle height for the sex,
/// the heel [`HEEL_FRACTION`](super::human::HEEL_FRACTION) of the length behind
/// the ankle as in the planar models, and a breadth of 0.055 × stature
/// (Drillis & Contini 1966; de Leva gives none).
pub fn feet(mass: f64, height: f64, sex: Sex) -> Foot3d {
    let a = Anthropometry::new(mass, height, sex);
    let l = a.segment("foot").length;
    let back = super::human::HEEL_FRACTION;
    Foot3d {
        ankle_height: a.ankle_height(),
        heel_x: back * l,
        toe_x: -(1.0 - back) * l,
        half_width: 0.5 * 0.055 * height,
    }
}

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
const FLIP_X: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

fn diag(x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]]
}

/// A rigid part: mass (kg), centre of mass (m), inertia about it (kg m²).
type Part = (f64, [f64; 3], [[f64; 3]; 3]);

/// Lump point-offset parts `(mass, position, inertia about own CoM)` into one
/// body: total mass, CoM, inertia about that CoM (parallel axes).
fn lump(parts: &[Part]) -> Part {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    let mut c = [0.0; 3];
    for p in parts {
        for k in 0..3 {
            c[k] += p.0 * p.1[k] / m;
        }
    }
    let mut i = [[0.0; 3]; 3];
    for p in parts {
        let d = [p.1[0] - c[0], p.1[1] - c[1], p.1[2] - c[2]];
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for a in 0..3 {
            for b in 0..3 {
                let delta = if a == b { 1.0 } else { 0.0 };
                i[a][b] += p.2[a][b] + p.0 * (dd * delta - d[a] * d[b]);
            }
        }
    }
    (m, c, i)
}

/// Build the chain for a subject. Inter-hip distance: 0.103 × stature (about
/// 0.18 m at 1.75 m; de Leva gives none).
pub fn five_segment(mass: f64, height: f64, sex: Sex) -> Result<FiveSegment3d> {
    let a = Anthropometry::new(mass, height, sex);
    let shank = a.segment("shank");
    let w = 0.5 * 0.103 * height;
    let mut b = right_leg(&a, w);
    b.push(trunk_body(&a, height, w));
    b.extend(left_leg(&a, w));
    let coordinates = COORDINATES.map(String::from).to_vec();
    let left_shank = b.len() - 1;
    // the feet are not modelled: the chain carries the rest of the body
    let model = Model3::new(b, [0.0, -crate::model::GRAVITY, 0.0])?;
    Ok(FiveSegment3d {
        model,
        half_hip_width: w,
        left_shank,
        left_ankle: [0.0, shank.length, 0.0],
        coordinates,
    })
}

const X: [f64; 3] = [1.0, 0.0, 0.0];
const Y: [f64; 3] = [0.0, 1.0, 0.0];
const Z: [f64; 3] = [0.0, 0.0, 1.0];

/// A segment's inertia in its frame: the flexion axis z is de Leva's sagittal
/// column, x the transverse, y the long axis.
fn segment_inertia(s: &Segment) -> [[f64; 3]; 3] {
    diag(s.i_transverse, s.i_longitudinal, s.i_sagittal)
}

/// A massless body that only carries one revolute of a multi-axis joint.
fn massless(name: &str, parent: usize, axis: [f64; 3], rot: [[f64; 3]; 3], at: [f64; 3]) -> Body3 {
    Body3 {
        name: name.into(),
        parent: Some(parent),
        joint: Joint3::Revolute { axis },
        placement_rotation: rot,
        placement: at,
        mass: 0.0,
        com: [0.0; 3],
        inertia: [[0.0; 3]; 3],
    }
}

/// Bodies 0–5, up the right leg: the right ankle's flexion (z, hung on the world
/// at z = w) and adduction (x), the right shank on the ankle's axial rotation (y),
/// the right thigh on the knee (z), the right hip's flexion (z) and adduction (x).
fn right_leg(a: &Anthropometry, w: f64) -> Vec<Body3> {
    let (shank, thigh) = (a.segment("shank"), a.segment("thigh"));
    let mut b = vec![Body3 {
        name: "r_ankle_z".into(),
        parent: None,
        joint: Joint3::Revolute { axis: Z },
        placement_rotation: I3,
        placement: [0.0, 0.0, w],
        mass: 0.0,
        com: [0.0; 3],
        inertia: [[0.0; 3]; 3],
    }];
    b.push(massless("r_ankle_x", 0, X, I3, [0.0; 3]));
    // the right shank: de Leva measures its CoM from the knee
    b.push(Body3 {
        name: "r_shank".into(),
        parent: Some(1),
        joint: Joint3::Revolute { axis: Y },
        placement_rotation: I3,
        placement: [0.0; 3],
        mass: shank.mass,
        com: [0.0, shank.length - shank.com, 0.0],
        inertia: segment_inertia(&shank),
    });
    b.push(Body3 {
        name: "r_thigh".into(),
        parent: Some(2),
        joint: Joint3::Revolute { axis: Z },
        placement_rotation: I3,
        placement: [0.0, shank.length, 0.0],
        mass: thigh.mass,
        com: [0.0, thigh.length - thigh.com, 0.0],
        inertia: segment_inertia(&thigh),
    });
    b.push(massless("r_hip_z", 3, Z, I3, [0.0, thigh.length, 0.0]));
    b.push(massless("r_hip_x", 4, X, I3, [0.0; 3]));
    b
}

/// Body 6, `trunk`, on the right hip's axial rotation (y): trunk, head and
/// both arms crossed over the chest, lumped in a frame at the mid-hip, y up. Its
/// frame sits at the right hip, so the mid-hip is w towards −z.
fn trunk_body(a: &Anthropometry, height: f64, w: f64) -> Body3 {
    let (trunk, head) = (a.segment("trunk"), a.segment("head"));
    let upper = a.segment("upper_trunk");
    let (ua, fa, hand) = (
        a.segment("upper_arm"),
        a.segment("forearm"),
        a.segment("hand"),
    );
    let trunk_c = [0.0, trunk.length - trunk.com, 0.0];
    let neck = a.neck_length();
    let head_c = [0.0, trunk.length + neck + (head.length - head.com), 0.0];
    let arms_m = 2.0 * (ua.mass + fa.mass + hand.mass);
    let chest = [-0.1 * height / 1.75, trunk.length - upper.com, 0.0];
    let (hat_m, hat_c, hat_i) = lump(&[
        (trunk.mass, trunk_c, segment_inertia(&trunk)),
        (head.mass, head_c, segment_inertia(&head)),
        (arms_m, chest, [[0.0; 3]; 3]),
    ]);
    Body3 {
        name: "trunk".into(),
        parent: Some(5),
        joint: Joint3::Revolute { axis: Y },
        placement_rotation: I3,
        placement: [0.0; 3],
        mass: hat_m,
        com: [hat_c[0], hat_c[1], hat_c[2] - w],
        inertia: hat_i,
    }
}

/// Bodies 7–10, down the left leg, numbered as seed 001 numbers them along the
/// chain: the left hip's rotation (y, its frame turned by π about x, at the left
/// hip 2w towards −z), adduction (x) and flexion (z, carrying the left thigh),
/// then the left shank on the knee (z). Their long axes point down, so their
/// centres of mass are measured from the proximal joint as de Leva gives them.
fn left_leg(a: &Anthropometry, w: f64) -> [Body3; 4] {
    let (shank, thigh) = (a.segment("shank"), a.segment("thigh"));
    [
        massless("l_hip_y", 6, Y, FLIP_X, [0.0, 0.0, -2.0 * w]),
        massless("l_hip_x", 7, X, I3, [0.0; 3]),
        Body3 {
            name: "l_thigh".into(),
            parent: Some(8),
            joint: Joint3::Revolute { axis: Z },
            placement_rotation: I3,
            placement: [0.0; 3],
            mass: thigh.mass,
            com: [0.0, thigh.com, 0.0],
            inertia: segment_inertia(&thigh),
        },
        Body3 {
            name: "l_shank".into(),
            parent: Some(9),
            joint: Joint3::Revolute { axis: Z },
            placement_rotation: I3,
            placement: [0.0, thigh.length, 0.0],
            mass: shank.mass,
            com: [0.0, shank.com, 0.0],
            inertia: segment_inertia(&shank),
        },
    ]
}
