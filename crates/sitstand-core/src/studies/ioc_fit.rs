//! The fit of studies::ioc end to end: the boxes and the start, the bounded
//! Levenberg-Marquardt upper level, identifiability, and what a fit reports.

use super::ioc::{DataWeights, FitProblem, LowerStats, Trial};
use crate::error::{Error, Result};
use crate::io::scenario::{FitSpec, Scenario};
use crate::outcome::Progress;
use crate::solvers::bounded_lm::{self, LmSettings, LmStatus};
use crate::solvers::ddp::{DdpSolution, OptimalControlProblem};
use crate::strategies::continuation::{get_weight, lower_settings};
use serde::Serialize;

/// One identified weight.
#[derive(Clone, Debug, Serialize)]
pub struct FittedWeight {
    /// The weight's name ([`super::ioc::WEIGHT_NAMES`]).
    pub name: String,
    /// The template's value, where the fit started unless told otherwise.
    pub start: f64,
    /// The value the fit ended at.
    pub fitted: f64,
    /// The box's lower end.
    pub lower: f64,
    /// The box's upper end.
    pub upper: f64,
    /// Standard error of `ln w` (≈ the relative standard error of `w`);
    /// infinite where the data do not determine it.
    pub std_error_log: f64,
    /// The fitted value lies on the box (within 10⁻⁶ in `ln w`).
    pub at_bound: bool,
    /// Relative standard error below 0.3, finite, and not at a bound.
    pub identified: bool,
}

/// One trial's fit error.
#[derive(Clone, Debug, Serialize)]
pub struct TrialFit {
    /// The trial's name.
    pub trial: String,
    /// Whether the lower level solved it at the fitted weights.
    pub solved: bool,
    /// RMS of the CoM distance (m) and of the joint angles (deg) at the samples,
    /// NaN where the trial has none.
    pub com_rms_m: f64,
    /// RMS of the joint angles' errors (deg), NaN without recorded angles.
    pub angle_rms_deg: f64,
    /// DDP iterations of its last solve.
    pub ddp_iterations: usize,
    /// Predicted CoM and angles at the samples (model frame).
    #[serde(skip)]
    pub predicted_com: Vec<[f64; 2]>,
    /// Predicted joint angles at the samples (rad), one row per sample.
    #[serde(skip)]
    pub predicted_angles: Vec<Vec<f64>>,
}

/// What a fit found.
#[derive(Clone, Debug)]
pub struct FitOutcome {
    /// How the upper level (bounded Levenberg-Marquardt) ended.
    pub status: LmStatus,
    /// Every identified weight, in `identify`'s order.
    pub weights: Vec<FittedWeight>,
    /// The weight held fixed to set the scale, and its value.
    pub reference: (String, f64),
    /// Condition number of the residuals' Jacobian at the end (NaN without one).
    pub condition: f64,
    /// The upper level's cost at the end: half the weighted sum of squares.
    pub cost: f64,
    /// Accepted upper-level steps.
    pub iterations: usize,
    /// Evaluations of every trial's residuals (each a lower-level solve per trial).
    pub evaluations: usize,
    /// Each trial's fit error at the end.
    pub trials: Vec<TrialFit>,
    /// The lower level's solves over the whole fit.
    pub lower: LowerStats,
    /// Wall-clock time of the fit (s).
    pub seconds: f64,
}

/// The start and box of each identified weight, in `ln w`.
fn start_and_box(
    trial: &Trial,
    spec: &FitSpec,
    file: &str,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut x0 = vec![];
    let mut lo = vec![];
    let mut hi = vec![];
    for name in &spec.identify {
        let w = get_weight(&trial.setup.problem, name, trial.w_body).unwrap_or(f64::NAN);
        let (l, h) = match spec.bounds.get(name) {
            Some(b) => (b[0], b[1]),
            None if w > 0.0 => (1e-2 * w, 1e2 * w),
            None => {
                return Err(Error::input(
                    format!("{file}: fit.identify"),
                    format!("`{name}` is {w} in the template: give fit.bounds.{name}"),
                ));
            }
        };
        let start = if w > 0.0 {
            w.clamp(l, h)
        } else {
            (l * h).sqrt()
        };
        x0.push(start.ln());
        lo.push(l.ln());
        hi.push(h.ln());
    }
    Ok((x0, lo, hi))
}

