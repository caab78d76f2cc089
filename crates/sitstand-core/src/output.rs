//! The files a run writes: `model.json`, `model.osim`, `trajectory.csv` (or
//! `trajectory.failed.csv`), the extra tables, `timing.json`, the report and,
//! last, `summary.json`, every one atomically. This is the top layer: it reads
//! the scenario, the outcome and the report, and nothing imports it but the
//! command line and the Python package.

use crate::error::{Error, Result};
use crate::io::scenario::Scenario;
use crate::io::write_atomic;
use crate::outcome::RunResult;
use std::path::Path;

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
    model_json["foot"] = crate::io::foot_to_json(&scenario.human.foot);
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
        .direct()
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
