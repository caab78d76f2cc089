//! `[subject]`: who rises, a named preset or a body built from mass, height and sex.

use super::Ctx;
use crate::error::Result;
use crate::model::anthropometry::Sex;
use crate::model::human::{self, Human, SegmentSet};
use crate::model::presets;
use serde::Deserialize;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSubject {
    preset: Option<String>,
    mass: Option<f64>,
    height: Option<f64>,
    sex: Option<Sex>,
    segments: Option<SegmentSet>,
}

impl RawSubject {
    /// The preset, mass, height and sex as written (for a method that builds its
    /// own body from them and must describe the same one).
    pub(super) fn written(&self) -> (Option<&str>, Option<f64>, Option<f64>, Option<Sex>) {
        (self.preset.as_deref(), self.mass, self.height, self.sex)
    }
}
/// Range of a subject's mass (kg).
pub const MIN_MASS: f64 = 15.0;
pub const MAX_MASS: f64 = 300.0;

/// The human model the `[subject]` table describes.
pub(super) fn build(cx: &Ctx, s: &RawSubject) -> Result<Human> {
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
