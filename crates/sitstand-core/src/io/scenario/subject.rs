//! `[subject]`: who rises, a named preset, a body built from mass, height and
//! sex, or one given segment by segment (`[[subject.segment]]`), and the joint
//! limits stated for them in clinical words (`[subject.limits]`).

use super::Ctx;
use crate::error::Result;
use crate::model::anthropometry::Sex;
use crate::model::human::{self, FootGeometry, Human, SegmentSet};
use crate::model::limits::Limits;
use crate::model::{ChainLink, Placement, presets, serial_chain};
use serde::Deserialize;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSubject {
    preset: Option<String>,
    mass: Option<f64>,
    height: Option<f64>,
    sex: Option<Sex>,
    segments: Option<SegmentSet>,
    /// Body parameters given directly, from the ankle up (issue 15).
    segment: Option<Vec<RawSegment>>,
    foot: Option<RawFoot>,
    /// `[subject.limits]`: joint limits in clinical words (`super::limits`).
    limits: Option<toml::Table>,
}

/// One link of a given body: a revolute joint at its lower end, the next link's
/// joint at its upper end, the centre of mass on the link's axis.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSegment {
    name: String,
    joint: String,
    /// m
    length: f64,
    /// kg
    mass: f64,
    /// Distance of the centre of mass from the lower joint, along the link (m).
    com: f64,
    /// About the centre of mass, sagittal axis (kg·m²).
    inertia: f64,
}

/// The base of support of a given body, relative to the ankle (m); the person
/// faces −x, so the toe tip is at negative x.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFoot {
    ankle_height: f64,
    heel_x: f64,
    toe_x: f64,
}

impl RawSubject {
    /// The preset, mass, height and sex as written (for a method that builds its
    /// own body from them and must describe the same one).
    pub(super) fn written(&self) -> (Option<&str>, Option<f64>, Option<f64>, Option<Sex>) {
        (self.preset.as_deref(), self.mass, self.height, self.sex)
    }
}

/// The `[subject.limits]` the subject states (none if absent), each entry
/// checked on its own; against a model by [`super::limits::check_planar`].
pub(super) fn limits(cx: &Ctx, s: &RawSubject) -> Result<Limits> {
    super::limits::read(cx, s.limits.as_ref())
}

/// Lightest subject (kg): about a 4-year-old child.
pub const MIN_MASS: f64 = 15.0;
/// Heaviest subject (kg).
pub const MAX_MASS: f64 = 300.0;

/// The human model the `[subject]` table describes.
pub(super) fn build(cx: &Ctx, s: &RawSubject) -> Result<Human> {
    if let Some(segs) = &s.segment {
        return given(cx, s, segs);
    }
    if s.foot.is_some() {
        return Err(cx.err(
            "subject",
            "foot",
            "only for a body given by `[[subject.segment]]` tables",
        ));
    }
    if let Some(p) = &s.preset {
        if s.mass.is_some() || s.height.is_some() || s.sex.is_some() || s.segments.is_some() {
            return Err(cx.err(
                "subject",
                "preset",
                "give either a preset or mass/height/sex/segments, not both",
            ));
        }
        return presets::by_name(p).map_err(|e| {
            cx.err(
                "subject",
                "preset",
                e.to_string().trim_start_matches("model: ").to_string(),
            )
        });
    }
    let mass = s
        .mass
        .ok_or_else(|| cx.err("subject", "mass", "missing (or give `preset`)"))?;
    let height = s
        .height
        .ok_or_else(|| cx.err("subject", "height", "missing (or give `preset`)"))?;
    // de Leva's regressions are for adults; the range holds children from about
    // 4 years to the heaviest adults, and refuses 1e-300 kg (issue 19)
    if !(mass.is_finite() && mass > 0.0) {
        return Err(cx.err(
            "subject",
            "mass",
            format!("must be a positive number of kg, got {mass}"),
        ));
    }
    if !(MIN_MASS..=MAX_MASS).contains(&mass) {
        return Err(cx.err(
            "subject",
            "mass",
            format!(
                "must be between {MIN_MASS} and {MAX_MASS} kg, got {}",
                crate::io::show(mass)
            ),
        ));
    }
    if !(height.is_finite() && (0.5..=2.6).contains(&height)) {
        return Err(cx.err(
            "subject",
            "height",
            format!("must be between 0.5 and 2.6 m, got {height}"),
        ));
    }
    let sex = s
        .sex
        .ok_or_else(|| cx.err("subject", "sex", "missing: `male` or `female`"))?;
    let set = s.segments.unwrap_or(SegmentSet::ThreeLink);
    human::build(mass, height, sex, set).map_err(|e| cx.err("subject", "mass", e.to_string()))
}

