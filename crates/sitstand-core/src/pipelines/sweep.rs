//! Cohort sweeps: one template scenario run for every subject of a cohort table ×
//! every impairment × every device variant (docs/sweep.md).
//!
//! A case's scenario is the template's TOML with, in this order, the impairment's
//! and the variant's overrides (`unset` paths removed, `set` tables merged key by
//! key), the subject's mass, height and sex, and the torque limits (per kilogram
//! from the impairment and the variant, then the subject's own columns, the most
//! specific last). It is written out as TOML text and parsed as any scenario, so a
//! case is checked as `sitstand run` checks a file, and its errors name the line of
//! its `scenario.toml`. Why text and not a patched [`Scenario`]: the overrides may
//! touch any key of any method, and the scenario's checks (ranges, model, `[[cost]]`
//! terms) stay in one place.
//!
//! Resume: a case is written into a temporary folder (`cases/.<id>.partial-<pid>`),
//! its marker `case.json` last, and the folder is renamed to `cases/<id>` in one
//! step. A folder `cases/<id>` with a `case.json` and the same `scenario.toml` as
//! the case now planned is finished and is not run again; anything else (a
//! partial folder, a case of an edited template) is run afresh. The cohort
//! summary is built from the markers, so an interrupted and resumed sweep writes
//! the same `cohort.csv` as an uninterrupted one. Wall-clock times go to
//! `timing.json` files only: every other file has the same bytes on any number of
//! threads.

use super::{Progress, RunResult, Status};
use crate::error::{Error, Result};
use crate::io::cohort::{self, Cohort, Subject};
use crate::io::line_at;
use crate::io::scenario::{MethodName, Scenario};
use crate::io::write_atomic;
use crate::model::anthropometry::Sex;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One device variant or impairment: overrides of the template.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub id: String,
    pub description: Option<String>,
    /// Tables merged into the template, key by key (a value replaces, a table merges).
    pub set: toml::Table,
    /// Dotted paths removed from the template first (`ddp.assist`).
    pub unset: Vec<String>,
    /// `(joint, N·m per kg of body mass)`: torque limits that scale with the subject.
    pub torque_limits_per_kg: Vec<(String, f64)>,
    /// `file:line` of its table, for errors.
    pub place: String,
}

impl Variant {
    /// The template as it is: no overrides.
    fn plain(id: &str) -> Variant {
        Variant {
            id: id.into(),
            description: None,
            set: toml::Table::new(),
            unset: vec![],
            torque_limits_per_kg: vec![],
            place: String::new(),
        }
    }

    /// The overrides in one line, for the cohort table's `design` column.
    fn design(&self) -> String {
        let mut parts: Vec<String> = self.unset.iter().map(|p| format!("-{p}")).collect();
        flatten("", &self.set, &mut parts);
        for (j, v) in &self.torque_limits_per_kg {
            parts.push(format!("torque_limits_per_kg.{j}={v}"));
        }
        parts.join("; ")
    }
}

fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(&key, sub, out),
            v => out.push(format!("{key}={v}")),
        }
    }
}

/// The variants file: `[[variant]]` and `[[impairment]]` tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Variants {
    pub variants: Vec<Variant>,
    pub impairments: Vec<Variant>,
}

