//! Segment inertial parameters from de Leva (1996), "Adjustments to
//! Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9):1223-1230,
//! Table 4 (segment endpoints: joint centres or the landmarks named below).
//!
//! Lengths are the table's mean lengths for the reference subjects (male 73.0 kg,
//! 1.741 m; female 61.9 kg, 1.735 m) and scale with stature; masses are fractions
//! of body mass; centre-of-mass positions are fractions of the segment length from
//! the *first* endpoint named; radii of gyration are fractions of the length.
//!
//! The radius used for planar (sagittal-plane) models is the table's "sagittal"
//! column, the one conventionally used for flexion-extension. The table does not
//! say unambiguously which axis each column belongs to; for the segments used
//! here the sagittal and transverse radii differ by at most 3 % of the length
//! (11 % for the hand, whose inertia is a negligible part of the forearm link).

use serde::{Deserialize, Serialize};

/// Sex of the subject, selecting the de Leva column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sex {
    /// de Leva's male column (reference subject [`REF_MALE`]).
    Male,
    /// de Leva's female column (reference subject [`REF_FEMALE`]).
    Female,
}

/// One row of de Leva (1996) Table 4 for one sex.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentRow {
    /// Segment name as [`Anthropometry::segment`] takes it (`thigh`, `upper_trunk`).
    pub name: &'static str,
    /// Endpoints, first (CoM origin) to second.
    pub endpoints: (&'static str, &'static str),
    /// Mean length of the reference subject (m).
    pub length: f64,
    /// Mass as a fraction of body mass.
    pub mass: f64,
    /// Centre of mass from the first endpoint, fraction of length.
    pub com: f64,
    /// Radius of gyration about the centre of mass, sagittal axis (the one normal
    /// to the sagittal plane, the flexion axis), fraction of length.
    pub r_sagittal: f64,
    /// Radius of gyration about the transverse (ab/adduction) axis, fraction of length.
    pub r_transverse: f64,
    /// Radius of gyration about the segment's long axis, fraction of length.
    pub r_longitudinal: f64,
}

/// de Leva's (1996) male reference subject, `(mass kg, stature m)`: segment
/// lengths scale by stature over this one's.
pub const REF_MALE: (f64, f64) = (73.0, 1.741);
/// de Leva's (1996) female reference subject, `(mass kg, stature m)`.
pub const REF_FEMALE: (f64, f64) = (61.9, 1.735);

macro_rules! row {
    ($n:expr, $a:expr, $b:expr, $l:expr, $m:expr, $c:expr, $rs:expr, $rt:expr, $rl:expr) => {
        SegmentRow {
            name: $n,
            endpoints: ($a, $b),
            length: $l / 1000.0,
            mass: $m / 100.0,
            com: $c / 100.0,
            r_sagittal: $rs / 100.0,
            r_transverse: $rt / 100.0,
            r_longitudinal: $rl / 100.0,
        }
    };
}

