//! `[chair]`: the seat a `ddp` scenario's person starts on (docs/scenario.md).

use super::Ctx;
use crate::error::Result;
use crate::model::chair::Chair;
use crate::model::human::Human;
use serde::Deserialize;

/// The chair's geometry (m, rad) and its seat's contact law.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChairSpec {
    /// Seat surface above the floor (m).
    pub height: f64,
    /// Horizontal distance from the ankle joint back to the seat's front edge (m).
    pub front: f64,
    /// Hip joint centre behind the front edge (m); 0.65 of the thigh if absent.
    pub hip_behind_edge: Option<f64>,
    /// Hip joint centre above the seat surface (m); 0.21 of the thigh if absent.
    pub hip_above_seat: Option<f64>,
    /// Forward lean of the trunk from vertical when seated (rad).
    #[serde(default)]
    pub trunk_lean: f64,
    /// Hunt-Crossley stiffness `k` (N/m^1.5) of seat and tissue.
    #[serde(default = "default_stiffness")]
    pub stiffness: f64,
    /// Hunt-Crossley damping `c` (s/m).
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Coulomb friction coefficient of the seat (0: frictionless).
    #[serde(default)]
    pub friction: f64,
    /// Slip speed of the regularised friction (m/s).
    #[serde(default = "default_slip_speed")]
    pub slip_speed: f64,
}

/// 5·10⁵ N/m^1.5: 500 N of seated load compress seat and tissue by 1 cm.
fn default_stiffness() -> f64 {
    5e5
}
/// 1 s/m: at 0.1 m/s of compression the force rises by 15 %.
fn default_damping() -> f64 {
    1.0
}
fn default_slip_speed() -> f64 {
    0.05
}

impl ChairSpec {
    /// The chair, with the model-relative defaults filled in.
    pub fn chair(&self, human: &Human) -> Result<Chair> {
        let (behind, above) = Chair::defaults_for(&human.model)?;
        Ok(Chair {
            height: self.height,
            front: self.front,
            hip_behind_edge: self.hip_behind_edge.unwrap_or(behind),
            hip_above_seat: self.hip_above_seat.unwrap_or(above),
            trunk_lean: self.trunk_lean,
        })
    }
}

pub(super) fn check(cx: &Ctx, c: &ChairSpec, human: &Human) -> Result<()> {
    let sec = "chair";
    let within = |key: &str, v: f64, lo: f64, hi: f64, what: &str| {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(cx.err(sec, key, format!("{v} is not {what}")))
        }
    };
    within(
        "height",
        c.height,
        0.05,
        1.5,
        "a seat height between 0.05 and 1.5 m",
    )?;
    if !(c.front > 0.0) {
        return Err(cx.err(
            sec,
            "front",
            format!(
                "{}: the feet are under the seat; `front` is the distance from the ankle back to the seat's front edge and must be > 0 m",
                c.front
            ),
        ));
    }
    within("front", c.front, 0.0, 1.0, "a distance of at most 1 m")?;
    if let Some(v) = c.hip_behind_edge {
        within(
            "hip_behind_edge",
            v,
            0.0,
            1.0,
            "a distance between 0 and 1 m",
        )?;
    }
    if let Some(v) = c.hip_above_seat {
        within(
            "hip_above_seat",
            v,
            0.0,
            0.5,
            "a height between 0 and 0.5 m",
        )?;
    }
    within(
        "trunk_lean",
        c.trunk_lean,
        -0.6,
        1.2,
        "a lean between -0.6 and 1.2 rad",
    )?;
    within(
        "stiffness",
        c.stiffness,
        1e3,
        1e9,
        "a stiffness between 1e3 and 1e9 N/m^1.5",
    )?;
    within(
        "damping",
        c.damping,
        0.0,
        100.0,
        "a damping between 0 and 100 s/m",
    )?;
    within(
        "friction",
        c.friction,
        0.0,
        2.0,
        "a friction coefficient between 0 and 2",
    )?;
    within(
        "slip_speed",
        c.slip_speed,
        1e-4,
        10.0,
        "a speed between 1e-4 and 10 m/s",
    )?;
    let chair = c
        .chair(human)
        .map_err(|e| cx.err(sec, "height", e.to_string()))?;
    chair
        .seated_pose(&human.model, human.foot.ankle_height, 0.0)
        .map_err(|(key, msg)| cx.err(sec, key, msg))?;
    Ok(())
}
