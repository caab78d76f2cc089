//! What an orthosis run reports of its nominal run and ensemble: the metrics
//! as JSON and the physics checks.

use super::{Failures, LoopConfig, Outcome, RunMetrics, RunRecord};
use crate::io::scenario::Scenario;
use crate::outcome::checks::{self, Check};
use serde_json::{Map, Value, json};

/// A run's metrics and failure tests as `metrics.nominal`.
pub(super) fn metrics_json(m: &RunMetrics, f: &Failures) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("final_angle_error".into(), json!(m.final_angle_error));
    o.insert("final_rate_error".into(), json!(m.final_rate_error));
    o.insert("peak_tracking_error".into(), json!(m.peak_tracking_error));
    o.insert("max_theta2".into(), json!(m.max_theta2));
    o.insert("min_fy".into(), json!(m.min_fy));
    o.insert("peak_fy".into(), json!(m.peak_fy));
    o.insert("peak_abs_tau_hip".into(), json!(m.peak_abs_tau_hip));
    o.insert(
        "peak_abs_tau_shoulder".into(),
        json!(m.peak_abs_tau_shoulder),
    );
    o.insert("peak_abs_fx".into(), json!(m.peak_abs_fx));
    o.insert("final_com_x".into(), json!(m.final_com_x));
    o.insert("qp_solves".into(), json!(m.qp_solves));
    o.insert(
        "failures".into(),
        json!({
            "qp_infeasible": f.qp_infeasible, "numerical_failure": f.numerical_failure,
            "sit_back": f.sit_back, "step": f.step, "hyperextension": f.hyperextension,
            "not_near_final": f.not_near_final,
        }),
    );
    o
}

/// The nominal run's checks: no knee hyperextension, the final pose reached, the
/// centre of mass ending over the foot.
pub(super) fn nominal_checks(rec: &RunRecord, cfg: &LoopConfig, scenario: &Scenario) -> Vec<Check> {
    let m = &rec.metrics;
    let done = rec.outcome == Outcome::Completed;
    let (front, back) = scenario.human.foot.support();
    let end_x = if done { m.final_com_x } else { f64::NAN };
    vec![
        Check::at_most(
            "nominal_knee_hyperextension",
            "the nominal run's largest knee angle θ₂ (positive is hyperextension)",
            m.max_theta2,
            0.0,
            "rad",
        ),
        Check::at_most(
            "nominal_final_pose",
            "the nominal run's largest joint error from the final pose",
            if done { m.final_angle_error } else { f64::NAN },
            cfg.final_tolerance,
            "rad",
        ),
        checks::inside_support(
            "nominal_com_over_foot",
            "distance of the nominal run's final centre of mass outside the foot (sit-back or step)",
            end_x,
            end_x,
            front,
            back,
        ),
    ]
}

/// The ensemble's criteria as counts of runs, each held to zero: every run of a
/// robust design must end near the final pose, without hyperextension, without
/// sitting back or stepping, with a feasible allocation and finite numbers.
pub(super) fn ensemble_checks(ens: &Map<String, Value>) -> Vec<Check> {
    let f = &ens["failures"];
    let runs = ens["runs"].as_u64().unwrap_or(0);
    let criteria: [(&str, &str, &str); 6] = [
        (
            "not_near_final",
            "ensemble_missing_final_pose",
            "runs ending farther than the final tolerance from the final pose",
        ),
        (
            "hyperextension",
            "ensemble_knee_hyperextension",
            "runs hyperextending the knee (θ₂ > 0)",
        ),
        (
            "numerical_failure",
            "ensemble_numerical_failures",
            "runs failing numerically (non-finite state, singular mass matrix)",
        ),
        (
            "qp_infeasible",
            "ensemble_allocation_infeasible",
            "runs meeting an infeasible allocation QP",
        ),
        (
            "sit_back",
            "ensemble_sit_back",
            "runs whose CoM ends behind the heel",
        ),
        (
            "step",
            "ensemble_step",
            "runs whose CoM ends ahead of the toes",
        ),
    ];
    criteria
        .iter()
        .map(|(key, name, what)| {
            let n = f[*key].as_u64().map_or(f64::NAN, |n| n as f64);
            Check::at_most(name, &format!("{what}, of {runs}"), n, 0.0, "runs")
        })
        .collect()
}
