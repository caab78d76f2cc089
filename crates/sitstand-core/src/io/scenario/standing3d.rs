//! `[3d]`: seed 001's 3D standing-up of intact subjects and trans-femoral
//! amputees.

use super::subject::RawSubject;
use super::{Ctx, check_n};
use crate::error::Result;
use crate::model::anthropometry::Sex;
use crate::model::human3d::COORDINATES;
use serde::Deserialize;
use std::collections::BTreeMap;

choice! {
    /// How the closed chain (both feet on the ground) is held.
    pub enum ClosureKind ("closure") {
        /// Seed 001's transcription: c(q) = 0 at the collocation points.
        Collocation = "collocation",
        /// Three coordinates solved from the closure at every instant.
        Exact = "exact",
    }
}

choice! {
    /// Table 2's weights by name.
    pub enum Standing3dWeights ("preset") {
        /// Intact subjects (eqs. 4-7).
        Intact = "intact",
        /// Trans-femoral amputee A1 (eqs. 8-11).
        AmputeeA1 = "amputee_a1",
        /// Amputee A2.
        AmputeeA2 = "amputee_a2",
        /// Amputee A3.
        AmputeeA3 = "amputee_a3",
        /// Amputee A4.
        AmputeeA4 = "amputee_a4",
        /// Amputee A5.
        AmputeeA5 = "amputee_a5",
    }
}

impl Standing3dWeights {
    /// An amputee's weights: the left leg carries a passive prosthesis.
    pub fn is_amputee(self) -> bool {
        self != Standing3dWeights::Intact
    }
}

/// Settings of the `standing3d` method (seed 001, intact subjects and amputees): the
/// 3D five-segment chain built from the subject's mass, height and sex (de Leva's
/// male or female parameters); `[subject]` must describe the same body.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Standing3dSpec {
    /// Body mass (kg) of the 3D chain: `[subject] mass`, copied here at load.
    #[serde(skip)]
    pub mass: f64,
    /// Stature (m) of the 3D chain: `[subject] height`, copied here at load.
    #[serde(skip)]
    pub height: f64,
    /// `male` or `female`: `[subject] sex` (male if not given), copied here
    /// at load, so it is always given after [`Scenario::parse`](super::Scenario::parse).
    #[serde(skip)]
    pub sex: Option<Sex>,
    /// `|τ| ≤ limit` (N·m) per coordinate, by name (`r_knee = 40.0`): bounds of
    /// the optimisation, on its grid; coordinates not named are free.
    pub torque_limits: Option<BTreeMap<String, f64>>,
    /// Movement time T (s): the task's `horizon`, copied here at load (a file
    /// writes it in `[task]`; default 1.6 s).
    #[serde(skip)]
    pub duration: f64,
    /// Quintic B-spline control points per spline coordinate and per λ_L
    /// component.
    #[serde(default = "default_3d_ctrl")]
    pub control_points: usize,
    /// Points of the cost's quadrature (and of the closure, with
    /// `collocation`); at least `control_points`.
    #[serde(default = "default_3d_grid")]
    pub grid_points: usize,
    /// Points where the closure c(q) = 0 is imposed; `grid_points` if absent.
    pub collocation_points: Option<usize>,
    /// `collocation` (seed 001's, the default) or `exact` (three coordinates
    /// solved from the closure at every instant).
    #[serde(default = "default_3d_closure")]
    pub closure: ClosureKind,
    /// Sitting pose (rad, the eleven coordinates of docs/models.md); shanks 10°
    /// forward, knees at 100°, hips at 90° of flexion if absent.
    pub q0: Option<Vec<f64>>,
    /// Standing pose (rad, the eleven coordinates); upright if absent.
    pub qf: Option<Vec<f64>>,
    /// SQP iterations.
    #[serde(default = "default_3d_iterations")]
    pub max_iterations: usize,
    /// Table 2's weights by name: `intact` (the default) or `amputee_a1` …
    /// `amputee_a5`, which also give the left leg a passive prosthesis.
    #[serde(default = "default_3d_weights")]
    pub weights: Standing3dWeights,
    /// Amputees: the share of the weight carried at the ankles that the prosthesis
    /// bears at both ends (0.4 if neither this nor the forces are given).
    pub prosthesis_share: Option<f64>,
    /// Amputees, instead of the share: the force along the prosthetic shank
    /// (compression, N) at the start and at the end.
    pub prosthesis_axial_force: Option<Vec<f64>>,
    /// Amputees: the force along the prosthetic knee axis (N, positive pointing
    /// laterally) at the start and at the end; zero if absent.
    pub prosthesis_lateral_force: Option<Vec<f64>>,
}

fn default_3d_closure() -> ClosureKind {
    ClosureKind::Collocation
}
fn default_3d_weights() -> Standing3dWeights {
    Standing3dWeights::Intact
}

fn default_3d_ctrl() -> usize {
    8
}
fn default_3d_grid() -> usize {
    21
}
fn default_3d_iterations() -> usize {
    200
}

impl Standing3dSpec {
    /// The torque limits per coordinate, in chain order; infinite where none is given.
    pub fn torque_limit_array(&self) -> Option<[f64; 11]> {
        let given = self.torque_limits.as_ref()?;
        Some(std::array::from_fn(|j| {
            given.get(COORDINATES[j]).copied().unwrap_or(f64::INFINITY)
        }))
    }
}

