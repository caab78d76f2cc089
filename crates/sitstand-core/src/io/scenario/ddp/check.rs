//! The checks of a `[ddp]` table against the subject's model: one helper per
//! group of keys, in the order the errors are reported.

use super::super::task::{Horizon, TaskSpec};
use super::super::{Ctx, MAX_DISTANCE, MAX_WEIGHT, check_n};
use super::{AssistPoint, AssistSpec, DdpSpec, HandleSpec, LegsSpec};
use crate::error::Result;
use crate::model::human::Human;

/// Checks a `[ddp]` table: the welded foot its cost or chair needs, the
/// horizon, the start and target, the limits, the weights, the assistance.
pub(in crate::io::scenario) fn check(
    cx: &Ctx,
    s: &DdpSpec,
    task: &TaskSpec,
    human: &Human,
    chair: bool,
) -> Result<()> {
    let sec = "ddp";
    let n = human.model.nq;
    check_foot(cx, task, human, chair)?;
    check_horizon(cx, s, task)?;
    check_start(cx, s, n, chair)?;
    if let Some(v) = s.kkt_tolerance {
        // a relative model decrease: beyond 1e-2 it would stop far from an optimum
        cx.range(sec, "kkt_tolerance", v, 0.0, 1e-2, "")?;
    }
    check_target(cx, task, n)?;
    check_limits(cx, s, n)?;
    if let Some(legs) = &s.legs {
        check_legs(cx, s, task, legs, n)?;
    }
    check_torque_limits(cx, s, n)?;
    check_regularisation(cx, s)?;
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "must be between 1 and 100000"));
    }
    if let Some(a) = &s.assist {
        check_assist(cx, a, human)?;
    }
    if let Some(h) = &s.handles {
        check_handles(cx, h, s.assist.as_ref())?;
    }
    Ok(())
}

/// The welded foot that seed 003's default cost (its ZMP window) and a
/// `[chair]` (its seated balance limits) need.
fn check_foot(cx: &Ctx, task: &TaskSpec, human: &Human, chair: bool) -> Result<()> {
    let welded = human.model.welded_root();
    // seed 003's cost needs the welded foot for its ZMP; a cost of the user's own
    // (`replace_default_cost`) may do without one
    if !welded && !task.replace_default_cost {
        return Err(cx.err(
            "subject",
            "preset",
            "the ddp method's default cost (its ZMP window) needs a foot welded to the floor: \
             `geravand2016_s1`, or segments `three_link_foot` or `six_body`; a model without a \
             foot needs `replace_default_cost = true` and [[cost]] terms",
        ));
    }
    if !welded && chair {
        return Err(cx.err(
            "subject",
            "preset",
            "a [chair] needs a foot welded to the floor (the seated balance limits use its ZMP)",
        ));
    }
    Ok(())
}

/// `dt` divides a fixed horizon; a free one is checked with the task.
fn check_horizon(cx: &Ctx, s: &DdpSpec, task: &TaskSpec) -> Result<()> {
    match task.horizon {
        Horizon::Fixed(t) => check_fixed_horizon(cx, t, s.dt),
        Horizon::Free => Ok(()),
    }
}

/// The start state: `q0` (or a `[chair]` to start seated on) and `v0`.
fn check_start(cx: &Ctx, s: &DdpSpec, n: usize, chair: bool) -> Result<()> {
    let sec = "ddp";
    match &s.q0 {
        Some(q0) => check_n(cx, sec, "q0", q0, n, "one angle per joint")?,
        None if !chair => {
            return Err(cx.err(
                sec,
                "q0",
                "a start pose is needed: give `q0`, or a [chair] to start seated on",
            ));
        }
        None => {}
    }
    if let Some(v0) = &s.v0 {
        check_n(cx, sec, "v0", v0, n, "one rate per joint (rad/s)")?;
        if v0.iter().any(|v| v.abs() > s.speed_limit) {
            return Err(cx.err(sec, "v0", "a start rate is beyond ddp.speed_limit"));
        }
    }
    if let Some(q0) = &s.q0 {
        cx.angles(sec, "q0", q0)?;
    }
    Ok(())
}

