//! `[direct]`: the settings of the `direct` method (seed 000's B-spline
//! transcription solved by SQP); the device it holds is the scene's `[device]`
//! and the movement time the task's `horizon`.

use super::{Ctx, MAX_DISTANCE, MAX_WEIGHT, check_n};
use crate::error::Result;
use crate::model::human::Human;
use serde::Deserialize;

/// Settings of the `direct` method (seed 000): B-spline transcription of the
/// human holding the scene's device, SQP.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DirectSpec {
    /// Movement time T (s): the task's `horizon`, copied here at load (a file
    /// writes it in `[task]`; default 4 s).
    #[serde(skip)]
    pub duration: f64,
    /// Control points per angle and per wrench component (cubic).
    #[serde(default = "default_control_points")]
    pub control_points: usize,
    /// Evaluation points of the objective and the path constraints.
    #[serde(default = "default_grid_points")]
    pub grid_points: usize,
    /// Sitting pose: absolute angles θ₁…θ₄ (rad, from +x) of shank, thigh,
    /// trunk and upper arm; θ₅ = π (forearm horizontal). Required without a
    /// `[chair]`; with one the chair builds it (and `sit` is an error).
    pub sit: Option<Vec<f64>>,
    /// Standing pose, as `sit`.
    pub stand: Vec<f64>,
    /// Seat height (m): the lowest height of the hip joint centre (the thigh's
    /// upper end) above the ankle joint; the sitting hip less 1 cm if absent.
    pub seat_height: Option<f64>,
    /// Weight of Σ|F|² over the wrench control points in the objective.
    #[serde(default = "default_wrench_regularisation")]
    pub wrench_regularisation: f64,
    /// Injured knee: |F_x|, |F_y| of the knee reaction (RNEA with the hand
    /// wrench) bounded by this (N) at every grid point.
    pub knee_bound: Option<f64>,
    /// The human's torque limits |τ_j| ≤ value (N·m), ankle, knee, hip, shoulder,
    /// elbow, at every grid point; `inf` for a joint without one.
    pub torque_limits: Option<Vec<f64>>,
    /// Starts of the SQP (the plain guess and perturbed ones); the best is kept.
    #[serde(default = "default_starts")]
    pub starts: usize,
    /// Further starts, a Latin hypercube over the box of the free angle control
    /// points (global search).
    #[serde(default = "default_global_starts")]
    pub global_starts: usize,
    /// Seed of the Latin hypercube.
    #[serde(default)]
    pub seed: u64,
    /// The box: each free angle's control points within the end poses' range
    /// widened by this much on both sides (rad).
    #[serde(default = "default_search_margin")]
    pub search_margin: f64,
    /// SQP iterations per start.
    #[serde(default = "default_sqp_iterations")]
    pub max_iterations: usize,
    /// Largest change of an angle control point in one SQP step (rad): a start
    /// stays in its own basin (the global search explores, not a first leap).
    #[serde(default = "default_max_step")]
    pub max_step: f64,
}

fn default_control_points() -> usize {
    8
}
fn default_grid_points() -> usize {
    41
}
fn default_wrench_regularisation() -> f64 {
    1e-5
}
fn default_starts() -> usize {
    4
}
fn default_global_starts() -> usize {
    12
}
fn default_search_margin() -> f64 {
    1.0
}
fn default_max_step() -> f64 {
    0.2
}
fn default_sqp_iterations() -> usize {
    300
}

pub(super) fn check(cx: &Ctx, s: &DirectSpec, human: &Human) -> Result<()> {
    let b = &human.model.bodies;
    let chain = b.len() == 5
        && b.iter().enumerate().all(|(i, x)| {
            x.joint == crate::model::JointType::Revolute && x.parent == i.checked_sub(1)
        });
    if !chain {
        return Err(cx.err("subject", "preset", "the direct method needs the five-link chain hinged at the ankle: `rakshit2017` or segments `five_link`"));
    }
    check_grid(cx, s)?;
    check_poses(cx, s)?;
    check_loads(cx, s)?;
    check_search(cx, s)
}

