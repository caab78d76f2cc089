//! The sweep primitives the Python `sitstand.sweep` drives (docs/sweep.md):
//! plan the cases, run one, write the cohort summary. Plans, cases and outcomes
//! cross the boundary as JSON text.

use crate::convert::{as_path, json_err, json_to_py, path_arg, py_err, to_toml, value_err};
use pyo3::prelude::*;

/// Plans a sweep (docs/sweep.md): ``template`` and ``cohort`` paths, ``variants``
/// a path, a dict with the variants file's structure, or None (the template
/// alone), ``out`` the sweep's folder. Returns ``(plan, cases, ids)``: the plan
/// and each case as JSON text (opaque: what :func:`sweep_run_case` and
/// :func:`sweep_finish` take), and the case ids. Every case is checked now.
#[pyfunction]
#[pyo3(signature = (template, cohort, variants, out))]
pub(crate) fn sweep_plan(
    py: Python<'_>,
    template: &Bound<'_, PyAny>,
    cohort: &Bound<'_, PyAny>,
    variants: Option<&Bound<'_, PyAny>>,
    out: &Bound<'_, PyAny>,
) -> PyResult<(String, Vec<String>, Vec<String>)> {
    use sitstand_core::studies::sweep::{self, Variants};
    let (template, cohort, out) = (
        path_arg(template, "template")?,
        path_arg(cohort, "cohort")?,
        path_arg(out, "out")?,
    );
    let variants = match variants {
        None => Variants::default(),
        Some(v) if v.is_none() => Variants::default(),
        Some(v) => match as_path(v)? {
            Some(p) => Variants::load(&p).map_err(py_err)?,
            None => {
                let value = to_toml(v, "")?;
                let src = toml::to_string(&value).map_err(|e| value_err("variants", e))?;
                Variants::parse(&src, "<variants>").map_err(py_err)?
            }
        },
    };
    py.detach(|| {
        let c = sitstand_core::io::cohort::read(&cohort)?;
        sitstand_core::io::ensure_writable_dir(&out)?;
        sweep::remove_partial_cases(&out)?;
        sweep::plan(&template, &c, &variants, &out)
    })
    .map_err(py_err)
    .map(|plan| {
        let cases = plan
            .cases
            .iter()
            .map(|c| serde_json::to_string(c).expect("case JSON"))
            .collect();
        let ids = plan.cases.iter().map(|c| c.id.clone()).collect();
        (serde_json::to_string(&plan).expect("plan JSON"), cases, ids)
    })
}

/// Runs one case of a sweep (its JSON from :func:`sweep_plan`: the case's scenario
/// text, the template with its overrides) into ``out/cases/<id>/``, or reads it
/// back when it is finished there. Returns the outcome as JSON text; the case's
/// files are written as ``sitstand sweep`` writes them. The GIL is released.
#[pyfunction]
pub(crate) fn sweep_run_case(
    py: Python<'_>,
    case: &str,
    out: &Bound<'_, PyAny>,
) -> PyResult<String> {
    let case: sitstand_core::studies::sweep::Case =
        serde_json::from_str(case).map_err(|e| json_err("case", e))?;
    let out = path_arg(out, "out")?;
    let o = py
        .detach(|| sitstand_core::studies::sweep::run_case(&case, &out))
        .map_err(py_err)?;
    Ok(serde_json::to_string(&o).expect("outcome JSON"))
}

/// Writes the cohort summary (cohort.csv, cohort.json, report.html) and
/// timing.json of a sweep from its plan and its cases' outcomes (JSON texts, in
/// the plan's order); returns the rows as dicts.
#[pyfunction]
pub(crate) fn sweep_finish<'py>(
    py: Python<'py>,
    plan: &str,
    outcomes: Vec<String>,
    out: &Bound<'py, PyAny>,
    seconds: f64,
    engine: &str,
) -> PyResult<Bound<'py, PyAny>> {
    use sitstand_core::studies::sweep::{self, CaseOutcome, Plan};
    let plan: Plan = serde_json::from_str(plan).map_err(|e| json_err("plan", e))?;
    let outcomes = outcomes
        .iter()
        .map(|o| serde_json::from_str::<CaseOutcome>(o))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| json_err("outcomes", e))?;
    let out = path_arg(out, "out")?;
    let done = py
        .detach(|| sweep::finish(&out, &plan, &outcomes, seconds, engine))
        .map_err(py_err)?;
    json_to_py(py, &serde_json::to_value(&done.rows).expect("rows JSON"))
}
