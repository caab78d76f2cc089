//! What a DDP run's trajectory says beyond the solver's status: the seat phase
//! (seat-off, re-contact), the movement time, and the physics checks a
//! clinician would ask for (balance, the floor only pushing, torques and joint
//! ranges, the robot's reach).

use super::balance::balance_check;
use super::checks::Check;
use crate::io::csv::Table;
use serde_json::{Map, Value, json};

/// The seat phase read off the trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SeatPhase {
    /// The first time after which the seat carries nothing to the end (s);
    /// `None` when the seat still carries the person at the end.
    pub seat_off: Option<f64>,
    /// The seat touched again after it had let go.
    pub recontact: bool,
    /// Largest vertical seat force (N).
    pub peak: f64,
    /// Vertical seat force at the end (N).
    pub last: f64,
}

/// Seat phase of a trajectory with `time` and `seat_fy` columns.
pub(crate) fn seat_phase(table: &Table) -> Option<SeatPhase> {
    let t = table.column("time")?;
    let f = table.column("seat_fy")?;
    let carried = |v: f64| v > 0.0;
    let last_carried = f.iter().rposition(|v| carried(*v));
    let first_free = f.iter().position(|v| !carried(*v));
    let seat_off = match last_carried {
        None => Some(t[0]),
        Some(i) if i + 1 < t.len() => Some(t[i + 1]),
        Some(_) => None,
    };
    let recontact = matches!((first_free, last_carried), (Some(a), Some(b)) if a < b);
    Some(SeatPhase {
        seat_off,
        recontact,
        peak: f.iter().cloned().fold(0.0, f64::max),
        last: *f.last().unwrap_or(&0.0),
    })
}

/// The zero-moment point's worst excursion (m) beyond the window over the
/// knots where the floor carries at least `min_load` (N): elsewhere the feet
/// are (nearly) unloaded, on the seat, and their ZMP is not defined.
pub(crate) fn zmp_excursion(table: &Table, window: [f64; 2], min_load: f64) -> Option<f64> {
    let z = table.column("zmp_x")?;
    let fy = table.column("grf_y")?;
    Some(
        z.iter()
            .zip(&fy)
            .filter(|(z, f)| z.is_finite() && **f >= min_load)
            .map(|(z, _)| (window[0] - z).max(z - window[1]).max(0.0))
            .fold(0.0, f64::max),
    )
}

/// What the physics checks of a DDP run read.
pub(crate) struct DdpCheckInputs<'a> {
    /// The trajectory (`zmp_x`, `grf_y`, `seat_fy`, … columns).
    pub table: &'a Table,
    /// The run's metrics (`final_com_error_m`, torque peaks, …).
    pub metrics: &'a Map<String, Value>,
    /// The ZMP window `[p_min, p_max]` (m, world x): the base of support.
    pub zmp_window: [f64; 2],
    /// The subject's weight m g (N): the ZMP is checked where the floor
    /// carries at least 5 % of it.
    pub body_weight: f64,
    /// The seat phase, with a chair.
    pub seat: Option<SeatPhase>,
    /// Whether the feet are welded to the floor: without a foot the root
    /// reaction is an ankle pin's, and balance is not checked.
    pub welded_foot: bool,
    /// The stated least balance margin (m, `task.balance_margin`), checked
    /// against `metrics.balance_margin_m` when given.
    pub balance_margin: Option<f64>,
}

/// ZMP tolerance beyond the foot (m): the window is a penalty (a hinge), which
/// an optimum overshoots by millimetres; a centimetre is what a clinician would
/// read as "at the edge of the foot", not beyond it.
pub(crate) const ZMP_TOLERANCE: f64 = 0.01;

/// The seat's checks, with a chair (every method that seats a person): the
/// person leaves it by the end, and it does not carry them again once it has
/// let go.
pub(crate) fn seat_checks(s: SeatPhase) -> Vec<Check> {
    vec![
        Check::at_least(
            "seat_off",
            "the person leaves the seat (seat force at the end)",
            -s.last,
            0.0,
            "N",
        ),
        Check::at_most(
            "no_recontact",
            "the seat does not carry the person again after seat-off",
            f64::from(u8::from(s.recontact)),
            0.0,
            "",
        ),
    ]
}

