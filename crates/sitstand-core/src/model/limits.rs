//! Joint limits stated once, in clinical words, per joint and per side; read by
//! every method in its own coordinates.
//!
//! A scenario's `[subject.limits]` (io's `scenario::limits` reads it into a
//! [`Limits`]) says "hip flexion −20° to 90°, at most 200 N·m; the right hip at
//! most 60 N·m". This module holds what was said and maps it:
//!
//! * [`Limits::bounds`] onto the coordinates of a planar [`Model`]: ranges (rad)
//!   through [`ClinicalAngle::coordinate_range`], the anatomical default
//!   ([`anatomical_range`]) where no range is stated, torques (N·m) where stated;
//! * [`Limits::bounds_3d`] onto seed 001's eleven coordinates
//!   ([`COORDINATES`]), leg by leg.
//!
//! Conventions (the scenario documentation repeats them):
//!
//! * **Joints** are the clinical ones, [`JOINTS`]: ankle, knee, hip, shoulder,
//!   elbow. Each range is the joint's clinical angle in degrees, under its own
//!   name ([`range_key`]): `dorsiflexion` for the ankle, `flexion` for the others.
//! * **Sides.** Every one of them is a joint of each side of the body (two legs,
//!   two arms), so each may be written `<joint>` (both sides), `left_<joint>` or
//!   `right_<joint>`; a side's entry overrides the plain one key by key (a
//!   `right_hip` with only a torque keeps the `hip` range).
//! * **A value is one side's**: `hip = { torque = 200 }` is 200 N·m at each hip.
//!   The planar models lump both sides into one chain (de Leva's masses of both
//!   legs; the two legs move together), so [`Side::Both`] asks for that lumped
//!   joint: its range is where both sides' ranges overlap and its torque what
//!   both give together, the sum of the two sides' bounds (as `[ddp.legs]` sums
//!   a left and a right leg; `ddp.torque_limits` instead is already lumped).
//! * **Torques** are in the sign of the coordinate's generalised force
//!   (docs/models.md): `τ > 0` raises the coordinate, so it is a dorsiflexion or
//!   hip-flexion moment, but a knee or elbow *extension* moment and a shoulder
//!   extension moment. A single number `v` stands for `[−v, v]`.
//! * A range or torque not stated keeps the method's default: the anatomical
//!   range, and no torque bound (`None`) unless the method has its own.
//!
//! No method is bound here: the pipelines read [`Bounds`] and decide how a stated
//! bound combines with their own settings.

use super::human3d::COORDINATES;
use super::ranges::{ClinicalAngle, anatomical_range};
use super::{JointType, Model};
use std::collections::BTreeMap;

/// The joints a limit may be stated for: those with a clinical angle.
pub const JOINTS: [&str; 5] = ["ankle", "knee", "hip", "shoulder", "elbow"];

/// Largest magnitude of a clinical angle in a range (degrees): half a turn either
/// way; beyond it the number is not an angle of a human joint (or radians typed
/// as degrees the other way round are not caught, but a turn and more is).
pub const MAX_RANGE_DEG: f64 = 180.0;

/// Largest torque bound (N·m). A human joint gives a few hundred N·m; beyond
/// ten thousand the number is a unit error (N·mm), and "no limit" is said by
/// leaving `torque` out.
pub const MAX_TORQUE: f64 = 1e4;

/// Which side of the body a limit is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Side {
    /// Both sides: as an entry, `<joint>` (each side's value); as a query of a
    /// planar model, the lumped joint of the two sides.
    Both,
    /// The left side: `left_<joint>`.
    Left,
    /// The right side: `right_<joint>`.
    Right,
}

impl Side {
    /// The key prefix of the side: `""`, `left_`, `right_`.
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Both => "",
            Side::Left => "left_",
            Side::Right => "right_",
        }
    }

    /// The side and the joint of a `[subject.limits]` key: `right_hip` is
    /// `(Right, "hip")`, `hip` is `(Both, "hip")`. The joint is not checked.
    pub fn split_key(key: &str) -> (Side, &str) {
        if let Some(j) = key.strip_prefix("left_") {
            (Side::Left, j)
        } else if let Some(j) = key.strip_prefix("right_") {
            (Side::Right, j)
        } else {
            (Side::Both, key)
        }
    }

    /// The key of `joint` on this side (`right_hip`).
    pub fn key(self, joint: &str) -> String {
        format!("{}{joint}", self.prefix())
    }
}

