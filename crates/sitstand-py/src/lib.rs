//! Python bindings of `sitstand-core` (the `sitstand` Python package).
//!
//! Conversions only: Python objects and numpy arrays in, calls into the core, Python
//! objects out. No physics lives here. Errors become Python exceptions carrying the
//! core's one-line message: `ValueError` for bad input, `OSError` for files,
//! `RuntimeError` for a computation that failed (a singular matrix). The GIL is
//! released while a scenario runs or its files are written.

use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sitstand_core::Error;
use sitstand_core::dynamics::{self, Data};
use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, Human, SegmentSet};
use sitstand_core::model::presets;
use sitstand_core::pipelines::{self, Progress};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The core's error as a Python exception with the same message.
fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::Singular(_) | Error::Numerical(_) => PyRuntimeError::new_err(msg),
        Error::Model(_) | Error::Input { .. } => PyValueError::new_err(msg),
    }
}

fn value_err(arg: &str, msg: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{arg}: {msg}"))
}

/// A `str` or an `os.PathLike`, as a path.
fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_instance_of::<PyString>() {
        return Ok(Some(PathBuf::from(obj.extract::<String>()?)));
    }
    if obj.hasattr("__fspath__")? {
        let p = obj.call_method0("__fspath__")?;
        return Ok(Some(PathBuf::from(p.extract::<String>()?)));
    }
    Ok(None)
}

// ---------------------------------------------------------------- conversions

