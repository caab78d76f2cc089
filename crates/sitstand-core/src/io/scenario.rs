//! The scenario format: one TOML file describes the subject, the model, the method
//! and its settings, and the outputs. See `docs/scenario.md` for every field.
//!
//! Errors name the file, the line and the field: `examples/x.toml:7: subject.mass: must be > 0 kg`.

use crate::error::{Error, Result};
use crate::model::anthropometry::Sex;
use crate::model::human::{self, Human, SegmentSet};
use crate::model::presets::{self, ThreeLinkParams};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The methods `sitstand run` knows.
pub const METHODS: [&str; 2] = ["simulate", "orthosis"];

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    method: String,
    subject: RawSubject,
    simulate: Option<SimulateSpec>,
    orthosis: Option<OrthosisSpec>,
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

/// Settings of the `orthosis` method (seed 002): a rest-to-rest reference planned in
/// centre-of-mass space, tracked by feedback linearisation with LQR gains and
/// QP control allocation, on a plant that may differ from the controller's model.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OrthosisSpec {
    /// Movement time t_f of the reference (s).
    pub tf: f64,
    /// Simulated time (s), at least t_f; after t_f the reference rests at its end. Default t_f.
    pub duration: Option<f64>,
    /// Integrator step (s): RK4.
    pub dt: f64,
    /// Start pose θ(0) = [θ₁, θ₂, θ₃] (rad); z(0) follows by forward kinematics.
    pub q0: Vec<f64>,
    /// End point z(t_f) = [θ₂, x_CoM, y_CoM] (rad, m, m).
    pub z_final: Vec<f64>,
    /// Time law of the reference: `cubic` (the report's) or `quintic`.
    #[serde(default)]
    pub profile: crate::planning::com_space::Profile,
    /// Controller sample period (s), a multiple of `dt`, input held in between
    /// (zero-order hold). Absent: the controller runs at every integrator stage.
    pub control_dt: Option<f64>,
    /// A run "ends near the final pose" when every |θ_i(end) − θ̄_i(t_f)| is below this (rad).
    #[serde(default = "default_final_tolerance")]
    pub final_tolerance: f64,
    #[serde(default)]
    pub lqr: LqrSpec,
    #[serde(default)]
    pub allocation: AllocationSpec,
    /// Monte Carlo over the model parameters; absent: the nominal run only.
    pub monte_carlo: Option<MonteCarloSpec>,
}

fn default_final_tolerance() -> f64 {
    0.05
}

/// LQR weights `Q = q I₆`, `R = r I₃` on the error double integrator.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LqrSpec {
    pub q: f64,
    pub r: f64,
}

impl Default for LqrSpec {
    fn default() -> Self {
        LqrSpec { q: 1.0, r: 0.01 }
    }
}

/// `min ½‖W ξ‖²` subject to `A_τ ξ = b`, `lb ≤ ξ ≤ ub`, for `ξ = [τ₁, τ₂, F_x, F_y]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AllocationSpec {
    /// Diagonal of W.
    pub weights: Vec<f64>,
    /// Lower bounds; `-inf` for none.
    pub lower: Vec<f64>,
    /// Upper bounds; `inf` for none.
    pub upper: Vec<f64>,
}

impl Default for AllocationSpec {
    fn default() -> Self {
        AllocationSpec {
            weights: vec![1.0, 1.0, 10.0, 1.0],
            lower: vec![f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0],
            upper: vec![f64::INFINITY; 4],
        }
    }
}

/// Where the sampled centre-of-mass distances l_ci are centred.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LcCenter {
    /// `l_ci = l_i/2 ± δ` with the run's sampled `l_i` (Table 1's "l_i/2 ± 0.01").
    #[default]
    SampledHalfLength,
    /// `l_ci = nominal l_ci ± δ`, independent of the sampled length.
    Nominal,
}

/// Latin hypercube Monte Carlo over the 12 parameters (m_i, I_i, l_i, l_ci).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    #[serde(default = "default_runs")]
    pub runs: usize,
    pub seed: u64,
    #[serde(default)]
    pub lc_center: LcCenter,
    /// Half-widths of the uniform ranges; Table 1's ± values if absent.
    pub half_widths: Option<HalfWidths>,
}

fn default_runs() -> usize {
    200
}

