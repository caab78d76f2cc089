//! Seed 003 end to end: sit-to-stand as optimal feedback control, solved by
//! control-limited DDP, unassisted (healthy, elderly) and robot-assisted (maximal
//! assist at the upper trunk, moderate assist at the hands), with the handle path a
//! mobility-assistance robot must follow.

mod report;
mod setup;
mod solve;

pub use crate::strategies::Setup;
pub(crate) use report::{Report, report};
pub(crate) use setup::free_time;
pub use setup::{settings, setup, weight_moment};
pub use solve::fitted_preset_start;

use crate::outcome::balance::balance_metrics;
use crate::outcome::ddp::{
    DdpCheckInputs, SeatPhase, ddp_checks, seat_and_time_metrics, seat_phase,
};
use crate::outcome::{Progress, RunResult, Status, Summary};
// seed 003's handle robot lives in `devices`; its names stay reachable from here
pub use crate::devices::handle_robot::{
    HandleReport, ROBOT_BOX, ROBOT_THETA_MAX, handle_report, robot_arm_ik,
};
use crate::error::{Error, Result};
use crate::io::scenario::{Scenario, WeightPreset};
use crate::solvers::ddp::DdpSolution;
use serde_json::{Map, Value, json};

pub use crate::papers::geravand2016::Table2;
use crate::papers::geravand2016::{self, Column};

/// Table 2 by column name.
pub fn table2(preset: &str) -> Option<Table2> {
    WeightPreset::from_name(preset).map(table2_column)
}

/// Table 2's column of a preset.
pub fn table2_column(preset: WeightPreset) -> Table2 {
    geravand2016::table2(match preset {
        WeightPreset::Healthy => Column::Healthy,
        WeightPreset::UnassistedElderly => Column::UnassistedElderly,
        WeightPreset::AssistedElderly => Column::AssistedElderly,
        // fitted presets are data (data/ioc_presets.toml), not Table 2 columns
        WeightPreset::StsSbNatural
        | WeightPreset::StsSbMomentumTransfer
        | WeightPreset::StsSbNaturalFour => {
            return crate::strategies::presets::preset(preset.name())
                .expect("data/ioc_presets.toml holds every fitted preset");
        }
    })
}

/// Anatomical joint ranges (rad) in sitstand's coordinates: the model's
/// ([`crate::model::ranges::anatomical_range`], with the clinical angles they
/// stand for).
pub use crate::model::ranges::anatomical_range as joint_range;

/// Runs a `[ddp]` scenario end to end: the problem set up, solved (from the
/// fitted preset's continuation start where the preset is fitted), reported,
/// checked, and its status corrected where a converged solve did not do the task.
pub fn run(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    let spec = scenario
        .ddp()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [ddp] table"))?;
    let mut setup = setup(scenario)?;
    if let Some(why) = start_outside_limits(scenario, &setup) {
        // the verdict is the pose, not the solver's violation at knot 0
        let summary =
            Summary::new(&scenario.name, "ddp", Status::Infeasible).with_message(Some(why));
        return Ok(RunResult {
            summary,
            trajectory: None,
            extra: vec![],
        });
    }
    let settings = settings(spec);
    let continuation = solve::start_fitted_preset(&scenario.task, &mut setup, &settings);
    let solved = solve::solve(scenario, spec, &mut setup, settings, progress)?;
    progress.finish();
    let sol = &solved.solution;
    let (status, message) = solve::status_of(&sol.status);
    let mut timing = solve::timing_of(sol);
    if sol.x.is_empty() {
        let summary = summary_of(scenario, sol, status, message, Map::new(), timing);
        return Ok(RunResult {
            summary,
            trajectory: None,
            extra: vec![],
        });
    }
    let mut rep = report(&setup, spec, sol);
    let p = &setup.problem;
    if let (Some(legs), Some(split)) = (&spec.legs, &solved.per_leg) {
        crate::strategies::legs::add_to_report(&mut rep.table, &mut rep.metrics, p, legs, split);
    }
    let seat = p.seat.and_then(|_| seat_phase(&rep.table));
    let duration = p.knots as f64 * p.dt;
    let time_term = free_time(&scenario.task, &setup).map_or(0.0, |f| f.weight * duration);
    seat_and_time_metrics(&mut rep.metrics, seat, duration, solved.free);
    if let Some(c) = continuation {
        rep.metrics.insert("preset_continuation".into(), c);
    }
    if let Some((r, seconds)) = solved.refinement {
        // the time in timing.json: summary.json is the same bytes on any machine
        timing.insert("refinement_seconds".into(), json!(seconds));
        rep.metrics.insert("refinement".into(), r);
    }
    if p.model.welded_root() {
        balance_metrics(&mut rep.metrics, &rep.table, p.support, setup.body_weight);
    }
    let checks = ddp_checks(&DdpCheckInputs {
        table: &rep.table,
        metrics: &rep.metrics,
        zmp_window: p.support,
        body_weight: setup.body_weight,
        seat,
        welded_foot: p.model.welded_root(),
        balance_margin: scenario.task.balance_margin,
    });
    let (status, message) = verdict(status, message, &rep, seat);
    let metrics = std::mem::take(&mut rep.metrics);
    let mut summary = summary_of(scenario, sol, status, message, metrics, timing);
    summary.objective = Some(sol.cost + time_term);
    Ok(answer(summary, checks, rep))
}

