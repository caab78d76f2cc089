//! The parameter tables printed in the seeds, as ready-made models.

use super::anthropometry::{Anthropometry, Sex};
use super::human::{self, FootGeometry, HEEL_FRACTION, Human, SegmentSet};
use super::{Body, ChainLink, GRAVITY, JointType, Model, Placement, serial_chain};
use crate::error::{Error, Result};

/// Parameters of the three-link model of seed 002 (Narváez-Aroche et al. 2017).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThreeLinkParams {
    /// Masses m₁..m₃ (kg): shanks, thighs, head-arms-trunk.
    pub m: [f64; 3],
    /// Inertias about the link centres of mass (kg m²).
    pub i: [f64; 3],
    /// Lengths l₁..l₃ (m): ankle-knee, knee-hip, hip-shoulder.
    pub l: [f64; 3],
    /// Centre-of-mass distances from the lower joint (m).
    pub lc: [f64; 3],
}

/// Seed 002, Table 1 as printed.
pub const NARVAEZ_2017: ThreeLinkParams = ThreeLinkParams {
    m: [9.68, 12.59, 44.57],
    i: [1.16, 0.52, 2.56],
    l: [0.53, 0.41, 0.52],
    lc: [0.265, 0.205, 0.26],
};

/// Seed 002 with the more precise values of the authors' published code, which
/// reproduce the report's own centre-of-mass figures (0.309, 0.6678) and (0, 0.590).
pub const NARVAEZ_2017_PRECISE: ThreeLinkParams = ThreeLinkParams {
    m: [9.68, 12.59, 44.57],
    i: [1.165, 0.519, 2.557],
    l: [0.533, 0.406, 0.52],
    lc: [0.2665, 0.203, 0.26],
};

/// Seed 002, Table 1: the ± half-widths of the uncertainty of m, I, l and l_c.
pub const NARVAEZ_2017_UNCERTAINTY: ThreeLinkParams = ThreeLinkParams {
    m: [0.1; 3],
    i: [0.1; 3],
    l: [0.01; 3],
    lc: [0.01; 3],
};

impl ThreeLinkParams {
    /// The parameters of a three-link serial chain built like [`ThreeLinkParams::model`]
    /// (revolute joints, links end to end, centres of mass on the link axes).
    pub fn from_model(model: &Model) -> Result<Self> {
        let b = &model.bodies;
        let chain = b.len() == 3
            && b.iter().enumerate().all(|(i, x)| {
                x.joint == JointType::Revolute && x.parent == i.checked_sub(1) && x.com[1] == 0.0
            })
            && b[0].placement == Placement::ORIGIN
            && (1..3).all(|i| {
                b[i].placement.x == b[i - 1].length
                    && b[i].placement.y == 0.0
                    && b[i].placement.angle == 0.0
            });
        if !chain {
            return Err(Error::Model(format!(
                "`{}` is not seed 002's three-link chain (three revolute links end to end, centres of mass on the link axes)",
                model.name
            )));
        }
        Ok(ThreeLinkParams {
            m: [b[0].mass, b[1].mass, b[2].mass],
            i: [b[0].inertia, b[1].inertia, b[2].inertia],
            l: [b[0].length, b[1].length, b[2].length],
            lc: [b[0].com[0], b[1].com[0], b[2].com[0]],
        })
    }

    /// The chain as a [`Model`] named `name`: shank, thigh and trunk on the
    /// ankle, knee and hip, links end to end, centres of mass on the link axes.
    pub fn model(&self, name: &str) -> Result<Model> {
        let names = [("shank", "ankle"), ("thigh", "knee"), ("trunk", "hip")];
        let links: Vec<ChainLink> = (0..3)
            .map(|k| ChainLink {
                name: names[k].0,
                joint: names[k].1,
                length: self.l[k],
                mass: self.m[k],
                com: self.lc[k],
                inertia: self.i[k],
            })
            .collect();
        serial_chain(name, Placement::ORIGIN, &links)
    }
}

/// Seed 000, Table I (Huston 2009), for an 80.42 kg subject: masses (kg) of the
/// shank, thigh, head-trunk, upper arm and forearm with hand, both sides together.
/// The seed gives no lengths; these come from de Leva (1996), male, for the
/// stated height [`RAKSHIT_2017_HEIGHT`].
pub const RAKSHIT_2017_MASS: [f64; 5] = [8.96, 16.9, 46.28, 4.46, 3.82];
/// Seed 000, Table I: sagittal inertias (kg m²) about the centres of mass of the
/// same five links, both sides together.
pub const RAKSHIT_2017_INERTIA: [f64; 5] = [0.828, 0.83, 2.564, 0.268, 0.317];
/// Height assumed for the seed-000 subject (m): 80.42 kg at 1.75 m (BMI 26).
pub const RAKSHIT_2017_HEIGHT: f64 = 1.75;

