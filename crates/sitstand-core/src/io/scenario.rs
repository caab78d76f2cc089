//! The scenario format: one TOML file describes the subject, the model, the method
//! and its settings, and the outputs. See `docs/scenario.md` for every field.
//!
//! Errors name the file, the line and the field: `examples/x.toml:7: subject.mass: must be > 0 kg`.

use crate::error::{Error, Result};
use crate::model::anthropometry::Sex;
use crate::model::human::{self, Human, SegmentSet};
use crate::model::presets;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The methods `sitstand run` knows.
pub const METHODS: [&str; 1] = ["simulate"];

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    method: String,
    subject: RawSubject,
    simulate: Option<SimulateSpec>,
    #[serde(default)]
    output: OutputSpec,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSubject {
    preset: Option<String>,
    mass: Option<f64>,
    height: Option<f64>,
    sex: Option<Sex>,
    segments: Option<SegmentSet>,
}

/// Settings of the `simulate` method: forward dynamics under a torque law.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulateSpec {
    /// Simulated time (s).
    pub duration: f64,
    /// Integrator step (s); RK4.
    pub dt: f64,
    /// Initial joint angles (rad).
    pub q0: Vec<f64>,
    /// Initial joint velocities (rad/s); zero if absent.
    pub v0: Option<Vec<f64>>,
    pub controller: ControllerSpec,
}

/// A joint torque law.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// No joint torque: the body falls.
    Passive,
    /// `τ = g(q) + Kp (q* − q) − Kd q̇`: gravity compensation plus PD to a target pose.
    GravityPd {
        target: Vec<f64>,
        kp: Vec<f64>,
        kd: Vec<f64>,
    },
}

/// Output settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between rows of `trajectory.csv` (s).
    #[serde(default = "default_sample_dt")]
    pub sample_dt: f64,
}

fn default_sample_dt() -> f64 {
    0.01
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            sample_dt: default_sample_dt(),
        }
    }
}

/// A parsed and validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub path: PathBuf,
    pub name: String,
    pub description: Option<String>,
    pub method: String,
    pub human: Human,
    pub simulate: Option<SimulateSpec>,
    pub output: OutputSpec,
}

/// Line (1-based) of `key = ...` inside `[section]` ("" for the top level).
pub fn locate(src: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, line) in src.lines().enumerate() {
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[') {
            current = h.trim_end_matches(']').trim().to_string();
            if current == section && key.is_empty() {
                return Some(i + 1);
            }
            continue;
        }
        if current == section {
            if let Some(rest) = t.strip_prefix(key) {
                if rest.trim_start().starts_with('=') {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

struct Ctx<'a> {
    file: &'a str,
    src: &'a str,
}

impl Ctx<'_> {
    fn err(&self, section: &str, key: &str, msg: impl Into<String>) -> Error {
        let field = if section.is_empty() {
            key.to_string()
        } else {
            format!("{section}.{key}")
        };
        let line = locate(self.src, section, key).or_else(|| locate(self.src, section, ""));
        let place = match line {
            Some(l) => format!("{}:{l}: {field}", self.file),
            None => format!("{}: {field}", self.file),
        };
        Error::input(place, msg)
    }

    fn finite(&self, section: &str, key: &str, v: &[f64]) -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(self.err(section, key, format!("element {i} is not a finite number"))),
            None => Ok(()),
        }
    }
}

impl Scenario {
    pub fn load(path: &Path) -> Result<Scenario> {
        let src = super::read_text(path)?;
        Self::parse(&src, path)
    }