/// A Python value (dict, list, str, int, float, bool) as TOML; `at` names it in errors.
fn to_toml(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj
            .extract()
            .map_err(|_| value_err("scenario", format!("`{at}`: integer out of range")))?;
        return Ok(toml::Value::Integer(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                value_err("scenario", format!("`{at}`: keys must be strings, got {k}"))
            })?;
            let here = if at.is_empty() {
                key.clone()
            } else {
                format!("{at}.{key}")
            };
            if v.is_none() {
                // TOML has no null: a key set to None is left out
                continue;
            }
            t.insert(key, to_toml(&v, &here)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            a.push(to_toml(&v?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    if obj.hasattr("tolist")? {
        // numpy arrays and scalars
        return to_toml(&obj.call_method0("tolist")?, at);
    }
    Err(value_err(
        "scenario",
        format!(
            "`{at}`: a {} has no TOML equivalent",
            obj.get_type().name()?
        ),
    ))
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as V;
    Ok(match v {
        V::Null => py.None().into_bound(py),
        V::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        V::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        V::String(s) => PyString::new(py, s).into_any(),
        V::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        V::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A table as a dict of column name → 1-D numpy array.
fn table_to_py<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (j, c) in t.columns.iter().enumerate() {
        let col: Vec<f64> = t.rows.iter().map(|r| r[j]).collect();
        d.set_item(c, PyArray1::from_vec(py, col))?;
    }
    Ok(d)
}

/// A dict of column → 1-D array (or sequence) of one length, as a table.
fn table_from_py(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Table> {
    let d = obj
        .cast::<PyDict>()
        .map_err(|_| value_err(arg, "expected a path or a dict of column name → 1-D array"))?;
    let mut columns = Vec::new();
    let mut data: Vec<Vec<f64>> = Vec::new();
    for (k, v) in d.iter() {
        let name: String = k
            .extract()
            .map_err(|_| value_err(arg, "column names must be strings"))?;
        let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = v
            .extract()
            .map_err(|_| value_err(arg, format!("column `{name}` is not an array of numbers")))?;
        let view = a.as_array();
        if view.ndim() != 1 {
            return Err(value_err(
                arg,
                format!("column `{name}` must be 1-D, got shape {:?}", view.shape()),
            ));
        }
        let col: Vec<f64> = view.iter().copied().collect();
        if let Some(i) = col.iter().position(|x| !x.is_finite()) {
            return Err(value_err(
                arg,
                format!("column `{name}`, row {i}: not a finite number"),
            ));
        }
        if let Some(first) = data.first()
            && first.len() != col.len()
        {
            return Err(value_err(
                arg,
                format!(
                    "column `{name}` has {} rows, column `{}` has {}",
                    col.len(),
                    columns[0],
                    first.len()
                ),
            ));
        }
        columns.push(name);
        data.push(col);
    }
    let n = data.first().map_or(0, Vec::len);
    let rows = (0..n)
        .map(|i| data.iter().map(|c| c[i]).collect())
        .collect();
    Ok(Table { columns, rows })
}

/// A table from a path (CSV or OpenSim storage) or a dict of arrays.
fn table_arg(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<(Table, String)> {
    match as_path(obj)? {
        Some(p) => Ok((
            sitstand_core::io::csv::read_motion(&p).map_err(py_err)?,
            p.display().to_string(),
        )),
        None => Ok((table_from_py(obj, arg)?, arg.to_string())),
    }
}

// ---------------------------------------------------------------- run

/// A Python callable as the core's progress sink: `callback(event, info)` with
/// `event` one of `start` (`info = {"total": n, "what": text}`), `advance`,
/// `finish` (`info = {}`) and `message` (`info = {"line": text}`). The first
/// exception it raises is re-raised once the run is over (the run goes on).
struct PyProgress {
    callback: Py<PyAny>,
    error: Mutex<Option<PyErr>>,
}

impl PyProgress {
    fn emit(&self, event: &str, info: &[(&str, serde_json::Value)]) {
        let mut err = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if err.is_some() {
            return;
        }
        Python::attach(|py| {
            let call = || -> PyResult<()> {
                let d = PyDict::new(py);
                for (k, v) in info {
                    d.set_item(k, json_to_py(py, v)?)?;
                }
                self.callback.call1(py, (event, d))?;
                Ok(())
            };
            if let Err(e) = call() {
                *err = Some(e);
            }
        });
    }
}

impl Progress for PyProgress {
    fn start(&self, total: u64, what: &str) {
        self.emit(
            "start",
            &[("total", total.into()), ("what", what.to_string().into())],
        );
    }
    fn advance(&self) {
        self.emit("advance", &[]);
    }
    fn finish(&self) {
        self.emit("finish", &[]);
    }
    fn message(&self, line: &str) {
        self.emit("message", &[("line", line.to_string().into())]);
    }
}

/// The outcome of :func:`run`: status, summary (as ``summary.json``), trajectory and
/// further tables; :meth:`write` writes the files the command line writes.
#[pyclass(name = "RunResult", module = "sitstand", frozen)]
struct PyRunResult {
    scenario: Scenario,
    result: pipelines::RunResult,
}

#[pymethods]
impl PyRunResult {
    /// ``converged``, ``completed``, ``converged_with_warnings``,
    /// ``completed_with_warnings`` (an answer that fails a physics check, see
    /// :attr:`checks`), ``infeasible``, ``iteration_limit`` or ``numerical_failure``.
    #[getter]
    fn status(&self) -> String {
        serde_json::to_value(self.result.summary.status)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default()
    }
    /// Whether the run produced an answer (converged or completed, with or
    /// without warnings).
    #[getter]
    fn success(&self) -> bool {
        self.result.summary.status.is_success()
    }
    /// Whether the run produced an answer that fails a physics check (the
    /// command line's exit code 3).
    #[getter]
    fn warnings(&self) -> bool {
        self.result.summary.status.has_warnings()
    }
    /// The physics checks, as ``summary["checks"]``: a list of dicts with
    /// ``name``, ``what``, ``value``, ``limit``, ``unit``, ``bound``
    /// (``at_most``/``at_least``) and ``passed``.
    #[getter]
    fn checks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.result.summary.checks)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }
    /// The failed checks, one line each, as the command line prints them.
    #[getter]
    fn failed_checks(&self) -> Vec<String> {
        pipelines::checks::failed_lines(&self.result.summary.checks)
    }
    /// The summary, equal to the command line's ``summary.json``.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.result.summary)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }
    /// Wall-clock times (s), as ``timing.json``.
    #[getter]
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut t = self.result.summary.timing.clone();
        t.insert(
            "solve_seconds".into(),
            serde_json::json!(self.result.summary.solve_seconds),
        );
        json_to_py(py, &serde_json::Value::Object(t))
    }
    /// Why the run did not succeed, or a note on how it did; ``None`` otherwise.
    #[getter]
    fn message(&self) -> Option<String> {
        self.result.summary.message.clone()
    }
    #[getter]
    fn objective(&self) -> Option<f64> {
        self.result.summary.objective
    }
    #[getter]
    fn iterations(&self) -> usize {
        self.result.summary.iterations
    }
    /// The scenario's name and method.
    #[getter]
    fn name(&self) -> String {
        self.scenario.name.clone()
    }
    #[getter]
    fn method(&self) -> String {
        self.scenario.method.name().to_string()
    }
    /// The trajectory as a dict of column name → numpy array (empty if the run
    /// failed before producing one); the columns of ``trajectory.csv``.
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match &self.result.trajectory {
            Some(t) => table_to_py(py, t),
            None => Ok(PyDict::new(py)),
        }
    }
    /// Further tables by file name (``ensemble.csv``, ``gains.csv``), each a dict
    /// of column → numpy array.
    #[getter]
    fn tables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, t) in &self.result.extra {
            d.set_item(name, table_to_py(py, t)?)?;
        }
        Ok(d)
    }
    /// The model the scenario ran on.
    #[getter]
    fn model(&self) -> PyModel {
        PyModel {
            human: self.scenario.human.clone(),
        }
    }
    /// Write the files ``sitstand run`` writes (summary.json, trajectory.csv,
    /// model.json, model.osim, motion.mot, forces.sto, report.html, ...) into ``dir``.
    fn write(&self, py: Python<'_>, dir: &Bound<'_, PyAny>) -> PyResult<()> {
        let dir = as_path(dir)?.ok_or_else(|| value_err("dir", "expected a path"))?;
        py.detach(|| sitstand_core::output::write_outputs(&dir, &self.scenario, &self.result))
            .map_err(py_err)
    }
    fn __repr__(&self) -> String {
        let obj = self
            .result
            .summary
            .objective
            .map(|o| format!("{o:.6e}"))
            .unwrap_or_else(|| "None".into());
        format!(
            "RunResult(name={:?}, method={:?}, status={:?}, objective={obj}, iterations={})",
            self.scenario.name,
            self.scenario.method.name(),
            self.status(),
            self.result.summary.iterations
        )
    }
}

/// Run a scenario: a path to a TOML file, or a dict with the TOML's structure
/// (docs/scenario.md). ``progress(event, info)`` is called as the run goes on
/// (see docs/python.md). The GIL is released while the run computes.
#[pyfunction]
#[pyo3(signature = (scenario, progress = None))]
fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyRunResult> {
    let sc = match as_path(scenario)? {
        Some(p) => py.detach(|| Scenario::load(&p)).map_err(py_err)?,
        None => {
            if scenario.cast::<PyDict>().is_err() {
                return Err(value_err(
                    "scenario",
                    format!(
                        "expected a path or a dict, got a {}",
                        scenario.get_type().name()?
                    ),
                ));
            }
            let value = to_toml(scenario, "")?;
            let src = toml::to_string(&value).map_err(|e| value_err("scenario", e))?;
            Scenario::parse(&src, Path::new("<dict>")).map_err(py_err)?
        }
    };
    if let Some(cb) = &progress
        && !cb.bind(py).is_callable()
    {
        return Err(value_err("progress", "expected a callable"));
    }
    let result = match progress {
        None => py.detach(|| pipelines::run(&sc)),
        Some(callback) => {
            let sink = PyProgress {
                callback,
                error: Mutex::new(None),
            };
            let r = py.detach(|| pipelines::run_with_progress(&sc, &sink));
            if let Some(e) = sink.error.into_inner().unwrap_or_else(|p| p.into_inner()) {
                return Err(e);
            }
            r
        }
    }
    .map_err(py_err)?;
    Ok(PyRunResult {
        scenario: sc,
        result,
    })
}

/// Read a motion or a trajectory (CSV, or an OpenSim .mot/.sto with its angles
/// turned into sitstand's radians and names) as a dict of column → numpy array.
#[pyfunction]
fn read_motion<'py>(py: Python<'py>, path: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let p = as_path(path)?.ok_or_else(|| value_err("path", "expected a path"))?;
    let t = sitstand_core::io::csv::read_motion(&p).map_err(py_err)?;
    table_to_py(py, &t)
}