/// The key of a joint's range: the last word of its clinical angle's name
/// (`flexion`, `dorsiflexion` for the ankle); `None` for a joint with no clinical
/// angle.
pub fn range_key(joint: &str) -> Option<&'static str> {
    let c = ClinicalAngle::of(joint)?;
    c.name.rsplit(' ').next()
}

/// The anatomical range of a joint in its clinical angle (degrees, low < high),
/// rounded to a nanodegree: the defaults are whole degrees, and a message should
/// say 30°, not the 30.000000000000004° of the round trip through radians.
pub fn anatomical_range_deg(joint: &str) -> Option<[f64; 2]> {
    let c = ClinicalAngle::of(joint)?;
    let (a, b) = anatomical_range(joint, false)?;
    let round = |x: f64| (x * 1e9).round() / 1e9;
    let (a, b) = (round(c.degrees(a)), round(c.degrees(b)));
    Some([a.min(b), a.max(b)])
}

/// What one entry states for one joint: a range of its clinical angle and a
/// torque bound, either or both.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointLimit {
    /// `[low, high]` of the clinical angle (degrees, low < high); `None`: the
    /// default range.
    pub range_deg: Option<[f64; 2]>,
    /// `[min, max]` (N·m, in the coordinate's sign, min ≤ 0 ≤ max, min < max);
    /// `None`: no bound of the subject's (the method's default).
    pub torque: Option<[f64; 2]>,
}

impl JointLimit {
    /// Whether the entry states nothing.
    pub fn is_empty(&self) -> bool {
        self.range_deg.is_none() && self.torque.is_none()
    }

    /// `self` key by key, `base` where `self` states nothing: a side's entry
    /// over the plain one.
    pub fn over(self, base: JointLimit) -> JointLimit {
        JointLimit {
            range_deg: self.range_deg.or(base.range_deg),
            torque: self.torque.or(base.torque),
        }
    }

    /// What is wrong with the entry for `joint`, as the key at fault (its range
    /// key or `torque`) and a message; `Ok` when every stated value is sound.
    pub fn check(&self, joint: &str) -> Result<(), (&'static str, String)> {
        let Some(key) = range_key(joint) else {
            return Err(("", format!("`{joint}` has no clinical angle")));
        };
        if let Some([lo, hi]) = self.range_deg {
            let m = MAX_RANGE_DEG;
            if !(lo.abs() <= m && hi.abs() <= m) {
                return Err((
                    key,
                    format!("[{lo}, {hi}]: the angles must be between −{m} and {m} degrees"),
                ));
            }
            if lo >= hi {
                return Err((
                    key,
                    format!("[{lo}, {hi}]: the low end must be below the high end (degrees)"),
                ));
            }
        }
        if let Some([lo, hi]) = self.torque {
            check_torque(lo, hi).map_err(|m| ("torque", m))?;
        }
        Ok(())
    }
}

/// A torque bound `[lo, hi]` (N·m) is sound: finite, within [`MAX_TORQUE`],
/// `lo < hi`, and zero inside it (a relaxed joint gives no torque, so a bound
/// that excludes zero cannot be a strength).
fn check_torque(lo: f64, hi: f64) -> Result<(), String> {
    let m = MAX_TORQUE;
    if !(lo.abs() <= m && hi.abs() <= m) {
        return Err(format!(
            "[{lo}, {hi}]: torques must be within ±{m} N·m (leave `torque` out for no limit)"
        ));
    }
    if lo >= hi {
        return Err(format!(
            "[{lo}, {hi}]: the minimum must be below the maximum (N·m)"
        ));
    }
    if lo > 0.0 || hi < 0.0 {
        return Err(format!(
            "[{lo}, {hi}]: zero torque must be allowed (a relaxed joint gives none): min ≤ 0 ≤ max"
        ));
    }
    Ok(())
}

