//! Pipelines: one per method, thin, each turning a [`Scenario`] into a [`RunResult`].

pub mod checks;
pub mod codesign;
pub mod codesign_device_d;
pub mod ddp;
pub mod ddp_legs;
pub mod ddp_outcome;
pub mod device;
pub mod free_time;
pub mod inverse_dynamics;
pub mod ioc;
pub mod ioc_data;
pub mod ioc_fit;
pub mod ioc_loso;
pub mod ioc_presets;
pub mod ioc_run;
pub mod orthosis;
pub mod simulate;
pub mod standing3d;
pub mod sweep;
pub mod validate;

use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{Method, Scenario};
use crate::io::write_atomic;
use serde::Serialize;
use std::path::Path;

/// How a run ended. Solvers map their own statuses onto these.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// An optimisation met its convergence tests.
    Converged,
    /// A simulation reached its end time.
    Completed,
    /// The optimiser converged, but a physics check of the result failed
    /// (`summary.checks`): an answer to the problem posed, not a motion to trust.
    ConvergedWithWarnings,
    /// The simulation reached its end time, but a physics check failed.
    CompletedWithWarnings,
    /// The problem has no feasible point (or a constraint could not be met).
    Infeasible,
    /// The iteration limit was reached before convergence.
    IterationLimit,
    /// A non-finite number or a singular matrix stopped the computation.
    NumericalFailure,
}

impl Status {
    /// Whether the run produced an answer (and its trajectory may be written as one).
    pub fn is_success(self) -> bool {
        matches!(
            self,
            Status::Converged
                | Status::Completed
                | Status::ConvergedWithWarnings
                | Status::CompletedWithWarnings
        )
    }

    /// Whether a physics check failed on an otherwise successful run.
    pub fn has_warnings(self) -> bool {
        matches!(
            self,
            Status::ConvergedWithWarnings | Status::CompletedWithWarnings
        )
    }
}

/// `summary.json`: fixed keys that scripts can rely on, and a free `metrics` object.
/// It holds only what the scenario determines, so the same scenario gives the same
/// bytes; wall-clock times go to `timing.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub method: String,
    pub status: Status,
    pub objective: Option<f64>,
    pub iterations: usize,
    /// Wall-clock time of the whole run (s); written to `timing.json`.
    #[serde(skip)]
    pub solve_seconds: f64,
    /// Why the run did not succeed, if it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    pub metrics: serde_json::Map<String, serde_json::Value>,
    /// Physics checks of the result ([`checks::Check`]); empty where a pipeline
    /// has none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<checks::Check>,
    /// Further wall-clock times of the run's parts (s); written to `timing.json`.
    #[serde(skip)]
    pub timing: serde_json::Map<String, serde_json::Value>,
}

/// What a pipeline returns.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub summary: Summary,
    /// The trajectory; `None` when the run failed before producing one.
    pub trajectory: Option<Table>,
    /// Further tables, by file name (for example `ensemble.csv`).
    pub extra: Vec<(String, Table)>,
}

/// Progress of a long pipeline (independent runs), for a progress bar. Must be `Sync`:
/// runs report from rayon's threads.
pub trait Progress: Sync {
    fn start(&self, _total: u64, _what: &str) {}
    fn advance(&self) {}
    fn finish(&self) {}
    /// A live status line (an optimiser's iteration), replacing the previous one.
    fn message(&self, _line: &str) {}
}

/// Reports nothing.
pub struct Silent;
impl Progress for Silent {}

