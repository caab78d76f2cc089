//! `[codesign]`: device parameters as decision variables beside the motion of a
//! `ddp` scenario (docs/codesign.md). The part is a passive spring at the knee or
//! hip, or the handle robot of `[ddp.handles]`; its parameters are bounded; one
//! subject (the scenario's) or several (`[[codesign.subject]]` or a CSV). Or, in
//! a `direct` scenario, device D's geometry beside seed 000's SQP motion.

use super::{Ctx, check_n};
use super::{DdpSpec, DeviceEntry, DirectSpec, Scenario};
use crate::error::Result;
use crate::model::human::Human;
use serde::Deserialize;

choice! {
    /// The part whose parameters are designed.
    pub enum DesignPart ("part") {
        /// A passive spring at the knee: `[stiffness (N·m/rad), rest (rad)]`.
        KneeSpring = "knee_spring",
        /// A passive spring at the hip: `[stiffness (N·m/rad), rest (rad)]`.
        HipSpring = "hip_spring",
        /// The handle robot of `[ddp.handles]`: `[link_1, link_2, base_x, base_y]` (m).
        HandleRobot = "handle_robot",
        /// Device D of a `direct` scenario: `[l_i, l_ii, base_x, base_y]` (m).
        DeviceD = "device_d",
    }
}

choice! {
    /// How the design and the motion are solved together.
    pub enum Formulation ("formulation") {
        /// The parameters are states of the same DDP as the motion.
        OneProblem = "one_problem",
        /// An outer bounded search on the parameters, the gradient from the
        /// lower level's envelope theorem (springs only).
        Bilevel = "bilevel",
    }
}

choice! {
    /// What a design for several subjects minimises.
    pub enum CohortObjective ("objective") {
        /// The mean of the subjects' optimal costs.
        Mean = "mean",
        /// The largest of them.
        Worst = "worst",
    }
}

/// One subject of a design for several people.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CodesignSubject {
    /// Names the subject in `metrics.codesign.subjects`.
    pub id: String,
    /// Body mass (kg), 15-300, replacing `[subject] mass`.
    pub mass: f64,
    /// Stature (m), 0.5-2.5, replacing `[subject] height`.
    pub height: f64,
    /// `"male"` or `"female"`, replacing `[subject] sex`.
    pub sex: String,
    /// Per-joint torque limits (N·m) replacing `ddp.torque_limits` for this subject.
    pub torque_limits: Option<Vec<f64>>,
}

/// `[codesign]`: a device's parameters designed with the motion, and compared
/// with a fixed design (docs/codesign.md).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CodesignSpec {
    /// The part designed: a knee or hip spring, the handle robot, device D.
    pub part: DesignPart,
    /// Bounds of the part's parameters, in its order (a parameter whose bounds
    /// are equal is held).
    pub lower: Vec<f64>,
    /// Upper bounds of the part's parameters, each at or above its `lower`.
    pub upper: Vec<f64>,
    /// The fixed design it is compared with, and the search's start: a spring
    /// of zero stiffness at rest angle 0; the robot of `[ddp.handles]`.
    pub start: Option<Vec<f64>>,
    /// `one_problem` (default for one subject) or `bilevel` (needed for several).
    pub formulation: Option<Formulation>,
    /// Several subjects: the `mean` or the `worst` of their optimal costs.
    #[serde(default = "default_objective")]
    pub objective: CohortObjective,
    /// The robot's joint ranges are imposed this far inside (rad).
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Outer iterations of the bilevel search.
    #[serde(default = "default_outer")]
    pub max_iterations: usize,
    /// `[[codesign.subject]]`: the people designed for, each replacing the
    /// scenario's `[subject]` mass, height and sex.
    #[serde(default)]
    pub subject: Vec<CodesignSubject>,
    /// A CSV of subjects, `id,mass,height,sex` (path relative to the scenario).
    pub subjects_csv: Option<String>,
    /// Device D: weight (N²·m²) of the pull towards the fixed design,
    /// Σ w ((p − p_fixed)/(upper − lower))², which decides the design where the
    /// human's effort does not depend on it.
    #[serde(default = "default_regularisation")]
    pub regularisation: f64,
    /// Device D: largest change of a parameter in one SQP step (m).
    #[serde(default = "default_design_step")]
    pub max_step: f64,
    /// The scenario's text, from which each subject's scenario is made.
    #[serde(skip)]
    pub source: String,
}