    pub fn parse(src: &str, path: &Path) -> Result<Scenario> {
        let file = path.display().to_string();
        let raw: RawScenario = toml::from_str(src).map_err(|e| {
            let line = e
                .span()
                .map(|s| src[..s.start.min(src.len())].lines().count().max(1));
            let msg = e.message().trim().replace('\n', " ");
            match line {
                Some(l) => Error::input(format!("{file}:{l}"), msg),
                None => Error::input(file.clone(), msg),
            }
        })?;
        let cx = Ctx { file: &file, src };
        if !METHODS.contains(&raw.method.as_str()) {
            return Err(cx.err(
                "",
                "method",
                format!(
                    "unknown method `{}` (known: {})",
                    raw.method,
                    METHODS.join(", ")
                ),
            ));
        }
        let human = subject(&cx, &raw.subject)?;
        let nq = human.model.nq;
        if raw.method == "simulate" {
            let s = raw.simulate.as_ref().ok_or_else(|| {
                cx.err("", "simulate", "method `simulate` needs a [simulate] table")
            })?;
            check_simulate(&cx, s, nq)?;
        }
        if !(raw.output.sample_dt.is_finite() && raw.output.sample_dt > 0.0) {
            return Err(cx.err(
                "output",
                "sample_dt",
                "must be a positive number of seconds",
            ));
        }
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        Ok(Scenario {
            path: path.to_path_buf(),
            name,
            description: raw.description,
            method: raw.method,
            human,
            simulate: raw.simulate,
            output: raw.output,
        })
    }
}

fn subject(cx: &Ctx, s: &RawSubject) -> Result<Human> {
    if let Some(p) = &s.preset {
        if s.mass.is_some() || s.height.is_some() || s.sex.is_some() || s.segments.is_some() {
            return Err(cx.err(
                "subject",
                "preset",
                "give either a preset or mass/height/sex/segments, not both",
            ));
        }
        return presets::by_name(p).map_err(|e| {
            cx.err(
                "subject",
                "preset",
                e.to_string().trim_start_matches("model: ").to_string(),
            )
        });
    }
    let mass = s
        .mass
        .ok_or_else(|| cx.err("subject", "mass", "missing (or give `preset`)"))?;
    let height = s
        .height
        .ok_or_else(|| cx.err("subject", "height", "missing (or give `preset`)"))?;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(cx.err(
            "subject",
            "mass",
            format!("must be a positive number of kg, got {mass}"),
        ));
    }
    if !(height.is_finite() && (0.5..=2.6).contains(&height)) {
        return Err(cx.err(
            "subject",
            "height",
            format!("must be between 0.5 and 2.6 m, got {height}"),
        ));
    }
    let sex = s
        .sex
        .ok_or_else(|| cx.err("subject", "sex", "missing: `male` or `female`"))?;
    let set = s.segments.unwrap_or(SegmentSet::ThreeLink);
    human::build(mass, height, sex, set).map_err(|e| cx.err("subject", "mass", e.to_string()))
}

fn check_len(cx: &Ctx, section: &str, key: &str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != n {
        return Err(cx.err(
            section,
            key,
            format!("has {} values, the model has {n} joints", v.len()),
        ));
    }
    cx.finite(section, key, v)
}

fn check_simulate(cx: &Ctx, s: &SimulateSpec, nq: usize) -> Result<()> {
    let sec = "simulate";
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= 600.0) {
        return Err(cx.err(sec, "duration", "must be between 0 and 600 s"));
    }
    if !(s.dt.is_finite() && s.dt > 0.0 && s.dt <= s.duration) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the duration",
        ));
    }
    if s.duration / s.dt > 1e8 {
        return Err(cx.err(sec, "dt", "more than 1e8 steps: choose a larger step"));
    }
    check_len(cx, sec, "q0", &s.q0, nq)?;
    if let Some(v0) = &s.v0 {
        check_len(cx, sec, "v0", v0, nq)?;
    }
    if let ControllerSpec::GravityPd { target, kp, kd } = &s.controller {
        let c = "simulate.controller";
        check_len(cx, c, "target", target, nq)?;
        check_len(cx, c, "kp", kp, nq)?;
        check_len(cx, c, "kd", kd, nq)?;
        if kp.iter().chain(kd).any(|g| *g < 0.0) {
            return Err(cx.err(c, "kp", "gains must be >= 0"));
        }
    }
    Ok(())
}
