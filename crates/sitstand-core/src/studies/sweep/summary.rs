//! The whole sweep run in parallel, and its cohort summary: `cohort.csv`,
//! `cohort.json`, `report.html` and `timing.json`.

use super::{CaseOutcome, CaseRow, Plan, remove_partial_cases, run_case};
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::model::ranges::ClinicalAngle;
use crate::outcome::{Progress, Status};
use rayon::prelude::*;
use std::path::Path;

/// What a sweep did.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// One row per case, in the plan's order.
    pub rows: Vec<CaseRow>,
    /// Cases run now.
    pub ran: usize,
    /// Cases found finished and not run again.
    pub skipped: usize,
    /// Wall-clock seconds of the whole sweep.
    pub seconds: f64,
}

/// Runs every case of `plan` not yet finished in `out`, in parallel (rayon), then
/// writes the cohort summary and `timing.json` ([`finish`]).
pub fn sweep(plan: &Plan, out: &Path, progress: &dyn Progress) -> Result<SweepOutcome> {
    crate::io::ensure_writable_dir(out)?;
    remove_partial_cases(out)?;
    let start = std::time::Instant::now();
    progress.start(plan.cases.len() as u64, "cases");
    let outcomes: Result<Vec<CaseOutcome>> = plan
        .cases
        .par_iter()
        .map(|c| {
            let o = run_case(c, out);
            progress.advance();
            o
        })
        .collect();
    progress.finish();
    let engine = match rayon::current_num_threads() {
        1 => "rayon, 1 thread".to_string(),
        n => format!("rayon, {n} threads"),
    };
    finish(
        out,
        plan,
        &outcomes?,
        start.elapsed().as_secs_f64(),
        &engine,
    )
}

/// Writes the cohort summary ([`write_cohort`]) of the cases' outcomes (in the
/// plan's order) and `timing.json`: wall-clock times, `engine` (what ran the
/// cases), and how many cases were run now and found finished.
pub fn finish(
    out: &Path,
    plan: &Plan,
    outcomes: &[CaseOutcome],
    seconds: f64,
    engine: &str,
) -> Result<SweepOutcome> {
    if outcomes.len() != plan.cases.len()
        || plan
            .cases
            .iter()
            .zip(outcomes)
            .any(|(c, o)| c.id != o.row.id)
    {
        return Err(Error::input(
            out.display().to_string(),
            "the outcomes are not those of the plan's cases, in its order",
        ));
    }
    let rows: Vec<CaseRow> = outcomes.iter().map(|o| o.row.clone()).collect();
    write_cohort(out, plan, &rows)?;
    let ran = outcomes.iter().filter(|o| o.ran).count();
    let per_case: serde_json::Map<String, serde_json::Value> = outcomes
        .iter()
        .filter(|o| o.ran)
        .map(|o| (o.row.id.clone(), o.seconds.into()))
        .collect();
    let timing = serde_json::json!({
        "engine": engine,
        "cases": plan.cases.len(),
        "cases_run": ran,
        "cases_skipped": plan.cases.len() - ran,
        "wall_seconds": seconds,
        "cases_run_per_second": if seconds > 0.0 { ran as f64 / seconds } else { 0.0 },
        "case_seconds": per_case,
    });
    let timing = serde_json::to_string_pretty(&timing).expect("timing JSON");
    write_atomic(&out.join("timing.json"), timing.as_bytes())?;
    Ok(SweepOutcome {
        rows,
        ran,
        skipped: plan.cases.len() - ran,
        seconds,
    })
}

/// `cohort.csv` text: one row per case.
pub fn cohort_csv(rows: &[CaseRow]) -> String {
    let joints = rows.first().map_or(&[][..], |r| &r.joints[..]);
    let mut head: Vec<String> = [
        "id",
        "subject",
        "impairment",
        "variant",
        "mass",
        "height",
        "sex",
        "status",
        "objective",
        "iterations",
        "duration_s",
    ]
    .map(String::from)
    .to_vec();
    head.extend(joints.iter().map(|j| format!("peak_abs_tau_{j}_Nm")));
    head.push("peak_assist_force_N".into());
    // the clinical angles the joints have (a precaution's angle in the table)
    let angles: Vec<(usize, ClinicalAngle)> = joints
        .iter()
        .enumerate()
        .filter_map(|(j, n)| Some((j, ClinicalAngle::of(n)?)))
        .collect();
    head.extend(
        angles
            .iter()
            .map(|(_, a)| format!("peak_{}_deg", a.name.replace(' ', "_"))),
    );
    head.extend(["seat_off_s", "balance_margin_m", "failed_checks", "design"].map(String::from));
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(&head).expect("CSV to memory");
    let num = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for r in rows {
        let mut rec = vec![
            r.id.clone(),
            r.subject.clone(),
            r.impairment.clone(),
            r.variant.clone(),
            r.mass.to_string(),
            r.height.to_string(),
            r.sex.clone(),
            r.status.clone(),
            num(r.objective),
            r.iterations.to_string(),
            num(r.duration_s),
        ];
        for j in joints {
            let k = r.joints.iter().position(|n| n == j);
            rec.push(num(k.and_then(|k| r.peak_abs_tau_nm[k])));
        }
        rec.push(num(r.peak_assist_force_n));
        for (j, _) in &angles {
            let k = r.joints.iter().position(|n| *n == joints[*j]);
            rec.push(num(
                k.and_then(|k| r.peak_angle_deg.get(k).copied().flatten())
            ));
        }
        rec.push(num(r.seat_off_s));
        rec.push(num(r.balance_margin_m));
        rec.push(r.failed_checks.join(" "));
        rec.push(r.design.clone());
        w.write_record(&rec).expect("CSV to memory");
    }
    String::from_utf8(w.into_inner().expect("CSV to memory")).expect("UTF-8")
}

/// Writes `cohort.csv`, `cohort.json` and the cohort report `report.html` into `out`.
pub fn write_cohort(out: &Path, plan: &Plan, rows: &[CaseRow]) -> Result<()> {
    let file_name = |p: &str| {
        Path::new(p)
            .file_name()
            .map_or(p.to_string(), |n| n.to_string_lossy().into_owned())
    };
    let json = serde_json::json!({
        "template": file_name(&plan.template.display().to_string()),
        "cohort": file_name(&plan.cohort),
        "cases": rows,
        "statuses": status_counts(rows),
    });
    write_atomic(&out.join("cohort.csv"), cohort_csv(rows).as_bytes())?;
    let json = serde_json::to_string_pretty(&json).expect("cohort JSON");
    write_atomic(&out.join("cohort.json"), json.as_bytes())?;
    let html = super::cohort_report::html(rows);
    write_atomic(&out.join("report.html"), html.as_bytes())
}

/// How many cases ended with each status, by variant (in the rows' order).
fn status_counts(rows: &[CaseRow]) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for r in rows {
        let v = out
            .entry(r.variant.clone())
            .or_insert_with(|| serde_json::json!({}));
        let n = v[r.status.as_str()].as_u64().unwrap_or(0);
        v[r.status.as_str()] = (n + 1).into();
    }
    out.into()
}

/// Whether a row's run produced an answer (its numbers are a motion).
pub fn answered(r: &CaseRow) -> bool {
    [
        Status::Converged,
        Status::Completed,
        Status::ConvergedWithWarnings,
        Status::CompletedWithWarnings,
    ]
    .iter()
    .any(|s| {
        serde_json::to_value(s)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            == Some(r.status.clone())
    })
}