fn default_objective() -> CohortObjective {
    CohortObjective::Mean
}
fn default_margin() -> f64 {
    1.0_f64.to_radians()
}
fn default_outer() -> usize {
    12
}
fn default_regularisation() -> f64 {
    1.0
}
fn default_design_step() -> f64 {
    0.05
}

impl CodesignSpec {
    /// How many parameters the part has.
    pub fn dim(&self) -> usize {
        match self.part {
            DesignPart::KneeSpring | DesignPart::HipSpring => 2,
            DesignPart::HandleRobot | DesignPart::DeviceD => 4,
        }
    }
    /// Whether the design is for several people (`[[codesign.subject]]` or
    /// `subjects_csv`), not the scenario's subject alone.
    pub fn several_subjects(&self) -> bool {
        !self.subject.is_empty() || self.subjects_csv.is_some()
    }
    /// The formulation asked for, else one problem for one subject and the
    /// bilevel search for several (their motions are separate DDPs).
    pub fn formulation(&self) -> Formulation {
        self.formulation.unwrap_or(if self.several_subjects() {
            Formulation::Bilevel
        } else {
            Formulation::OneProblem
        })
    }
}

pub(super) fn check(
    cx: &Ctx,
    s: &CodesignSpec,
    human: &Human,
    ddp: Option<&DdpSpec>,
    direct: Option<&DirectSpec>,
    device: Option<&DeviceEntry>,
) -> Result<()> {
    let sec = "codesign";
    if s.part == DesignPart::DeviceD || direct.is_some() {
        return check_device_d(cx, s, direct, device);
    }
    let Some(ddp) = ddp else {
        return Err(cx.err(
            sec,
            "part",
            "[codesign] needs `method = \"ddp\"` (its lower level)",
        ));
    };
    let n = s.dim();
    let what = "one value per parameter of the part";
    check_n(cx, sec, "lower", &s.lower, n, what)?;
    check_n(cx, sec, "upper", &s.upper, n, what)?;
    if let Some(i) = (0..n).find(|&i| s.lower[i] > s.upper[i]) {
        return Err(cx.err_at(sec, "lower", &format!("lower[{i}]"), "is above upper"));
    }
    if let Some(st) = &s.start {
        check_n(cx, sec, "start", st, n, what)?;
        if let Some(i) = (0..n).find(|&i| !(st[i] >= s.lower[i] && st[i] <= s.upper[i])) {
            return Err(cx.err_at(
                sec,
                "start",
                &format!("start[{i}]"),
                "is outside [lower, upper]",
            ));
        }
    }
    match s.part {
        DesignPart::KneeSpring | DesignPart::HipSpring => check_spring(cx, s, human, device)?,
        DesignPart::DeviceD => unreachable!("checked by check_device_d"),
        DesignPart::HandleRobot => {
            if ddp.assist.as_ref().map(|a| a.at) != Some(super::AssistPoint::Hands) {
                return Err(cx.err(
                    sec,
                    "part",
                    "the handle robot holds the hands: it needs [ddp.assist] with at = \"hands\"",
                ));
            }
            if s.lower[0] <= 0.0 || s.lower[1] <= 0.0 {
                return Err(cx.err(sec, "lower", "link lengths must be positive"));
            }
            if s.formulation == Some(Formulation::Bilevel) {
                return Err(cx.err(
                    sec,
                    "formulation",
                    "the robot's parameters enter only its constraints: its co-design is one problem",
                ));
            }
        }
    }
    if !(s.margin >= 0.0 && s.margin < 0.3) {
        return Err(cx.err(sec, "margin", "between 0 and 0.3 rad"));
    }
    if s.several_subjects() && s.formulation == Some(Formulation::OneProblem) {
        return Err(cx.err(
            sec,
            "formulation",
            "several subjects need `bilevel`: each subject's motion is its own DDP",
        ));
    }
    for (i, sub) in s.subject.iter().enumerate() {
        let ok = (15.0..=300.0).contains(&sub.mass) && (0.5..=2.5).contains(&sub.height);
        if !ok || !["male", "female"].contains(&sub.sex.as_str()) {
            return Err(cx.err_at(
                sec,
                "subject",
                &format!("subject[{i}]"),
                "needs mass 15-300 kg, height 0.5-2.5 m, sex \"male\" or \"female\"",
            ));
        }
    }
    Ok(())
}