/// The limits a scenario states, per joint and side, as written (each entry
/// checked by [`JointLimit::check`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Limits {
    entries: BTreeMap<(String, Side), JointLimit>,
}

/// A model's bounds from [`Limits`], one entry per coordinate in the model's
/// order. `None` where the subject's limits say nothing and the model has no
/// default of theirs: the method keeps its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// The coordinates' names: a planar model's joint names, or the 3D chain's
    /// [`COORDINATES`].
    pub coordinates: Vec<String>,
    /// Lower bound of the coordinate (rad): the stated clinical range mapped to
    /// it, else the anatomical default; `None` for a coordinate with neither.
    pub q_min: Vec<Option<f64>>,
    /// Upper bound (rad), `None` exactly where `q_min` is.
    pub q_max: Vec<Option<f64>>,
    /// Whether the range comes from `[subject.limits]` (else it is the default,
    /// which a method may replace by its own, as `restricted_ankle` does).
    pub range_stated: Vec<bool>,
    /// Lower torque bound (N·m, the coordinate's sign); `None`: not limited.
    pub tau_min: Vec<Option<f64>>,
    /// Upper torque bound (N·m); `None`: not limited.
    pub tau_max: Vec<Option<f64>>,
    /// The stated limits this model has no coordinate for, by their verdict
    /// names (`right shoulder flexion`, `left ankle torque`): a method may say
    /// it leaves them out.
    pub unused: Vec<String>,
}

impl Bounds {
    fn empty(coordinates: Vec<String>) -> Bounds {
        let n = coordinates.len();
        Bounds {
            coordinates,
            q_min: vec![None; n],
            q_max: vec![None; n],
            range_stated: vec![false; n],
            tau_min: vec![None; n],
            tau_max: vec![None; n],
            unused: vec![],
        }
    }

    /// The range `(q_min, q_max)` (rad) of coordinate `j`, if it has one.
    pub fn range(&self, j: usize) -> Option<(f64, f64)> {
        Some((self.q_min[j]?, self.q_max[j]?))
    }

    /// The range of coordinate `j` the subject states (`None` for the default).
    pub fn stated_range(&self, j: usize) -> Option<(f64, f64)> {
        self.range(j).filter(|_| self.range_stated[j])
    }

    /// The stated torque bound of coordinate `j` as one `|τ| ≤ value`, for a
    /// method whose problem bounds the magnitude: `None` when none is stated, an
    /// error naming the coordinate when the two signs have different bounds.
    pub fn symmetric_torque(&self, j: usize, method: &str) -> Result<Option<f64>, String> {
        match (self.tau_min[j], self.tau_max[j]) {
            (Some(lo), Some(hi)) if lo == -hi => Ok(Some(hi)),
            (Some(_), Some(_)) => Err(format!(
                "the {method} method bounds |τ|, and [subject.limits] gives `{}` a torque = [min, max] of a bound for each sign: give one value (|τ| ≤ it), or solve with the ddp method, which bounds each sign",
                self.coordinates[j]
            )),
            _ => Ok(None),
        }
    }

    /// Coordinate `j` takes the limit `lim` through the clinical angle `c`
    /// (`default_q`: its range when none is stated).
    fn set(&mut self, j: usize, c: &ClinicalAngle, lim: JointLimit, default_q: Option<(f64, f64)>) {
        let q = match lim.range_deg {
            Some([lo, hi]) => Some(c.coordinate_range(lo, hi)),
            None => default_q,
        };
        self.q_min[j] = q.map(|q| q.0);
        self.q_max[j] = q.map(|q| q.1);
        self.range_stated[j] = lim.range_deg.is_some();
        self.tau_min[j] = lim.torque.map(|t| t[0]);
        self.tau_max[j] = lim.torque.map(|t| t[1]);
    }
}

impl Limits {
    /// No limits stated.
    pub fn new() -> Limits {
        Limits::default()
    }

