//! `sitstand fit`: the fit of pipelines::ioc on recorded files, on an STS_SB
//! directory or on synthetic recordings, and what it writes: `fit.json`,
//! `summary.json`, `fit_errors.csv`, one `fit_<trial>.csv` per trial and
//! `report.svg` overlaying fit and recording.

use super::ioc::Trial;
use super::ioc_fit::{FitOutcome, fit, metrics, run_status};
use super::{Progress, Status, Summary};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{FitSpec, Scenario};
use serde_json::json;
use std::path::{Path, PathBuf};

/// A finished fit: the outcome, its trials and the summary.
pub struct FitRun {
    pub outcome: FitOutcome,
    pub trials: Vec<Trial>,
    pub summary: Summary,
}

fn spec_of(sc: &Scenario) -> Result<&FitSpec> {
    sc.fit.as_ref().ok_or_else(|| {
        Error::input(
            sc.path.display().to_string(),
            "no [fit] table: say which weights to identify (docs/ioc.md)",
        )
    })
}

fn summary(sc: &Scenario, o: &FitOutcome) -> Summary {
    let (status, message) = run_status(&o.status, &o.lower);
    let mut timing = serde_json::Map::new();
    timing.insert("fit_seconds".into(), json!(o.seconds));
    Summary {
        scenario: sc.name.clone(),
        method: "fit".into(),
        status,
        objective: Some(o.cost),
        iterations: o.iterations,
        solve_seconds: o.seconds,
        message,
        metrics: metrics(o),
        timing,
        checks: vec![],
    }
}

/// Fits the scenario's `[fit]` weights to the recordings: one directory in the
/// STS_SB layout, or CSV files.
pub fn run_fit(sc: &Scenario, recorded: &[PathBuf], progress: &dyn Progress) -> Result<FitRun> {
    let spec = spec_of(sc)?;
    let mut trials = match recorded {
        [d] if d.is_dir() => super::ioc_data::directory_trials(sc, d, spec)?,
        files => super::ioc_data::file_trials(sc, files, spec)?,
    };
    let outcome = fit(sc, &mut trials, spec, progress)?;
    let summary = summary(sc, &outcome);
    Ok(FitRun {
        outcome,
        trials,
        summary,
    })
}

/// The synthetic check of `[fit.synthetic]`: for every true weight set, a
/// recording made by the model (with the seeded noise), then the fit from the
/// template; the relative error of every identified weight.
pub fn run_synthetic(sc: &Scenario, progress: &dyn Progress) -> Result<FitRun> {
    let spec = spec_of(sc)?;
    let syn = spec.synthetic.as_ref().ok_or_else(|| {
        Error::input(
            sc.path.display().to_string(),
            "no recordings (--recorded) and no [fit.synthetic]",
        )
    })?;
    let mut truths = vec![];
    let mut fitted = vec![];
    let mut worst = 0.0f64;
    let mut last = None;
    let mut statuses = vec![];
    for (i, set) in syn.truth.iter().enumerate() {
        let truth: Vec<(String, f64)> = set.iter().map(|(k, v)| (k.clone(), *v)).collect();
        let mut t = super::ioc_data::synthetic_trial(
            sc,
            spec,
            &truth,
            [syn.noise_com, syn.noise_angle],
            syn.seed + i as u64,
        )?;
        if let Some(f) = syn.start_factor {
            for (n, v) in &truth {
                super::ioc::set_weight(&mut t.setup.problem, n, v * f, t.w_body);
            }
            t.setup.problem.build_cost().map_err(Error::Numerical)?;
        }
        let mut trials = vec![t];
        let o = fit(sc, &mut trials, spec, progress)?;
        let mut fw = serde_json::Map::new();
        for w in &o.weights {
            fw.insert(w.name.clone(), json!(w.fitted));
            if let Some(v) = set.get(&w.name)
                && w.identified
            {
                worst = worst.max((w.fitted - v).abs() / v);
            }
        }
        statuses.push(run_status(&o.status, &o.lower).0);
        truths.push(json!(set));
        fitted.push(serde_json::Value::Object(fw));
        last = Some((o, trials));
    }
    let (outcome, trials) = last.ok_or_else(|| {
        Error::input(
            sc.path.display().to_string(),
            "fit.synthetic.truth is empty",
        )
    })?;
    let mut summary = summary(sc, &outcome);
    summary.metrics.insert("weights_true".into(), json!(truths));
    summary
        .metrics
        .insert("weights_fitted".into(), json!(fitted));
    summary
        .metrics
        .insert("max_relative_error".into(), json!(worst));
    if let Some(s) = statuses.iter().find(|s| **s != Status::Converged) {
        summary.status = *s;
    }
    Ok(FitRun {
        outcome,
        trials,
        summary,
    })
}