/// The physics checks of a DDP trajectory (docs/checks.md): the final CoM at
/// its target; with a welded foot the ZMP over the feet and the floor pushing;
/// the joint ranges and torque limits; with a chair seat-off and no
/// re-contact; with robot handles their reach.
pub(crate) fn ddp_checks(c: &DdpCheckInputs) -> Vec<Check> {
    let m = c.metrics;
    let num = |k: &str| m.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let mut checks = vec![Check::at_most(
        "final_com_error",
        "the centre of mass ends at the standing target",
        num("final_com_error_m"),
        0.01,
        "m",
    )];
    if !c.welded_foot {
        // no foot, no balance to check: the ankle is pinned to the world
    } else if let Some(e) = zmp_excursion(c.table, c.zmp_window, 0.05 * c.body_weight) {
        checks.push(Check::at_most(
            "zmp_inside_support",
            "the ZMP stays over the feet wherever they carry ≥ 5 % of the weight",
            e,
            ZMP_TOLERANCE,
            "m",
        ));
    }
    if let Some(least) = c.balance_margin.filter(|_| c.welded_foot) {
        checks.push(balance_check(num("balance_margin_m"), least));
    }
    if let Some(fy) = c.table.column("grf_y").filter(|_| c.welded_foot) {
        let least = fy.iter().cloned().fold(f64::INFINITY, f64::min);
        checks.push(Check::at_least(
            "floor_pushes",
            "the floor pushes on the feet, never pulls (within 1 % of the weight)",
            least,
            -0.01 * c.body_weight,
            "N",
        ));
    }
    checks.push(Check::at_most(
        "joint_ranges",
        &joint_ranges_what(m.get("joint_limit_worst")),
        num("joint_limit_excess_deg"),
        1.0,
        "deg",
    ));
    if let Some(Value::Object(tau)) = m.get("human_torques") {
        let worst = tau
            .values()
            .filter_map(|j| {
                // the share of its limit on the side it pushes; else |τ| / limit
                if let Some(u) = j.get("limit_use").and_then(Value::as_f64) {
                    return Some(u);
                }
                let peak = j.get("peak_abs_Nm")?.as_f64()?;
                let lim = j.get("limit_Nm")?.as_f64()?;
                Some(peak / lim)
            })
            .fold(None, |a: Option<f64>, r| Some(a.map_or(r, |a| a.max(r))));
        if let Some(r) = worst {
            checks.push(Check::at_most(
                "torques_within_limits",
                "every joint torque within the subject's limit (peak / limit)",
                r,
                1.0 + 1e-9,
                "",
            ));
        }
    }
    if let Some(s) = c.seat {
        checks.extend(seat_checks(s));
    }
    if let Some(Value::Object(h)) = m.get("handle_violations") {
        let n = |k: &str| h.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        checks.push(Check::at_most(
            "handle_reachable",
            "the robot's handle stays within its reach and joint ranges at every knot (knots outside)",
            n("unreachable_knots").max(n("robot_joint_limit_knots")),
            0.0,
            "knots",
        ));
    }
    checks
}

/// What the joint-range check says, with where a joint went furthest past its
/// range when one did: `hip flexion reached 121.5° against its 120° at
/// t = 0.00 s` (a verdict names the limit, where and by how much), and whether
/// the range was a hard limit or the cost's soft one.
fn joint_ranges_what(worst: Option<&Value>) -> String {
    let what = "no joint beyond its range (by more than 1°)";
    let Some(w) = worst else {
        return what.to_string();
    };
    let f = |k: &str| w.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let kind = if w.get("hard").and_then(Value::as_bool) == Some(true) {
        "a hard limit"
    } else {
        "a soft range of the cost, which the optimum may overshoot: a warning, not a verdict on the rise"
    };
    format!(
        "{what}; furthest: {} reached {:.1}° against {:.1}° at t = {:.2} s ({kind})",
        w.get("angle").and_then(Value::as_str).unwrap_or("a joint"),
        f("value_deg"),
        f("limit_deg"),
        f("time_s"),
    )
}

/// The seat and time metrics of a run: `duration_s`, `seat_off_s`, `seat`
/// (peak and final force, re-contact) and `free_time` when T was free.
pub(crate) fn seat_and_time_metrics(
    m: &mut Map<String, Value>,
    seat: Option<SeatPhase>,
    duration: f64,
    free_time: Option<Value>,
) {
    m.insert("duration_s".into(), json!(duration));
    m.insert("seat_off_s".into(), json!(seat.and_then(|s| s.seat_off)));
    if let Some(s) = seat {
        m.insert(
            "seat".into(),
            json!({"peak_force_N": s.peak, "final_force_N": s.last, "recontact": s.recontact}),
        );
    }
    if let Some(f) = free_time {
        m.insert("free_time".into(), f);
    }
}
