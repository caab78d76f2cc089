//! `sitstand.Model`: a human model and its dynamics (kinematics, mass matrix,
//! inverse and forward dynamics) on numpy arrays, one row or a batch of rows.

use crate::convert::{as_path, json_to_py, py_err, table_arg, table_to_py, value_err};
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sitstand_core::dynamics::{self, Data};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, Human, SegmentSet};
use sitstand_core::model::presets;

/// A human model: ``Model(preset="narvaez2017")``, ``Model(mass=60, height=1.6,
/// sex="female", segments="three_link_foot")`` or ``Model(scenario="x.toml")``.
/// Arrays are numpy arrays (or sequences) of one row of ``nq`` values, or 2-D with
/// one row per sample; the results have the same batching.
#[pyclass(name = "Model", module = "sitstand", frozen)]
#[derive(Clone)]
pub(crate) struct PyModel {
    pub(crate) human: Human,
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
            .detach(|| {
                sitstand_core::studies::inverse_dynamics::inverse_dynamics(
                    &self.human,
                    &table,
                    &origin,
                )
            })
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