/// The preset models' names.
#[pyfunction(name = "presets")]
fn preset_names() -> Vec<&'static str> {
    presets::NAMES.to_vec()
}

// ---------------------------------------------------------------- Model

/// A human model: ``Model(preset="narvaez2017")``, ``Model(mass=60, height=1.6,
/// sex="female", segments="three_link_foot")`` or ``Model(scenario="x.toml")``.
/// Arrays are numpy arrays (or sequences) of one row of ``nq`` values, or 2-D with
/// one row per sample; the results have the same batching.
#[pyclass(name = "Model", module = "sitstand", frozen)]
#[derive(Clone)]
struct PyModel {
    human: Human,
}

/// The rows of an array argument: `(values, rows)` with `rows = None` for 1-D.
/// Anything numpy cannot turn into an array of floats (strings, ragged lists,
/// `None`) is a `ValueError` naming the argument, as a wrong shape or a NaN is.
fn rows_of(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<(Vec<f64>, Option<usize>)> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e: PyErr| value_err(arg, format!("expected an array of numbers ({e})")))?;
    let view = a.as_array();
    let shape = view.shape().to_vec();
    let rows = match shape.as_slice() {
        [k] if *k == n => None,
        [r, k] if *k == n => Some(*r),
        _ => {
            let got: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
            return Err(value_err(
                arg,
                format!(
                    "expected shape ({n},) or (rows, {n}), got ({}{})",
                    got.join(", "),
                    if got.len() == 1 { "," } else { "" }
                ),
            ));
        }
    };
    let vals: Vec<f64> = view.iter().copied().collect();
    if let Some(i) = vals.iter().position(|x| !x.is_finite()) {
        let at = match rows {
            None => format!("element {i}"),
            Some(_) => format!("row {}, element {}", i / n, i % n),
        };
        return Err(value_err(arg, format!("{at} is not a finite number")));
    }
    Ok((vals, rows))
}