/// ± half-widths per link: masses (kg), inertias (kg m²), lengths (m), CoM distances (m).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HalfWidths {
    pub m: Vec<f64>,
    pub i: Vec<f64>,
    pub l: Vec<f64>,
    pub lc: Vec<f64>,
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
    pub orthosis: Option<OrthosisSpec>,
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
        if current == section
            && let Some(rest) = t.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            return Some(i + 1);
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
        if raw.method == "orthosis" {
            let s = raw.orthosis.as_ref().ok_or_else(|| {
                cx.err(
                    "",
                    "orthosis",
                    "method `orthosis` needs an [orthosis] table",
                )
            })?;
            if let Err(e) = ThreeLinkParams::from_model(&human.model) {
                let msg = e.to_string();
                return Err(cx.err(
                    "subject",
                    "preset",
                    msg.trim_start_matches("model: ").to_string(),
                ));
            }
            check_orthosis(&cx, s)?;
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
            orthosis: raw.orthosis,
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

fn check_orthosis(cx: &Ctx, s: &OrthosisSpec) -> Result<()> {
    let sec = "orthosis";
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !(pos(s.tf) && s.tf <= 600.0) {
        return Err(cx.err(sec, "tf", "must be between 0 and 600 s"));
    }
    let duration = s.duration.unwrap_or(s.tf);
    if !(duration.is_finite() && duration >= s.tf && duration <= 600.0) {
        return Err(cx.err(
            sec,
            "duration",
            format!("must be at least tf = {} s (and at most 600 s)", s.tf),
        ));
    }
    if !(pos(s.dt) && s.dt <= s.tf) {
        return Err(cx.err(sec, "dt", "must be a positive step no longer than tf"));
    }
    if duration / s.dt > 1e8 {
        return Err(cx.err(sec, "dt", "more than 1e8 steps: choose a larger step"));
    }
    let whole = |x: f64| (x - x.round()).abs() <= 1e-9 * x.abs().max(1.0);
    if !whole(duration / s.dt) {
        return Err(cx.err(
            sec,
            "dt",
            format!("must divide the duration {duration} s into whole steps"),
        ));
    }
    if let Some(c) = s.control_dt
        && !(pos(c) && c >= s.dt && whole(c / s.dt))
    {
        return Err(cx.err(
            sec,
            "control_dt",
            format!("must be a whole multiple of dt = {} s", s.dt),
        ));
    }
    check_n(cx, sec, "q0", &s.q0, 3, "the three joint angles")?;
    check_n(cx, sec, "z_final", &s.z_final, 3, "[theta2, x_com, y_com]")?;
    if !pos(s.final_tolerance) {
        return Err(cx.err(sec, "final_tolerance", "must be a positive angle (rad)"));
    }
    let l = "orthosis.lqr";
    if !pos(s.lqr.q) {
        return Err(cx.err(l, "q", "must be > 0"));
    }
    if !pos(s.lqr.r) {
        return Err(cx.err(l, "r", "must be > 0"));
    }
    let a = "orthosis.allocation";
    let al = &s.allocation;
    check_n(
        cx,
        a,
        "weights",
        &al.weights,
        4,
        "weights of [tau1, tau2, fx, fy]",
    )?;
    if al.weights.iter().any(|w| !(*w > 0.0)) {
        return Err(cx.err(a, "weights", "must all be > 0"));
    }
    for (key, v) in [("lower", &al.lower), ("upper", &al.upper)] {
        if v.len() != 4 {
            return Err(cx.err(
                a,
                key,
                format!("has {} values, needs 4 (for [tau1, tau2, fx, fy])", v.len()),
            ));
        }
        if let Some(i) = v.iter().position(|x| x.is_nan()) {
            return Err(cx.err(
                a,
                key,
                format!("element {i} is NaN (use inf or -inf for no bound)"),
            ));
        }
    }
    if let Some(i) = (0..4).find(|&i| !(al.lower[i] <= al.upper[i])) {
        return Err(cx.err(
            a,
            "lower",
            format!(
                "element {i}: lower bound {} exceeds upper bound {}",
                al.lower[i], al.upper[i]
            ),
        ));
    }
    if let Some(mc) = &s.monte_carlo {
        let m = "orthosis.monte_carlo";
        if mc.runs > 100_000 {
            return Err(cx.err(m, "runs", "at most 100000 runs"));
        }
        if let Some(h) = &mc.half_widths {
            let h_sec = "orthosis.monte_carlo.half_widths";
            for (key, v) in [("m", &h.m), ("i", &h.i), ("l", &h.l), ("lc", &h.lc)] {
                check_n(cx, h_sec, key, v, 3, "one half-width per link")?;
                if v.iter().any(|x| *x < 0.0) {
                    return Err(cx.err(h_sec, key, "half-widths must be >= 0"));
                }
            }
        }
    }
    Ok(())
}

fn check_n(cx: &Ctx, section: &str, key: &str, v: &[f64], n: usize, what: &str) -> Result<()> {
    if v.len() != n {
        return Err(cx.err(
            section,
            key,
            format!("has {} values, needs {n} ({what})", v.len()),
        ));
    }
    cx.finite(section, key, v)
}
