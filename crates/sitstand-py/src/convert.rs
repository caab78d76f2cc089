//! Conversions between Python values and the core's: errors as exceptions,
//! paths, dicts as TOML, JSON as Python objects, tables as dicts of numpy arrays.

use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sitstand_core::Error;
use sitstand_core::io::csv::Table;
use std::path::PathBuf;

/// The core's error as a Python exception with the same message.
pub(crate) fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::Singular(_) | Error::Numerical(_) => PyRuntimeError::new_err(msg),
        Error::Model(_) | Error::Input { .. } => PyValueError::new_err(msg),
    }
}

/// A `ValueError` naming the argument: ``arg: msg``.
pub(crate) fn value_err(arg: &str, msg: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{arg}: {msg}"))
}

/// A `str` or an `os.PathLike`, as a path.
pub(crate) fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_instance_of::<PyString>() {
        return Ok(Some(PathBuf::from(obj.extract::<String>()?)));
    }
    if obj.hasattr("__fspath__")? {
        let p = obj.call_method0("__fspath__")?;
        return Ok(Some(PathBuf::from(p.extract::<String>()?)));
    }
    Ok(None)
}

/// A Python value (dict, list, str, int, float, bool) as TOML; `at` names it in errors.
pub(crate) fn to_toml(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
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

/// A JSON value as the Python object `json.loads` would give (dict, list, str,
/// int, float, bool, None).
pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    v: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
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
pub(crate) fn table_to_py<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) fn table_arg(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<(Table, String)> {
    match as_path(obj)? {
        Some(p) => Ok((
            sitstand_core::io::csv::read_motion(&p).map_err(py_err)?,
            p.display().to_string(),
        )),
        None => Ok((table_from_py(obj, arg)?, arg.to_string())),
    }
}

/// A path argument.
pub(crate) fn path_arg(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<PathBuf> {
    as_path(obj)?.ok_or_else(|| value_err(arg, "expected a path (str or os.PathLike)"))
}

/// A `ValueError` for a plan, case or outcome that is not the JSON a sweep wrote.
pub(crate) fn json_err(arg: &str, e: serde_json::Error) -> PyErr {
    value_err(arg, format!("not a sweep's JSON: {e}"))
}
