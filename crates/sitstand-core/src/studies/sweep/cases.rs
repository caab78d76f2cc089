//! One case run (or found finished) into its folder, and its row of the
//! cohort table.

use super::Case;
use crate::error::{Error, Result};
use crate::io::scenario::Scenario;
use crate::io::write_atomic;
use crate::model::anthropometry::Sex;
use crate::model::ranges::ClinicalAngle;
use crate::outcome::RunResult;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One row of `cohort.csv`: what a case gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRow {
    /// The case's id, `<subject>.<impairment>.<variant>`.
    pub id: String,
    /// The subject's id.
    pub subject: String,
    /// The impairment's id.
    pub impairment: String,
    /// The variant's id.
    pub variant: String,
    /// Body mass (kg).
    pub mass: f64,
    /// Body height (m).
    pub height: f64,
    /// `male` or `female`.
    pub sex: String,
    /// The run's status (`converged`, …) or `error` when the pipeline stopped with one.
    pub status: String,
    /// The run's objective, where it has one.
    pub objective: Option<f64>,
    /// The solver's iterations (or the controller's evaluations).
    pub iterations: usize,
    /// Movement time (s).
    pub duration_s: Option<f64>,
    /// Joint names and their peak |τ| over the trajectory (N·m), `None` without one.
    pub joints: Vec<String>,
    /// Per joint of `joints`, the peak |τ| (N·m).
    pub peak_abs_tau_nm: Vec<Option<f64>>,
    /// Peak |F| of the assistance at the person (N), where the run has one.
    pub peak_assist_force_n: Option<f64>,
    /// Per joint of `joints`, the largest clinical angle reached (degrees:
    /// hip and knee flexion, ankle dorsiflexion, …; `None` for a joint with no
    /// clinical angle): a precaution's angle against the design.
    #[serde(default)]
    pub peak_angle_deg: Vec<Option<f64>>,
    /// Seat-off (s), with a chair.
    #[serde(default)]
    pub seat_off_s: Option<f64>,
    /// The least distance of the ZMP inside the foot (m), where the run has a floor.
    #[serde(default)]
    pub balance_margin_m: Option<f64>,
    /// Names of the physics checks that failed.
    pub failed_checks: Vec<String>,
    /// The case's overrides in one line ([`Case::design`]).
    pub design: String,
    /// The run's message, or the error that stopped it.
    pub message: Option<String>,
}

/// Peak of `f(row)` over a table's rows, ignoring non-finite values.
fn peak(t: &crate::io::csv::Table, f: impl Fn(&[f64]) -> f64) -> Option<f64> {
    t.rows
        .iter()
        .map(|r| f(r))
        .filter(|v| v.is_finite())
        .reduce(f64::max)
}

impl CaseRow {
    /// The row of a case with `status` and nothing measured yet.
    fn new(case: &Case, status: String, message: Option<String>) -> CaseRow {
        let s = &case.subject;
        CaseRow {
            id: case.id.clone(),
            subject: s.id.clone(),
            impairment: case.impairment.clone(),
            variant: case.variant.clone(),
            mass: s.mass,
            height: s.height,
            sex: match s.sex {
                Sex::Male => "male".into(),
                Sex::Female => "female".into(),
            },
            status,
            objective: None,
            iterations: 0,
            duration_s: None,
            joints: case.joints.clone(),
            peak_abs_tau_nm: vec![None; case.joints.len()],
            peak_assist_force_n: None,
            peak_angle_deg: vec![None; case.joints.len()],
            seat_off_s: None,
            balance_margin_m: None,
            failed_checks: vec![],
            design: case.design.clone(),
            message,
        }
    }

    /// The row of a finished run: peaks read from its trajectory (`tau_<joint>`,
    /// `assist_fx`, `assist_fy`), so that every method is read alike.
    pub fn of(case: &Case, r: &RunResult) -> CaseRow {
        let s = &r.summary;
        let status = serde_json::to_value(s.status)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let mut row = CaseRow::new(case, status, s.message.clone());
        row.objective = s.objective;
        row.iterations = s.iterations;
        row.failed_checks = s
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.clone())
            .collect();
        row.duration_s = s.metrics.get("duration_s").and_then(|v| v.as_f64());
        row.seat_off_s = s.metrics.get("seat_off_s").and_then(|v| v.as_f64());
        row.balance_margin_m = s.metrics.get("balance_margin_m").and_then(|v| v.as_f64());
        if let Some(t) = &r.trajectory {
            if row.duration_s.is_none()
                && let Some(time) = t.column("time")
                && time.len() > 1
            {
                row.duration_s = Some(time[time.len() - 1] - time[0]);
            }
            for (j, name) in case.joints.iter().enumerate() {
                if let Some(c) = t.column_index(&format!("tau_{name}")) {
                    row.peak_abs_tau_nm[j] = peak(t, |r| r[c].abs());
                }
                if let (Some(c), Some(a)) = (
                    t.column_index(&format!("q_{name}")),
                    ClinicalAngle::of(name),
                ) {
                    row.peak_angle_deg[j] = peak(t, |r| a.degrees(r[c]));
                }
            }
            if let (Some(fx), Some(fy)) = (t.column_index("assist_fx"), t.column_index("assist_fy"))
            {
                row.peak_assist_force_n = peak(t, |r| r[fx].hypot(r[fy]));
            }
        }
        row
    }
}

