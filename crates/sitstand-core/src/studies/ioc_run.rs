//! `sitstand fit`: the fit of studies::ioc on recorded files, on an STS_SB
//! directory or on synthetic recordings, and what it writes: `fit.json`,
//! `summary.json`, `fit_errors.csv`, one `fit_<trial>.csv` per trial and
//! `report.svg` overlaying fit and recording.

use super::ioc::Trial;
use super::ioc_fit::{FitOutcome, fit, metrics, run_status};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{FitSpec, Scenario};
use crate::outcome::checks::Check;
use crate::outcome::{Progress, Status, Summary};
use serde_json::json;
use std::path::{Path, PathBuf};

/// A finished fit: the outcome, its trials and the summary.
pub struct FitRun {
    /// What the fit found.
    pub outcome: FitOutcome,
    /// The trials fitted, their problems at the fitted weights.
    pub trials: Vec<Trial>,
    /// The run's `summary.json`.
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
    Summary::new(&sc.name, "fit", status)
        .with_objective(Some(o.cost))
        .with_iterations(o.iterations)
        .with_seconds(o.seconds)
        .with_message(message)
        .with_metrics(metrics(o))
        .with_timing(timing)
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

/// A weight counts as identifiable in the synthetic check when the standard
/// error of its `ln w` that the stated noise predicts at the truth is below
/// this: the 15 % bar with noise is then three standard errors. Decided before
/// any fit is run (docs/ioc.md); without noise the same set is held to 5 %.
pub const IDENTIFIABLE_SE: f64 = 0.05;

/// The synthetic check's bar without noise: the largest relative error of an
/// identifiable weight.
pub const BAR_NOISE_FREE: f64 = 0.05;
/// The synthetic check's bar with the stated noise.
pub const BAR_NOISY: f64 = 0.15;

/// The standard errors of `ln w` that the stated noise predicts for a fit at
/// the truth: the noise-free trial solved at the true weights gives the
/// Jacobian, the noise its rows' deviations ([`super::ioc::row_noise`]).
fn predicted_errors(
    sc: &Scenario,
    spec: &FitSpec,
    trial: &mut Trial,
    truth: &[(String, f64)],
    noise: [f64; 2],
) -> Result<Vec<f64>> {
    use crate::solvers::bounded_lm::Residuals;
    let ddp = sc
        .ddp()
        .ok_or_else(|| Error::input(sc.path.display().to_string(), "no [ddp] table"))?;
    let settings =
        crate::strategies::continuation::lower_settings(&crate::methods::ddp::settings(ddp));
    let data = super::ioc::DataWeights {
        com: spec.com_weight,
        angles: spec.angle_weight,
    };
    let logw: Vec<f64> = spec
        .identify
        .iter()
        .map(|n| {
            truth.iter().find(|(k, _)| k == n).map_or_else(
                || {
                    crate::strategies::continuation::get_weight(
                        &trial.setup.problem,
                        n,
                        trial.w_body,
                    )
                    .unwrap_or(1.0)
                },
                |(_, v)| *v,
            )
        })
        .map(f64::ln)
        .collect();
    let sd = super::ioc::row_noise(trial, data, noise);
    let tick = || {};
    let mut fp = super::ioc::FitProblem::new(
        std::slice::from_mut(trial),
        spec.identify.clone(),
        data,
        settings,
        &tick,
    );
    let (_, jac) = fp.evaluate(&logw).map_err(Error::Numerical)?;
    drop(fp);
    let n = spec.identify.len();
    Ok(crate::solvers::bounded_lm::predicted_standard_errors(
        &jac, n, &sd,
    ))
}

/// One synthetic fit of trial `t`, from the template (or `start_factor` ×
/// truth).
fn synthetic_fit(
    sc: &Scenario,
    spec: &FitSpec,
    truth: &[(String, f64)],
    mut t: Trial,
    progress: &dyn Progress,
) -> Result<(FitOutcome, Vec<Trial>)> {
    let syn = spec.synthetic.as_ref().expect("a synthetic spec");
    if let Some(f) = syn.start_factor {
        for (n, v) in truth {
            crate::strategies::continuation::set_weight(&mut t.setup.problem, n, v * f, t.w_body);
        }
    }
    let mut trials = vec![t];
    let o = fit(sc, &mut trials, spec, progress)?;
    Ok((o, trials))
}

/// Forwards a fit's ticks to the check's one progress bar and keeps the
/// parallel fits from restarting it.
struct Ticks<'a>(&'a dyn Progress);
impl Progress for Ticks<'_> {
    fn advance(&self) {
        self.0.advance();
    }
}

