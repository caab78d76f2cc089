//! Leave one subject out on an STS_SB-layout directory: the weights fitted on
//! every subject but one, then that one predicted from mass, height, sex and
//! the measured start only; beside the baseline of the mean of the other
//! subjects' measured paths (docs/validation.md).

use super::ioc::Trial;
use super::ioc_fit::fit;
use crate::error::{Error, Result};
use crate::io::scenario::Scenario;
use crate::outcome::Progress;
use crate::solvers::ddp::OptimalControlProblem;
use std::path::Path;

/// One subject predicted with the weights of the others.
#[derive(Clone, Debug)]
pub struct LosoRow {
    /// The subject left out and predicted.
    pub subject: String,
    /// The rising strategy of the trial (`natural`, `momentum_transfer`, …).
    pub strategy: String,
    /// Whether the fit on the others converged and the prediction solved.
    pub fit_status: String,
    /// RMS distance of the predicted CoM path from the measured one (m).
    pub predicted_rms_m: f64,
    /// The same distance of the baseline, the mean of the other subjects'
    /// measured paths (m).
    pub baseline_rms_m: f64,
    /// The weights fitted on the others.
    pub weights: Vec<(String, f64)>,
}

/// RMS CoM distance between a trial's target and the CoM of a solution.
fn rms_of(t: &Trial, x: &[f64]) -> f64 {
    let p = &t.setup.problem;
    let (nx, nq, n) = (p.state_dim(), p.nq(), p.knots());
    let Some(c) = &t.target.com else {
        return f64::NAN;
    };
    let mut s = p.scratch::<f64>();
    let com: Vec<[f64; 2]> = (0..=n)
        .map(|k| p.com(&mut s, &x[k * nx..k * nx + nq]))
        .collect();
    let se: f64 = t
        .target
        .s
        .iter()
        .zip(c)
        .map(|(&si, m)| {
            let tt = (si * n as f64).clamp(0.0, n as f64);
            let k = (tt.floor() as usize).min(n - 1);
            let w = tt - k as f64;
            let px = (1.0 - w) * com[k][0] + w * com[k + 1][0];
            let py = (1.0 - w) * com[k][1] + w * com[k + 1][1];
            (px - m[0]).powi(2) + (py - m[1]).powi(2)
        })
        .sum();
    (se / t.target.s.len() as f64).sqrt()
}

/// The leave-one-subject-out table of the scenario's `[fit]` strategy.
pub fn leave_one_out(sc: &Scenario, dir: &Path, progress: &dyn Progress) -> Result<Vec<LosoRow>> {
    let spec = sc
        .fit
        .as_ref()
        .ok_or_else(|| Error::input(sc.path.display().to_string(), "no [fit] table"))?;
    let subjects = super::validate::read_subjects(dir)?;
    let mut cases = vec![];
    for sub in &subjects {
        if let Some(p) = super::validate::read_path(dir, &sub.id, &spec.strategy)? {
            cases.push((sub.clone(), p));
        }
    }
    let m = spec.samples - 1;
    let mut rows = vec![];
    for i in 0..cases.len() {
        let mut trials = cases
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, (s, p))| super::ioc_data::subject_trial(sc, s, p, spec))
            .collect::<Result<Vec<_>>>()?;
        let o = fit(sc, &mut trials, spec, progress)?;
        let (status, _) = super::ioc_fit::run_status(&o.status, &o.lower);
        let mut me = super::ioc_data::subject_trial(sc, &cases[i].0, &cases[i].1, spec)?;
        let weights: Vec<(String, f64)> = o
            .weights
            .iter()
            .map(|w| (w.name.clone(), w.fitted))
            .collect();
        let settings =
            crate::strategies::continuation::lower_settings(&crate::methods::ddp::settings(
                sc.ddp()
                    .ok_or_else(|| Error::input(sc.path.display().to_string(), "no [ddp]"))?,
            ));
        // solved and polished as the fit's lower level is, and reached as the
        // fit reaches its weights: from the template's by short steps
        let (x0, u0) = (me.setup.x0.clone(), me.setup.u0.clone());
        let solved = crate::strategies::continuation::solve_by_continuation(
            &mut me.setup.problem,
            (&x0, &u0),
            me.w_body,
            &weights,
            &settings,
        )
        .map(|(sol, pol, _)| (sol, pol));
        let why = solved.as_ref().err().cloned();
        let predicted_rms_m = solved.map_or(f64::NAN, |(sol, _)| rms_of(&me, &sol.x));
        // the baseline in the data frame: the mean of the others' measured paths
        let others: Vec<_> = (0..cases.len())
            .filter(|j| *j != i)
            .map(|j| cases[j].1.on(m))
            .collect();
        let mine = cases[i].1.on(m);
        let mut se = 0.0;
        for k in 0..=m {
            let n = others.len() as f64;
            let bx = others.iter().map(|p| p.x[k]).sum::<f64>() / n;
            let by = others.iter().map(|p| p.y[k]).sum::<f64>() / n;
            se += (bx - mine.x[k]).powi(2) + (by - mine.y[k]).powi(2);
        }
        rows.push(LosoRow {
            subject: cases[i].0.id.clone(),
            strategy: spec.strategy.clone(),
            fit_status: format!(
                "{}{}",
                serde_json::to_value(status)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                match &why {
                    None => String::new(),
                    Some(e) => format!(" (prediction failed: {e})"),
                }
            ),
            predicted_rms_m,
            baseline_rms_m: (se / (m + 1) as f64).sqrt(),
            weights,
        });
    }
    Ok(rows)
}

/// The rows as a Markdown table with the means.
pub fn rows_markdown(rows: &[LosoRow]) -> String {
    let mut s = String::from(
        "| subject | strategy | fit on the others | predicted CoM RMS (m) | mean-of-others RMS (m) |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:.4} | {:.4} |\n",
            r.subject, r.strategy, r.fit_status, r.predicted_rms_m, r.baseline_rms_m
        );
    }
    let mean = |f: fn(&LosoRow) -> f64| {
        let v: Vec<f64> = rows.iter().map(f).filter(|v| v.is_finite()).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    s += &format!(
        "| mean | | | {:.4} | {:.4} |\n",
        mean(|r| r.predicted_rms_m),
        mean(|r| r.baseline_rms_m)
    );
    s
}

/// The rows as CSV, with the weights fitted on the others.
pub fn rows_csv(rows: &[LosoRow]) -> String {
    let names: Vec<String> = rows
        .first()
        .map(|r| r.weights.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default();
    let mut s = format!(
        "subject,strategy,fit_status,predicted_rms_m,baseline_rms_m,{}\n",
        names.join(",")
    );
    for r in rows {
        let w: Vec<String> = r.weights.iter().map(|(_, v)| format!("{v:e}")).collect();
        s += &format!(
            "{},{},{},{},{},{}\n",
            r.subject,
            r.strategy,
            r.fit_status,
            r.predicted_rms_m,
            r.baseline_rms_m,
            w.join(",")
        );
    }
    s
}