    /// States `limit` for `joint` on `side`, replacing what was stated there;
    /// refused (the key at fault and why) for a joint not in [`JOINTS`], an
    /// empty entry or an unsound value.
    pub fn set(
        &mut self,
        joint: &str,
        side: Side,
        limit: JointLimit,
    ) -> Result<(), (&'static str, String)> {
        if !JOINTS.contains(&joint) {
            return Err((
                "",
                format!("unknown joint `{joint}` (known: {})", JOINTS.join(", ")),
            ));
        }
        if limit.is_empty() {
            let key = range_key(joint).unwrap_or("flexion");
            return Err((
                "",
                format!("states no limit: give `{key}` (degrees), `torque` (N·m) or both"),
            ));
        }
        limit.check(joint)?;
        self.entries.insert((joint.to_string(), side), limit);
        Ok(())
    }

    /// Whether nothing is stated.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The entry written for `joint` on `side` (`Both`: the plain `<joint>`).
    pub fn entry(&self, joint: &str, side: Side) -> Option<&JointLimit> {
        self.entries.get(&(joint.to_string(), side))
    }

    /// Every entry as written: joint, side, limit.
    pub fn entries(&self) -> impl Iterator<Item = (&str, Side, &JointLimit)> {
        self.entries.iter().map(|((j, s), l)| (j.as_str(), *s, l))
    }

    /// What one side's joint is limited to: its own entry key by key over the
    /// plain `<joint>` one. For `Both`, the plain entry alone.
    pub fn side(&self, joint: &str, side: Side) -> JointLimit {
        let plain = self.entry(joint, Side::Both).copied().unwrap_or_default();
        match side {
            Side::Both => plain,
            s => self
                .entry(joint, s)
                .copied()
                .unwrap_or_default()
                .over(plain),
        }
    }

    /// The limit of `joint` on `side` as a model sees it: one side's
    /// ([`Limits::side`]) for `Left` and `Right`; for `Both` the lumped joint of
    /// the two sides, which move together: the range where both sides' ranges
    /// overlap (a side with none stated takes the anatomical one), stated if
    /// either side states one, and the sum of both sides' torque bounds (none
    /// when neither is bounded). Errors when the two ranges do not overlap, and
    /// when only one side has a torque bound (it would be dropped).
    pub fn resolved(&self, joint: &str, side: Side) -> Result<JointLimit, String> {
        if side != Side::Both {
            return Ok(self.side(joint, side));
        }
        let (l, r) = (self.side(joint, Side::Left), self.side(joint, Side::Right));
        let torque = match (l.torque, r.torque) {
            (Some(a), Some(b)) => Some([a[0] + b[0], a[1] + b[1]]),
            (None, None) => None,
            (one, _) => {
                // one side bounded, the other not: the lumped joint would have
                // no bound, and a precaution would be dropped without a word
                let (stated, other) = if one.is_some() {
                    ("left", "right")
                } else {
                    ("right", "left")
                };
                return Err(format!(
                    "this model's {joint} is both sides together, and its bound is the sum of both sides' bounds: \
                     state the {other} {joint}'s too (`{joint} = {{ torque = … }}` for both sides, or `{other}_{joint}`), or the {stated} side's bound would be dropped"
                ));
            }
        };
        let range_deg = match (l.range_deg, r.range_deg) {
            (None, None) => None,
            (a, b) => {
                let dflt = anatomical_range_deg(joint);
                let (Some(a), Some(b)) = (a.or(dflt), b.or(dflt)) else {
                    return Err(format!("`{joint}` has no anatomical range"));
                };
                let (lo, hi) = (a[0].max(b[0]), a[1].min(b[1]));
                if lo >= hi {
                    return Err(format!(
                        "the left {0} [{1}, {2}]° and the right {0} [{3}, {4}]° have no angle in common \
                         (subject.limits.left_{5}, subject.limits.right_{5}); this model moves both sides together",
                        ClinicalAngle::of(joint).map_or(joint, |c| c.name),
                        a[0],
                        a[1],
                        b[0],
                        b[1],
                        joint
                    ));
                }
                Some([lo, hi])
            }
        };
        Ok(JointLimit { range_deg, torque })
    }