/// Why no motion within the hard joint limits can start where the person
/// starts, if none can: the start pose (the seated pose the chair builds, or
/// `ddp.q0`) already passes a limit. Said in the clinic's words, with what to
/// change (issue 28: "hip flexion ≤ 90°" on a chair that seats him at 96.5°).
fn start_outside_limits(scenario: &Scenario, setup: &crate::strategies::Setup) -> Option<String> {
    let p = &setup.problem;
    if !p.hard_limits {
        return None;
    }
    let names = p.model.joint_names();
    // the AL's tolerance on a range: a start on the bound is within it
    let tol = 1e-6;
    let j =
        (0..p.nq()).find(|&j| setup.q0[j] > p.q_max[j] + tol || setup.q0[j] < p.q_min[j] - tol)?;
    let (q, name) = (setup.q0[j], names[j]);
    let bound = if q > p.q_max[j] {
        p.q_max[j]
    } else {
        p.q_min[j]
    };
    let (angle, value, limit) = crate::model::ranges::ClinicalAngle::describe(name, q, bound);
    // the seated hip flexes less on a higher seat or with the trunk reclined
    let hip_flexed = name == "hip" && q > p.q_max[j];
    let (start, change) = match &scenario.chair {
        Some(c) if hip_flexed => (
            format!(
                "the seated pose on this chair ({} m seat)",
                seat_height(c.height)
            ),
            "a higher seat (chair.height), the trunk reclined when seated (a negative chair.trunk_lean, rad) or the feet further forward (chair.front), or a limit the clinician can allow",
        ),
        Some(c) => (
            format!(
                "the seated pose on this chair ({} m seat)",
                seat_height(c.height)
            ),
            "a seat height (chair.height) or foot placement (chair.front) that seats the person within it, or a limit the clinician can allow",
        ),
        None => (
            "the start pose (ddp.q0)".to_string(),
            "a start pose within the limit, or a limit the clinician can allow",
        ),
    };
    // a hundredth of a degree where a tenth would read "by 0.0°"
    let excess = (value - limit).abs();
    let d = if excess < 0.1 { 2 } else { 1 };
    Some(format!(
        "{start} already needs {value:.d$}° of {angle}, past its limit of {limit:.1}° by {excess:.d$}°: no motion within the limits starts there; try {change}"
    ))
}

/// A seat height as a clinician writes it: centimetres, `0.40`, `0.425`.
fn seat_height(h: f64) -> String {
    let s = format!("{h:.3}");
    if s.ends_with('0') {
        format!("{h:.2}")
    } else {
        s
    }
}

/// The run's `summary.json` for solution `sol`, without an objective or checks.
fn summary_of(
    scenario: &Scenario,
    sol: &DdpSolution,
    status: Status,
    message: Option<String>,
    metrics: Map<String, Value>,
    timing: Map<String, Value>,
) -> Summary {
    Summary::new(&scenario.name, "ddp", status)
        .with_iterations(sol.iterations)
        .with_seconds(sol.seconds)
        .with_message(message)
        .with_metrics(metrics)
        .with_timing(timing)
}

/// The status once the task is judged: every penalty is soft, so a converged
/// solve that did not do the task is infeasible; an infeasible one whose
/// person never left the seat says first that they cannot rise.
fn verdict(
    status: Status,
    mut message: Option<String>,
    rep: &Report,
    seat: Option<SeatPhase>,
) -> (Status, Option<String>) {
    let never_left = seat.is_some_and(|s| s.seat_off.is_none());
    if status == Status::Converged && !rep.task_achieved {
        // every penalty is soft: a converged solver is not a person standing up
        return (Status::Infeasible, Some(report::not_achieved(rep, seat)));
    }
    if status == Status::Infeasible && never_left {
        // limits that cannot be met by someone who never left the seat: the
        // finding is that they cannot rise, the violation is the detail
        let detail = message.take().unwrap_or_default();
        message = Some(format!("{}; {detail}", report::not_achieved(rep, seat)));
    }
    (status, message)
}

/// The run's result: the checks applied to an answer (or only listed), the
/// trajectory, and the feedback gains only of an answer.
fn answer(
    mut summary: Summary,
    checks: Vec<crate::outcome::checks::Check>,
    rep: Report,
) -> RunResult {
    if summary.status.is_success() {
        crate::outcome::checks::apply(&mut summary, checks);
    } else {
        summary.checks = checks;
    }
    let ok = summary.status.is_success();
    RunResult {
        summary,
        trajectory: Some(rep.table),
        // the feedback gains only of an answer
        extra: if ok {
            vec![("gains.csv".into(), rep.gains)]
        } else {
            vec![]
        },
    }
}