/// What the synthetic check knows of one true weight set before fitting it.
struct SetPlan {
    set: std::collections::BTreeMap<String, f64>,
    truth: Vec<(String, f64)>,
    /// The recordings to fit: noise-free, then with the stated noise.
    trials: Vec<Trial>,
    /// Standard errors of `ln w` the stated noise predicts at the truth.
    se: Vec<f64>,
    /// Whether each identified weight counts: without noise when the data
    /// determine it at all (a finite predicted error), with noise when its
    /// predicted error is below [`IDENTIFIABLE_SE`].
    identifiable: [Vec<bool>; 2],
}

fn plan_set(
    sc: &Scenario,
    spec: &FitSpec,
    set: &std::collections::BTreeMap<String, f64>,
    seed: u64,
    runs: &[[f64; 2]],
    noise: [f64; 2],
) -> Result<SetPlan> {
    let truth: Vec<(String, f64)> = set.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let (trials, u_truth) = super::ioc_data::synthetic_trials(sc, spec, &truth, runs, seed)?;
    // the noise-free recording, warm-started at the truth's optimum
    let mut clean = super::ioc_data::copy_trial(&trials[0]);
    clean.setup.u0 = u_truth;
    // the deviations only scale the errors: a unit noise where none is stated
    let sd = if noise.iter().any(|v| *v > 0.0) {
        noise
    } else {
        [1e-3, 1e-3]
    };
    let se = predicted_errors(sc, spec, &mut clean, &truth, sd)?;
    let known = |n: &String| set.contains_key(n);
    let free = spec
        .identify
        .iter()
        .zip(&se)
        .map(|(n, s)| known(n) && s.is_finite())
        .collect();
    let noisy = spec
        .identify
        .iter()
        .zip(&se)
        .map(|(n, s)| known(n) && *s < IDENTIFIABLE_SE)
        .collect();
    Ok(SetPlan {
        set: set.clone(),
        truth,
        trials,
        se,
        identifiable: [free, noisy],
    })
}

/// The named values of the identified weights as a JSON object.
fn named(spec: &FitSpec, f: &dyn Fn(usize) -> serde_json::Value) -> serde_json::Value {
    serde_json::Value::Object(
        spec.identify
            .iter()
            .enumerate()
            .map(|(k, n)| (n.clone(), f(k)))
            .collect(),
    )
}

/// One row of `metrics.synthetic_sets`, by key.
type SetRow = serde_json::Map<String, serde_json::Value>;

/// The labels of the synthetic check's two recordings, noise-free and noisy.
const RUN_LABELS: [&str; 2] = ["noise_free", "noisy"];

/// The synthetic check of `[fit.synthetic]`: for every true weight set, the
/// weights the data identify (predicted at the truth), then a fit of a
/// noise-free recording and, when noise is given, of a noisy one, all in
/// parallel; the relative error of every identifiable weight against the bars
/// (5 % without noise, 15 % with), as checks.
pub fn run_synthetic(sc: &Scenario, progress: &dyn Progress) -> Result<FitRun> {
    let spec = spec_of(sc)?;
    let file = sc.path.display().to_string();
    let syn = spec
        .synthetic
        .as_ref()
        .ok_or_else(|| Error::input(&file, "no recordings (--recorded) and no [fit.synthetic]"))?;
    if syn.truth.is_empty() {
        return Err(Error::input(&file, "fit.synthetic.truth is empty"));
    }
    let noise = [syn.noise_com, syn.noise_angle];
    let noisy = noise.iter().any(|v| *v > 0.0);
    let runs: Vec<[f64; 2]> = if noisy {
        vec![[0.0; 2], noise]
    } else {
        vec![[0.0; 2]]
    };
    let (plans, index, fits) = synthetic_fits(sc, spec, &runs, noise, progress)?;
    let mut rows = set_rows(spec, &plans, runs.len());
    let (worst, statuses) = score_fits(spec, &plans, &index, &fits, &mut rows);
    let (outcome, trials) = fits.into_iter().last().expect("at least one fit");
    let mut summary = summary(sc, &outcome);
    synthetic_metrics(&mut summary.metrics, &rows, worst, noisy);
    if let Some(s) = statuses.iter().find(|s| **s != Status::Converged) {
        summary.status = *s;
    }
    let mut checks = vec![Check::at_most(
        "synthetic_recovery_noise_free",
        "largest relative error of an identifiable weight, noise-free recordings",
        worst[0],
        BAR_NOISE_FREE,
        "",
    )];
    if noisy {
        checks.push(Check::at_most(
            "synthetic_recovery_noisy",
            "largest relative error of an identifiable weight, recordings with the stated noise",
            worst[1],
            BAR_NOISY,
            "",
        ));
    }
    crate::outcome::checks::apply(&mut summary, checks);
    Ok(FitRun {
        outcome,
        trials,
        summary,
    })
}