    /// The bounds of every coordinate of the planar `model` for `side`
    /// (`Both`: the lumped model of both sides, as every planar model is; `Left`
    /// or `Right`: that side's joints, as a two-leg split bounds each leg). A
    /// revolute joint named in [`JOINTS`] gets its range through its
    /// [`ClinicalAngle`] (the anatomical default if none is stated) and its
    /// stated torques; any other coordinate keeps `None`. Errors as
    /// [`Limits::resolved`].
    pub fn bounds(&self, model: &Model, side: Side) -> Result<Bounds, String> {
        let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
        let mut b = Bounds::empty(names.clone());
        let mut mapped = vec![];
        for (j, name) in names.iter().enumerate() {
            let body = model.body_of_coordinate(j);
            let Some(c) = ClinicalAngle::of(name) else {
                continue;
            };
            if model.bodies[body].joint != JointType::Revolute {
                continue;
            }
            let lim = self.resolved(name, side)?;
            b.set(j, &c, lim, anatomical_range(name, false));
            mapped.push(name.as_str());
        }
        b.unused = self.stated_outside(|joint, _| mapped.contains(&joint), &[]);
        Ok(b)
    }

    /// The bounds of seed 001's 3D chain, coordinate by coordinate
    /// ([`COORDINATES`]), each leg's from its side ([`clinical_angle_3d`]):
    /// sagittal ranges (the stated one, else the anatomical default) and torques.
    /// The ab/adduction and rotation coordinates have no clinical limit here and
    /// keep `None`; the left ankle is the chain's free end, held by the closure
    /// (no coordinate), so a left ankle limit is `unused`, as are the arms'
    /// (the chain's trunk carries the arms).
    pub fn bounds_3d(&self) -> Bounds {
        let mut b = Bounds::empty(COORDINATES.map(String::from).to_vec());
        for (j, name) in COORDINATES.iter().enumerate() {
            let Some((joint, side, c)) = clinical_angle_3d(name) else {
                continue;
            };
            let dflt = anatomical_range_deg(joint).map(|[lo, hi]| c.coordinate_range(lo, hi));
            b.set(j, &c, self.side(joint, side), dflt);
        }
        let mapped = |joint: &str, side: Side| {
            COORDINATES
                .iter()
                .filter_map(|n| clinical_angle_3d(n))
                .any(|(j, s, _)| j == joint && s == side)
        };
        b.unused = self.stated_outside(mapped, &[Side::Left, Side::Right]);
        b
    }

    /// The verdict names of the stated limits, resolved per side in `sides`
    /// (none: the entries' own sides), whose joint and side `reached` refuses.
    fn stated_outside(&self, reached: impl Fn(&str, Side) -> bool, sides: &[Side]) -> Vec<String> {
        let mut out = vec![];
        for joint in JOINTS {
            let per_side: Vec<(Side, JointLimit)> = if sides.is_empty() {
                self.entries()
                    .filter(|(j, _, _)| *j == joint)
                    .map(|(_, s, l)| (s, *l))
                    .collect()
            } else {
                sides.iter().map(|&s| (s, self.side(joint, s))).collect()
            };
            for (side, lim) in per_side {
                if reached(joint, side) {
                    continue;
                }
                if lim.range_deg.is_some() {
                    out.push(Limits::verdict_name(joint, side));
                }
                if lim.torque.is_some() {
                    out.push(Limits::torque_name(joint, side));
                }
            }
        }
        out
    }

    /// The clinical name a verdict prints for the range of `joint` on `side`:
    /// `right hip flexion`, `ankle dorsiflexion` (both sides), the joint's own
    /// name for a joint with no clinical angle.
    pub fn verdict_name(joint: &str, side: Side) -> String {
        let angle = ClinicalAngle::of(joint).map_or(joint, |c| c.name);
        match side {
            Side::Both => angle.to_string(),
            Side::Left => format!("left {angle}"),
            Side::Right => format!("right {angle}"),
        }
    }

