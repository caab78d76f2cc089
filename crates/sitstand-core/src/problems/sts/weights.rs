//! Seed 003's weights by Table 2's names ([`crate::papers::geravand2016::WEIGHT_NAMES`]):
//! each name weighs one or more named terms (or elements of one) of the composed
//! cost, and is read and changed there, in place, without rebuilding the problem.
//!
//! | name | term(s) and element(s) | unit |
//! |---|---|---|
//! | `zmp` | running `zmp`, overall weight | W1 |
//! | `smoothness` | running `smoothness`, every element | W2 |
//! | `torque_change` | running `torque_change`, every element | W3 |
//! | `effort_ankle`, `effort_knee`, `effort_hip` | running `effort`, element 0, 1 and 2 (the arm joints take the hip's) | W4 |
//! | `limits` | running and terminal `joint_limits`, `speed_limits`; with a seat, running `support_zmp`, `support_push` at 100 × | W5 |
//! | `final_com`, `final_velocity` | terminal `final_com`, `final_velocity`, overall weight | per newton of body weight |

use super::*;

/// The weights the default cost (eq. 6) is composed with, in the units the terms
/// carry them (the terminal ones already times the body weight). Set once when
/// the problem is set up; [`StsProblem::set_weight`] keeps them in step with the
/// composed terms, so that a later [`StsProblem::build_cost`] composes the same
/// cost.
#[derive(Clone, Debug, Default)]
pub(crate) struct StsWeights {
    /// W1: the ZMP window's hinge.
    pub(crate) zmp: f64,
    /// W2, per joint: C2's weights.
    pub(crate) smoothness: Vec<f64>,
    /// W3, per joint: C3's torque-change weights.
    pub(crate) torque_change: Vec<f64>,
    /// W4, per joint: C4's effort weights.
    pub(crate) effort: Vec<f64>,
    /// W5: the joint-angle and joint-speed limit hinges (and, from a seat, 100 ×
    /// W5 on the support).
    pub(crate) limits: f64,
    /// W_f1 times the body weight: the final centre of mass at `com_target`.
    pub(crate) final_com: f64,
    /// W_f2 times the body weight: the final joint rates at zero.
    pub(crate) final_velocity: f64,
    /// Running weight of the posture term (`q − q_ref`).
    pub(crate) posture: f64,
    /// Terminal weight of the posture term.
    pub(crate) posture_final: f64,
    /// Weight of the torque regularisation `|τ|²`, on top of W4.
    pub(crate) torque_regularisation: f64,
    /// The body weight (N) the terminal weights are given per newton of.
    pub(crate) body_weight: f64,
}

/// Joint `j`'s effort weight is Table 2's `idx`-th (ankle, knee, hip): the arm
/// joints take the hip's.
fn effort_joint(j: usize, idx: usize) -> bool {
    j.min(2) == idx
}

/// Index (ankle 0, knee 1, hip 2) of an `effort_*` name.
fn effort_index(name: &str) -> Option<usize> {
    match name {
        "effort_ankle" => Some(0),
        "effort_knee" => Some(1),
        "effort_hip" => Some(2),
        _ => None,
    }
}

impl StsWeights {
    /// The named weight in Table 2's units; None for an unknown name.
    fn get(&self, name: &str) -> Option<f64> {
        if let Some(j) = effort_index(name) {
            return self.effort.get(j).copied();
        }
        Some(match name {
            "zmp" => self.zmp,
            "smoothness" => *self.smoothness.first()?,
            "torque_change" => *self.torque_change.first()?,
            "limits" => self.limits,
            "final_com" => self.final_com / self.body_weight,
            "final_velocity" => self.final_velocity / self.body_weight,
            _ => return None,
        })
    }

