//! Human models built from anthropometry: the segment sets of the four seeds.
//!
//! Both legs (and both arms) move together in the sagittal plane, so every link
//! lumps the left and right segments: twice the mass, twice the inertia.
//!
//! Frames: the world origin is at the ankle joint centre, x forward, y up; the
//! floor is the line `y = −ankle_height`. Coordinates, as in seed 002:
//! `q_ankle` is the absolute angle of the shank from the +x axis (π/2 upright),
//! every other joint angle is relative to the parent segment (the knee is
//! negative when flexed, the hip positive when flexed with the trunk forward).

use super::anthropometry::{Anthropometry, Sex};
use super::{Body, ChainLink, GRAVITY, JointType, Model, Placement, serial_chain};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which segments a human model has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentSet {
    /// Shank, thigh, head-arms-trunk (seed 002): ankle, knee, hip.
    ThreeLink,
    /// A foot welded to the floor, then shank, thigh, head-arms-trunk (seed 003, unassisted).
    ThreeLinkFoot,
    /// Lower leg, upper leg, head-trunk, upper arm, forearm with hand (seed 000).
    FiveLink,
    /// Foot (welded), shank, thigh, head-trunk, upper arm, forearm with hand (seed 003).
    SixBody,
}

impl SegmentSet {
    /// Every set with the name scenarios give it (`[subject] segments = ...`).
    pub const ALL: [(&'static str, SegmentSet); 4] = [
        ("three_link", SegmentSet::ThreeLink),
        ("three_link_foot", SegmentSet::ThreeLinkFoot),
        ("five_link", SegmentSet::FiveLink),
        ("six_body", SegmentSet::SixBody),
    ];
}

/// Geometry of the foot on the floor, relative to the ankle joint centre. The
/// person faces −x (see docs/models.md), so the toes lie at −x and the heel at +x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FootGeometry {
    /// Height of the ankle above the floor (the floor is `y = −ankle_height`).
    pub ankle_height: f64,
    /// Heel, behind the ankle (x > 0, m): the back of the base of support.
    pub heel_x: f64,
    /// Toe tip, in front of the ankle (x < 0, m): the front of the base of support.
    pub toe_x: f64,
}

impl FootGeometry {
    /// The base of support along x, `(front, back) = (toe_x, heel_x)`, lower first.
    pub fn support(&self) -> (f64, f64) {
        (self.toe_x.min(self.heel_x), self.toe_x.max(self.heel_x))
    }
}

/// A human model with its foot geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Human {
    /// The rigid-body model.
    pub model: Model,
    /// The foot's base of support and ankle height (whether or not the model has
    /// a foot body).
    pub foot: FootGeometry,
    /// Where the parameters came from.
    pub source: String,
}

/// Fraction of the foot length behind the ankle: the heel lies 25 % of HEEL–TTIP
/// behind the ankle joint centre (a round figure for the malleolus position).
pub const HEEL_FRACTION: f64 = 0.25;

/// Point masses along one axis lumped into one rigid link: (mass, position, inertia about own CoM).
fn lump(parts: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    let x = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / m;
    let i = parts.iter().map(|p| p.2 + p.0 * (p.1 - x).powi(2)).sum();
    (m, x, i)
}

/// Build a human from mass (kg), height (m) and sex with de Leva (1996) parameters.
pub fn build(mass: f64, height: f64, sex: Sex, set: SegmentSet) -> Result<Human> {
    check_subject(mass, height)?;
    let a = Anthropometry::new(mass, height, sex);
    let with_arms = matches!(set, SegmentSet::ThreeLink | SegmentSet::ThreeLinkFoot);
    let mut links = Vec::from(leg_links(&a));
    links.push(trunk_link(&a, with_arms));
    if matches!(set, SegmentSet::FiveLink | SegmentSet::SixBody) {
        links.extend(arm_links(&a));
    }
    let foot_geom = foot_geometry(&a);
    let name = format!("{:?}_{:?}_{mass}kg_{height}m", set, sex).to_lowercase();
    let chain = serial_chain(&name, Placement::ORIGIN, &links)?;
    let model = if matches!(set, SegmentSet::ThreeLinkFoot | SegmentSet::SixBody) {
        with_root(&name, foot_body(&a, &foot_geom), chain)?
    } else {
        chain
    };
    Ok(Human {
        model,
        foot: foot_geom,
        source: format!("de Leva (1996) Table 4, {sex:?}, {mass} kg, {height} m").to_lowercase(),
    })
}

/// The subject's mass (kg, > 0) and height (m, within 0.5–2.6, the range the
/// regressions make sense for) as the builders accept them.
fn check_subject(mass: f64, height: f64) -> Result<()> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(Error::Model(format!(
            "subject mass must be a positive number of kg, got {mass}"
        )));
    }
    if !(height.is_finite() && (0.5..=2.6).contains(&height)) {
        return Err(Error::Model(format!(
            "subject height must be between 0.5 and 2.6 m, got {height}"
        )));
    }
    Ok(())
}

