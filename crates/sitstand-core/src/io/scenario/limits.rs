//! `[subject.limits]`: joint limits in clinical words, per joint and side
//! (`model::limits` holds what they mean and maps them to each model).
//!
//! ```toml
//! [subject.limits]
//! hip = { flexion = [-20.0, 90.0], torque = 200.0 }  # each hip: degrees; |τ| ≤ 200 N·m
//! right_hip = { torque = 60.0 }                       # the right hip's torque instead
//! knee = { flexion = [0.0, 110.0], torque = [-150.0, 120.0] }  # [min, max] N·m
//! ankle = { dorsiflexion = [-20.0, 30.0] }
//! ```
//!
//! Each entry may also be its own table (`[subject.limits.right_hip]`). Errors
//! name the entry's field and line: `file:7: subject.limits.right_hip.flexion: …`.

use super::Ctx;
use crate::error::Result;
use crate::model::Model;
use crate::model::limits::{JOINTS, JointLimit, Limits, Side, range_key};

/// The section every entry lives in.
const SEC: &str = "subject.limits";

/// The limits of a `[subject.limits]` table (none if absent), each entry checked.
pub(super) fn read(cx: &Ctx, table: Option<&toml::Table>) -> Result<Limits> {
    let mut limits = Limits::new();
    let Some(table) = table else {
        return Ok(limits);
    };
    for (key, value) in table {
        let (side, joint) = Side::split_key(key);
        let entry = format!("{SEC}.{key}");
        // the entry as a whole: on its `[subject.limits.key]` header or its `key =` line
        let whole = |msg: String| cx.err_field(&entry, "", &entry, msg);
        if !JOINTS.contains(&joint) {
            return Err(whole(format!(
                "unknown joint `{joint}` (known: {}; each for both sides, or one side as `left_<joint>`, `right_<joint>`)",
                JOINTS.join(", ")
            )));
        }
        let range = range_key(joint).unwrap_or("flexion");
        let Some(t) = value.as_table() else {
            return Err(whole(format!(
                "must be a table of limits, e.g. `{key} = {{ {range} = [low, high], torque = 100.0 }}`"
            )));
        };
        let limit = entry_limit(cx, &entry, joint, t)?;
        limits.set(joint, side, limit).map_err(|(k, msg)| {
            if k.is_empty() {
                whole(msg)
            } else {
                cx.err(&entry, k, msg)
            }
        })?;
    }
    Ok(limits)
}

/// One entry's keys: the joint's range key and `torque`, read as numbers (the
/// values' soundness is `JointLimit::check`'s).
fn entry_limit(cx: &Ctx, entry: &str, joint: &str, t: &toml::Table) -> Result<JointLimit> {
    let range = range_key(joint).unwrap_or("flexion");
    let mut limit = JointLimit::default();
    for (k, v) in t {
        if k == range {
            let [lo, hi] = pair(v).ok_or_else(|| {
                cx.err(
                    entry,
                    k,
                    format!("must be `[low, high]` in degrees of {joint} {range}"),
                )
            })?;
            limit.range_deg = Some([lo, hi]);
        } else if k == "torque" {
            limit.torque = Some(torque(v).map_err(|msg| cx.err(entry, k, msg))?);
        } else {
            return Err(cx.err(entry, k, unknown_key(joint, range, k)));
        }
    }
    Ok(limit)
}

/// The message for key `k` that `joint` does not take, with a hint for the
/// usual slips (a flexion of the ankle, an extension range, plantarflexion).
fn unknown_key(joint: &str, range: &str, k: &str) -> String {
    let hint = match k {
        "flexion" | "dorsiflexion" | "plantarflexion" | "extension" => {
            format!("; a range is one angle, `{range}`, its low end negative for the other way")
        }
        _ => String::new(),
    };
    format!(
        "unknown key: `{joint}` takes `{range}` (degrees, [low, high]) and `torque` (N·m){hint}"
    )
}

/// A number, integer or not.
fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// `[a, b]`, two numbers.
fn pair(v: &toml::Value) -> Option<[f64; 2]> {
    match v.as_array()?.as_slice() {
        [a, b] => Some([number(a)?, number(b)?]),
        _ => None,
    }
}

/// A torque bound: `v` for `[−v, v]` (a positive number), or `[min, max]`
/// (whose soundness is the check's); the message says what is wrong.
fn torque(v: &toml::Value) -> std::result::Result<[f64; 2], String> {
    if let Some(x) = number(v) {
        if !(x > 0.0 && x.is_finite()) {
            return Err(format!(
                "must be a positive number of N·m (|τ| ≤ it), got {}; leave `torque` out for no limit",
                crate::io::show(x)
            ));
        }
        return Ok([-x, x]);
    }
    pair(v).ok_or_else(|| {
        "must be a number (N·m: |τ| ≤ it) or `[min, max]` (N·m, in the sign of the joint's torque)"
            .to_string()
    })
}

/// The stated limits against the planar `model` every method but `standing3d`
/// moves: both sides move together there, so each joint's left and right ranges
/// must overlap. The error is placed on the side's entry.
pub(super) fn check_planar(cx: &Ctx, limits: &Limits, model: &Model) -> Result<()> {
    for name in model.joint_names() {
        if !JOINTS.contains(&name) {
            continue;
        }
        let (l, r) = (
            limits.side(name, Side::Left).torque,
            limits.side(name, Side::Right).torque,
        );
        if l.is_some() != r.is_some()
            && let Err(msg) = limits.resolved(name, Side::Both)
        {
            // one side's torque bound alone: on that side's `torque`
            let side = if l.is_some() { Side::Left } else { Side::Right };
            return Err(cx.err(&format!("{SEC}.{}", side.key(name)), "torque", msg));
        }
        if let Err(msg) = limits.resolved(name, Side::Both) {
            // on the side that narrows the other's range (the right's if both do)
            let side = [Side::Right, Side::Left]
                .into_iter()
                .find(|&s| limits.entry(name, s).is_some())
                .unwrap_or(Side::Both);
            let key = side.key(name);
            let range = range_key(name).unwrap_or("flexion");
            return Err(cx.err(&format!("{SEC}.{key}"), range, msg));
        }
    }
    Ok(())
}