/// Seed 003, Table 1, subject S1 (74 kg, 1.72 m): length, centre of gravity (read as
/// measured from the segment's lower joint), half-body mass and inertia.
pub const GERAVAND_S1: [(&str, f64, f64, f64, f64); 3] = [
    ("shank", 0.414, 0.257, 3.346, 0.0476),
    ("thigh", 0.459, 0.224, 9.56, 0.2431),
    ("trunk", 0.736, 0.431, 22.66, 2.6967),
];
/// Seed 003, Table 1, foot: "length" 0.11 m (read as the ankle height), COG
/// (0.115, 0.01) m (read as measured from the heel on the floor), half-body mass.
pub const GERAVAND_S1_FOOT: (f64, [f64; 2], f64) = (0.11, [0.115, 0.01], 1.434);

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 4] = [
    "narvaez2017",
    "narvaez2017_precise",
    "rakshit2017",
    "geravand2016_s1",
];

/// A preset human by name.
pub fn by_name(name: &str) -> Result<Human> {
    // base of support from de Leva feet where the seed gives none
    let foot_for = |mass: f64, height: f64| {
        let a = Anthropometry::new(mass, height, Sex::Male);
        let f = a.segment("foot");
        FootGeometry {
            ankle_height: a.ankle_height(),
            heel_x: HEEL_FRACTION * f.length,
            toe_x: -(1.0 - HEEL_FRACTION) * f.length,
        }
    };
    match name {
        "narvaez2017" => Ok(Human {
            model: NARVAEZ_2017.model(name)?,
            foot: foot_for(66.84, 1.70),
            source: "seed 002 (Narvaez-Aroche et al. 2017), Table 1 as printed".into(),
        }),
        "narvaez2017_precise" => Ok(Human {
            model: NARVAEZ_2017_PRECISE.model(name)?,
            foot: foot_for(66.84, 1.70),
            source: "seed 002, precise values of the authors' code".into(),
        }),
        "rakshit2017" => rakshit2017(),
        "geravand2016_s1" => geravand_s1(),
        _ => Err(Error::Model(format!(
            "unknown preset `{name}` (known: {})",
            NAMES.join(", ")
        ))),
    }
}

fn rakshit2017() -> Result<Human> {
    let base = human::build(80.42, RAKSHIT_2017_HEIGHT, Sex::Male, SegmentSet::FiveLink)?;
    let mut bodies = base.model.bodies.clone();
    for (k, b) in bodies.iter_mut().enumerate() {
        b.mass = RAKSHIT_2017_MASS[k];
        b.inertia = RAKSHIT_2017_INERTIA[k];
    }
    Ok(Human {
        model: Model::new("rakshit2017", bodies, GRAVITY)?,
        foot: base.foot,
        source: format!(
            "seed 000 (Rakshit & Akella), Table I masses and inertias; lengths and CoM positions de Leva male at {RAKSHIT_2017_HEIGHT} m"
        ),
    })
}

fn geravand_s1() -> Result<Human> {
    let (ankle_height, cog, foot_half_mass) = GERAVAND_S1_FOOT;
    let names = ["ankle", "knee", "hip"];
    let links: Vec<ChainLink> = GERAVAND_S1
        .iter()
        .zip(names)
        .map(|(&(seg, l, c, m, i), j)| ChainLink {
            name: seg,
            joint: j,
            length: l,
            mass: 2.0 * m,
            com: c,
            inertia: 2.0 * i,
        })
        .collect();
    let chain = serial_chain("geravand2016_s1", Placement::ORIGIN, &links)?;
    let a = Anthropometry::new(74.0, 1.72, Sex::Male);
    let foot_len = a.segment("foot").length;
    let heel_x = HEEL_FRACTION * foot_len;
    let foot = Body {
        name: "foot".into(),
        joint_name: "ground".into(),
        parent: None,
        joint: JointType::Fixed,
        placement: Placement::ORIGIN,
        length: foot_len,
        mass: 2.0 * foot_half_mass,
        com: [heel_x - cog[0], -ankle_height + cog[1]],
        inertia: 2.0 * a.segment("foot").i_sagittal,
    };
    Ok(Human {
        model: human::with_root("geravand2016_s1", foot, chain)?,
        foot: FootGeometry {
            ankle_height,
            heel_x,
            toe_x: heel_x - foot_len,
        },
        source: "seed 003 (Geravand et al.), Table 1 subject S1, half-body values doubled".into(),
    })
}

/// Whether `human` is one of seed 002's presets exactly (`narvaez2017…`, its
/// Table 1 parameters unchanged): its Monte Carlo then samples Table 1's absolute
/// half-widths about l_i/2, as the report does.
pub fn is_seed002(human: &Human) -> bool {
    human.model.name.starts_with("narvaez2017")
        && by_name(&human.model.name).is_ok_and(|p| p == *human)
}
