//! `sitstand.run`: a scenario run (the GIL released), its progress reported to a
//! Python callable, and its outcome as a `RunResult`; `read_motion` and `presets`.

use crate::convert::{as_path, json_to_py, py_err, table_to_py, to_toml, value_err};
use crate::model::PyModel;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::presets;
use sitstand_core::outcome::Progress;
use sitstand_core::pipelines;
use std::path::Path;
use std::sync::Mutex;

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
pub(crate) struct PyRunResult {
    scenario: Scenario,
    result: sitstand_core::outcome::RunResult,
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
        sitstand_core::outcome::checks::failed_lines(&self.result.summary.checks)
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
pub(crate) fn run(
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
pub(crate) fn read_motion<'py>(
    py: Python<'py>,
    path: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = as_path(path)?.ok_or_else(|| value_err("path", "expected a path"))?;
    let t = sitstand_core::io::csv::read_motion(&p).map_err(py_err)?;
    table_to_py(py, &t)
}

/// The preset models' names.
#[pyfunction(name = "presets")]
pub(crate) fn preset_names() -> Vec<&'static str> {
    presets::NAMES.to_vec()
}
