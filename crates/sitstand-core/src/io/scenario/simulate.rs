//! `[simulate]`: forward dynamics under a torque law.

use super::Ctx;
use crate::error::Result;
use serde::Deserialize;

/// Settings of the `simulate` method: forward dynamics under a torque law.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulateSpec {
    /// Simulated time (s).
    pub duration: f64,
    /// Integrator step (s); RK4.
    pub dt: f64,
    /// Initial joint angles (rad), one per joint in the model's joint order.
    pub q0: Vec<f64>,
    /// Initial joint velocities (rad/s); zero if absent.
    pub v0: Option<Vec<f64>>,
    /// `|τ_j| ≤ torque_limits[j]` (N·m) per joint of the model (a lumped planar
    /// joint carries both legs: twice one knee's strength); `inf` for none. The
    /// controller's torques saturate at these limits.
    pub torque_limits: Option<Vec<f64>>,
    /// A PD run "reaches the target" when every |q_j(end) − target_j| is below
    /// this (rad); a physics check. Default 0.05 rad (about 3°).
    #[serde(default = "default_final_tolerance")]
    pub final_tolerance: f64,
    /// `[simulate.controller]`: the torque law.
    pub controller: ControllerSpec,
}

fn default_final_tolerance() -> f64 {
    0.05
}

/// A joint torque law.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSpec {
    /// No joint torque: the body falls.
    Passive,
    /// `τ = g(q) + Kp (q* − q) − Kd q̇`: gravity compensation plus PD to a target pose.
    GravityPd {
        /// Target pose q* (rad), one angle per joint.
        target: Vec<f64>,
        /// Proportional gains Kp (N·m/rad), one per joint, ≥ 0.
        kp: Vec<f64>,
        /// Derivative gains Kd (N·m·s/rad), one per joint, ≥ 0.
        kd: Vec<f64>,
    },
}

choice! {
    /// The torque law's name (the `kind` key).
    pub enum ControllerKind ("controller") {
        /// τ = 0.
        Passive = "passive",
        /// Gravity compensation plus PD to a target pose.
        GravityPd = "gravity_pd",
    }
}

/// `[simulate.controller]` as written. Read as a plain table rather than an
/// internally tagged enum: serde buffers a tagged enum's content and its errors
/// lose the key and its line (`kp = [1, "x"]` was reported against the table,
/// issue 19).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    kind: ControllerKind,
    target: Option<Vec<f64>>,
    kp: Option<Vec<f64>>,
    kd: Option<Vec<f64>>,
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error as _;
        let r = RawController::deserialize(d)?;
        match r.kind {
            ControllerKind::Passive => match [("target", &r.target), ("kp", &r.kp), ("kd", &r.kd)]
                .into_iter()
                .find(|(_, v)| v.is_some())
            {
                Some((k, _)) => Err(D::Error::custom(format!(
                    "unknown field `{k}`: kind `passive` takes no target or gains"
                ))),
                None => Ok(ControllerSpec::Passive),
            },
            ControllerKind::GravityPd => Ok(ControllerSpec::GravityPd {
                target: r.target.ok_or_else(|| D::Error::missing_field("target"))?,
                kp: r.kp.ok_or_else(|| D::Error::missing_field("kp"))?,
                kd: r.kd.ok_or_else(|| D::Error::missing_field("kd"))?,
            }),
        }
    }
}

fn check_len(cx: &Ctx, section: &str, key: &str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != n {
        return Err(cx.err(
            section,
            key,
            format!("has {} values, the model has {n} joints", v.len()),
        ));
    }
    cx.finite(section, key, v)
}

/// Largest PD gain (N·m/rad, N·m·s/rad): a stiffer law is not a muscle and needs a
/// step far below any the integrator is given.
pub const MAX_GAIN: f64 = 1e6;

/// Most integrator steps of one simulation (a time budget: about a minute).
pub const MAX_STEPS: f64 = 1e7;

/// Largest initial joint speed (rad/s).
pub const MAX_SPEED: f64 = 100.0;

pub(super) fn check(cx: &Ctx, s: &SimulateSpec, nq: usize) -> Result<()> {
    let sec = "simulate";
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= 600.0) {
        return Err(cx.err(sec, "duration", "must be between 0 and 600 s"));
    }
    if !(s.dt.is_finite() && s.dt > 0.0 && s.dt <= s.duration) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the duration",
        ));
    }
    if s.duration / s.dt > MAX_STEPS {
        return Err(cx.err(
            sec,
            "dt",
            format!("more than {MAX_STEPS:e} steps: choose a larger step"),
        ));
    }
    check_len(cx, sec, "q0", &s.q0, nq)?;
    cx.angles(sec, "q0", &s.q0)?;
    if let Some(v0) = &s.v0 {
        check_len(cx, sec, "v0", v0, nq)?;
        cx.range_all(sec, "v0", v0, -MAX_SPEED, MAX_SPEED, " rad/s")?;
    }
    if let Some(l) = &s.torque_limits {
        if l.len() != nq {
            return Err(cx.err(
                sec,
                "torque_limits",
                format!("has {} values, the model has {nq} joints", l.len()),
            ));
        }
        if let Some(j) = l.iter().position(|x| !(*x > 0.0)) {
            return Err(cx.err(
                sec,
                "torque_limits",
                format!("element {j} must be a positive torque (N·m) or inf for none"),
            ));
        }
    }
    if !(s.final_tolerance.is_finite() && s.final_tolerance > 0.0) {
        return Err(cx.err(sec, "final_tolerance", "must be a positive angle (rad)"));
    }
    if let ControllerSpec::GravityPd { target, kp, kd } = &s.controller {
        let c = "simulate.controller";
        check_len(cx, c, "target", target, nq)?;
        cx.angles(c, "target", target)?;
        check_len(cx, c, "kp", kp, nq)?;
        check_len(cx, c, "kd", kd, nq)?;
        for (key, gains) in [("kp", kp), ("kd", kd)] {
            if let Some(j) = gains.iter().position(|g| !(*g >= 0.0 && *g <= MAX_GAIN)) {
                return Err(cx.err(
                    c,
                    key,
                    format!(
                        "element {j} is {}: gains must be between 0 and {MAX_GAIN:e}",
                        gains[j]
                    ),
                ));
            }
        }
    }
    Ok(())
}
