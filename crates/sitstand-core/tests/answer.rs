//! The answer at the top of a report and on the console (issue 28): in words
//! and units, from summary.json alone.

use serde_json::json;
use sitstand_core::report::answer;

#[test]
fn a_rise_is_said_with_its_times_torques_limits_and_balance() {
    let s = json!({
        "status": "converged",
        "checks": [{"name": "seat_off", "passed": true}],
        "metrics": {
            "duration_s": 2.5, "seat_off_s": 0.84,
            "human_torques": {
                "hip": {"peak_abs_Nm": 62.1, "limit_Nm": [-210.0, 250.0], "limit_use": 0.2485},
                "knee": {"peak_abs_Nm": 330.2, "limit_Nm": null, "limit_use": null}
            },
            "peak_assist_force_N": 412.4,
            "balance_margin_m": -0.0005, "balance_at_edge_s": 0.98
        }
    });
    let a = answer(&s);
    assert_eq!(a[0], "Rises: an answer, every physics check passes.");
    assert_eq!(a[1], "Rise time 2.50 s, leaving the seat at 0.84 s.");
    assert_eq!(
        a[2],
        "Peak joint torques: hip 62 N·m, 25 % of its limit [-210, 250] N·m; knee 330 N·m (no limit stated)."
    );
    assert_eq!(a[3], "The device's peak force on the person: 412 N.");
    assert!(
        a[4].starts_with(
            "Balance: at the foot's edge (margin -0.5 mm, within the model's 1 cm) for 0.98 s"
        ),
        "{}",
        a[4]
    );
    assert!(a[4].contains("for 0.98 s") && a[4].contains("task.balance_margin"));
}

#[test]
fn no_rise_says_why_and_warnings_name_the_checks() {
    let s = json!({
        "status": "infeasible",
        "message": "the seated pose on this chair (0.40 m seat) already needs 96.5° of hip flexion",
        "metrics": {"seat_off_s": 2.5, "peak_device_force_N": 633.0}
    });
    assert_eq!(
        answer(&s),
        [
            "Cannot rise as posed: the seated pose on this chair (0.40 m seat) already needs 96.5° of hip flexion."
        ]
    );
    let w = json!({
        "status": "converged_with_warnings",
        "checks": [{"name": "zmp_inside_support", "passed": false}, {"name": "seat_off", "passed": true}],
        "metrics": {"balance_margin_m": -0.047, "balance_at_edge_s": 0.32}
    });
    let a = answer(&w);
    assert!(
        a[0].contains("the checks zmp_inside_support fail"),
        "{}",
        a[0]
    );
    assert_eq!(
        a[1],
        "Balance: the ZMP leaves the foot by 47 mm; it is within 1 cm of the edge or past it for 0.32 s."
    );
}