/// Shank (ankle) and thigh (knee), both legs lumped.
fn leg_links(a: &Anthropometry) -> [ChainLink<'static>; 2] {
    let shank = a.segment("shank");
    let thigh = a.segment("thigh");
    [
        ChainLink {
            name: "shank",
            joint: "ankle",
            length: shank.length,
            mass: 2.0 * shank.mass,
            com: shank.length - shank.com, // de Leva measures from the knee
            inertia: 2.0 * shank.i_sagittal,
        },
        ChainLink {
            name: "thigh",
            joint: "knee",
            length: thigh.length,
            mass: 2.0 * thigh.mass,
            com: thigh.length - thigh.com, // de Leva measures from the hip
            inertia: 2.0 * thigh.i_sagittal,
        },
    ]
}

/// The `trunk` body on the hip, from the hip (MIDH) towards the shoulder (SUPR
/// level): trunk and head, and with `with_arms` both arms hanging along the
/// trunk (the head-arms-trunk, HAT, of seeds 002 and 003). Every model calls it
/// `trunk`, whatever it lumps.
fn trunk_link(a: &Anthropometry, with_arms: bool) -> ChainLink<'static> {
    let trunk = a.segment("trunk");
    let head = a.segment("head");
    let neck = a.neck_length();
    let l_hat = trunk.length;
    let trunk_part = (trunk.mass, l_hat - trunk.com, trunk.i_sagittal);
    let head_part = (
        head.mass,
        l_hat + neck + head.length - head.com,
        head.i_sagittal,
    );
    let hat = if with_arms {
        let (ua, fa, hand) = (
            a.segment("upper_arm"),
            a.segment("forearm"),
            a.segment("hand"),
        );
        // arms hanging along the trunk, both sides
        lump(&[
            trunk_part,
            head_part,
            (2.0 * ua.mass, l_hat - ua.com, 2.0 * ua.i_sagittal),
            (
                2.0 * fa.mass,
                l_hat - ua.length - fa.com,
                2.0 * fa.i_sagittal,
            ),
            (
                2.0 * hand.mass,
                l_hat - ua.length - fa.length - hand.com,
                2.0 * hand.i_sagittal,
            ),
        ])
    } else {
        lump(&[trunk_part, head_part])
    };
    ChainLink {
        name: "trunk",
        joint: "hip",
        length: l_hat,
        mass: hat.0,
        com: hat.1,
        inertia: hat.2,
    }
}

/// Upper arm (shoulder) and forearm with hand (elbow), both arms lumped; the
/// forearm link ends at the grip, taken at the hand's centre of mass.
fn arm_links(a: &Anthropometry) -> [ChainLink<'static>; 2] {
    let ua = a.segment("upper_arm");
    let fa = a.segment("forearm");
    let hand = a.segment("hand");
    let grip = fa.length + hand.com;
    let forearm = lump(&[
        (2.0 * fa.mass, fa.com, 2.0 * fa.i_sagittal),
        (2.0 * hand.mass, grip, 2.0 * hand.i_sagittal),
    ]);
    [
        ChainLink {
            name: "upper_arm",
            joint: "shoulder",
            length: ua.length,
            mass: 2.0 * ua.mass,
            com: ua.com,
            inertia: 2.0 * ua.i_sagittal,
        },
        ChainLink {
            name: "forearm",
            joint: "elbow",
            length: grip,
            mass: forearm.0,
            com: forearm.1,
            inertia: forearm.2,
        },
    ]
}

/// The foot's base of support about the ankle: de Leva's ankle height, the heel
/// [`HEEL_FRACTION`] of the foot length behind the ankle.
fn foot_geometry(a: &Anthropometry) -> FootGeometry {
    let foot = a.segment("foot");
    FootGeometry {
        ankle_height: a.ankle_height(),
        heel_x: HEEL_FRACTION * foot.length,
        toe_x: -(1.0 - HEEL_FRACTION) * foot.length,
    }
}

/// Both feet as one body welded to the floor, the root of the models that have it.
fn foot_body(a: &Anthropometry, geom: &FootGeometry) -> Body {
    let foot = a.segment("foot");
    let h_a = geom.ankle_height;
    Body {
        name: "foot".into(),
        joint_name: "ground".into(),
        parent: None,
        joint: JointType::Fixed,
        placement: Placement::ORIGIN,
        length: foot.length,
        mass: 2.0 * foot.mass,
        // centre of mass 44 % (male) of heel-to-toe from the heel, half-way down to the floor
        com: [geom.heel_x - foot.com, -0.5 * h_a],
        inertia: 2.0 * foot.i_sagittal,
    }
}

/// Put `root` under an existing model: the old roots become its children.
pub fn with_root(name: &str, root: Body, chain: Model) -> Result<Model> {
    let mut bodies = vec![root];
    for mut b in chain.bodies {
        b.parent = Some(b.parent.map_or(0, |p| p + 1));
        bodies.push(b);
    }
    Model::new(name, bodies, GRAVITY)
}