/// The standing pose has one angle per joint (the rest of the target is the
/// task's own check).
fn check_target(cx: &Ctx, task: &TaskSpec, n: usize) -> Result<()> {
    if let Some(v) = &task.stand {
        check_n(cx, "task", "stand", v, n, "one angle per joint")?;
    }
    Ok(())
}

/// The bounds on the state: `q_min`/`q_max`, the ZMP window and the speed limit.
fn check_limits(cx: &Ctx, s: &DdpSpec, n: usize) -> Result<()> {
    let sec = "ddp";
    for (key, v) in [("q_min", &s.q_min), ("q_max", &s.q_max)] {
        if let Some(v) = v {
            check_n(cx, sec, key, v, n, "one angle per joint")?;
            cx.angles(sec, key, v)?;
        }
    }
    if let (Some(lo), Some(hi)) = (&s.q_min, &s.q_max)
        && let Some(j) = (0..n).find(|&j| !(lo[j] < hi[j]))
    {
        return Err(cx.err(
            sec,
            "q_min",
            format!("joint {j}: q_min {} is not below q_max {}", lo[j], hi[j]),
        ));
    }
    if let Some(v) = &s.zmp_window {
        check_n(cx, sec, "zmp_window", v, 2, "[p_min, p_max] in m")?;
        cx.range_all(sec, "zmp_window", v, -MAX_DISTANCE, MAX_DISTANCE, " m")?;
        if !(v[0] < v[1]) {
            return Err(cx.err(sec, "zmp_window", "p_min must be below p_max"));
        }
    }
    if !(s.speed_limit.is_finite() && s.speed_limit > 0.0) {
        return Err(cx.err(sec, "speed_limit", "must be a positive speed (rad/s)"));
    }
    cx.range(sec, "speed_limit", s.speed_limit, 0.0, 100.0, " rad/s")
}

/// The lumped `torque_limits`, one per joint.
fn check_torque_limits(cx: &Ctx, s: &DdpSpec, n: usize) -> Result<()> {
    let sec = "ddp";
    if let Some(t) = &s.torque_limits {
        check_n(cx, sec, "torque_limits", t, n, "one limit per joint (N m)")?;
        if t.iter().any(|v| !(*v >= 0.0)) {
            return Err(cx.err(sec, "torque_limits", "limits must be >= 0 N m"));
        }
        // 1e9 is the shipped examples' "no limit" for the arm joints
        cx.range_all(sec, "torque_limits", t, 0.0, 1e10, " N m")?;
    }
    Ok(())
}

/// The weights of the quadratic regularisation toward `stand`.
fn check_regularisation(cx: &Ctx, s: &DdpSpec) -> Result<()> {
    for (key, v) in [
        ("regularise_q", s.regularise_q),
        ("regularise_q_final", s.regularise_q_final),
        ("regularise_tau", s.regularise_tau),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.err("ddp", key, "must be >= 0"));
        }
        cx.range("ddp", key, v, 0.0, MAX_WEIGHT, "")?;
    }
    Ok(())
}

fn check_fixed_horizon(cx: &Ctx, horizon: f64, dt: f64) -> Result<()> {
    let sec = "ddp";
    if !(horizon.is_finite() && horizon > 0.0 && horizon <= 60.0) {
        return Err(cx.err("task", "horizon", "must be between 0 and 60 s"));
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= horizon) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the horizon",
        ));
    }
    let knots = horizon / dt;
    if (knots - knots.round()).abs() > 1e-6 * knots || knots.round() > 20000.0 {
        return Err(cx.err(
            sec,
            "dt",
            format!("must divide the horizon {horizon} s into at most 20000 whole knots"),
        ));
    }
    Ok(())
}