/// A body given segment by segment: a serial chain rooted at the ankle, no foot
/// body (the foot's weight is then not in the model; its `[subject.foot]`
/// geometry is the base of support).
fn given(cx: &Ctx, s: &RawSubject, segs: &[RawSegment]) -> Result<Human> {
    if s.preset.is_some() || s.mass.is_some() || s.height.is_some() || s.segments.is_some() {
        return Err(cx.err(
            "subject",
            "segment",
            "give either `[[subject.segment]]` tables or preset/mass/height/segments, not both",
        ));
    }
    check_segments(cx, segs)?;
    let foot = check_foot(cx, s.foot)?;
    let links: Vec<ChainLink> = segs
        .iter()
        .map(|g| ChainLink {
            name: &g.name,
            joint: &g.joint,
            length: g.length,
            mass: g.mass,
            com: g.com,
            inertia: g.inertia,
        })
        .collect();
    let model = serial_chain("given", Placement::ORIGIN, &links)
        .map_err(|e| cx.err("subject", "segment", e.to_string()))?;
    Ok(Human {
        model,
        foot: FootGeometry {
            ankle_height: foot.ankle_height,
            heel_x: foot.heel_x,
            toe_x: foot.toe_x,
        },
        source: "given in the scenario ([[subject.segment]])".into(),
    })
}

/// The `[[subject.segment]]` tables: 1 to 8 links, each with positive length,
/// mass and inertia, its centre of mass on the link, names and joints distinct,
/// and together a body's mass.
fn check_segments(cx: &Ctx, segs: &[RawSegment]) -> Result<()> {
    if !(1..=8).contains(&segs.len()) {
        return Err(cx.err(
            "subject",
            "segment",
            format!("1 to 8 segments, got {}", segs.len()),
        ));
    }
    for (i, g) in segs.iter().enumerate() {
        check_segment(cx, segs, i, g)?;
    }
    let total: f64 = segs.iter().map(|g| g.mass).sum();
    if !(MIN_MASS..=MAX_MASS).contains(&total) {
        return Err(cx.err(
            "subject",
            "segment",
            format!("the segments weigh {total} kg together; a body is {MIN_MASS}-{MAX_MASS} kg"),
        ));
    }
    Ok(())
}

/// Segment `i` (`g`) of `segs`: its sizes, its centre of mass, its names
/// distinct from the segments below it.
fn check_segment(cx: &Ctx, segs: &[RawSegment], i: usize, g: &RawSegment) -> Result<()> {
    let at = |key: &str, msg: String| {
        cx.err_at("subject", "segment", &format!("segment[{i}].{key}"), msg)
    };
    let positive = [
        ("length", g.length),
        ("mass", g.mass),
        ("inertia", g.inertia),
    ];
    for (key, v) in positive {
        if !(v.is_finite() && v > 0.0 && v < 1e3) {
            return Err(at(key, format!("must be positive and below 1000, got {v}")));
        }
    }
    if !(g.com.is_finite() && (0.0..=g.length).contains(&g.com)) {
        return Err(at(
            "com",
            format!(
                "must lie on the link, 0 to its length {} m, got {}",
                g.length, g.com
            ),
        ));
    }
    if g.name.is_empty()
        || g.joint.is_empty()
        || segs[..i]
            .iter()
            .any(|o| o.name == g.name || o.joint == g.joint)
    {
        return Err(at(
            "name",
            "names and joints must be non-empty and distinct".into(),
        ));
    }
    Ok(())
}

/// The `[subject.foot]` of a given body: present, the ankle above the floor,
/// the heel behind the ankle and the toes in front of it.
fn check_foot(cx: &Ctx, foot: Option<RawFoot>) -> Result<RawFoot> {
    let foot = foot.ok_or_else(|| {
        cx.err(
            "subject",
            "foot",
            "missing: a given body needs its `[subject.foot]` (ankle_height, heel_x, toe_x in m)",
        )
    })?;
    let f = |key: &str, msg: String| cx.err_at("subject", "foot", &format!("foot.{key}"), msg);
    if !(foot.ankle_height.is_finite() && (0.0..0.5).contains(&foot.ankle_height)) {
        return Err(f(
            "ankle_height",
            format!("must be 0 to 0.5 m, got {}", foot.ankle_height),
        ));
    }
    if !(foot.heel_x.is_finite() && (0.0..0.5).contains(&foot.heel_x)) {
        return Err(f(
            "heel_x",
            format!(
                "the heel is behind the ankle: 0 to 0.5 m, got {}",
                foot.heel_x
            ),
        ));
    }
    if !(foot.toe_x.is_finite() && (-0.5..0.0).contains(&foot.toe_x)) {
        return Err(f(
            "toe_x",
            format!(
                "the toes are in front (the person faces −x): −0.5 to 0 m, got {}",
                foot.toe_x
            ),
        ));
    }
    Ok(foot)
}