/// One trial's fit and recording at the samples.
fn trial_table(t: &Trial, f: &super::ioc_fit::TrialFit) -> Table {
    let joints = t.setup.problem.model.joint_names();
    let mut cols = vec!["s".to_string(), "time".to_string()];
    for c in ["com_x", "com_y"] {
        cols.push(format!("{c}_fit"));
        cols.push(format!("{c}_recorded"));
    }
    for j in &joints {
        cols.push(format!("q_{j}_fit"));
        cols.push(format!("q_{j}_recorded"));
    }
    let mut table = Table::new(cols);
    let duration = t.setup.problem.knots as f64 * t.setup.problem.dt;
    for (i, &s) in t.target.s.iter().enumerate() {
        let mut row = vec![s, s * duration];
        for a in 0..2 {
            row.push(f.predicted_com.get(i).map_or(f64::NAN, |c| c[a]));
            row.push(t.target.com.as_ref().map_or(f64::NAN, |c| c[i][a]));
        }
        for q in 0..joints.len() {
            row.push(f.predicted_angles.get(i).map_or(f64::NAN, |v| v[q]));
            row.push(t.target.angles.as_ref().map_or(f64::NAN, |v| v[i][q]));
        }
        table.rows.push(row);
    }
    table
}

/// CoM paths, fitted (solid) over recorded (dashed), one colour per trial.
fn report_svg(run: &FitRun) -> String {
    let mut pts: Vec<[f64; 2]> = vec![];
    for (t, f) in run.trials.iter().zip(&run.outcome.trials) {
        pts.extend(f.predicted_com.iter().copied());
        if let Some(c) = &t.target.com {
            pts.extend(c.iter().copied());
        }
    }
    let (w, h, pad) = (640.0, 480.0, 50.0);
    let fold = |i: usize, f: fn(f64, f64) -> f64, init: f64| {
        pts.iter()
            .map(|p| p[i])
            .filter(|v| v.is_finite())
            .fold(init, f)
    };
    let (x0, x1) = (
        fold(0, f64::min, f64::INFINITY),
        fold(0, f64::max, f64::NEG_INFINITY),
    );
    let (y0, y1) = (
        fold(1, f64::min, f64::INFINITY),
        fold(1, f64::max, f64::NEG_INFINITY),
    );
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    // the person faces −x: forward drawn to the right
    let px = |x: f64| pad + (x1 - x) / span * (w - 2.0 * pad);
    let py = |y: f64| h - pad - (y - y0) / span * (h - 2.0 * pad);
    let colours = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
    ];
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\">\n\
         <text x=\"{pad}\" y=\"24\" font-family=\"sans-serif\" font-size=\"14\">\
         CoM paths: fit (solid) over recording (dashed), forward to the right; {}</text>\n",
        run.summary.scenario
    );
    let poly = |p: &[[f64; 2]], colour: &str, dash: &str| {
        let d: Vec<String> = p
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| format!("{:.1},{:.1}", px(p[0]), py(p[1])))
            .collect();
        format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" {dash} points=\"{}\"/>\n",
            d.join(" ")
        )
    };
    for (i, (t, f)) in run.trials.iter().zip(&run.outcome.trials).enumerate() {
        let c = colours[i % colours.len()];
        out += &poly(&f.predicted_com, c, "");
        if let Some(r) = &t.target.com {
            out += &poly(r, c, "stroke-dasharray=\"5,4\"");
        }
        out += &format!(
            "<text x=\"{}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"12\" fill=\"{c}\">{}: RMS {:.1} mm</text>\n",
            w - 200.0,
            50.0 + 16.0 * i as f64,
            t.name,
            1e3 * f.com_rms_m
        );
    }
    out + "</svg>\n"
}

/// Writes a fit's files into `dir`, `summary.json` last.
pub fn write_fit(dir: &Path, run: &FitRun) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let o = &run.outcome;
    let fit_json = json!({
        "status": format!("{:?}", o.status),
        "weights": o.weights,
        "reference": { "name": o.reference.0, "value": o.reference.1 },
        "condition_number": o.condition,
        "upper_cost": o.cost,
        "iterations": o.iterations,
        "evaluations": o.evaluations,
        "lower_level": {
            "solves": o.lower.solves,
            "failures": o.lower.failures,
            "ddp_iterations": o.lower.iterations,
            "last_failure": o.lower.last_failure,
        },
        "trials": o.trials,
    });
    let text = serde_json::to_string_pretty(&fit_json).expect("fit JSON");
    crate::io::write_atomic(&dir.join("fit.json"), text.as_bytes())?;
    let mut errors = Table::new(
        ["com_rms_m", "angle_rms_deg", "ddp_iterations", "solved"]
            .map(String::from)
            .to_vec(),
    );
    let mut names = vec![];
    for f in &o.trials {
        names.push(f.trial.clone());
        errors.rows.push(vec![
            f.com_rms_m,
            f.angle_rms_deg,
            f.ddp_iterations as f64,
            f64::from(u8::from(f.solved)),
        ]);
    }
    // the trial names as the first column
    let mut csv = String::from("trial,");
    for (line, name) in errors
        .to_csv()
        .lines()
        .zip(std::iter::once("").chain(names.iter().map(String::as_str)))
    {
        if name.is_empty() {
            csv += line;
        } else {
            csv += &format!("{name},{line}");
        }
        csv.push('\n');
    }
    crate::io::write_atomic(&dir.join("fit_errors.csv"), csv.as_bytes())?;
    for (t, f) in run.trials.iter().zip(&o.trials) {
        let table = trial_table(t, f);
        crate::io::write_atomic(
            &dir.join(format!("fit_{}.csv", t.name)),
            table.to_csv().as_bytes(),
        )?;
    }
    crate::io::write_atomic(&dir.join("report.svg"), report_svg(run).as_bytes())?;
    let s = serde_json::to_string_pretty(&run.summary).expect("summary JSON");
    crate::io::write_atomic(&dir.join("summary.json"), s.as_bytes())
}