/// de Leva (1996) Table 4, males: length (mm), mass (%), CoM (%), radii (%).
pub const MALE: [SegmentRow; 11] = [
    row!("head", "VERT", "MIDG", 203.3, 6.94, 59.76, 36.2, 37.6, 31.2),
    row!(
        "trunk", "SUPR", "MIDH", 531.9, 43.46, 44.86, 37.2, 34.7, 19.1
    ),
    row!(
        "upper_trunk",
        "SUPR",
        "XYPH",
        170.7,
        15.96,
        29.99,
        71.6,
        45.4,
        65.9
    ),
    row!(
        "mid_trunk",
        "XYPH",
        "OMPH",
        215.5,
        16.33,
        45.02,
        48.2,
        38.3,
        46.8
    ),
    row!(
        "lower_trunk",
        "OMPH",
        "MIDH",
        145.7,
        11.17,
        61.15,
        61.5,
        55.1,
        58.7
    ),
    row!(
        "upper_arm",
        "SJC",
        "EJC",
        281.7,
        2.71,
        57.72,
        28.5,
        26.9,
        15.8
    ),
    row!(
        "forearm", "EJC", "WJC", 268.9, 1.62, 45.74, 27.6, 26.5, 12.1
    ),
    row!("hand", "WJC", "MET3", 86.2, 0.61, 79.00, 62.8, 51.3, 40.1),
    row!("thigh", "HJC", "KJC", 422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
    row!("shank", "KJC", "LMAL", 434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
    row!("foot", "HEEL", "TTIP", 258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
];

/// de Leva (1996) Table 4, females.
pub const FEMALE: [SegmentRow; 11] = [
    row!("head", "VERT", "MIDG", 200.2, 6.68, 58.94, 33.0, 35.9, 31.8),
    row!(
        "trunk", "SUPR", "MIDH", 529.3, 42.57, 41.51, 35.7, 33.9, 17.1
    ),
    row!(
        "upper_trunk",
        "SUPR",
        "XYPH",
        142.5,
        15.45,
        20.77,
        74.6,
        50.2,
        71.8
    ),
    row!(
        "mid_trunk",
        "XYPH",
        "OMPH",
        205.3,
        14.65,
        45.12,
        43.3,
        35.4,
        41.5
    ),
    row!(
        "lower_trunk",
        "OMPH",
        "MIDH",
        181.5,
        12.47,
        49.20,
        43.3,
        40.2,
        44.4
    ),
    row!(
        "upper_arm",
        "SJC",
        "EJC",
        275.1,
        2.55,
        57.54,
        27.8,
        26.0,
        14.8
    ),
    row!("forearm", "EJC", "WJC", 264.3, 1.38, 45.59, 26.1, 25.7, 9.4),
    row!("hand", "WJC", "MET3", 78.0, 0.56, 74.74, 53.1, 45.4, 33.5),
    row!("thigh", "HJC", "KJC", 368.5, 14.78, 36.12, 36.9, 36.4, 16.2),
    row!("shank", "KJC", "LMAL", 432.3, 4.81, 44.16, 27.1, 26.7, 9.3),
    row!("foot", "HEEL", "TTIP", 228.3, 1.29, 40.14, 29.9, 27.9, 13.9),
];

/// Height of the ankle joint centre above the floor as a fraction of stature
/// (Drillis & Contini, as tabulated by Winter, "Biomechanics and Motor Control of
/// Human Movement", fig. 4.1: 0.039 H). de Leva gives no floor-to-malleolus length.
pub const ANKLE_HEIGHT_RATIO: f64 = 0.039;

/// A segment's absolute parameters for one subject.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Segment {
    /// Segment name, as in the table.
    pub name: &'static str,
    /// Length (m).
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass from the first endpoint (m).
    pub com: f64,
    /// Moment of inertia about the centre of mass (kg m²), sagittal axis (flexion).
    pub i_sagittal: f64,
    /// Moment of inertia about the centre of mass (kg m²), transverse axis.
    pub i_transverse: f64,
    /// Moment of inertia about the centre of mass (kg m²), long axis.
    pub i_longitudinal: f64,
}

/// de Leva segments scaled to a subject: lengths by stature, masses by body mass.
#[derive(Clone, Debug, PartialEq)]
pub struct Anthropometry {
    /// Body mass (kg).
    pub mass: f64,
    /// Stature (m).
    pub height: f64,
    /// Which column of de Leva's table.
    pub sex: Sex,
}

impl Anthropometry {
    /// A subject of `mass` (kg), `height` (m) and `sex`; nothing is checked here
    /// (the model builders check the subject).
    pub fn new(mass: f64, height: f64, sex: Sex) -> Self {
        Anthropometry { mass, height, sex }
    }

    /// de Leva's Table 4 column for the subject's sex, relative values.
    pub fn table(&self) -> &'static [SegmentRow; 11] {
        match self.sex {
            Sex::Male => &MALE,
            Sex::Female => &FEMALE,
        }
    }

    fn reference_height(&self) -> f64 {
        match self.sex {
            Sex::Male => REF_MALE.1,
            Sex::Female => REF_FEMALE.1,
        }
    }

    /// One segment by its table name (`head`, `trunk`, `upper_arm`, `forearm`,
    /// `hand`, `thigh`, `shank`, `foot`, and the three trunk parts).
    pub fn segment(&self, name: &str) -> Segment {
        let r = self
            .table()
            .iter()
            .find(|r| r.name == name)
            .unwrap_or_else(|| panic!("de Leva table has no segment `{name}`"));
        let length = r.length * self.height / self.reference_height();
        let mass = r.mass * self.mass;
        let i = |rg: f64| mass * (rg * length).powi(2);
        Segment {
            name: r.name,
            length,
            mass,
            com: r.com * length,
            i_sagittal: i(r.r_sagittal),
            i_transverse: i(r.r_transverse),
            i_longitudinal: i(r.r_longitudinal),
        }
    }

    /// Ankle joint height above the floor.
    pub fn ankle_height(&self) -> f64 {
        ANKLE_HEIGHT_RATIO * self.height
    }

    /// Gap between the top of the trunk (suprasternale) and the bottom of the head
    /// (mid-gonion): what is left of stature after the ankle height and the shank,
    /// thigh, trunk and head lengths. Placing the head there makes the standing
    /// model exactly as tall as the subject.
    pub fn neck_length(&self) -> f64 {
        self.height
            - self.ankle_height()
            - self.segment("shank").length
            - self.segment("thigh").length
            - self.segment("trunk").length
            - self.segment("head").length
    }
}