/// A spring part: its joint in the model, no second spring on it from the
/// scene's `[device]`, a stiffness that is not negative.
fn check_spring(
    cx: &Ctx,
    s: &CodesignSpec,
    human: &Human,
    device: Option<&DeviceEntry>,
) -> Result<()> {
    let sec = "codesign";
    let joint = if s.part == DesignPart::KneeSpring {
        "knee"
    } else {
        "hip"
    };
    if !human.model.joint_names().contains(&joint) {
        return Err(cx.err(sec, "part", format!("the model has no `{joint}` joint")));
    }
    // the part's name is the scene's spring kind: one spring per joint
    let part = format!("{joint}_spring");
    if device.is_some_and(|d| d.kind == part) {
        return Err(cx.err(
            sec,
            "part",
            format!("designs the {joint}'s spring, and the scene's [device] is already a {part}: give one of them"),
        ));
    }
    if s.lower[0] < 0.0 {
        return Err(cx.err_at(sec, "lower", "lower[0]", "a stiffness is not negative"));
    }
    Ok(())
}

/// `[codesign] part = "device_d"` in a `direct` scenario holding device D:
/// the bounds in order, positive lengths. The fixed design (`[device]`'s, read
/// by the device) is checked against them when the study builds it
/// ([`Scenario::check_device_d_design`]).
fn check_device_d(
    cx: &Ctx,
    s: &CodesignSpec,
    direct: Option<&DirectSpec>,
    device: Option<&DeviceEntry>,
) -> Result<()> {
    let sec = "codesign";
    match (direct, device) {
        (Some(_), Some(d)) if s.part == DesignPart::DeviceD && d.kind == "d" => {}
        (Some(_), _) => {
            return Err(cx.err(
                sec,
                "part",
                "a `direct` scenario designs device D: part = \"device_d\" with [device] kind = \"d\"",
            ));
        }
        (None, _) => {
            return Err(cx.err(
                sec,
                "part",
                "device_d needs `method = \"direct\"` with [device] kind = \"d\" (its SQP)",
            ));
        }
    }
    check_device_d_bounds(cx, s)
}

impl Scenario {
    /// Device D's fixed design `[l_i, l_ii, base_x, base_y]` (m), as its
    /// `[device]` table builds it, against `[codesign]`: inside the bounds, and
    /// the loop closable at both end poses of `[direct]` by some design in the
    /// bounds and by the fixed one. Errors at `codesign.lower`/`upper` or
    /// `device.l_i`.
    pub fn check_device_d_design(&self, fixed: [f64; 4]) -> Result<()> {
        let (Some(s), Some(d)) = (&self.codesign, self.direct()) else {
            return Ok(());
        };
        let owned = self.locator();
        let cx = owned.ctx();
        check_fixed_design(&cx, s, &fixed)?;
        let sit = d.sit.as_ref().ok_or_else(|| {
            cx.err(
                "codesign",
                "part",
                "device D's co-design needs `[direct] sit` (no [chair])",
            )
        })?;
        for (pose, angles) in [("sitting", sit), ("standing", &d.stand)] {
            check_loop_closes(&cx, s, &fixed, pose, end_hand(&self.human, angles))?;
        }
        Ok(())
    }
}

/// Device D's `lower`/`upper` bounds of `[l_i, l_ii, base_x, base_y]` (m) in
/// order and the link lengths positive; the keys of a bilevel co-design refused
/// (device D's is one problem); `regularisation` and `max_step`.
fn check_device_d_bounds(cx: &Ctx, s: &CodesignSpec) -> Result<()> {
    let sec = "codesign";
    let what = "one value per parameter: [l_i, l_ii, base_x, base_y] (m)";
    check_n(cx, sec, "lower", &s.lower, 4, what)?;
    check_n(cx, sec, "upper", &s.upper, 4, what)?;
    if let Some(i) = (0..4).find(|&i| s.lower[i] > s.upper[i]) {
        return Err(cx.err_at(sec, "lower", &format!("lower[{i}]"), "is above upper"));
    }
    if let Some(i) = (0..2).find(|&i| !(s.lower[i] > 0.0)) {
        return Err(cx.err_at(
            sec,
            "lower",
            &format!("lower[{i}]"),
            "a link length must be > 0 m",
        ));
    }
    for (key, v) in [("lower", &s.lower), ("upper", &s.upper)] {
        cx.range_all(sec, key, v, -super::MAX_DISTANCE, super::MAX_DISTANCE, " m")?;
    }
    for (key, bad) in [
        ("start", s.start.is_some()),
        ("formulation", s.formulation == Some(Formulation::Bilevel)),
        ("subject", s.several_subjects()),
    ] {
        if bad {
            return Err(cx.err(sec, key, "device D's co-design is one problem for the scenario's subject, from the fixed design of [device] (base, l_i, l_ii)"));
        }
    }
    if !(s.regularisation.is_finite() && s.regularisation >= 0.0) {
        return Err(cx.err(sec, "regularisation", "must be >= 0 (N²·m²)"));
    }
    if !(s.max_step > 0.0) {
        return Err(cx.err(sec, "max_step", "must be > 0 m (inf for no limit)"));
    }
    Ok(())
}

