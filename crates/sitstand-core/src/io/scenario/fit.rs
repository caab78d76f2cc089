//! The `[fit]` table: which cost weights `sitstand fit` identifies from
//! recorded motion (studies::ioc), their boxes, the weight held fixed for the
//! scale, and the weights of the data.

use super::Ctx;
use crate::error::Result;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Settings of an inverse optimal control fit (docs/ioc.md).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// The weights to identify, by name (`papers::geravand2016::WEIGHT_NAMES`).
    pub identify: Vec<String>,
    /// The weight held at the template's value: the optimum is invariant to
    /// scaling every weight, so one fixes the scale.
    #[serde(default = "default_reference")]
    pub reference: String,
    /// Boxes `[lower, upper]` of identified weights (Table 2 units); the default
    /// is 10⁻² to 10² times the template's value.
    #[serde(default)]
    pub bounds: BTreeMap<String, Vec<f64>>,
    /// Weight of the recorded-minus-predicted CoM residuals, per m² (0 leaves
    /// the CoM data out).
    #[serde(default = "one")]
    pub com_weight: f64,
    /// Weight of the recorded-minus-predicted joint-angle residuals, per rad²
    /// (0, the default, leaves the angles out).
    #[serde(default)]
    pub angle_weight: f64,
    /// Samples per trial on normalised time.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Upper-level (Levenberg-Marquardt) iterations.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
    /// The strategy read from an STS_SB-layout directory, as its file names
    /// write it (`N` natural, `MT` momentum transfer, `QS` quasi-static).
    #[serde(default = "default_strategy")]
    pub strategy: String,
    /// A synthetic check: recordings generated with known weights.
    pub synthetic: Option<SyntheticSpec>,
}

/// Recordings made by the model itself with known weights, with seeded noise.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SyntheticSpec {
    /// One weight set per trial: the identified weights' true values.
    pub truth: Vec<BTreeMap<String, f64>>,
    /// Standard deviation of the noise added to the CoM (m), 0-0.1.
    #[serde(default)]
    pub noise_com: f64,
    /// Standard deviation of the noise added to the joint angles (rad), 0-0.5.
    #[serde(default)]
    pub noise_angle: f64,
    /// Seed of the noise: the same seed gives the same recordings.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Where the fit starts: this factor times each true value (the template's
    /// value when absent).
    pub start_factor: Option<f64>,
}

fn default_reference() -> String {
    "torque_change".into()
}
fn one() -> f64 {
    1.0
}
fn default_samples() -> usize {
    51
}
fn default_iterations() -> usize {
    30
}
fn default_strategy() -> String {
    "N".into()
}
fn default_seed() -> u64 {
    1
}

/// The names a weight may have, for messages.
fn names() -> String {
    crate::papers::geravand2016::WEIGHT_NAMES.join(", ")
}

fn known(name: &str) -> bool {
    crate::papers::geravand2016::WEIGHT_NAMES.contains(&name)
}

/// Checks a `[fit]` table: known names, the reference not identified, boxes
/// with `0 < lower ≤ upper`, non-negative data weights.
pub(super) fn check(cx: &Ctx, f: &FitSpec) -> Result<()> {
    check_names(cx, f)?;
    check_bounds(cx, f)?;
    check_data(cx, f)?;
    if let Some(s) = &f.synthetic {
        check_synthetic(cx, f, s)?;
    }
    Ok(())
}

/// `identify`: known weights, none twice; `reference`: known and not identified.
fn check_names(cx: &Ctx, f: &FitSpec) -> Result<()> {
    if f.identify.is_empty() {
        return Err(cx.err("fit", "identify", "lists no weight to identify"));
    }
    for (i, n) in f.identify.iter().enumerate() {
        if !known(n) {
            return Err(cx.err_at(
                "fit",
                "identify",
                &format!("identify[{i}]"),
                format!("unknown weight `{n}` (one of {})", names()),
            ));
        }
        if f.identify[..i].contains(n) {
            return Err(cx.err("fit", "identify", format!("`{n}` is listed twice")));
        }
    }
    if !known(&f.reference) {
        return Err(cx.err(
            "fit",
            "reference",
            format!("unknown weight `{}` (one of {})", f.reference, names()),
        ));
    }
    if f.identify.contains(&f.reference) {
        return Err(cx.err(
            "fit",
            "reference",
            format!(
                "`{}` fixes the scale and cannot also be identified",
                f.reference
            ),
        ));
    }
    Ok(())
}

/// `[fit.bounds]`: a box `0 < lower ≤ upper` for identified weights only.
fn check_bounds(cx: &Ctx, f: &FitSpec) -> Result<()> {
    for (name, b) in &f.bounds {
        if !f.identify.contains(name) {
            return Err(cx.err(
                "fit.bounds",
                name,
                format!("`{name}` is not among the identified weights"),
            ));
        }
        if b.len() != 2 {
            return Err(cx.err("fit.bounds", name, "needs [lower, upper]"));
        }
        cx.finite("fit.bounds", name, b)?;
        if !(b[0] > 0.0) {
            return Err(cx.err("fit.bounds", name, "the lower bound must be positive"));
        }
        if b[0] > b[1] {
            return Err(cx.err(
                "fit.bounds",
                name,
                format!("lower {} > upper {}", b[0], b[1]),
            ));
        }
    }
    Ok(())
}

/// The data weights (not both 0) and the samples per trial.
fn check_data(cx: &Ctx, f: &FitSpec) -> Result<()> {
    cx.range("fit", "com_weight", f.com_weight, 0.0, 1e12, "")?;
    cx.range("fit", "angle_weight", f.angle_weight, 0.0, 1e12, "")?;
    if f.com_weight == 0.0 && f.angle_weight == 0.0 {
        return Err(cx.err(
            "fit",
            "com_weight",
            "com_weight and angle_weight are both 0",
        ));
    }
    if !(3..=2000).contains(&f.samples) {
        return Err(cx.err("fit", "samples", "must be between 3 and 2000"));
    }
    Ok(())
}

/// `[fit.synthetic]`: true values, positive, of identified weights only, and
/// the noise levels.
fn check_synthetic(cx: &Ctx, f: &FitSpec, s: &SyntheticSpec) -> Result<()> {
    for (i, t) in s.truth.iter().enumerate() {
        for (name, v) in t {
            if !f.identify.contains(name) {
                return Err(cx.err_at(
                    "fit.synthetic",
                    "truth",
                    &format!("truth[{i}].{name}"),
                    "not an identified weight",
                ));
            }
            if !(*v > 0.0 && v.is_finite()) {
                return Err(cx.err_at(
                    "fit.synthetic",
                    "truth",
                    &format!("truth[{i}].{name}"),
                    "must be a positive number",
                ));
            }
        }
    }
    cx.range("fit.synthetic", "noise_com", s.noise_com, 0.0, 0.1, " m")?;
    cx.range(
        "fit.synthetic",
        "noise_angle",
        s.noise_angle,
        0.0,
        0.5,
        " rad",
    )?;
    Ok(())
}
