//! Joint ranges: the anatomical defaults every method starts from, and the
//! clinical angles a clinician states a range in.
//!
//! A clinician says "hip flexion at most 90°" or "knee flexion 0 to 110°"; the
//! planar models' coordinates are other angles (the person faces −x, angles from
//! +x counter-clockwise, see docs/models.md). [`ClinicalAngle`] maps one to the
//! other, joint by joint, so that a limit is written once in the clinic's words and
//! every method reads it in its own coordinates:
//!
//! | joint | clinical angle (degrees) | planar coordinate (rad) |
//! |---|---|---|
//! | ankle | dorsiflexion (> 0: shank forward over the foot) | shank angle from +x: `q = 90° + dorsiflexion` |
//! | knee | flexion (> 0) | `q = −flexion` |
//! | hip | flexion (> 0: thigh toward the trunk) | `q = flexion` |
//! | shoulder | flexion (> 0: arm forward and up) | `q = 180° − flexion` |
//! | elbow | flexion (> 0) | `q = −flexion` |
//!
//! The anatomical ranges ([`anatomical_range`]) are the defaults of the ddp and
//! simulate methods: ankle 20° plantarflexion to 30° dorsiflexion, knee straight to
//! 140° flexion, hip 20° extension to 120° flexion, shoulder 50° extension to 180°
//! flexion, elbow straight to 150° flexion.

use std::f64::consts::PI;

const DEG: f64 = PI / 180.0;

/// How a joint's clinical angle relates to its planar coordinate:
/// `q = offset + sign · angle`, both in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClinicalAngle {
    /// The clinical name of the angle, as a scenario's `[subject.limits]` and a
    /// verdict name it (`hip flexion`).
    pub name: &'static str,
    /// +1 where the coordinate grows with the clinical angle, −1 where it falls.
    pub sign: f64,
    /// The coordinate at a clinical angle of zero (rad).
    pub offset: f64,
}

impl ClinicalAngle {
    /// The clinical angle of the planar joint `joint` (`ankle`, `knee`, `hip`,
    /// `shoulder`, `elbow`); `None` for a joint with no clinical convention.
    pub fn of(joint: &str) -> Option<ClinicalAngle> {
        let (name, sign, offset) = match joint {
            "ankle" => ("ankle dorsiflexion", 1.0, 90.0 * DEG),
            "knee" => ("knee flexion", -1.0, 0.0),
            "hip" => ("hip flexion", 1.0, 0.0),
            "shoulder" => ("shoulder flexion", -1.0, PI),
            "elbow" => ("elbow flexion", -1.0, 0.0),
            _ => return None,
        };
        Some(ClinicalAngle { name, sign, offset })
    }

    /// The planar coordinate (rad) at a clinical angle given in degrees.
    pub fn coordinate(&self, degrees: f64) -> f64 {
        self.offset + self.sign * degrees * DEG
    }

    /// The clinical angle (degrees) at a planar coordinate (rad).
    pub fn degrees(&self, q: f64) -> f64 {
        self.sign * (q - self.offset) / DEG
    }

    /// How a verdict names joint `joint` at coordinate `q` against its bound
    /// `bound` (rad): the clinical angle's name and both in its degrees, or the
    /// joint's own name and degrees of the coordinate where it has none.
    pub fn describe(joint: &str, q: f64, bound: f64) -> (String, f64, f64) {
        match ClinicalAngle::of(joint) {
            Some(c) => (c.name.to_string(), c.degrees(q), c.degrees(bound)),
            None => (
                format!("joint `{joint}`"),
                q.to_degrees(),
                bound.to_degrees(),
            ),
        }
    }

    /// The coordinate interval (rad, lower ≤ upper) of a clinical range
    /// `[low, high]` in degrees: a sign of −1 swaps the ends.
    pub fn coordinate_range(&self, low: f64, high: f64) -> (f64, f64) {
        let (a, b) = (self.coordinate(low), self.coordinate(high));
        (a.min(b), a.max(b))
    }
}

/// Anatomical joint range (rad, lower ≤ upper) of a planar joint in sitstand's
/// coordinates: ankle 70°-120° (20° plantarflexion to 30° dorsiflexion), knee
/// −140° to 0, hip −20° to 120°, shoulder 0 to 230°, elbow −150° to 0.
/// `restricted_ankle` (seed 003's maximal assist: knees and feet held) narrows
/// the ankle to 85°-125°. `None` for a joint with no anatomical default.
pub fn anatomical_range(joint: &str, restricted_ankle: bool) -> Option<(f64, f64)> {
    Some(match joint {
        "ankle" if restricted_ankle => (85.0 * DEG, 125.0 * DEG),
        "ankle" => (70.0 * DEG, 120.0 * DEG),
        "knee" => (-140.0 * DEG, 0.0),
        "hip" => (-20.0 * DEG, 120.0 * DEG),
        "shoulder" => (0.0, 230.0 * DEG),
        "elbow" => (-150.0 * DEG, 0.0),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The anatomical ranges read in clinical angles are the textbook ones the
    /// module doc states.
    #[test]
    fn anatomical_ranges_in_clinical_angles() {
        for (joint, lo, hi) in [
            ("ankle", -20.0, 30.0),
            ("knee", 0.0, 140.0),
            ("hip", -20.0, 120.0),
            ("shoulder", -50.0, 180.0),
            ("elbow", 0.0, 150.0),
        ] {
            let c = ClinicalAngle::of(joint).unwrap();
            let (qa, qb) = anatomical_range(joint, false).unwrap();
            let (a, b) = (c.degrees(qa), c.degrees(qb));
            let (a, b) = (a.min(b), a.max(b));
            assert!(
                (a - lo).abs() < 1e-9 && (b - hi).abs() < 1e-9,
                "{joint}: {a}..{b}"
            );
            let (ra, rb) = c.coordinate_range(lo, hi);
            assert!(
                (ra - qa).abs() < 1e-12 && (rb - qb).abs() < 1e-12,
                "{joint}"
            );
        }
    }

    #[test]
    fn clinical_angles_round_trip() {
        for joint in ["ankle", "knee", "hip", "shoulder", "elbow"] {
            let c = ClinicalAngle::of(joint).unwrap();
            for deg in [-30.0, 0.0, 17.5, 90.0, 130.0] {
                assert!(
                    (c.degrees(c.coordinate(deg)) - deg).abs() < 1e-12,
                    "{joint} {deg}"
                );
            }
        }
        // 90° of hip flexion is a coordinate of π/2; the knee's flexion is negative
        assert!((ClinicalAngle::of("hip").unwrap().coordinate(90.0) - PI / 2.0).abs() < 1e-15);
        assert!(ClinicalAngle::of("knee").unwrap().coordinate(90.0) < 0.0);
        assert!(ClinicalAngle::of("trunk").is_none());
    }
}
