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

mod cases;
mod cohort_report;
mod overrides;
mod summary;
mod variants;

pub use cases::{CaseOutcome, CaseRow, remove_partial_cases, run_case};
pub use summary::{SweepOutcome, answered, cohort_csv, finish, sweep, write_cohort};
pub use variants::{Variant, Variants};

use crate::error::{Error, Result};
use crate::io::cohort::{Cohort, Subject};
use crate::io::scenario::{MethodName, Scenario};
use crate::io::write_atomic;
use crate::model::anthropometry::Sex;
use overrides::{merge, set_torque_limits, table_at, unset};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One case of a sweep: a subject under an impairment with a variant. Serialisable,
/// so that another process (a Dask worker) can run it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// `<subject>.<impairment>.<variant>`: the case's folder under `cases/`.
    pub id: String,
    /// The cohort's subject: body, sex and own torque limits.
    pub subject: Subject,
    /// The impairment's id.
    pub impairment: String,
    /// The variant's id.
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
    /// The template scenario's path.
    pub template: PathBuf,
    /// The cohort table's file name, as given.
    pub cohort: String,
    /// Every case, in order.
    pub cases: Vec<Case>,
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
    // the scene states the body once, in [subject]; every method reads it there
    let t = table_at(&mut doc, &["subject"])
        .ok_or_else(|| Error::input(cohort.file.clone(), "[subject] is not a table"))?;
    for (k, v) in &body {
        t.insert(k.to_string(), toml::Value::Float(*v));
    }
    t.insert("sex".into(), toml::Value::String(sex.into()));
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