fn same_rows(args: &[(&str, Option<usize>)]) -> PyResult<Option<usize>> {
    let (first, r0) = args[0];
    for &(name, r) in &args[1..] {
        if r != r0 {
            let d = |r: Option<usize>| r.map_or("1-D".to_string(), |r| format!("{r} rows"));
            return Err(value_err(
                name,
                format!("{} but {first} is {}", d(r), d(r0)),
            ));
        }
    }
    Ok(r0)
}

fn out_array<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    rows: Option<usize>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    let mut dims: Vec<usize> = rows.into_iter().collect();
    dims.extend_from_slice(shape);
    if dims.len() == 1 {
        return Ok(a.into_any());
    }
    Ok(a.reshape(dims)?.into_any())
}

fn parse_sex(s: &str) -> PyResult<Sex> {
    match s.to_ascii_lowercase().as_str() {
        "male" | "m" => Ok(Sex::Male),
        "female" | "f" => Ok(Sex::Female),
        _ => Err(value_err(
            "sex",
            format!("`{s}`: expected `male` or `female`"),
        )),
    }
}

fn parse_segments(s: &str) -> PyResult<SegmentSet> {
    SegmentSet::ALL
        .iter()
        .find(|(n, _)| *n == s)
        .map(|(_, set)| *set)
        .ok_or_else(|| {
            let known: Vec<&str> = SegmentSet::ALL.iter().map(|(n, _)| *n).collect();
            value_err(
                "segments",
                format!("unknown segment set `{s}` (known: {})", known.join(", ")),
            )
        })
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (preset = None, *, mass = None, height = None, sex = None, segments = None, scenario = None))]
    fn new(
        py: Python<'_>,
        preset: Option<String>,
        mass: Option<f64>,
        height: Option<f64>,
        sex: Option<String>,
        segments: Option<String>,
        scenario: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let subject = mass.is_some() || height.is_some() || sex.is_some() || segments.is_some();
        if let Some(sc) = scenario {
            if preset.is_some() || subject {
                return Err(value_err(
                    "scenario",
                    "give either a scenario, a preset or mass/height/sex/segments",
                ));
            }
            let p = as_path(sc)?.ok_or_else(|| value_err("scenario", "expected a path"))?;
            let s = py.detach(|| Scenario::load(&p)).map_err(py_err)?;
            return Ok(PyModel { human: s.human });
        }
        if let Some(p) = preset {
            if subject {
                return Err(value_err(
                    "preset",
                    "give either a preset or mass/height/sex/segments, not both",
                ));
            }
            let human = presets::by_name(&p)
                .map_err(|e| value_err("preset", e.to_string().trim_start_matches("model: ")))?;
            return Ok(PyModel { human });
        }
        let mass = mass.ok_or_else(|| value_err("mass", "missing (or give `preset`)"))?;
        let height = height.ok_or_else(|| value_err("height", "missing (or give `preset`)"))?;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(value_err(
                "mass",
                format!("must be a positive number of kg, got {mass}"),
            ));
        }
        if !(height.is_finite() && (0.5..=2.6).contains(&height)) {
            return Err(value_err(
                "height",
                format!("must be between 0.5 and 2.6 m, got {height}"),
            ));
        }
        let sex = parse_sex(&sex.ok_or_else(|| value_err("sex", "missing: `male` or `female`"))?)?;
        let set = match segments {
            Some(s) => parse_segments(&s)?,
            None => SegmentSet::ThreeLink,
        };
        let human = human::build(mass, height, sex, set).map_err(py_err)?;
        Ok(PyModel { human })
    }

    #[getter]
    fn name(&self) -> String {
        self.human.model.name.clone()
    }
    /// Number of coordinates.
    #[getter]
    fn nq(&self) -> usize {
        self.human.model.nq
    }
    /// The joints, in coordinate order (``q[k]`` is ``joints[k]``).
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.human
            .model
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
    /// The segments (bodies), root first.
    #[getter]
    fn bodies(&self) -> Vec<String> {
        self.human
            .model
            .bodies
            .iter()
            .map(|b| b.name.clone())
            .collect()
    }
    #[getter]
    fn total_mass(&self) -> f64 {
        self.human.model.total_mass()
    }
    #[getter]
    fn gravity(&self) -> f64 {
        self.human.model.gravity
    }
    /// Where the parameters come from.
    #[getter]
    fn source(&self) -> String {
        self.human.source.clone()
    }
    /// The model as ``sitstand model --json`` prints it.
    fn to_json<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut v = self.human.model.to_json();
        v["source"] = serde_json::json!(self.human.source);
        v["foot"] = sitstand_core::report::foot_to_json(&self.human.foot);
        json_to_py(py, &v)
    }

    /// Joint torques ``tau = M(q) a + h(q, v)`` (recursive Newton-Euler).
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.human.model;
        let n = model.nq;
        let (q, rq) = rows_of(q, "q", n)?;
        let (v, rv) = rows_of(v, "v", n)?;
        let (a, ra) = rows_of(a, "a", n)?;
        let rows = same_rows(&[("q", rq), ("v", rv), ("a", ra)])?;
        let mut data = Data::new(model);
        let mut out = Vec::with_capacity(q.len());
        for r in 0..rows.unwrap_or(1) {
            let s = r * n..(r + 1) * n;
            out.extend_from_slice(dynamics::rnea(
                model,
                &mut data,
                &q[s.clone()],
                &v[s.clone()],
                &a[s],
            ));
        }
        out_array(py, out, rows, &[n])
    }

    /// The joint-space mass matrix ``M(q)``, ``(nq, nq)`` per row.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.human.model;
        let n = model.nq;
        let (q, rows) = rows_of(q, "q", n)?;
        let mut data = Data::new(model);
        let mut out = Vec::with_capacity(q.len() * n);
        for r in 0..rows.unwrap_or(1) {
            out.extend_from_slice(dynamics::mass_matrix(
                model,
                &mut data,
                &q[r * n..(r + 1) * n],
            ));
        }
        out_array(py, out, rows, &[n, n])
    }

    /// Joint accelerations ``a = M(q)⁻¹ (tau − h(q, v))``.
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.human.model;
        let n = model.nq;
        let (q, rq) = rows_of(q, "q", n)?;
        let (v, rv) = rows_of(v, "v", n)?;
        let (tau, rt) = rows_of(tau, "tau", n)?;
        let rows = same_rows(&[("q", rq), ("v", rv), ("tau", rt)])?;
        let mut data = Data::new(model);
        let mut out = Vec::with_capacity(q.len());
        for r in 0..rows.unwrap_or(1) {
            let s = r * n..(r + 1) * n;
            let qdd = dynamics::forward_dynamics(
                model,
                &mut data,
                &q[s.clone()],
                &v[s.clone()],
                &tau[s],
                &[],
            )
            .map_err(py_err)?;
            out.extend_from_slice(qdd);
        }
        out_array(py, out, rows, &[n])
    }

    /// The whole-body centre of mass ``(x, y)`` (m, the world origin at the ankle).
    fn com<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.human.model;
        let n = model.nq;
        let (q, rows) = rows_of(q, "q", n)?;
        let mut data = Data::new(model);
        let mut out = Vec::with_capacity(2 * rows.unwrap_or(1));
        for r in 0..rows.unwrap_or(1) {
            dynamics::forward_kinematics(model, &mut data, &q[r * n..(r + 1) * n]);
            out.extend_from_slice(&dynamics::center_of_mass(model, &data));
        }
        out_array(py, out, rows, &[2])
    }

    /// Inverse dynamics of a recorded motion, as ``sitstand id``: a path (CSV or
    /// OpenSim .mot/.sto) or a dict with ``time`` and ``q_<joint>`` arrays (rad),
    /// optionally ``qd_<joint>``, ``qdd_<joint>``. Returns a dict of arrays.
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        motion: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (table, origin) = table_arg(motion, "motion")?;
        let out = py
            .detach(|| pipelines::inverse_dynamics::inverse_dynamics(&self.human, &table, &origin))
            .map_err(py_err)?;
        table_to_py(py, &out)
    }

    /// Write the model as an OpenSim 4 model (``model.osim``, docs/models.md).
    fn to_osim(&self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = as_path(path)?.ok_or_else(|| value_err("path", "expected a path"))?;
        let text = sitstand_core::report::model_osim(&self.human, None);
        py.detach(|| sitstand_core::io::write_atomic(&p, text.as_bytes()))
            .map_err(py_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name={:?}, joints={:?}, total_mass={:.3})",
            self.human.model.name,
            self.joints(),
            self.human.model.total_mass()
        )
    }
}

