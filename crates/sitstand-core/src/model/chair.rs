//! A chair, and the seated pose it puts a person in.
//!
//! Frames as in [`super::human`]: origin at the ankle joint centre, the person
//! facing −x, so the seat lies behind the feet (+x), its front edge at
//! `x = front`; the floor is `y = −ankle_height`.
//!
//! The seated pose is built, not guessed: the hip joint centre sits
//! `hip_above_seat` above the seat surface (minus the seat's compression under
//! the seated load) and `hip_behind_edge` behind the front edge; the shank and
//! thigh then follow from the two-link geometry with the knee forward, and the
//! trunk stands at `trunk_lean` from vertical. Any further joints (arms) hang.

use super::Model;
use crate::error::{Error, Result};
use std::f64::consts::{FRAC_PI_2, PI};

/// Share of the thigh (hip to knee centre) between the hip joint and the seat's
/// front edge when seated: people sit with 5-10 cm between the back of the knee
/// and the edge, and the knee centre lies some 5 cm in front of the popliteal
/// fossa, which leaves about two thirds of a 0.42 m thigh on the seat.
pub const HIP_BEHIND_EDGE_PER_THIGH: f64 = 0.65;

/// Height of the hip joint centre above the seat surface, per thigh length: the
/// ischial tuberosities lie 7-8 cm below the hip joint centre, plus 1-2 cm of
/// compressed tissue: about 9 cm for a 0.42 m thigh. An estimate, not a
/// measurement; give `hip_above_seat` where it is known.
pub const HIP_ABOVE_SEAT_PER_THIGH: f64 = 0.21;

/// A chair's geometry relative to the feet (m, rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chair {
    /// Seat surface above the floor.
    pub height: f64,
    /// Horizontal distance from the ankle joint back to the seat's front edge.
    pub front: f64,
    /// The hip joint centre behind the front edge (m).
    pub hip_behind_edge: f64,
    /// The hip joint centre above the uncompressed seat surface (m).
    pub hip_above_seat: f64,
    /// The trunk's forward lean from vertical when seated (rad).
    pub trunk_lean: f64,
}

/// The seated pose and where it puts the hip.
#[derive(Clone, Debug, PartialEq)]
pub struct SeatedPose {
    /// The model's coordinates when seated (rad), in joint order: the ankle's
    /// absolute shank angle, then relative angles.
    pub q: Vec<f64>,
    /// World position of the hip joint centre (m).
    pub hip: [f64; 2],
    /// World position of the knee joint centre (m).
    pub knee: [f64; 2],
}

fn length(model: &Model, body: &str) -> Result<f64> {
    model
        .body(body)
        .map(|b| model.bodies[b].length)
        .ok_or_else(|| Error::Model(format!("a chair needs a model with a `{body}` body")))
}

impl Chair {
    /// The defaults of `hip_behind_edge` and `hip_above_seat` for a model.
    pub fn defaults_for(model: &Model) -> Result<(f64, f64)> {
        let thigh = length(model, "thigh")?;
        Ok((
            HIP_BEHIND_EDGE_PER_THIGH * thigh,
            HIP_ABOVE_SEAT_PER_THIGH * thigh,
        ))
    }

    /// World height of the seat surface, for a floor `ankle_height` below the ankle.
    pub fn seat_y(&self, ankle_height: f64) -> f64 {
        self.height - ankle_height
    }

    /// The seated pose with the seat compressed by `compression` (m). Errors name
    /// what cannot be: a hip the legs cannot reach (the seat too high or too far
    /// back), a seat so low or close that the legs fold past each other, feet
    /// under the seat (the shin would pass through its front edge).
    /// `Err((field, why))` names the chair's field at fault.
    pub fn seated_pose(
        &self,
        model: &Model,
        ankle_height: f64,
        compression: f64,
    ) -> std::result::Result<SeatedPose, (&'static str, String)> {
        let names = model.joint_names();
        if names.len() < 3 || names[..3] != ["ankle", "knee", "hip"] {
            return Err((
                "height",
                "a chair needs a model whose first joints are ankle, knee, hip".into(),
            ));
        }
        let ls = length(model, "shank").map_err(|e| ("height", e.to_string()))?;
        let lt = length(model, "thigh").map_err(|e| ("height", e.to_string()))?;
        let hip = [
            self.front + self.hip_behind_edge,
            self.seat_y(ankle_height) + self.hip_above_seat - compression,
        ];
        let d = hip[0].hypot(hip[1]);
        if d >= ls + lt - 1e-3 {
            return Err((
                "height",
                format!(
                    "the hip cannot reach the seat: it would sit {d:.3} m from the ankle, the legs \
                     reach {:.3} m (a lower seat, or the feet nearer the seat: a smaller chair.front)",
                    ls + lt
                ),
            ));
        }
        if d <= (ls - lt).abs() + 1e-3 || hip[1] <= 0.0 {
            return Err((
                "height",
                format!(
                    "the seat is too low or too close to the feet for these legs \
                     (the hip {d:.3} m from the ankle, {:.3} m above it)",
                    hip[1]
                ),
            ));
        }
        // knee forward (towards −x) of the ankle-hip line
        let phi = hip[1].atan2(hip[0]);
        let alpha = ((ls * ls + d * d - lt * lt) / (2.0 * ls * d))
            .clamp(-1.0, 1.0)
            .acos();
        let ankle = phi + alpha;
        let knee = [ls * ankle.cos(), ls * ankle.sin()];
        if knee[0] >= self.front {
            return Err((
                "front",
                format!(
                    "the feet are under the seat: the knee (x = {:.3} m) would be behind the seat's \
                     front edge (x = {:.3} m), so the shin would pass through it",
                    knee[0], self.front
                ),
            ));
        }
        let thigh_abs = (hip[1] - knee[1]).atan2(hip[0] - knee[0]);
        let trunk_abs = FRAC_PI_2 + self.trunk_lean;
        let mut q = vec![ankle, thigh_abs - ankle, trunk_abs - thigh_abs];
        for name in names.iter().skip(3) {
            q.push(match *name {
                // the upper arm hanging down: absolute −π/2, as an angle from the trunk in (0, 2π)
                "shoulder" => (-FRAC_PI_2 - trunk_abs).rem_euclid(2.0 * PI),
                _ => 0.0,
            });
        }
        Ok(SeatedPose { q, hip, knee })
    }
}