impl Default for Variants {
    /// The template alone: one variant `template`, one impairment `none`.
    fn default() -> Self {
        Variants {
            variants: vec![Variant::plain("template")],
            impairments: vec![Variant::plain("none")],
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariants {
    #[serde(default)]
    variant: Vec<toml::Spanned<RawVariant>>,
    #[serde(default)]
    impairment: Vec<toml::Spanned<RawVariant>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariant {
    id: String,
    description: Option<String>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    unset: Vec<String>,
    #[serde(default)]
    torque_limits_per_kg: toml::Table,
}

impl Variants {
    pub fn load(path: &Path) -> Result<Variants> {
        Self::parse(&crate::io::read_text(path)?, &path.display().to_string())
    }

    /// Parses a variants file; `file` names it in errors. A file without
    /// `[[variant]]` (or `[[impairment]]`) tables has the template's one.
    pub fn parse(src: &str, file: &str) -> Result<Variants> {
        let raw: RawVariants = toml::from_str(src).map_err(|e| {
            let line = e.span().map_or(1, |s| line_at(src, s.start));
            // the key written on that line names the field (toml keeps its path private)
            let text = src.lines().nth(line - 1).unwrap_or("").trim();
            let field = match text.split_once('=') {
                Some((k, _)) => k.trim().to_string(),
                None => text.trim_matches(['[', ']']).to_string(),
            };
            Error::input(
                format!("{file}:{line}: {field}"),
                e.message().trim().replace('\n', " "),
            )
        })?;
        let list = |raw: Vec<toml::Spanned<RawVariant>>, what: &str| -> Result<Vec<Variant>> {
            let mut out: Vec<Variant> = vec![];
            for r in raw {
                let place = format!("{file}:{}", line_at(src, r.span().start));
                let r = r.into_inner();
                if !cohort::is_id(&r.id) {
                    return Err(Error::input(
                        format!("{place}: {what}.id"),
                        format!("`{}` is not an id: 1-64 letters, digits, `_` or `-`", r.id),
                    ));
                }
                if out.iter().any(|v| v.id == r.id) {
                    return Err(Error::input(
                        format!("{place}: {what}.id"),
                        format!("`{}` is given twice", r.id),
                    ));
                }
                let mut per_kg = vec![];
                for (j, v) in &r.torque_limits_per_kg {
                    let x = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                    match x {
                        Some(x) if (0.0..=100.0).contains(&x) => per_kg.push((j.clone(), x)),
                        _ => {
                            return Err(Error::input(
                                format!("{place}: {what}.torque_limits_per_kg.{j}"),
                                format!("{v} is not a number between 0 and 100 N·m/kg"),
                            ));
                        }
                    }
                }
                out.push(Variant {
                    id: r.id,
                    description: r.description,
                    set: r.set,
                    unset: r.unset,
                    torque_limits_per_kg: per_kg,
                    place,
                });
            }
            Ok(out)
        };
        let mut v = Variants {
            variants: list(raw.variant, "variant")?,
            impairments: list(raw.impairment, "impairment")?,
        };
        let plain = Variants::default();
        if v.variants.is_empty() {
            v.variants = plain.variants;
        }
        if v.impairments.is_empty() {
            v.impairments = plain.impairments;
        }
        Ok(v)
    }
}

/// One case of a sweep: a subject under an impairment with a variant. Serialisable,
/// so that another process (a Dask worker) can run it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// `<subject>.<impairment>.<variant>`: the case's folder under `cases/`.
    pub id: String,
    pub subject: Subject,
    pub impairment: String,
    pub variant: String,
    /// The case's scenario, TOML text.
    pub scenario: String,
    /// The overrides in one line (impairment, then variant).
    pub design: String,
    /// The model's joint names (the peak-torque columns).
    pub joints: Vec<String>,
}

/// Every case of a sweep, in order: subjects (in the cohort's order) × impairments
/// × variants.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plan {
    pub template: PathBuf,
    pub cohort: String,
    pub cases: Vec<Case>,
}

/// The table at dotted `path` in `doc`, made when absent.
fn table_at<'a>(doc: &'a mut toml::Table, path: &[&str]) -> Option<&'a mut toml::Table> {
    let mut t = doc;
    for k in path {
        t = t
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()?;
    }
    Some(t)
}