    /// The name a verdict prints for the torque of `joint` on `side`:
    /// `right hip torque`.
    pub fn torque_name(joint: &str, side: Side) -> String {
        match side {
            Side::Both => format!("{joint} torque"),
            Side::Left => format!("left {joint} torque"),
            Side::Right => format!("right {joint} torque"),
        }
    }
}

/// The clinical joint, side and angle of a coordinate of seed 001's 3D chain
/// (docs/models.md: upright at zero, the person facing −x, flexion about z):
/// `r_ankle_flexion` is the right ankle's dorsiflexion (the shank's tilt forward,
/// `q = dorsiflexion`), `r_knee` and `l_knee` the knees (`q = −flexion`, as in
/// the planar models), `r_hip_flexion` and `l_hip_flexion` the hips (`q =
/// flexion`; the left leg's frames are turned so that equal angles flex both
/// legs alike). Their generalised forces keep the planar models' signs. `None`
/// for the ab/adduction and rotation coordinates.
pub fn clinical_angle_3d(coordinate: &str) -> Option<(&'static str, Side, ClinicalAngle)> {
    let planar = |joint: &'static str| ClinicalAngle::of(joint);
    Some(match coordinate {
        "r_ankle_flexion" => {
            let c = ClinicalAngle {
                offset: 0.0,
                ..planar("ankle")?
            };
            ("ankle", Side::Right, c)
        }
        "r_knee" => ("knee", Side::Right, planar("knee")?),
        "l_knee" => ("knee", Side::Left, planar("knee")?),
        "r_hip_flexion" => ("hip", Side::Right, planar("hip")?),
        "l_hip_flexion" => ("hip", Side::Left, planar("hip")?),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_sides() {
        assert_eq!(Side::split_key("right_hip"), (Side::Right, "hip"));
        assert_eq!(Side::split_key("left_ankle"), (Side::Left, "ankle"));
        assert_eq!(Side::split_key("knee"), (Side::Both, "knee"));
        assert_eq!(Side::Right.key("hip"), "right_hip");
        assert_eq!(range_key("ankle"), Some("dorsiflexion"));
        assert_eq!(range_key("shoulder"), Some("flexion"));
        assert_eq!(range_key("trunk"), None);
        assert_eq!(anatomical_range_deg("ankle"), Some([-20.0, 30.0]));
        assert_eq!(anatomical_range_deg("shoulder"), Some([-50.0, 180.0]));
    }

    #[test]
    fn unsound_entries_are_refused() {
        let mut l = Limits::new();
        let r = |lo, hi| JointLimit {
            range_deg: Some([lo, hi]),
            torque: None,
        };
        let t = |lo, hi| JointLimit {
            range_deg: None,
            torque: Some([lo, hi]),
        };
        assert_eq!(
            l.set("hip", Side::Both, r(90.0, -20.0)).unwrap_err().0,
            "flexion"
        );
        assert_eq!(
            l.set("ankle", Side::Left, r(-190.0, 0.0)).unwrap_err().0,
            "dorsiflexion"
        );
        assert_eq!(
            l.set("knee", Side::Both, r(f64::NAN, 1.0)).unwrap_err().0,
            "flexion"
        );
        assert_eq!(
            l.set("knee", Side::Both, t(10.0, 120.0)).unwrap_err().0,
            "torque"
        );
        assert_eq!(
            l.set("knee", Side::Both, t(-0.0, 0.0)).unwrap_err().0,
            "torque"
        );
        assert_eq!(
            l.set("knee", Side::Both, t(-1e5, 1.0)).unwrap_err().0,
            "torque"
        );
        assert_eq!(l.set("trunk", Side::Both, t(-1.0, 1.0)).unwrap_err().0, "");
        assert_eq!(
            l.set("hip", Side::Both, JointLimit::default())
                .unwrap_err()
                .0,
            ""
        );
        assert!(l.is_empty());
        l.set("knee", Side::Right, t(0.0, 120.0)).unwrap();
        assert!(!l.is_empty());
    }
}