/// The spline's control points and the evaluation grid.
fn check_grid(cx: &Ctx, s: &DirectSpec) -> Result<()> {
    let sec = "direct";
    if s.control_points < 7 || s.control_points > 60 {
        return Err(cx.err(
            sec,
            "control_points",
            "between 7 and 60 (six hold the end poses at rest)",
        ));
    }
    if s.grid_points < 2 || s.grid_points > 2000 {
        return Err(cx.err(sec, "grid_points", "between 2 and 2000"));
    }
    Ok(())
}

/// The end poses `sit` and `stand` and the seat height.
fn check_poses(cx: &Ctx, s: &DirectSpec) -> Result<()> {
    let sec = "direct";
    let sit = s.sit.as_deref().unwrap_or(&[]);
    for (k, v) in [("sit", sit), ("stand", &s.stand[..])] {
        if v.len() == 4 {
            cx.angles(sec, k, v)?;
        }
    }
    if s.sit.is_some() {
        check_n(
            cx,
            sec,
            "sit",
            sit,
            4,
            "absolute angles of shank, thigh, trunk, upper arm (rad)",
        )?;
    }
    check_n(
        cx,
        sec,
        "stand",
        &s.stand,
        4,
        "absolute angles of shank, thigh, trunk, upper arm (rad)",
    )?;
    if let Some(h) = s.seat_height {
        cx.range(sec, "seat_height", h, -MAX_DISTANCE, MAX_DISTANCE, " m")?;
    }
    Ok(())
}

/// The wrench regularisation and the bounds on the human's loads: the knee
/// reaction and the joint torques.
fn check_loads(cx: &Ctx, s: &DirectSpec) -> Result<()> {
    let sec = "direct";
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !(s.wrench_regularisation.is_finite() && s.wrench_regularisation >= 0.0) {
        return Err(cx.err(sec, "wrench_regularisation", "must be >= 0"));
    }
    cx.range(
        sec,
        "wrench_regularisation",
        s.wrench_regularisation,
        0.0,
        MAX_WEIGHT,
        "",
    )?;
    if let Some(k) = s.knee_bound
        && !pos(k)
    {
        return Err(cx.err(sec, "knee_bound", "must be a positive force (N)"));
    }
    if let Some(k) = s.knee_bound {
        cx.range(sec, "knee_bound", k, 0.0, 1e5, " N")?;
    }
    if let Some(t) = &s.torque_limits {
        // not `check_n`: `inf` is how a joint without a limit is written
        if t.len() != 5 {
            return Err(cx.err(
                sec,
                "torque_limits",
                format!(
                    "has {} values, needs 5 (N·m: ankle, knee, hip, shoulder, elbow; inf for none)",
                    t.len()
                ),
            ));
        }
        if t.iter().any(|v| v.is_nan() || *v <= 0.0) {
            return Err(cx.err(
                sec,
                "torque_limits",
                "every limit must be > 0 N·m (inf for none)",
            ));
        }
    }
    Ok(())
}

/// The SQP's starts, the global search's box and the iteration limits.
fn check_search(cx: &Ctx, s: &DirectSpec) -> Result<()> {
    let sec = "direct";
    if s.global_starts > 1000 {
        return Err(cx.err(sec, "global_starts", "between 0 and 1000"));
    }
    if !(s.search_margin.is_finite() && (0.0..=std::f64::consts::PI).contains(&s.search_margin)) {
        return Err(cx.err(sec, "search_margin", "between 0 and π rad"));
    }
    if !(s.max_step > 0.0) {
        return Err(cx.err(sec, "max_step", "must be > 0 rad (inf for no limit)"));
    }
    if s.starts == 0 || s.starts > 50 {
        return Err(cx.err(sec, "starts", "between 1 and 50"));
    }
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "between 1 and 100000"));
    }
    Ok(())
}