    /// Sets the named weight (Table 2's units); false for an unknown name.
    fn set(&mut self, name: &str, value: f64) -> bool {
        if let Some(idx) = effort_index(name) {
            for (j, w) in self.effort.iter_mut().enumerate() {
                if effort_joint(j, idx) {
                    *w = value;
                }
            }
            return true;
        }
        match name {
            "zmp" => self.zmp = value,
            "smoothness" => self.smoothness.iter_mut().for_each(|w| *w = value),
            "torque_change" => self.torque_change.iter_mut().for_each(|w| *w = value),
            "limits" => self.limits = value,
            "final_com" => self.final_com = value * self.body_weight,
            "final_velocity" => self.final_velocity = value * self.body_weight,
            _ => return false,
        }
        true
    }
}

impl StsProblem {
    /// Whether the cost holds seed 003's default terms (built, and not replaced
    /// by the user's).
    fn default_cost_composed(&self) -> bool {
        !self.replace_default_cost && self.cost.running.get("zmp").is_some()
    }

    /// The body weight (N) the terminal weights `final_com` and `final_velocity`
    /// are given per newton of.
    pub fn body_weight(&self) -> f64 {
        self.weights.body_weight
    }

    /// The weight named `name` (one of Table 2's,
    /// [`crate::papers::geravand2016::WEIGHT_NAMES`]) as the cost's terms carry
    /// it, in Table 2's units (the terminal ones per newton of body weight); None
    /// for an unknown name. Before the cost is composed, or when the user's terms
    /// replace it, the weight the default cost would be composed with.
    pub fn weight(&self, name: &str) -> Option<f64> {
        if !self.default_cost_composed() {
            return self.weights.get(name);
        }
        let (running, terminal) = (&self.cost.running, &self.cost.terminal);
        let element = |term: &str, i: usize| running.get(term)?.element_weights.get(i).copied();
        if let Some(j) = effort_index(name) {
            return element("effort", j);
        }
        let bw = self.weights.body_weight;
        match name {
            "zmp" => Some(running.get("zmp")?.weight),
            "smoothness" => element("smoothness", 0),
            "torque_change" => element("torque_change", 0),
            "limits" => Some(running.get("joint_limits")?.weight),
            "final_com" => Some(terminal.get("final_com")?.weight / bw),
            "final_velocity" => Some(terminal.get("final_velocity")?.weight / bw),
            _ => None,
        }
    }

    /// Sets the weight named `name` (Table 2's units, as [`StsProblem::weight`])
    /// on every term and element it weighs, in place: nothing is rebuilt, and the
    /// cost is the one [`StsProblem::build_cost`] would compose with that weight,
    /// to the bit. False for an unknown name.
    pub fn set_weight(&mut self, name: &str, value: f64) -> bool {
        if !self.weights.set(name, value) {
            return false;
        }
        if self.default_cost_composed() {
            self.set_term_weights(name, value);
        }
        true
    }

    /// [`StsProblem::set_weight`] on the composed terms, the products formed as
    /// [`StsProblem::build_cost`] forms them.
    fn set_term_weights(&mut self, name: &str, value: f64) {
        let (running, terminal) = (&mut self.cost.running, &mut self.cost.terminal);
        let n = self.model.nq;
        let mut elements = |term: &str, pick: &dyn Fn(usize) -> bool| {
            for j in (0..n).filter(|&j| pick(j)) {
                running.set_element_weight(term, j, value);
            }
        };
        if let Some(idx) = effort_index(name) {
            elements("effort", &|j| effort_joint(j, idx));
            return;
        }
        match name {
            "zmp" => _ = running.set_weight("zmp", value),
            "smoothness" => elements("smoothness", &|_| true),
            "torque_change" => elements("torque_change", &|_| true),
            "limits" => {
                for sum in [&mut *running, &mut *terminal] {
                    sum.set_weight("joint_limits", value);
                    sum.set_weight("speed_limits", value);
                }
                running.set_weight("support_zmp", value * 100.0);
                running.set_weight("support_push", value * 100.0);
            }
            "final_com" => _ = terminal.set_weight("final_com", self.weights.final_com),
            "final_velocity" => {
                _ = terminal.set_weight("final_velocity", self.weights.final_velocity)
            }
            _ => {}
        }
    }
}