/// The fixed design of `[device]` (`fixed` = `[l_i, l_ii, base_x, base_y]`, m)
/// inside `[lower, upper]`: the co-design starts from it.
fn check_fixed_design(cx: &Ctx, s: &CodesignSpec, fixed: &[f64; 4]) -> Result<()> {
    let sec = "codesign";
    if let Some(i) = (0..4).find(|&i| !(fixed[i] >= s.lower[i] && fixed[i] <= s.upper[i])) {
        let names = ["l_i", "l_ii", "base[0]", "base[1]"];
        return Err(cx.err_at(
            sec,
            "lower",
            &format!("lower[{i}]"),
            format!(
                "the fixed design's {} = {} m ([device]) is outside [lower, upper]",
                names[i], fixed[i]
            ),
        ));
    }
    Ok(())
}

/// The loop closable at the end pose `pose`, whose hand is at `hand` (m): some
/// design in the bounds reaches it (the hand between the shaft's shortest and
/// the device's longest reach from some base in the box), and so does the fixed
/// design `fixed`.
fn check_loop_closes(
    cx: &Ctx,
    s: &CodesignSpec,
    fixed: &[f64; 4],
    pose: &str,
    hand: [f64; 2],
) -> Result<()> {
    let sec = "codesign";
    // the nearest and farthest base of the box from the hand
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for k in 0..2 {
        let (lo, hi) = (hand[k] - s.upper[k + 2], hand[k] - s.lower[k + 2]);
        let n = if lo > 0.0 {
            lo
        } else if hi < 0.0 {
            -hi
        } else {
            0.0
        };
        near += n * n;
        far += lo.abs().max(hi.abs()).powi(2);
    }
    let (near, far) = (near.sqrt(), far.sqrt());
    let longest = s.upper[0] + s.upper[1];
    if near > longest || far < s.lower[1] {
        return Err(cx.err(
            sec,
            "upper",
            format!(
                "no design in the bounds closes the loop at the {pose} pose: the hand is {near:.3}-{far:.3} m from the bases, the device reaches {:.3}-{longest:.3} m",
                s.lower[1]
            ),
        ));
    }
    let r = ((hand[0] - fixed[2]).powi(2) + (hand[1] - fixed[3]).powi(2)).sqrt();
    if r > fixed[0] + fixed[1] || r < fixed[1] {
        return Err(cx.err(
            "device",
            "l_i",
            format!(
                "the fixed design cannot close the loop at the {pose} pose: the hand is {r:.3} m from the base, the device reaches {:.3}-{:.3} m",
                fixed[1],
                fixed[0] + fixed[1]
            ),
        ));
    }
    Ok(())
}

/// The hand (the last link's end) of the five-link chain at absolute angles
/// θ₁…θ₄ and the forearm horizontal (θ₅ = π), as seed 000's device problem
/// places it.
fn end_hand(human: &Human, th: &[f64]) -> [f64; 2] {
    let model = &human.model;
    let mut abs = [0.0; 5];
    abs[..4].copy_from_slice(&th[..4]);
    abs[4] = std::f64::consts::PI;
    let q: Vec<f64> = (0..5)
        .map(|j| abs[j] - if j > 0 { abs[j - 1] } else { 0.0 })
        .collect();
    let mut data = crate::dynamics::Data::new(model);
    crate::dynamics::forward_kinematics(model, &mut data, &q);
    let last = model.bodies.len() - 1;
    crate::dynamics::point_position(&data, last, [model.bodies[last].length, 0.0])
}
