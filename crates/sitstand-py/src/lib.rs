//! Python bindings of `sitstand-core` (the `sitstand` Python package).
//!
//! Conversions only: Python objects and numpy arrays in, calls into the core, Python
//! objects out. No physics lives here. Errors become Python exceptions carrying the
//! core's one-line message: `ValueError` for bad input, `OSError` for files,
//! `RuntimeError` for a computation that failed (a singular matrix). The GIL is
//! released while a scenario runs or its files are written.
//!
//! Modules: `convert` (Python values ↔ the core's), `run` (`run`, `RunResult`,
//! `read_motion`, `presets`), `model` (`Model`), `sweep` (the sweep primitives).

mod convert;
mod model;
mod run;
mod sweep;

use model::PyModel;
use pyo3::prelude::*;
use run::PyRunResult;
use sweep::{sweep_finish, sweep_plan, sweep_run_case};

/// The extension module `sitstand._sitstand` that the `sitstand` package re-exports.
#[pymodule]
fn _sitstand(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::read_motion, m)?)?;
    m.add_function(wrap_pyfunction!(run::preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run_case, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_finish, m)?)?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyRunResult>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