/// Whether `dir` holds this case finished: its marker, and the same scenario.
fn finished(dir: &Path, case: &Case) -> Option<CaseRow> {
    let marker = std::fs::read_to_string(dir.join("case.json")).ok()?;
    let text = std::fs::read_to_string(dir.join("scenario.toml")).ok()?;
    if text != case.scenario {
        return None;
    }
    serde_json::from_str(&marker).ok()
}

/// What running a case did.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseOutcome {
    /// The case's row of `cohort.csv`.
    pub row: CaseRow,
    /// False when the case was found finished and not run again.
    pub ran: bool,
    /// Wall-clock seconds of its run (0 when skipped).
    pub seconds: f64,
}

/// Runs one case into `out/cases/<id>/`, or reads it back when it is finished.
/// An I/O error stops with an error; a pipeline's error is the case's result
/// (status `error`, its message), so one bad case does not stop a sweep.
pub fn run_case(case: &Case, out: &Path) -> Result<CaseOutcome> {
    let cases = out.join("cases");
    let dir = cases.join(&case.id);
    if let Some(row) = finished(&dir, case) {
        return Ok(CaseOutcome {
            row,
            ran: false,
            seconds: 0.0,
        });
    }
    let tmp = cases.join(format!(".{}.partial-{}", case.id, std::process::id()));
    for d in [&tmp, &dir] {
        if d.exists() {
            std::fs::remove_dir_all(d).map_err(|e| Error::io(d, e))?;
        }
    }
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    let start = std::time::Instant::now();
    let sc = Scenario::parse(&case.scenario, &dir.join("scenario.toml"))?;
    write_atomic(&tmp.join("scenario.toml"), case.scenario.as_bytes())?;
    let row = match crate::studies::run::run(&sc) {
        Ok(r) => {
            write_case(&tmp, &sc, &r)?;
            CaseRow::of(case, &r)
        }
        Err(e @ Error::Io { .. }) => return Err(e),
        Err(e) => CaseRow::new(case, "error".into(), Some(e.to_string())),
    };
    let seconds = start.elapsed().as_secs_f64();
    let marker = serde_json::to_string_pretty(&row).expect("row JSON");
    write_atomic(&tmp.join("case.json"), marker.as_bytes())?;
    std::fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, e))?;
    Ok(CaseOutcome {
        row,
        ran: true,
        seconds,
    })
}

/// A case's files: `summary.json`, `timing.json`, `model.json`, `trajectory.csv`
/// (`trajectory.failed.csv` for a run without an answer) and the extra tables.
/// No report: `sitstand report DIR/cases/<id>` makes one when it is wanted, and
/// 10⁵ cases need no 10⁵ reports.
fn write_case(dir: &Path, sc: &Scenario, r: &RunResult) -> Result<()> {
    let mut model = sc.human.model.to_json();
    model["foot"] = crate::io::foot_to_json(&sc.human.foot);
    let model = serde_json::to_string_pretty(&model).expect("model JSON");
    write_atomic(&dir.join("model.json"), model.as_bytes())?;
    if let Some(t) = &r.trajectory {
        let name = if r.summary.status.is_success() {
            "trajectory.csv"
        } else {
            "trajectory.failed.csv"
        };
        write_atomic(&dir.join(name), t.to_csv().as_bytes())?;
    }
    for (name, t) in &r.extra {
        write_atomic(&dir.join(name), t.to_csv().as_bytes())?;
    }
    let mut timing = r.summary.timing.clone();
    timing.insert("solve_seconds".into(), r.summary.solve_seconds.into());
    let timing = serde_json::to_string_pretty(&timing).expect("timing JSON");
    write_atomic(&dir.join("timing.json"), timing.as_bytes())?;
    let summary = serde_json::to_string_pretty(&r.summary).expect("summary JSON");
    write_atomic(&dir.join("summary.json"), summary.as_bytes())
}

/// Removes the temporary folders of cases an interrupted sweep left in `out/cases`.
pub fn remove_partial_cases(out: &Path) -> Result<()> {
    let cases = out.join("cases");
    let Ok(entries) = std::fs::read_dir(&cases) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".partial-") {
            let p = e.path();
            std::fs::remove_dir_all(&p).map_err(|err| Error::io(&p, err))?;
        }
    }
    Ok(())
}