/// Every true set's plan, and every recording's fit (all in parallel, in the
/// plans' order), with each fit's `(set, recording)` index.
#[allow(clippy::type_complexity)]
fn synthetic_fits(
    sc: &Scenario,
    spec: &FitSpec,
    runs: &[[f64; 2]],
    noise: [f64; 2],
    progress: &dyn Progress,
) -> Result<(
    Vec<SetPlan>,
    Vec<(usize, usize)>,
    Vec<(FitOutcome, Vec<Trial>)>,
)> {
    use rayon::prelude::*;
    let syn = spec.synthetic.as_ref().expect("a synthetic spec");
    let mut plans = syn
        .truth
        .par_iter()
        .enumerate()
        .map(|(i, set)| plan_set(sc, spec, set, syn.seed + i as u64, runs, noise))
        .collect::<Result<Vec<_>>>()?;
    let mut jobs: Vec<(usize, usize, Trial)> = vec![];
    for (i, p) in plans.iter_mut().enumerate() {
        for (r, t) in std::mem::take(&mut p.trials).into_iter().enumerate() {
            jobs.push((i, r, t));
        }
    }
    progress.start(
        (jobs.len() * (spec.max_iterations + 1)) as u64,
        "lower-level solves",
    );
    let ticks = Ticks(progress);
    let index: Vec<(usize, usize)> = jobs.iter().map(|(i, r, _)| (*i, *r)).collect();
    let fits = jobs
        .into_par_iter()
        .map(|(i, _, t)| synthetic_fit(sc, spec, &plans[i].truth, t, &ticks))
        .collect::<Result<Vec<_>>>()?;
    progress.finish();
    Ok((plans, index, fits))
}

/// Each true set's row before its fits: the truth, the predicted standard
/// errors and which weights count, per recording.
fn set_rows(spec: &FitSpec, plans: &[SetPlan], runs: usize) -> Vec<SetRow> {
    plans
        .iter()
        .map(|p| {
            let mut row = serde_json::Map::new();
            row.insert("weights_true".into(), json!(p.set));
            row.insert(
                "predicted_std_error_log".into(),
                named(spec, &|k| json!(p.se[k])),
            );
            for (r, l) in RUN_LABELS.iter().enumerate().take(runs) {
                let id = &p.identifiable[r];
                row.insert(format!("identifiable_{l}"), named(spec, &|k| json!(id[k])));
            }
            row
        })
        .collect()
}

/// Each fit's weights, relative errors, status and iterations put into its
/// set's row; returns the largest relative error of an identifiable weight per
/// recording (noise-free, noisy) and every fit's status.
fn score_fits(
    spec: &FitSpec,
    plans: &[SetPlan],
    index: &[(usize, usize)],
    fits: &[(FitOutcome, Vec<Trial>)],
    rows: &mut [SetRow],
) -> ([f64; 2], Vec<Status>) {
    let mut worst = [0.0f64; 2];
    let mut statuses = vec![];
    for (&(i, r), (o, _)) in index.iter().zip(fits) {
        let p = &plans[i];
        let rel: Vec<f64> = o
            .weights
            .iter()
            .map(|w| {
                p.set
                    .get(&w.name)
                    .map_or(f64::NAN, |v| (w.fitted - v).abs() / v)
            })
            .collect();
        let set_worst = rel
            .iter()
            .zip(&p.identifiable[r])
            .filter(|(_, id)| **id)
            .map(|(e, _)| *e)
            .fold(0.0f64, f64::max);
        worst[r] = worst[r].max(set_worst);
        let (st, _) = run_status(&o.status, &o.lower);
        statuses.push(st);
        let l = RUN_LABELS[r];
        let row = &mut rows[i];
        row.insert(
            format!("fitted_{l}"),
            named(spec, &|k| json!(o.weights[k].fitted)),
        );
        row.insert(
            format!("relative_error_{l}"),
            named(spec, &|k| json!(rel[k])),
        );
        row.insert(format!("max_relative_error_{l}"), json!(set_worst));
        row.insert(format!("status_{l}"), json!(st));
        row.insert(format!("upper_iterations_{l}"), json!(o.iterations));
    }
    (worst, statuses)
}

/// The synthetic check's metrics: the true and fitted weights of every set,
/// the largest relative errors, and the sets' rows.
fn synthetic_metrics(
    m: &mut serde_json::Map<String, serde_json::Value>,
    rows: &[SetRow],
    worst: [f64; 2],
    noisy: bool,
) {
    let pick = |key: &str| -> Vec<serde_json::Value> {
        rows.iter()
            .map(|s| s.get(key).cloned().unwrap_or_default())
            .collect()
    };
    m.insert("weights_true".into(), json!(pick("weights_true")));
    m.insert("weights_fitted".into(), json!(pick("fitted_noise_free")));
    m.insert("max_relative_error".into(), json!(worst[0]));
    if noisy {
        m.insert("weights_fitted_noisy".into(), json!(pick("fitted_noisy")));
        m.insert("max_relative_error_noisy".into(), json!(worst[1]));
    }
    m.insert("synthetic_sets".into(), json!(rows));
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
            "newton_steps": o.lower.newton_steps,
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