/// Fit error and predictions of each trial from its accepted solution.
fn trial_fits(trials: &[Trial], sols: &[Option<DdpSolution>]) -> Vec<TrialFit> {
    trials
        .iter()
        .zip(sols)
        .map(|(t, sol)| {
            let p = &t.setup.problem;
            let (nx, nq, n) = (p.state_dim(), p.nq(), p.knots());
            let Some(sol) = sol else {
                return TrialFit {
                    trial: t.name.clone(),
                    solved: false,
                    com_rms_m: f64::NAN,
                    angle_rms_deg: f64::NAN,
                    ddp_iterations: 0,
                    predicted_com: vec![],
                    predicted_angles: vec![],
                };
            };
            let mut s = p.scratch::<f64>();
            let at = |si: f64, f: &mut dyn FnMut(usize) -> Vec<f64>| -> Vec<f64> {
                let tt = (si * n as f64).clamp(0.0, n as f64);
                let k = (tt.floor() as usize).min(n - 1);
                let w = tt - k as f64;
                let (a, b) = (f(k), f(k + 1));
                a.iter()
                    .zip(&b)
                    .map(|(a, b)| (1.0 - w) * a + w * b)
                    .collect()
            };
            let com: Vec<[f64; 2]> = t
                .target
                .s
                .iter()
                .map(|&si| {
                    let c = at(si, &mut |k| {
                        p.com(&mut s, &sol.x[k * nx..k * nx + nq]).to_vec()
                    });
                    [c[0], c[1]]
                })
                .collect();
            let ang: Vec<Vec<f64>> = t
                .target
                .s
                .iter()
                .map(|&si| at(si, &mut |k| sol.x[k * nx..k * nx + nq].to_vec()))
                .collect();
            let m = t.target.s.len() as f64;
            let com_rms_m = t.target.com.as_ref().map_or(f64::NAN, |c| {
                (c.iter()
                    .zip(&com)
                    .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
                    .sum::<f64>()
                    / m)
                    .sqrt()
            });
            let angle_rms_deg = t.target.angles.as_ref().map_or(f64::NAN, |a| {
                let se: f64 = a
                    .iter()
                    .zip(&ang)
                    .map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).powi(2)).sum::<f64>())
                    .sum();
                (se / (m * nq as f64)).sqrt().to_degrees()
            });
            TrialFit {
                trial: t.name.clone(),
                solved: true,
                com_rms_m,
                angle_rms_deg,
                ddp_iterations: sol.iterations,
                predicted_com: com,
                predicted_angles: ang,
            }
        })
        .collect()
}

/// Fits the weights `spec.identify` to the trials (which share the template's
/// weights). `progress` counts the lower-level solves and shows each accepted
/// upper-level iterate.
pub(crate) fn fit(
    scenario: &Scenario,
    trials: &mut [Trial],
    spec: &FitSpec,
    progress: &dyn Progress,
) -> Result<FitOutcome> {
    let start_time = std::time::Instant::now();
    let file = scenario.path.display().to_string();
    let first = trials
        .first()
        .ok_or_else(|| Error::input(&file, "no recorded trial to fit"))?;
    let (x0, lo, hi) = start_and_box(first, spec, &file)?;
    let reference = (
        spec.reference.clone(),
        get_weight(&first.setup.problem, &spec.reference, first.w_body).unwrap_or(f64::NAN),
    );
    let ddp = scenario
        .ddp()
        .ok_or_else(|| Error::input(&file, "no [ddp] table"))?;
    let settings = lower_settings(&crate::methods::ddp::settings(ddp));
    let data = DataWeights {
        com: spec.com_weight,
        angles: spec.angle_weight,
    };
    let lm = lm_settings(spec);
    progress.start(
        (trials.len() * (spec.max_iterations + 1)) as u64,
        "lower-level solves",
    );
    let tick = || progress.advance();
    let names = spec.identify.clone();
    let mut fp = FitProblem::new(trials, names.clone(), data, settings, &tick);
    let observer = |it: &bounded_lm::LmIterate| {
        let w: Vec<String> = names
            .iter()
            .zip(&it.p)
            .map(|(n, v)| format!("{n} {:.4e}", v.exp()))
            .collect();
        progress.message(&format!(
            "fit iteration {}: cost {:.6e}, λ {:.1e}: {}",
            it.iteration,
            it.cost,
            it.lambda,
            w.join(", ")
        ));
    };
    let res = bounded_lm::minimise(&mut fp, &x0, &lo, &hi, &lm, &observer);
    let sols = fp.solutions();
    let lower = fp.stats.clone();
    drop(fp);
    progress.finish();
    let id = if res.residuals.is_empty() {
        None
    } else {
        Some(bounded_lm::identifiability(
            &res.residuals,
            &res.jacobian,
            names.len(),
        ))
    };
    let se: Vec<f64> = (0..names.len())
        .map(|i| id.as_ref().map_or(f64::INFINITY, |d| d.standard_errors[i]))
        .collect();
    let weights = fitted_weights(&names, &res.p, (&x0, &lo, &hi), &se);
    Ok(FitOutcome {
        status: res.status,
        weights,
        reference,
        condition: id.as_ref().map_or(f64::NAN, |d| d.condition),
        cost: res.cost,
        iterations: res.iterations,
        evaluations: res.evaluations,
        trials: trial_fits(trials, &sols),
        lower,
        seconds: start_time.elapsed().as_secs_f64(),
    })
}

