//! What the direct method reads of the scene beyond its own `[direct]` table:
//! the device the person holds and the subject's stated limits.

use crate::devices::{self, AnyDevice, Device};
use crate::error::Result;
use crate::io::scenario::Scenario;
use crate::model::Model;
use crate::model::limits::Side;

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
