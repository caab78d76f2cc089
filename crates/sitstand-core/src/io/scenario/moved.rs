//! The scenario form before the scene (issue 27), and what to write instead.
//!
//! Until 2026-12-22 each method had its own table for what is now the scene's:
//! the movement time and the cost lived in `[ddp]`, the device and the SQP's
//! settings shared `[device]`, and the methods were named after their seeds'
//! problems (`device`, `orthosis`, `standing3d`). A file in that form is refused
//! with the key to write instead, rather than read two ways.

use super::Ctx;
use crate::error::Result;

/// Old method names and the new.
const METHODS: [(&str, &str); 3] = [
    ("device", "direct"),
    ("orthosis", "controller"),
    ("standing3d", "3d"),
];

/// `[ddp]` keys that moved to `[task]` (same name there).
const DDP_TO_TASK: [&str; 8] = [
    "horizon",
    "free_time",
    "weights",
    "weight",
    "stand",
    "com_target",
    "stand_com_forward",
    "replace_default_cost",
];

/// `[device]` keys that are the direct method's settings, now in `[direct]`.
const DEVICE_TO_DIRECT: [&str; 14] = [
    "control_points",
    "grid_points",
    "sit",
    "stand",
    "seat_height",
    "wrench_regularisation",
    "knee_bound",
    "torque_limits",
    "starts",
    "global_starts",
    "seed",
    "search_margin",
    "max_iterations",
    "max_step",
];

/// The new method name for an old one.
pub(super) fn method(old: &str) -> Option<&'static str> {
    METHODS.iter().find(|(o, _)| *o == old).map(|(_, n)| *n)
}

/// Refuses the old form, naming what to write instead.
pub(super) fn check(cx: &Ctx, doc: &toml::Table) -> Result<()> {
    if let Some(m) = doc.get("method").and_then(|m| m.as_str())
        && let Some(new) = method(m)
    {
        return Err(cx.err(
            "",
            "method",
            format!("method `{m}` is now `{new}` (its settings table is [{new}]; the scene's device, task and limits have their own tables, docs/scenario.md)"),
        ));
    }
    for (old, new) in [("orthosis", "controller"), ("standing3d", "3d")] {
        if doc.contains_key(old) {
            return Err(cx.err(old, "", format!("[{old}] is now [{new}]")));
        }
    }
    let table = |name: &str| doc.get(name).and_then(|t| t.as_table());
    if let Some(ddp) = table("ddp") {
        for k in DDP_TO_TASK {
            if ddp.contains_key(k) {
                return Err(cx.err(
                    "ddp",
                    k,
                    format!(
                        "is now `{k}` in [task] (the task is the scene's, any method reads it)"
                    ),
                ));
            }
        }
    }
    if let Some(dev) = table("device") {
        for k in DEVICE_TO_DIRECT {
            if dev.contains_key(k) {
                return Err(cx.err(
                    "device",
                    k,
                    "is a setting of the direct method: write it in [direct] (the [device] table describes the device only)",
                ));
            }
        }
        if dev.contains_key("duration") {
            return Err(cx.err("device", "duration", "is now `horizon` in [task]"));
        }
        if dev.contains_key("lift_guide") {
            return Err(cx.err("device", "lift_guide", "is now `guide`"));
        }
    }
    for key in ["mass", "height", "sex"] {
        if table("3d").is_some_and(|t| t.contains_key(key)) {
            return Err(cx.err(
                "3d",
                key,
                format!("is read from [subject] now: write `{key}` there only (the scene describes the person once)"),
            ));
        }
    }
    for (sec, key) in [("3d", "duration"), ("controller", "tf")] {
        if table(sec).is_some_and(|t| t.contains_key(key)) {
            return Err(cx.err(sec, key, "is now `horizon` in [task]"));
        }
    }
    Ok(())
}
