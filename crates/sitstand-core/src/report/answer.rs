//! The answer a run gives, in words and units, for the top of a report and the
//! console: can the person rise (and if not, why), how long it takes, when the
//! seat lets go, each joint's peak torque against its limit, the device's peak
//! force and the balance margin. Read from `summary.json` alone, so that a
//! report of any earlier run says the same; the raw metrics follow, collapsed.

use crate::outcome::balance::EDGE;
use serde_json::Value;

/// The answer's lines, most important first, from a run's `summary.json`.
pub fn answer(summary: &Value) -> Vec<String> {
    let m = &summary["metrics"];
    let num = |v: &Value| v.as_f64().filter(|x| x.is_finite());
    let mut lines = vec![verdict(summary)];
    let answered = matches!(
        summary["status"].as_str(),
        Some("converged" | "completed" | "converged_with_warnings" | "completed_with_warnings")
    );
    if !answered {
        // a failed solve's numbers are not an answer: the verdict alone
        return lines;
    }
    if let Some(t) = num(&m["duration_s"]) {
        let seat = num(&m["seat_off_s"])
            .map(|s| format!(", leaving the seat at {s:.2} s"))
            .unwrap_or_default();
        lines.push(format!("Rise time {t:.2} s{seat}."));
    } else if let Some(s) = num(&m["seat_off_s"]) {
        lines.push(format!("Leaves the seat at {s:.2} s."));
    }
    if let Some(Value::Object(tau)) = m.get("human_torques") {
        let parts: Vec<String> = tau
            .iter()
            .filter_map(|(j, v)| {
                let peak = num(&v["peak_abs_Nm"])?;
                Some(match (&v["limit_Nm"], num(&v["limit_use"])) {
                    (Value::Null, _) => format!("{j} {peak:.0} N·m (no limit stated)"),
                    (lim, Some(u)) => format!(
                        "{j} {peak:.0} N·m, {:.0} % of its limit {} N·m",
                        100.0 * u,
                        limit_text(lim)
                    ),
                    (lim, None) => format!("{j} {peak:.0} N·m (limit {} N·m)", limit_text(lim)),
                })
            })
            .collect();
        if !parts.is_empty() {
            lines.push(format!("Peak joint torques: {}.", parts.join("; ")));
        }
    }
    if let Some(Value::Object(tau)) = m.get("peak_abs_tau_Nm")
        && m.get("human_torques").is_none()
    {
        let parts: Vec<String> = tau
            .iter()
            .filter_map(|(j, v)| Some(format!("{j} {:.0} N·m", num(v)?)))
            .collect();
        lines.push(format!("Peak joint torques: {}.", parts.join("; ")));
    }
    if let Some(f) = num(&m["peak_assist_force_N"]) {
        lines.push(format!("The device's peak force on the person: {f:.0} N."));
    }
    if let Some(f) = num(&m["peak_device_force_N"]) {
        lines.push(format!("The device's actuator peak force: {f:.0} N."));
    }
    if let Some(b) = num(&m["balance_margin_m"]) {
        let edge = num(&m["balance_at_edge_s"]).unwrap_or(0.0);
        lines.push(if b < -EDGE {
            format!(
                "Balance: the ZMP leaves the foot by {:.0} mm; it is within 1 cm of the edge or past it for {edge:.2} s.",
                -b * 1e3
            )
        } else if b < EDGE {
            format!(
                "Balance: at the foot's edge (margin {:.1} mm, within the model's 1 cm) for {edge:.2} s, balanced with no margin to spare; state task.balance_margin to keep one.",
                b * 1e3
            )
        } else {
            format!(
                "Balance margin {:.0} mm inside the foot throughout.",
                b * 1e3
            )
        });
    }
    lines
}

/// Whether the run is an answer, and if not, why, in one sentence.
fn verdict(summary: &Value) -> String {
    let status = summary["status"].as_str().unwrap_or("");
    let failed: Vec<&str> = summary["checks"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter(|c| c["passed"] != true)
                .filter_map(|c| c["name"].as_str())
                .collect()
        })
        .unwrap_or_default();
    let why = summary["message"].as_str().unwrap_or("no reason given");
    match status {
        "converged" | "completed" => "Rises: an answer, every physics check passes.".into(),
        "converged_with_warnings" | "completed_with_warnings" => format!(
            "Rises, with warnings: the checks {} fail (below); read the motion with them.",
            failed.join(", ")
        ),
        "infeasible" => format!("Cannot rise as posed: {why}."),
        "iteration_limit" => {
            format!("No answer: the solver stopped at its iteration limit ({why}).")
        }
        _ => format!("No answer ({status}): {why}."),
    }
}

/// A torque limit as written: `250` or `[-210, 250]`.
fn limit_text(v: &Value) -> String {
    match v {
        Value::Array(a) => {
            let n: Vec<String> = a
                .iter()
                .filter_map(Value::as_f64)
                .map(|x| format!("{x:.0}"))
                .collect();
            format!("[{}]", n.join(", "))
        }
        v => v.as_f64().map_or("?".into(), |x| format!("{x:.0}")),
    }
}