fn check_assist(cx: &Ctx, a: &AssistSpec, human: &Human) -> Result<()> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let asec = "ddp.assist";
    if a.at == AssistPoint::Hands && human.model.body("forearm").is_none() {
        return Err(cx.err(
            asec,
            "at",
            "`hands` needs a model with arms (segments `six_body`)",
        ));
    }
    if let Some(d) = a.trunk_distance
        && !pos(d)
    {
        return Err(cx.err(asec, "trunk_distance", "must be a positive distance (m)"));
    }
    if let Some(d) = a.trunk_distance {
        cx.range(asec, "trunk_distance", d, 0.0, 2.0, " m")?;
    }
    check_n(cx, asec, "weights", &a.weights, 3, "W6 for Fx, Fy, Mz")?;
    if a.weights.iter().any(|v| *v < 0.0) {
        return Err(cx.err(asec, "weights", "must be >= 0"));
    }
    cx.range_all(asec, "weights", &a.weights, 0.0, MAX_WEIGHT, "")?;
    for (key, v) in [("lower", &a.lower), ("upper", &a.upper)] {
        if let Some(v) = v
            && (v.len() != 3 || v.iter().any(|x| x.is_nan()))
        {
            return Err(cx.err(
                asec,
                key,
                "needs three numbers (inf allowed) for Fx, Fy, Mz",
            ));
        }
    }
    // the bounds meet in a clamp, which needs lower <= upper
    let inf = [f64::INFINITY; 3];
    let lo = a.lower.as_deref().unwrap_or(&[f64::NEG_INFINITY; 3]);
    let hi = a.upper.as_deref().unwrap_or(&inf);
    if let Some(i) = (0..3).find(|&i| !(lo[i] <= hi[i])) {
        return Err(cx.err_at(
            asec,
            "lower",
            &format!("lower[{i}]"),
            format!("{} is above {asec}.upper[{i}] = {}", lo[i], hi[i]),
        ));
    }
    Ok(())
}

fn check_handles(cx: &Ctx, h: &HandleSpec, assist: Option<&AssistSpec>) -> Result<()> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if assist.map(|a| a.at) != Some(AssistPoint::Hands) {
        return Err(cx.err(
            "ddp.handles",
            "origin",
            "robot handles need `[ddp.assist] at = \"hands\"`",
        ));
    }
    check_n(cx, "ddp.handles", "origin", &h.origin, 2, "[x, y] in m")?;
    cx.range_all(
        "ddp.handles",
        "origin",
        &h.origin,
        -MAX_DISTANCE,
        MAX_DISTANCE,
        " m",
    )?;
    if let Some(l) = &h.link_lengths {
        check_n(cx, "ddp.handles", "link_lengths", l, 2, "two lengths (m)")?;
        if l.iter().any(|v| !pos(*v)) {
            return Err(cx.err("ddp.handles", "link_lengths", "must be positive"));
        }
        cx.range_all("ddp.handles", "link_lengths", l, 0.0, 5.0, " m")?;
    }
    Ok(())
}

fn check_legs(cx: &Ctx, s: &DdpSpec, task: &TaskSpec, legs: &LegsSpec, n: usize) -> Result<()> {
    let sec = "ddp.legs";
    let l = legs.left_torque_limits.len();
    if l == 0 || l > n.min(3) {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            format!(
                "one limit per leg joint (ankle, knee, hip): 1 to {}, got {l}",
                n.min(3)
            ),
        ));
    }
    if legs.right_torque_limits.len() != l {
        return Err(cx.err(
            sec,
            "right_torque_limits",
            format!(
                "as many limits as left_torque_limits ({l}), got {}",
                legs.right_torque_limits.len()
            ),
        ));
    }
    for key in ["left_torque_limits", "right_torque_limits"] {
        let v = if key == "left_torque_limits" {
            &legs.left_torque_limits
        } else {
            &legs.right_torque_limits
        };
        cx.range_all(sec, key, v, 0.0, 1e10, " N m")?;
    }
    if s.torque_limits.is_some() {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            "give the leg joints' limits per leg here, or the lumped `ddp.torque_limits`, not both",
        ));
    }
    if task.horizon == Horizon::Free {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            "two legs need a fixed horizon (not yet with `horizon = \"free\"`)",
        ));
    }
    Ok(())
}
