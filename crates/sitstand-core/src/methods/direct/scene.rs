//! What the direct method reads of the scene beyond its own `[direct]` table:
//! the device the person holds, the subject's stated limits, and the chair
//! (the sitting pose, its seat, and the balance a seated start needs).

use crate::devices::{self, AnyDevice, Device};
use crate::dynamics::SeatContact;
use crate::error::Result;
use crate::io::scenario::Scenario;
use crate::model::Model;
use crate::model::limits::Side;
use crate::problems::device_sts::Support;

/// The scene's device, held at `grip` (the hand in the sitting pose) where its
/// table does not place it: built from `[device]` by the device's own keys
/// (`devices::from_table`), its errors on the table's line. The direct method
/// needs a device: without one the person has nothing to hold.
pub(crate) fn scene_device(scenario: &Scenario, grip: [f64; 2]) -> Result<AnyDevice> {
    let entry = scenario.device.as_ref().ok_or_else(|| {
        scenario.method_error("the direct method holds a device: give a [device] table (kind = \"d\", \"vertical_lift\", …)")
    })?;
    let place = devices::Placement {
        human: &scenario.human.model,
        grip,
        seat: None,
    };
    let device = devices::from_entry(entry, &place, &scenario.path)?;
    // the transcription's wrench is free: a device whose wrench is bounded (the
    // orthosis's crutch carries no moment and only pushes) would be given help
    // it cannot give, so it is refused rather than solved wrongly
    let (lo, hi) = device.wrench_bounds();
    if lo.iter().chain(&hi).any(|b| b.is_finite()) {
        return Err(scenario.method_error(format!(
            "the {} device bounds its wrench on the person (lower {lo:?}, upper {hi:?}), which the direct method does not impose yet: hold it under method = \"ddp\"",
            entry.kind
        )));
    }
    Ok(device)
}

/// The joint ranges and torque bounds of the transcription: `defaults` (the
/// ranges, rad) and `torque_limits` (the `[direct]` key, N·m) under the
/// subject's stated limits (`[subject.limits]`, both legs lumped as the planar
/// chain is). A torque stated in both places is an error; a bound of each sign
/// is refused, the problem bounding |τ|.
pub(super) fn limits(
    scenario: &Scenario,
    model: &Model,
    (mut q_min, mut q_max): ([f64; 5], [f64; 5]),
    torque_limits: Option<&[f64]>,
) -> Result<([f64; 5], [f64; 5], [f64; 5])> {
    let bounds = scenario
        .limits
        .bounds(model, Side::Both)
        .map_err(|e| scenario.method_error(format!("subject.limits: {e}")))?;
    let mut tau_max = match torque_limits {
        Some(t) => [t[0], t[1], t[2], t[3], t[4]],
        None => [f64::INFINITY; 5],
    };
    for j in 0..5 {
        if let Some((lo, hi)) = bounds.stated_range(j) {
            (q_min[j], q_max[j]) = (lo, hi);
        }
        let stated = bounds
            .symmetric_torque(j, "direct")
            .map_err(|e| scenario.method_error(e))?;
        if let Some(t) = stated {
            if tau_max[j].is_finite() {
                return Err(scenario.method_error(format!(
                    "the torque limit of `{}` is stated twice, in [subject.limits] and in direct.torque_limits: keep the [subject.limits] one",
                    bounds.coordinates[j]
                )));
            }
            tau_max[j] = t;
        }
    }
    Ok((q_min, q_max, tau_max))
}

/// The balance the problem imposes: with a `[chair]` or a stated
/// `task.balance_margin`, the ZMP inside the foot less the margin at every grid
/// point (a seated start lets the feet carry little, and seed 000's problem,
/// which has neither, lets its optimum lean on the device behind the heel);
/// none otherwise, as the seed solves it.
pub(super) fn support(scenario: &Scenario) -> Option<Support> {
    let margin = scenario.task.balance_margin;
    if scenario.chair.is_none() && margin.is_none() {
        return None;
    }
    let m = margin.unwrap_or(0.0);
    let (front, back) = scenario.human.foot.support();
    Some(Support {
        window: [front + m, back - m],
        ground_y: -scenario.human.foot.ankle_height,
    })
}

/// How deep (m) the hip may press into a chair's compliant seat: 3 cm carry
/// 2,600 N at the default stiffness, about three times a heavy person's weight.
pub(super) const MAX_SEAT_PRESS: f64 = 0.03;

/// The upper arm's absolute angle (rad) when seated on a chair: seed 000's,
/// 34° below the horizontal, forward (the person faces −x).
const SEATED_UPPER_ARM: f64 = 3.7350045992678623;

/// The sitting pose on the scene's `[chair]` (absolute angles of shank, thigh,
/// trunk, upper arm) and its seat: the chair's seated pose, the seat pressed in
/// by the weight above the knees (the shanks stand on the feet).
pub(super) fn chair_sit(
    scenario: &Scenario,
    model: &Model,
) -> Result<([f64; 4], Option<SeatContact>)> {
    let c = scenario
        .chair
        .as_ref()
        .ok_or_else(|| scenario.error_at("direct", "sit", "no `sit` and no [chair]"))?;
    let human = &scenario.human;
    let chair = c.chair(human)?;
    let law = [c.stiffness, c.damping, c.friction, c.slip_speed];
    let seat = SeatContact::of_chair(model, &chair, human.foot.ankle_height, law)
        .ok_or_else(|| scenario.error_at("chair", "height", "a chair needs a `thigh` body"))?;
    let shank = model.body("shank").map_or(0.0, |b| model.bodies[b].mass);
    let load = (model.total_mass() - shank) * model.gravity;
    let pose = chair
        .seated_pose(model, human.foot.ankle_height, seat.penetration_for(load))
        .map_err(|(key, msg)| scenario.error_at("chair", key, msg))?;
    let q = &pose.q;
    let sit = [q[0], q[0] + q[1], q[0] + q[1] + q[2], SEATED_UPPER_ARM];
    Ok((sit, Some(seat)))
}
