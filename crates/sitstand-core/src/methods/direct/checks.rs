//! The direct method's physics checks: the path constraints verified on a
//! dense grid between the SQP's grid points, the closure, and the balance the
//! seed's problem does not impose.

use super::Solved;
use crate::devices::Device;
use crate::io::csv::Table;
use crate::io::scenario::Scenario;
use crate::outcome::balance::{balance, balance_check};
use crate::outcome::checks::{Check, SUPPORT_TOLERANCE};
use serde_json::{Map, Value};

/// Physics checks of a device run, on the dense grid: the knee reaction within its
/// bound and the torques within their limits (1 % tolerated between the grid
/// points where they are imposed), the joint ranges (0.01 rad), the seat and the
/// device's reach (1 cm), and the closure (the hand on the device, 1e-6 m).
pub(super) fn physics_checks(solved: &Solved, closure: f64) -> Vec<Check> {
    let p = &solved.problem;
    let d = &solved.dense;
    let names = p.model.joint_names();
    let mut c = vec![];
    if let Some(b) = p.knee_bound {
        c.push(Check::at_most(
            "knee_reaction_within_bound",
            "largest |F_x|, |F_y| of the knee reaction on a 1 ms grid, against its bound + 1 %",
            d.knee,
            1.01 * b,
            "N",
        ));
    }
    for j in 0..5 {
        if p.tau_max[j].is_finite() {
            c.push(Check::at_most(
                &format!("torque_within_limit_{}", names[j]),
                &format!(
                    "peak |τ| of the {} on a 1 ms grid, against the subject's limit + 1 %",
                    names[j]
                ),
                d.tau[j],
                1.01 * p.tau_max[j],
                "N·m",
            ));
        }
    }
    c.push(Check::at_most(
        "joint_ranges",
        "largest excess over the anatomical joint ranges on a 1 ms grid",
        d.range.max(0.0),
        0.01,
        "rad",
    ));
    c.push(Check::at_most(
        "hip_above_seat",
        "largest depth of the hip below the seat on a 1 ms grid",
        d.seat.max(0.0),
        0.01,
        "m",
    ));
    if p.device.n_path() > 0 {
        c.push(Check::at_most(
            "device_reach",
            "largest excess of the hand beyond the device's reach on a 1 ms grid",
            d.device.max(0.0),
            0.01,
            "m",
        ));
    }
    c.push(Check::at_most(
        "closure_residual",
        "largest distance of the hand from the device's end effector (or guide)",
        closure,
        1e-6,
        "m",
    ));
    c
}

/// The balance checks of a device run: the ZMP over the feet wherever they
/// carry ≥ 5 % of the weight (the device and the feet share the load; seed
/// 000's problem has no seat, so the seated start is carried by them too), and
/// a stated least margin (`task.balance_margin`).
pub(super) fn balance_checks(
    table: &Table,
    m: &Map<String, Value>,
    support: [f64; 2],
    w_body: f64,
    scenario: &Scenario,
) -> Vec<Check> {
    let mut c = vec![];
    if let Some((margin, _)) = balance(table, support, 0.05 * w_body) {
        c.push(Check::at_most(
            "zmp_inside_support",
            "the ZMP stays over the feet wherever they carry ≥ 5 % of the weight (distance outside)",
            (-margin).max(0.0),
            SUPPORT_TOLERANCE,
            "m",
        ));
    }
    if let Some(least) = scenario.task.balance_margin {
        let margin = m.get("balance_margin_m").and_then(Value::as_f64);
        c.push(balance_check(margin.unwrap_or(f64::NAN), least));
    }
    c
}
