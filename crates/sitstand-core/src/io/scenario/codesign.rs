//! `[codesign]`: device parameters as decision variables beside the motion of a
//! `ddp` scenario (docs/codesign.md). The part is a passive spring at the knee or
//! hip, or the handle robot of `[ddp.handles]`; its parameters are bounded; one
//! subject (the scenario's) or several (`[[codesign.subject]]` or a CSV).

use super::DdpSpec;
use super::{Ctx, check_n};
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
    pub id: String,
    pub mass: f64,
    pub height: f64,
    pub sex: String,
    /// Per-joint torque limits (N·m) replacing `ddp.torque_limits` for this subject.
    pub torque_limits: Option<Vec<f64>>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CodesignSpec {
    pub part: DesignPart,
    /// Bounds of the part's parameters, in its order (a parameter whose bounds
    /// are equal is held).
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// The fixed design it is compared with, and the search's start: a spring
    /// of zero stiffness at rest angle 0; the robot of `[ddp.handles]`.
    pub start: Option<Vec<f64>>,
    /// `one_problem` (default for one subject) or `bilevel` (needed for several).
    pub formulation: Option<Formulation>,
    #[serde(default = "default_objective")]
    pub objective: CohortObjective,
    /// The robot's joint ranges are imposed this far inside (rad).
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Outer iterations of the bilevel search.
    #[serde(default = "default_outer")]
    pub max_iterations: usize,
    #[serde(default)]
    pub subject: Vec<CodesignSubject>,
    /// A CSV of subjects, `id,mass,height,sex` (path relative to the scenario).
    pub subjects_csv: Option<String>,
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

impl CodesignSpec {
    /// How many parameters the part has.
    pub fn dim(&self) -> usize {
        match self.part {
            DesignPart::KneeSpring | DesignPart::HipSpring => 2,
            DesignPart::HandleRobot => 4,
        }
    }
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
) -> Result<()> {
    let sec = "codesign";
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
        DesignPart::KneeSpring | DesignPart::HipSpring => {
            let joint = if s.part == DesignPart::KneeSpring {
                "knee"
            } else {
                "hip"
            };
            if !human.model.joint_names().contains(&joint) {
                return Err(cx.err(sec, "part", format!("the model has no `{joint}` joint")));
            }
            if s.lower[0] < 0.0 {
                return Err(cx.err_at(sec, "lower", "lower[0]", "a stiffness is not negative"));
            }
        }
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