#[pymodule]
fn _sitstand(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_motion, m)?)?;
    m.add_function(wrap_pyfunction!(preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run_case, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_finish, m)?)?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyRunResult>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

// ---------------------------------------------------------------- sweeps

/// A path argument.
fn path_arg(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<PathBuf> {
    as_path(obj)?.ok_or_else(|| value_err(arg, "expected a path (str or os.PathLike)"))
}

fn json_err(arg: &str, e: serde_json::Error) -> PyErr {
    value_err(arg, format!("not a sweep's JSON: {e}"))
}

/// Plans a sweep (docs/sweep.md): ``template`` and ``cohort`` paths, ``variants``
/// a path, a dict with the variants file's structure, or None (the template
/// alone), ``out`` the sweep's folder. Returns ``(plan, cases, ids)``: the plan
/// and each case as JSON text (opaque: what :func:`sweep_run_case` and
/// :func:`sweep_finish` take), and the case ids. Every case is checked now.
#[pyfunction]
#[pyo3(signature = (template, cohort, variants, out))]
fn sweep_plan(
    py: Python<'_>,
    template: &Bound<'_, PyAny>,
    cohort: &Bound<'_, PyAny>,
    variants: Option<&Bound<'_, PyAny>>,
    out: &Bound<'_, PyAny>,
) -> PyResult<(String, Vec<String>, Vec<String>)> {
    use sitstand_core::pipelines::sweep::{self, Variants};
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
fn sweep_run_case(py: Python<'_>, case: &str, out: &Bound<'_, PyAny>) -> PyResult<String> {
    let case: sitstand_core::pipelines::sweep::Case =
        serde_json::from_str(case).map_err(|e| json_err("case", e))?;
    let out = path_arg(out, "out")?;
    let o = py
        .detach(|| sitstand_core::pipelines::sweep::run_case(&case, &out))
        .map_err(py_err)?;
    Ok(serde_json::to_string(&o).expect("outcome JSON"))
}

/// Writes the cohort summary (cohort.csv, cohort.json, report.html) and
/// timing.json of a sweep from its plan and its cases' outcomes (JSON texts, in
/// the plan's order); returns the rows as dicts.
#[pyfunction]
fn sweep_finish<'py>(
    py: Python<'py>,
    plan: &str,
    outcomes: Vec<String>,
    out: &Bound<'py, PyAny>,
    seconds: f64,
    engine: &str,
) -> PyResult<Bound<'py, PyAny>> {
    use sitstand_core::pipelines::sweep::{self, CaseOutcome, Plan};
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