/// Run a scenario with the pipeline its `method` names.
/// The run's status and note from an SQP solve's: an acceptable-level solve is
/// an answer, and says so.
pub fn sqp_outcome(s: &crate::solvers::sqp::SqpStatus) -> (Status, Option<String>) {
    use crate::solvers::sqp::SqpStatus;
    match s {
        SqpStatus::Converged => (Status::Converged, None),
        SqpStatus::Acceptable { kkt_residual } => (
            Status::Converged,
            Some(format!(
                "SQP converged to the acceptable level only: KKT residual {kkt_residual:.2e}, \
                 within 1000 × the tolerance, the objective settled"
            )),
        ),
        SqpStatus::Infeasible { .. } => (
            Status::Infeasible,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
        SqpStatus::IterationLimit => (
            Status::IterationLimit,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
        SqpStatus::LineSearchFailure
        | SqpStatus::NumericalFailure(_)
        | SqpStatus::InvalidInput(_) => (
            Status::NumericalFailure,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
    }
}

pub fn run(scenario: &Scenario) -> Result<RunResult> {
    run_with_progress(scenario, &Silent)
}

/// [`run`], reporting progress.
pub fn run_with_progress(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    match scenario.method {
        Method::Simulate(_) => simulate::run(scenario),
        Method::Orthosis(_) => orthosis::run(scenario, progress),
        Method::Ddp(_) if scenario.codesign.is_some() => codesign::run(scenario, progress),
        Method::Ddp(_) => ddp::run(scenario, progress),
        Method::Device(_) => device::run(scenario),
        Method::Standing3d(_) => standing3d::run(scenario),
    }
}

/// Write `model.json`, `model.osim` (planar models), `trajectory.csv` (only for a
/// successful run; a failed one writes `trajectory.failed.csv` so it is never
/// mistaken for an answer), the extra tables, `timing.json` and, last, `summary.json`. Every file is written atomically.
pub fn write_outputs(dir: &Path, scenario: &Scenario, result: &RunResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    crate::io::remove_partial_files(dir)?;
    let (good, bad) = (
        dir.join("trajectory.csv"),
        dir.join("trajectory.failed.csv"),
    );
    // files of an earlier run in the same folder must not pass for this run's; the
    // summary goes first, since its presence says the folder is complete
    let others = [
        "summary.json",
        "timing.json",
        "ensemble.csv",
        "gains.csv",
        "report.html",
        "motion.mot",
        "forces.sto",
        "model.osim",
    ]
    .map(|f| dir.join(f));
    for stale in others.iter().chain([&good, &bad]) {
        if stale.exists() {
            std::fs::remove_file(stale).map_err(|e| Error::io(stale, e))?;
        }
    }
    let mut model_json = scenario.human.model.to_json();
    model_json["foot"] = crate::report::foot_to_json(&scenario.human.foot);
    let model = serde_json::to_string_pretty(&model_json).expect("model JSON");
    write_atomic(&dir.join("model.json"), model.as_bytes())?;
    if !matches!(scenario.method, crate::io::scenario::Method::Standing3d(_)) {
        write_atomic(&dir.join("model.osim"), model_osim(scenario).as_bytes())?;
    }
    let ok = result.summary.status.is_success();
    if let Some(t) = &result.trajectory {
        write_atomic(if ok { &good } else { &bad }, t.to_csv().as_bytes())?;
    }
    for (name, t) in &result.extra {
        write_atomic(&dir.join(name), t.to_csv().as_bytes())?;
    }
    let mut timing = result.summary.timing.clone();
    timing.insert(
        "solve_seconds".into(),
        serde_json::json!(result.summary.solve_seconds),
    );
    let timing_text = serde_json::to_string_pretty(&timing).expect("timing JSON");
    write_atomic(&dir.join("timing.json"), timing_text.as_bytes())?;
    if let Some(t) = &result.trajectory {
        let view = crate::report::RunView {
            label: scenario.name.clone(),
            summary: serde_json::to_value(&result.summary).expect("summary JSON"),
            timing: Some(serde_json::Value::Object(timing)),
            model: scenario.human.model.clone(),
            foot: Some(scenario.human.foot),
            table: t.clone(),
            failed: !ok,
            ensemble: result
                .extra
                .iter()
                .find(|(n, _)| n == "ensemble.csv")
                .map(|(_, t)| t.clone()),
        };
        write_report(dir, &[view])?;
        if ok {
            if let Some(m) = crate::report::motion_mot(t, &format!("{}.mot", scenario.name)) {
                write_atomic(&dir.join("motion.mot"), m.as_bytes())?;
            }
            if let Some(f) = crate::report::forces_sto(t, &format!("{}.sto", scenario.name)) {
                write_atomic(&dir.join("forces.sto"), f.as_bytes())?;
            }
        }
    }
    let summary = serde_json::to_string_pretty(&result.summary).expect("summary JSON");
    write_atomic(&dir.join("summary.json"), summary.as_bytes())
}

/// `model.osim` of a planar scenario's human (docs/models.md), with the chair of a
/// device scenario that gives its seat height.
pub fn model_osim(scenario: &Scenario) -> String {
    let chair = scenario
        .device()
        .and_then(|d| d.seat_height)
        .map(|height| crate::report::Chair {
            // the seat under the thigh, behind the knee
            x: 0.3,
            height: height + scenario.human.foot.ankle_height,
        });
    crate::report::model_osim(&scenario.human, chair)
}

/// Write `report.html` and `plots/<id>.svg` for one or several runs into `dir`.
pub fn write_report(dir: &Path, views: &[crate::report::RunView]) -> Result<()> {
    let html = crate::report::html(views)?;
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| Error::io(&plots_dir, e))?;
    // an earlier run's figures must not stay beside this run's
    if let Ok(entries) = std::fs::read_dir(&plots_dir) {
        for e in entries.flatten() {
            let path = e.path();
            if matches!(
                path.extension().and_then(|x| x.to_str()),
                Some("svg" | "png")
            ) {
                std::fs::remove_file(&path).map_err(|err| Error::io(&path, err))?;
            }
        }
    }
    crate::io::remove_partial_files(&plots_dir)?;
    for p in crate::report::plots(views) {
        write_atomic(&plots_dir.join(format!("{}.svg", p.id)), p.svg.as_bytes())?;
        if let Some(png) = p.png() {
            write_atomic(&plots_dir.join(format!("{}.png", p.id)), &png)?;
        }
    }
    write_atomic(&dir.join("report.html"), html.as_bytes())
}