/// `set` merged into `doc`: tables key by key, any other value replaced.
fn merge(doc: &mut toml::Table, set: &toml::Table) {
    for (k, v) in set {
        match (doc.get_mut(k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge(d, s),
            _ => {
                doc.insert(k.clone(), v.clone());
            }
        }
    }
}

/// `path` removed from `doc`; whether it was there.
fn unset(doc: &mut toml::Table, path: &str) -> bool {
    let keys: Vec<&str> = path.split('.').collect();
    let (last, parents) = keys.split_last().expect("split gives one key");
    let mut t = doc;
    for k in parents {
        match t.get_mut(*k).and_then(|v| v.as_table_mut()) {
            Some(sub) => t = sub,
            None => return false,
        }
    }
    t.remove(*last).is_some()
}

/// Sets the torque limit of each `(joint, N·m)` in the method's table of `doc`.
/// `ddp`, `simulate` and `device` take one value per joint (the others keep the
/// template's value, or none); `standing3d` a table by coordinate name.
fn set_torque_limits(
    doc: &mut toml::Table,
    method: MethodName,
    joints: &[String],
    limits: &[(String, f64, String)],
) -> Result<()> {
    if limits.is_empty() {
        return Ok(());
    }
    let m = method.name();
    let none = match method {
        // the ddp ranges stop at 1e10: 1e9 stands for no limit, as in the examples
        MethodName::Ddp => 1e9,
        MethodName::Simulate | MethodName::Device => f64::INFINITY,
        MethodName::Standing3d => 0.0,
        MethodName::Orthosis => {
            return Err(Error::input(
                limits[0].2.clone(),
                "the orthosis method has no torque limits",
            ));
        }
    };
    let t = table_at(doc, &[m])
        .ok_or_else(|| Error::input(limits[0].2.clone(), format!("[{m}] is not a table")))?;
    for (joint, value, place) in limits {
        let Some(j) = joints.iter().position(|n| n == joint) else {
            return Err(Error::input(
                place.clone(),
                format!(
                    "the model has no joint `{joint}` (joints: {})",
                    joints.join(", ")
                ),
            ));
        };
        if method == MethodName::Standing3d {
            let tl = t
                .entry("torque_limits")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(tl) = tl.as_table_mut() {
                tl.insert(joint.clone(), toml::Value::Float(*value));
            }
            continue;
        }
        let arr = t
            .entry("torque_limits")
            .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(none); joints.len()]));
        match arr.as_array_mut() {
            Some(a) if a.len() == joints.len() => a[j] = toml::Value::Float(*value),
            _ => {
                return Err(Error::input(
                    place.clone(),
                    format!(
                        "the template's {m}.torque_limits is not an array of {} values",
                        joints.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Plans a sweep: every case's scenario, each parsed and checked now, so that a
/// bad override or subject is an error before anything runs. `out` is the sweep's
/// folder (a case's errors name its `cases/<id>/scenario.toml`, written then).
pub fn plan(template: &Path, cohort: &Cohort, variants: &Variants, out: &Path) -> Result<Plan> {
    let text = crate::io::read_text(template)?;
    let file = template.display().to_string();
    let base = Scenario::parse(&text, template)?;
    let doc: toml::Table =
        toml::from_str(&text).map_err(|e| Error::input(&file, e.message().to_string()))?;
    if doc.get("subject").and_then(|s| s.get("preset")).is_some() {
        let line = crate::io::scenario::locate(&text, "subject", "preset").unwrap_or(1);
        return Err(Error::input(
            format!("{file}:{line}: subject.preset"),
            "a sweep's template builds its subject from mass, height and sex (a preset is one person): give `mass`, `height`, `sex` (the cohort's replace them)",
        ));
    }
    let method = base.method.kind();
    let mut triples = vec![];
    for s in &cohort.subjects {
        for imp in &variants.impairments {
            for var in &variants.variants {
                triples.push((s, imp, var));
            }
        }
    }
    // each case is parsed and its problem built (no solve): in parallel, for
    // cohorts of 10⁵; collect keeps the order, and the first error in it wins
    let cases: Vec<Result<Case>> = triples
        .par_iter()
        .map(|(s, imp, var)| case(&doc, method, s, imp, var, cohort, out))
        .collect();
    let cases = cases.into_iter().collect::<Result<Vec<Case>>>()?;
    Ok(Plan {
        template: template.to_path_buf(),
        cohort: cohort.file.clone(),
        cases,
    })
}

/// One case's scenario, parsed and checked.
fn case(
    template: &toml::Table,
    method: MethodName,
    s: &Subject,
    imp: &Variant,
    var: &Variant,
    cohort: &Cohort,
    out: &Path,
) -> Result<Case> {
    let id = format!("{}.{}.{}", s.id, imp.id, var.id);
    let mut doc = template.clone();
    for v in [imp, var] {
        for p in &v.unset {
            if !unset(&mut doc, p) {
                return Err(Error::input(
                    format!("{}: unset", v.place),
                    format!("`{p}` is not in the template"),
                ));
            }
        }
        merge(&mut doc, &v.set);
    }
    doc.insert("name".into(), toml::Value::String(id.clone()));
    let sex = match s.sex {
        Sex::Male => "male",
        Sex::Female => "female",
    };
    let body = [("mass", s.mass), ("height", s.height)];
    let mut tables = vec!["subject"];
    if method == MethodName::Standing3d {
        tables.push("standing3d");
    }
    for t in tables {
        let t = table_at(&mut doc, &[t])
            .ok_or_else(|| Error::input(cohort.file.clone(), format!("[{t}] is not a table")))?;
        for (k, v) in &body {
            t.insert(k.to_string(), toml::Value::Float(*v));
        }
        t.insert("sex".into(), toml::Value::String(sex.into()));
    }
    // the model's joints: the subject's body with the template's segment set
    let path = out.join("cases").join(&id).join("scenario.toml");
    let first = to_text(&doc, &id, &[]);
    let joints: Vec<String> = parse_case(&first, &path)?
        .human
        .model
        .joint_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let mut limits = vec![];
    for v in [imp, var] {
        for (j, per_kg) in &v.torque_limits_per_kg {
            let place = format!("{}: torque_limits_per_kg.{j}", v.place);
            limits.push((j.clone(), per_kg * s.mass, place));
        }
    }
    for (j, n) in &s.torque_limits {
        limits.push((
            j.clone(),
            *n,
            format!("{}:{}: {j}_torque_limit", cohort.file, s.line),
        ));
    }
    set_torque_limits(&mut doc, method, &joints, &limits)?;
    // ids and descriptions, no file names: the text decides whether a finished
    // case is this case, and the same sweep given from another folder, or its
    // variants as a file or as a Python dict, is the same sweep
    let mut header = vec![format!(
        "subject `{}`, impairment `{}`, variant `{}`",
        s.id, imp.id, var.id
    )];
    for v in [imp, var] {
        if let Some(d) = &v.description {
            header.push(format!("{}: {}", v.id, d.replace('\n', " ")));
        }
    }
    let text = to_text(&doc, &id, &header);
    parse_case(&text, &path)?;
    let design = [imp.design(), var.design()]
        .into_iter()
        .filter(|d| !d.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    Ok(Case {
        id,
        subject: s.clone(),
        impairment: imp.id.clone(),
        variant: var.id.clone(),
        scenario: text,
        design,
        joints,
    })
}

/// The case's scenario text: a comment saying where it comes from, then the TOML.
fn to_text(doc: &toml::Table, id: &str, from: &[String]) -> String {
    let mut s = format!("# case {id} of a sitstand sweep (docs/sweep.md)\n");
    for f in from {
        s.push_str(&format!("# {}\n", f.trim()));
    }
    s.push_str(&toml::to_string(doc).expect("a TOML table serialises"));
    s
}

/// Parses a case's scenario; on an error the text is written where the error
/// says, so that its line can be read.
fn parse_case(text: &str, path: &Path) -> Result<Scenario> {
    Scenario::parse(text, path).inspect_err(|_| {
        let _ = write_atomic(path, text.as_bytes());
    })
}

/// One row of `cohort.csv`: what a case gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRow {
    pub id: String,
    pub subject: String,
    pub impairment: String,
    pub variant: String,
    pub mass: f64,
    pub height: f64,
    pub sex: String,
    /// The run's status (`converged`, …) or `error` when the pipeline stopped with one.
    pub status: String,
    pub objective: Option<f64>,
    pub iterations: usize,
    /// Movement time (s).
    pub duration_s: Option<f64>,
    /// Joint names and their peak |τ| over the trajectory (N·m), `None` without one.
    pub joints: Vec<String>,
    pub peak_abs_tau_nm: Vec<Option<f64>>,
    /// Peak |F| of the assistance at the person (N), where the run has one.
    pub peak_assist_force_n: Option<f64>,
    /// Names of the physics checks that failed.
    pub failed_checks: Vec<String>,
    pub design: String,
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
    let row = match super::run(&sc) {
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
    model["foot"] = crate::report::foot_to_json(&sc.human.foot);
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

/// What a sweep did.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// One row per case, in the plan's order.
    pub rows: Vec<CaseRow>,
    /// Cases run now, and cases found finished.
    pub ran: usize,
    pub skipped: usize,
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
    head.extend(["peak_assist_force_N", "failed_checks", "design"].map(String::from));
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
    let html = crate::report::cohort::html(rows);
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