/// The 3D chain's body from `[subject]`: the scene describes the person once,
/// and the 3D method builds de Leva's chain from the stated mass, height and sex.
pub(super) fn from_subject(cx: &Ctx, s: &mut Standing3dSpec, subject: &RawSubject) -> Result<()> {
    let (preset, mass, height, sex) = subject.written();
    if preset.is_some() {
        return Err(cx.err(
            "subject",
            "preset",
            "the 3d method builds its 3D body from mass, height and sex: give those in [subject] instead of a preset",
        ));
    }
    let need = |v: Option<f64>, key: &str| {
        v.ok_or_else(|| {
            cx.err(
                "subject",
                key,
                format!("the 3d method builds its body from [subject] mass, height and sex: give `{key}`"),
            )
        })
    };
    s.mass = need(mass, "mass")?;
    s.height = need(height, "height")?;
    s.sex = Some(sex.unwrap_or(Sex::Male));
    Ok(())
}

pub(super) fn check(cx: &Ctx, s: &Standing3dSpec) -> Result<()> {
    let sec = "3d";
    if let Some(t) = &s.torque_limits {
        // written as a [3d.torque_limits] table or inline on one line
        let sub = "3d.torque_limits";
        let err = |name: &str, msg: String| {
            if super::locate(cx.src, sub, name).is_some() {
                cx.err(sub, name, msg)
            } else {
                cx.err_at(sec, "torque_limits", &format!("torque_limits.{name}"), msg)
            }
        };
        for (name, v) in t {
            if !COORDINATES.contains(&name.as_str()) {
                return Err(err(
                    name,
                    format!("unknown coordinate (known: {})", COORDINATES.join(", ")),
                ));
            }
            if !(*v > 0.0) {
                return Err(err(
                    name,
                    "must be a positive torque (N·m) or inf for none".into(),
                ));
            }
        }
    }
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= 20.0) {
        return Err(cx.err("task", "horizon", "must be between 0 and 20 s"));
    }
    if s.control_points < 7 || s.control_points > 30 {
        return Err(cx.err(
            sec,
            "control_points",
            "between 7 and 30 (four hold the end poses at rest)",
        ));
    }
    if s.grid_points < 3 || s.grid_points > 400 {
        return Err(cx.err(sec, "grid_points", "between 3 and 400"));
    }
    // fewer grid points than control points leave the spline underdetermined
    // (a singular problem: `converged` with NaN rows, issue 19)
    if s.grid_points < s.control_points {
        return Err(cx.err(
            sec,
            "grid_points",
            format!(
                "{} is below control_points = {}: the spline needs at least one grid point per control point",
                s.grid_points, s.control_points
            ),
        ));
    }
    if let Some(c) = s.collocation_points
        && !(3..=400).contains(&c)
    {
        return Err(cx.err(sec, "collocation_points", "between 3 and 400"));
    }
    for (k, v) in [("q0", &s.q0), ("qf", &s.qf)] {
        if let Some(v) = v {
            check_n(cx, sec, k, v, 11, "the eleven coordinates (rad)")?;
            cx.angles(sec, k, v)?;
        }
    }
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "between 1 and 100000"));
    }
    check_prosthesis(cx, s)
}

/// The prosthesis's loads: amputees only, a share or forces, not both.
fn check_prosthesis(cx: &Ctx, s: &Standing3dSpec) -> Result<()> {
    let sec = "3d";
    let amputee = s.weights.is_amputee();
    for (k, given) in [
        ("prosthesis_share", s.prosthesis_share.is_some()),
        ("prosthesis_axial_force", s.prosthesis_axial_force.is_some()),
        (
            "prosthesis_lateral_force",
            s.prosthesis_lateral_force.is_some(),
        ),
    ] {
        if given && !amputee {
            return Err(cx.err(
                sec,
                k,
                "only for amputee weights (`weights = \"amputee_a…\"`)",
            ));
        }
    }
    if let Some(v) = s.prosthesis_share
        && !(v.is_finite() && (0.0..=1.0).contains(&v))
    {
        return Err(cx.err(sec, "prosthesis_share", "must be between 0 and 1"));
    }
    if s.prosthesis_share.is_some() && s.prosthesis_axial_force.is_some() {
        return Err(cx.err(
            sec,
            "prosthesis_axial_force",
            "give prosthesis_share or prosthesis_axial_force, not both",
        ));
    }
    for (k, v) in [
        ("prosthesis_axial_force", &s.prosthesis_axial_force),
        ("prosthesis_lateral_force", &s.prosthesis_lateral_force),
    ] {
        if let Some(v) = v {
            check_n(cx, sec, k, v, 2, "[start, end] (N)")?;
        }
    }
    if let Some(v) = &s.prosthesis_lateral_force {
        cx.range_all(sec, "prosthesis_lateral_force", v, -1e4, 1e4, " N")?;
    }
    if let Some(v) = &s.prosthesis_axial_force
        && v.iter().any(|f| *f < 0.0)
    {
        return Err(cx.err(
            sec,
            "prosthesis_axial_force",
            "must not be negative: the ground pushes on the foot, it cannot pull",
        ));
    }
    if let Some(v) = &s.prosthesis_axial_force {
        cx.range_all(sec, "prosthesis_axial_force", v, 0.0, 1e4, " N")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_weight_name_has_a_table2_row() {
        for name in Standing3dWeights::NAMES {
            assert!(
                crate::papers::kuzelicki2005::table2(name).is_some(),
                "{name}"
            );
        }
    }
}