/// The upper level's Levenberg-Marquardt settings: the scenario's iteration
/// limit, at most eight rejections in a row, steps of at most 0.5 in `ln w`.
fn lm_settings(spec: &FitSpec) -> LmSettings {
    LmSettings {
        max_iterations: spec.max_iterations,
        // each rejected step is a solve of every trial; eight in a row shorten
        // the step 4⁸ ≈ 6·10⁴ times: on the measured rises the stall took 20
        // (docs/validation.md), 120 of the fit's 132 solves
        max_rejections: 8,
        // a factor of e^0.5 ≈ 1.65 per weight and step: the Gauss-Newton steps
        // of the measured fits ran into the box's corners (Δ ln w ≈ 4.6), where
        // the warm-started solves took thousands of iterations and were rejected
        max_step: 0.5,
        ..LmSettings::default()
    }
}

/// Each identified weight at the fit's end `p` (in `ln w`), with its start and
/// box `(x0, lo, hi)` (in `ln w`) and its standard error `se` of `ln w`: at a
/// bound within 10⁻⁶, identified when the error is finite, below 0.3 and the
/// weight is not at a bound.
fn fitted_weights(
    names: &[String],
    p: &[f64],
    (x0, lo, hi): (&[f64], &[f64], &[f64]),
    se: &[f64],
) -> Vec<FittedWeight> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let se = se[i];
            let at_bound = (p[i] - lo[i]).abs() < 1e-6 || (hi[i] - p[i]).abs() < 1e-6;
            FittedWeight {
                name: n.clone(),
                start: x0[i].exp(),
                fitted: p[i].exp(),
                lower: lo[i].exp(),
                upper: hi[i].exp(),
                std_error_log: se,
                at_bound,
                identified: se.is_finite() && se < 0.3 && !at_bound,
            }
        })
        .collect()
}

/// A status of the upper level as a run's status, with why.
pub(crate) fn run_status(
    s: &LmStatus,
    lower: &LowerStats,
) -> (crate::outcome::Status, Option<String>) {
    use crate::outcome::Status;
    let lower_note = (lower.failures > 0).then(|| {
        format!(
            "{} of {} lower-level solves failed (last: {})",
            lower.failures,
            lower.solves,
            lower.last_failure.clone().unwrap_or_default()
        )
    });
    match s {
        LmStatus::Converged(_) => (Status::Converged, lower_note),
        LmStatus::Stalled => (
            Status::Converged,
            Some(
                lower_note.unwrap_or_else(|| {
                    "the upper level stalled: no step lowered the cost (the noise floor of the lower-level solves)".into()
                }),
            ),
        ),
        LmStatus::IterationLimit => (
            Status::IterationLimit,
            Some("the upper level reached fit.max_iterations".into()),
        ),
        LmStatus::EvaluationFailed(e) => (Status::NumericalFailure, Some(e.clone())),
    }
}

/// The fit's metrics for `summary.json`.
pub(crate) fn metrics(o: &FitOutcome) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::json;
    let mut m = serde_json::Map::new();
    let obj = |f: &dyn Fn(&FittedWeight) -> serde_json::Value| {
        serde_json::Value::Object(o.weights.iter().map(|w| (w.name.clone(), f(w))).collect())
    };
    m.insert("weights_fitted".into(), obj(&|w| json!(w.fitted)));
    m.insert("std_error_log".into(), obj(&|w| json!(w.std_error_log)));
    m.insert("identified".into(), obj(&|w| json!(w.identified)));
    m.insert(
        "reference".into(),
        json!({ o.reference.0.clone(): o.reference.1 }),
    );
    m.insert("condition_number".into(), json!(o.condition));
    m.insert("upper_cost".into(), json!(o.cost));
    m.insert("upper_evaluations".into(), json!(o.evaluations));
    m.insert("lower_solves".into(), json!(o.lower.solves));
    m.insert("lower_failures".into(), json!(o.lower.failures));
    m.insert("lower_ddp_iterations".into(), json!(o.lower.iterations));
    m.insert("lower_newton_steps".into(), json!(o.lower.newton_steps));
    let rms: Vec<f64> = o.trials.iter().map(|t| t.com_rms_m).collect();
    m.insert("com_rms_m".into(), json!(rms));
    let ok: Vec<f64> = rms.iter().copied().filter(|v| v.is_finite()).collect();
    if !ok.is_empty() {
        m.insert(
            "mean_com_rms_m".into(),
            json!(ok.iter().sum::<f64>() / ok.len() as f64),
        );
    }
    m
}
