//! Seed 002 end to end: plan a rest-to-rest movement in centre-of-mass space, map it
//! to joint space with h(z, ż, z̈), track it with feedback linearisation (LQR gains)
//! and QP control allocation on a plant whose parameters may differ from the
//! controller's, and repeat over a Latin hypercube of parameter errors.
//!
//! The plant is integrated with RK4 at `dt`. By default the controller is evaluated
//! at every RK4 stage (a continuous-time controller); with `control_dt` it is sampled
//! and its input held (a digital controller).

mod closed_loop;
mod ensemble;
mod plan;
mod verdict;

pub use closed_loop::{Failures, LoopConfig, Outcome, RunMetrics, RunRecord, closed_loop};
pub use ensemble::{is_seed002_preset, monte_carlo, sample_parameters, sampling_rule};
pub use plan::{Plan, plan};

use crate::control::feedback_linearization::{TrackingController, TrackingSettings};
use crate::dynamics::three_link::ThreeLink;
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{OrthosisSpec, Scenario};
use crate::model::presets::ThreeLinkParams;
use crate::outcome::checks;
use crate::outcome::{Progress, RunResult, Status, Summary};
use serde_json::{Map, Value, json};
use std::time::Instant;

/// The signals recorded per run, in `trajectory.csv` and (as min/median/max) in
/// `ensemble.csv`: joint angles and rates, the plant's CoM and its velocity, and
/// the inputs `u = [τ₁ (hip), τ₂ (shoulder), F_x, F_y]`.
pub const SIGNALS: [&str; 14] = [
    "q_ankle",
    "q_knee",
    "q_hip",
    "qd_ankle",
    "qd_knee",
    "qd_hip",
    "com_x",
    "com_y",
    "com_vx",
    "com_vy",
    "tau_hip",
    "tau_shoulder",
    "f_x",
    "f_y",
];

/// Runs a `controller` scenario: the controller designed on the nominal
/// parameters, the reference planned, the nominal run tracked and checked,
/// then (when it completed) the Monte Carlo ensemble over parameter errors.
pub fn run(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    let spec = scenario.controller().ok_or_else(|| {
        Error::input(scenario.path.display().to_string(), "no [controller] table")
    })?;
    let start = Instant::now();
    let nominal = ThreeLinkParams::from_model(&scenario.human.model)?;
    let (nominal_model, ctrl) = controller(spec, nominal)?;
    let mut metrics = Map::new();
    metrics.insert(
        "gains".into(),
        json!({"kp": ctrl.kp[0][0], "kd": ctrl.kd[0][0], "kp_matrix": ctrl.kp, "kd_matrix": ctrl.kd}),
    );
    let plan = match plan(&nominal, spec) {
        Ok(p) => p,
        Err(e) => {
            let secs = start.elapsed().as_secs_f64();
            return Ok(RunResult {
                summary: summary(
                    scenario,
                    Status::Infeasible,
                    Some(e.to_string()),
                    metrics,
                    0,
                    secs,
                ),
                trajectory: None,
                extra: vec![],
            });
        }
    };
    let dt = spec.dt;
    let every = ((scenario.output.sample_dt / dt).round() as usize).max(1);
    let cfg = LoopConfig {
        hold_steps: spec.control_dt.map(|c| (c / dt).round() as usize),
        record_every: Some(every),
        final_tolerance: spec.final_tolerance,
        heel_x: scenario.human.foot.heel_x,
        toe_x: scenario.human.foot.toe_x,
    };
    let t0 = Instant::now();
    let rec = closed_loop(&nominal_model, &ctrl, &plan, &cfg);
    let nominal_seconds = t0.elapsed().as_secs_f64();
    let traj = nominal_table(&rec, &plan, every);
    metrics.insert(
        "nominal".into(),
        Value::Object(verdict::metrics_json(&rec.metrics, &rec.failures)),
    );
    let (status, message) = outcome_status(&rec.outcome);
    let mut timing = Map::new();
    timing.insert("nominal_seconds".into(), json!(nominal_seconds));
    let mut extra = vec![];
    if status == Status::Completed
        && let Some(mc) = &spec.monte_carlo
    {
        let t1 = Instant::now();
        let preset = is_seed002_preset(&scenario.human);
        let (mut ens, table) = monte_carlo(&nominal, mc, preset, &ctrl, &plan, &cfg, progress);
        // the report's verdict says how far "near the final pose" is
        ens.insert("final_tolerance".into(), json!(cfg.final_tolerance));
        timing.insert("ensemble_seconds".into(), json!(t1.elapsed().as_secs_f64()));
        metrics.insert("ensemble".into(), Value::Object(ens));
        extra.push(("ensemble.csv".to_string(), table));
    }
    let iterations = rec.metrics.qp_solves;
    let mut found = verdict::nominal_checks(&rec, &cfg, scenario);
    if let Some(Value::Object(ens)) = metrics.get("ensemble") {
        found.extend(verdict::ensemble_checks(ens));
    }
    let secs = start.elapsed().as_secs_f64();
    let mut s = summary(scenario, status, message, metrics, iterations, secs);
    s.timing = timing;
    checks::apply(&mut s, found);
    Ok(RunResult {
        summary: s,
        trajectory: Some(traj),
        extra,
    })
}

/// The nominal plant and the tracking controller designed on it: LQR gains
/// and the allocation's weights and bounds from the scenario.
fn controller(
    spec: &OrthosisSpec,
    nominal: ThreeLinkParams,
) -> Result<(ThreeLink, TrackingController)> {
    let settings = TrackingSettings {
        lqr_q: spec.lqr.q,
        lqr_r: spec.lqr.r,
        weights: arr4(&spec.allocation.weights),
        lower: arr4(&spec.allocation.lower),
        upper: arr4(&spec.allocation.upper),
    };
    let nominal_model = ThreeLink::new(nominal)?;
    let ctrl = TrackingController::new(nominal_model, settings)?;
    Ok((nominal_model, ctrl))
}

/// The run's summary, without checks (and its timing set by the caller).
fn summary(
    scenario: &Scenario,
    status: Status,
    message: Option<String>,
    metrics: Map<String, Value>,
    iterations: usize,
    secs: f64,
) -> Summary {
    Summary::new(&scenario.name, "controller", status)
        .with_iterations(iterations)
        .with_seconds(secs)
        .with_message(message)
        .with_metrics(metrics)
}

/// `trajectory.csv`: the nominal run's recorded [`SIGNALS`] every `every`
/// steps, with the joint reference and the centre-of-mass reference there.
fn nominal_table(rec: &RunRecord, plan: &Plan, every: usize) -> Table {
    let mut cols: Vec<String> = vec!["time".into()];
    cols.extend(SIGNALS.iter().map(|s| s.to_string()));
    for p in ["qref", "qdref"] {
        cols.extend(["ankle", "knee", "hip"].iter().map(|j| format!("{p}_{j}")));
    }
    cols.extend(["comref_x", "comref_y"].map(String::from));
    let mut traj = Table::new(cols);
    for (i, s) in rec.samples.iter().enumerate() {
        let k = (i * every).min(plan.steps);
        let r = &plan.half_steps[2 * k];
        let mut row = vec![k as f64 * plan.dt];
        row.extend_from_slice(s);
        row.extend_from_slice(&r.q);
        row.extend_from_slice(&r.v);
        row.extend_from_slice(&plan.z[k][1..]);
        traj.rows.push(row);
    }
    traj
}

/// The run's status and message from how the nominal run ended.
fn outcome_status(outcome: &Outcome) -> (Status, Option<String>) {
    match outcome {
        Outcome::Completed => (Status::Completed, None),
        Outcome::QpInfeasible { t } => (
            Status::Infeasible,
            Some(format!(
                "the control-allocation QP is infeasible at t = {t:.4} s: no input within the bounds gives the feedback law's generalised force"
            )),
        ),
        Outcome::NumericalFailure { t, why } => (
            Status::NumericalFailure,
            Some(format!("t = {t:.4} s: {why}")),
        ),
    }
}

/// The first four values of a list the scenario checked to have four.
fn arr4(v: &[f64]) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}
