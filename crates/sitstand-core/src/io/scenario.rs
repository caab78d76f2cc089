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
pub const METHODS: [&str; 5] = ["simulate", "orthosis", "ddp", "device", "standing3d"];

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    method: String,
    subject: RawSubject,
    simulate: Option<SimulateSpec>,
    orthosis: Option<OrthosisSpec>,
    ddp: Option<DdpSpec>,
    device: Option<DeviceSpec>,
    standing3d: Option<Standing3dSpec>,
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

/// Settings of the `ddp` method (seed 003): sit-to-stand as optimal feedback
/// control, solved by control-limited DDP.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DdpSpec {
    /// Movement time T (s).
    #[serde(default = "default_horizon")]
    pub horizon: f64,
    /// Knot spacing Δt (s).
    #[serde(default = "default_ddp_dt")]
    pub dt: f64,
    #[serde(default = "default_integrator")]
    pub integrator: crate::problems::sts::Integrator,
    /// Start pose (rad), one angle per joint; at rest.
    pub q0: Vec<f64>,
    /// The standing pose whose CoM is the target; upright (shank vertical, the rest
    /// straight) if absent.
    pub stand: Option<Vec<f64>>,
    /// The CoM target (m), instead of `stand`.
    pub com_target: Option<Vec<f64>>,
    /// Weight preset of Table 2: `healthy`, `unassisted_elderly`, `assisted_elderly`.
    #[serde(default = "default_weight_preset")]
    pub weights: String,
    /// Overrides of single weights.
    #[serde(default)]
    pub weight: WeightOverrides,
    #[serde(default = "default_smoothness")]
    pub smoothness: crate::problems::sts::SmoothnessTerm,
    /// Penalise the torque change at the first knot against gravity compensation
    /// (`gravity_compensation`) or not (`free`).
    #[serde(default = "default_first_torque")]
    pub first_torque: String,
    /// ZMP window `[p_min, p_max]` (m); the base of support if absent.
    pub zmp_window: Option<Vec<f64>>,
    /// `anatomical` or `restricted_ankle` (maximal assist), or explicit limits below.
    #[serde(default = "default_limits")]
    pub joint_limits: String,
    pub q_min: Option<Vec<f64>>,
    pub q_max: Option<Vec<f64>>,
    /// Symmetric joint-speed limit (rad/s).
    #[serde(default = "default_speed_limit")]
    pub speed_limit: f64,
    /// Joint limits also as hard constraints (augmented Lagrangian). Default: on when
    /// torque limits or assistance are given.
    pub hard_limits: Option<bool>,
    /// `|τ_j| ≤ torque_limits[j]` (N·m), per lumped joint (both legs together).
    pub torque_limits: Option<Vec<f64>>,
    /// Quadratic regularisation toward `stand`: running and terminal weights on `q`,
    /// and a running weight on `τ`.
    #[serde(default)]
    pub regularise_q: f64,
    #[serde(default)]
    pub regularise_q_final: f64,
    #[serde(default)]
    pub regularise_tau: f64,
    #[serde(default = "default_ddp_iterations")]
    pub max_iterations: usize,
    pub assist: Option<AssistSpec>,
    pub handles: Option<HandleSpec>,
}

fn default_horizon() -> f64 {
    1.5
}
fn default_ddp_dt() -> f64 {
    0.01
}
fn default_integrator() -> crate::problems::sts::Integrator {
    crate::problems::sts::Integrator::Euler
}
fn default_weight_preset() -> String {
    "healthy".into()
}
fn default_smoothness() -> crate::problems::sts::SmoothnessTerm {
    crate::problems::sts::SmoothnessTerm::Acceleration
}
fn default_first_torque() -> String {
    "free".into()
}
fn default_limits() -> String {
    "anatomical".into()
}
fn default_speed_limit() -> f64 {
    6.0
}
fn default_ddp_iterations() -> usize {
    500
}

/// Single-weight overrides of the Table 2 preset.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WeightOverrides {
    pub zmp: Option<f64>,
    pub smoothness: Option<f64>,
    pub torque_change: Option<f64>,
    /// W4 for ankle, knee, hip (arm joints take the hip's).
    pub effort: Option<Vec<f64>>,
    pub limits: Option<f64>,
    /// W_f1 / w and W_f2 / w, w the body weight (N).
    pub final_com_per_newton: Option<f64>,
    pub final_velocity_per_newton: Option<f64>,
}

/// The assistive wrench `(F_x, F_y, M_z)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AssistSpec {
    /// `upper_trunk` (maximal assist: under the shoulders) or `hands` (moderate assist).
    pub at: String,
    /// Distance along the trunk from the hip (m), for `upper_trunk`; 0.7 of the trunk if absent.
    pub trunk_distance: Option<f64>,
    /// W6 (default diag(8, 8, 8)).
    #[serde(default = "default_w6")]
    pub weights: Vec<f64>,
    /// Bounds on `(F_x, F_y, M_z)` (N, N, N·m); unbounded if absent.
    pub lower: Option<Vec<f64>>,
    pub upper: Option<Vec<f64>>,
}

fn default_w6() -> Vec<f64> {
    vec![8.0, 8.0, 8.0]
}

/// The mobility-assistance robot's handle (seed 003, Sec. 4.2.1).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HandleSpec {
    /// World position (m) of the handle with the robot arm stretched upright.
    pub origin: Vec<f64>,
    /// Link lengths of the robot's 2-DOF arm (m); 0.285 m each if absent.
    pub link_lengths: Option<Vec<f64>>,
    /// Keep the hands inside the robot's reachable handle box (a hard constraint); default true.
    pub keep_in_workspace: Option<bool>,
}

/// Settings of the `device` method (seed 000): the human holding an assistive
/// device, B-spline transcription, SQP.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DeviceSpec {
    /// `d` (rotary base and telescopic shaft) or `vertical_lift`.
    pub kind: String,
    /// Device D's base (m).
    #[serde(default = "default_device_base")]
    pub base: Vec<f64>,
    /// The lift's guide: `exact` (θ₄ solved from it at every point) or `knots`
    /// (imposed at the interior knots only; the hand drifts between them).
    #[serde(default = "default_lift_guide")]
    pub lift_guide: String,
    #[serde(default = "default_l_i")]
    pub l_i: f64,
    #[serde(default = "default_l_ii")]
    pub l_ii: f64,
    #[serde(default = "default_m_i")]
    pub m_i: f64,
    #[serde(default = "default_m_ii")]
    pub m_ii: f64,
    /// Movement time T (s).
    #[serde(default = "default_device_duration")]
    pub duration: f64,
    /// Control points per angle and per wrench component (cubic).
    #[serde(default = "default_control_points")]
    pub control_points: usize,
    /// Evaluation points of the objective and the path constraints.
    #[serde(default = "default_grid_points")]
    pub grid_points: usize,
    /// Absolute angles θ₁…θ₄ (rad) sitting and standing; θ₅ = π (forearm horizontal).
    pub sit: Vec<f64>,
    pub stand: Vec<f64>,
    /// Seat height (m): the hip stays at or above it; the sitting hip less 1 cm if absent.
    pub seat_height: Option<f64>,
    #[serde(default = "default_wrench_regularisation")]
    pub wrench_regularisation: f64,
    /// Injured knee: |F_x|, |F_y| of the knee reaction bounded (N).
    pub knee_bound: Option<f64>,
    /// Starts of the SQP (the plain guess and perturbed ones); the best is kept.
    #[serde(default = "default_starts")]
    pub starts: usize,
    #[serde(default = "default_sqp_iterations")]
    pub max_iterations: usize,
}

fn default_device_base() -> Vec<f64> {
    vec![-1.2, 0.0]
}
fn default_lift_guide() -> String {
    "exact".into()
}
fn default_l_i() -> f64 {
    0.85
}
fn default_l_ii() -> f64 {
    0.8
}
fn default_m_i() -> f64 {
    12.0
}
fn default_m_ii() -> f64 {
    6.0
}
fn default_device_duration() -> f64 {
    4.0
}
fn default_control_points() -> usize {
    8
}
fn default_grid_points() -> usize {
    41
}
fn default_wrench_regularisation() -> f64 {
    1e-5
}
fn default_starts() -> usize {
    4
}
fn default_sqp_iterations() -> usize {
    300
}

/// Settings of the `standing3d` method (seed 001, intact subjects and amputees): the
/// 3D five-segment chain built from the subject's mass and height (male, as in
/// seed 001); the `[subject]` table is not used for the model.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Standing3dSpec {
    pub mass: f64,
    pub height: f64,
    #[serde(default = "default_3d_duration")]
    pub duration: f64,
    #[serde(default = "default_3d_ctrl")]
    pub control_points: usize,
    #[serde(default = "default_3d_grid")]
    pub grid_points: usize,
    /// Points where the closure c(q) = 0 is imposed; `grid_points` if absent.
    pub collocation_points: Option<usize>,
    /// `collocation` (seed 001's, the default) or `exact` (three coordinates
    /// solved from the closure at every instant).
    #[serde(default = "default_3d_closure")]
    pub closure: String,
    /// Sitting and standing poses (rad, the eleven coordinates); plausible defaults if absent.
    pub q0: Option<Vec<f64>>,
    pub qf: Option<Vec<f64>>,
    #[serde(default = "default_3d_iterations")]
    pub max_iterations: usize,
    /// Table 2's weights by name: `intact` (the default) or `amputee_a1` …
    /// `amputee_a5`, which also give the left leg a passive prosthesis.
    #[serde(default = "default_3d_weights")]
    pub weights: String,
    /// Amputees: the share of the weight carried at the ankles that the prosthesis
    /// bears at both ends (0.4 if neither this nor the forces are given).
    pub prosthesis_share: Option<f64>,
    /// Amputees, instead of the share: the force along the prosthetic shank
    /// (compression, N) at the start and at the end.
    pub prosthesis_axial_force: Option<Vec<f64>>,
    /// Amputees: the force along the prosthetic knee axis (N, positive pointing
    /// laterally) at the start and at the end; zero if absent.
    pub prosthesis_lateral_force: Option<Vec<f64>>,
}

fn default_3d_closure() -> String {
    "collocation".into()
}
fn default_3d_weights() -> String {
    "intact".into()
}

fn default_3d_duration() -> f64 {
    1.6
}
fn default_3d_ctrl() -> usize {
    8
}
fn default_3d_grid() -> usize {
    21
}
fn default_3d_iterations() -> usize {
    200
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
    pub ddp: Option<DdpSpec>,
    pub device: Option<DeviceSpec>,
    pub standing3d: Option<Standing3dSpec>,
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
        if raw.method == "standing3d" {
            let s = raw.standing3d.as_ref().ok_or_else(|| {
                cx.err(
                    "",
                    "standing3d",
                    "method `standing3d` needs a [standing3d] table",
                )
            })?;
            check_standing3d(&cx, s)?;
        }
        if raw.method == "device" {
            let s = raw
                .device
                .as_ref()
                .ok_or_else(|| cx.err("", "device", "method `device` needs a [device] table"))?;
            check_device(&cx, s, &human)?;
        }
        if raw.method == "ddp" {
            let s = raw
                .ddp
                .as_ref()
                .ok_or_else(|| cx.err("", "ddp", "method `ddp` needs a [ddp] table"))?;
            check_ddp(&cx, s, &human)?;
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
            ddp: raw.ddp,
            device: raw.device,
            standing3d: raw.standing3d,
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

/// Weight presets of seed 003, Table 2.
pub const DDP_WEIGHT_PRESETS: [&str; 3] = ["healthy", "unassisted_elderly", "assisted_elderly"];

fn check_ddp(cx: &Ctx, s: &DdpSpec, human: &Human) -> Result<()> {
    let sec = "ddp";
    let n = human.model.nq;
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !human
        .model
        .bodies
        .first()
        .is_some_and(|b| b.joint == crate::model::JointType::Fixed)
    {
        return Err(cx.err(
            "subject",
            "preset",
            "the ddp method needs a foot welded to the floor: `geravand2016_s1`, or segments `three_link_foot` or `six_body`",
        ));
    }
    if !(pos(s.horizon) && s.horizon <= 60.0) {
        return Err(cx.err(sec, "horizon", "must be between 0 and 60 s"));
    }
    if !(pos(s.dt) && s.dt <= s.horizon) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the horizon",
        ));
    }
    let knots = s.horizon / s.dt;
    if (knots - knots.round()).abs() > 1e-6 * knots || knots.round() > 20000.0 {
        return Err(cx.err(
            sec,
            "dt",
            format!(
                "must divide the horizon {} s into at most 20000 whole knots",
                s.horizon
            ),
        ));
    }
    check_n(cx, sec, "q0", &s.q0, n, "one angle per joint")?;
    if let Some(v) = &s.stand {
        check_n(cx, sec, "stand", v, n, "one angle per joint")?;
    }
    if let Some(v) = &s.com_target {
        check_n(cx, sec, "com_target", v, 2, "[x, y] in m")?;
    }
    if !DDP_WEIGHT_PRESETS.contains(&s.weights.as_str()) {
        return Err(cx.err(
            sec,
            "weights",
            format!(
                "unknown preset `{}` (known: {})",
                s.weights,
                DDP_WEIGHT_PRESETS.join(", ")
            ),
        ));
    }
    if !["free", "gravity_compensation"].contains(&s.first_torque.as_str()) {
        return Err(cx.err(
            sec,
            "first_torque",
            "must be `free` or `gravity_compensation`",
        ));
    }
    if !["anatomical", "restricted_ankle"].contains(&s.joint_limits.as_str()) {
        return Err(cx.err(
            sec,
            "joint_limits",
            "must be `anatomical` or `restricted_ankle`",
        ));
    }
    for (key, v) in [("q_min", &s.q_min), ("q_max", &s.q_max)] {
        if let Some(v) = v {
            check_n(cx, sec, key, v, n, "one angle per joint")?;
        }
    }
    if let (Some(lo), Some(hi)) = (&s.q_min, &s.q_max)
        && let Some(j) = (0..n).find(|&j| !(lo[j] < hi[j]))
    {
        return Err(cx.err(
            sec,
            "q_min",
            format!("joint {j}: q_min {} is not below q_max {}", lo[j], hi[j]),
        ));
    }
    if let Some(v) = &s.zmp_window {
        check_n(cx, sec, "zmp_window", v, 2, "[p_min, p_max] in m")?;
        if !(v[0] < v[1]) {
            return Err(cx.err(sec, "zmp_window", "p_min must be below p_max"));
        }
    }
    if !pos(s.speed_limit) {
        return Err(cx.err(sec, "speed_limit", "must be a positive speed (rad/s)"));
    }
    if let Some(t) = &s.torque_limits {
        check_n(cx, sec, "torque_limits", t, n, "one limit per joint (N m)")?;
        if t.iter().any(|v| !(*v >= 0.0)) {
            return Err(cx.err(sec, "torque_limits", "limits must be >= 0 N m"));
        }
    }
    for (key, v) in [
        ("regularise_q", s.regularise_q),
        ("regularise_q_final", s.regularise_q_final),
        ("regularise_tau", s.regularise_tau),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.err(sec, key, "must be >= 0"));
        }
    }
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "must be between 1 and 100000"));
    }
    let w = &s.weight;
    for (key, v) in [
        ("zmp", w.zmp),
        ("smoothness", w.smoothness),
        ("torque_change", w.torque_change),
        ("limits", w.limits),
        ("final_com_per_newton", w.final_com_per_newton),
        ("final_velocity_per_newton", w.final_velocity_per_newton),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v >= 0.0)
        {
            return Err(cx.err("ddp.weight", key, "weights must be >= 0"));
        }
    }
    if let Some(e) = &w.effort {
        check_n(cx, "ddp.weight", "effort", e, 3, "W4 for ankle, knee, hip")?;
    }
    if let Some(a) = &s.assist {
        let asec = "ddp.assist";
        match a.at.as_str() {
            "upper_trunk" => {}
            "hands" => {
                if human.model.body("forearm").is_none() {
                    return Err(cx.err(
                        asec,
                        "at",
                        "`hands` needs a model with arms (segments `six_body`)",
                    ));
                }
            }
            other => {
                return Err(cx.err(
                    asec,
                    "at",
                    format!("unknown point `{other}` (known: upper_trunk, hands)"),
                ));
            }
        }
        if let Some(d) = a.trunk_distance
            && !pos(d)
        {
            return Err(cx.err(asec, "trunk_distance", "must be a positive distance (m)"));
        }
        check_n(cx, asec, "weights", &a.weights, 3, "W6 for Fx, Fy, Mz")?;
        if a.weights.iter().any(|v| *v < 0.0) {
            return Err(cx.err(asec, "weights", "must be >= 0"));
        }
        for (key, v) in [("lower", &a.lower), ("upper", &a.upper)] {
            if let Some(v) = v
                && (v.len() != 3 || v.iter().any(|x| x.is_nan()))
            {
                return Err(cx.err(
                    asec,
                    key,
                    "needs three numbers (inf allowed) for Fx, Fy, Mz",
                ));
            }
        }
    }
    if let Some(h) = &s.handles {
        if s.assist.as_ref().map(|a| a.at.as_str()) != Some("hands") {
            return Err(cx.err(
                "ddp.handles",
                "origin",
                "robot handles need `[ddp.assist] at = \"hands\"`",
            ));
        }
        check_n(cx, "ddp.handles", "origin", &h.origin, 2, "[x, y] in m")?;
        if let Some(l) = &h.link_lengths {
            check_n(cx, "ddp.handles", "link_lengths", l, 2, "two lengths (m)")?;
            if l.iter().any(|v| !pos(*v)) {
                return Err(cx.err("ddp.handles", "link_lengths", "must be positive"));
            }
        }
    }
    Ok(())
}

fn check_device(cx: &Ctx, s: &DeviceSpec, human: &Human) -> Result<()> {
    let sec = "device";
    let b = &human.model.bodies;
    let chain = b.len() == 5
        && b.iter().enumerate().all(|(i, x)| {
            x.joint == crate::model::JointType::Revolute && x.parent == i.checked_sub(1)
        });
    if !chain {
        return Err(cx.err("subject", "preset", "the device method needs the five-link chain hinged at the ankle: `rakshit2017` or segments `five_link`"));
    }
    if !["d", "vertical_lift"].contains(&s.kind.as_str()) {
        return Err(cx.err(
            sec,
            "kind",
            format!("unknown device `{}` (known: d, vertical_lift)", s.kind),
        ));
    }
    if !["exact", "knots"].contains(&s.lift_guide.as_str()) {
        return Err(cx.err(sec, "lift_guide", "must be `exact` or `knots`"));
    }
    let pos = |v: f64| v.is_finite() && v > 0.0;
    check_n(cx, sec, "base", &s.base, 2, "[x, y] in m")?;
    for (k, v) in [
        ("l_i", s.l_i),
        ("l_ii", s.l_ii),
        ("m_i", s.m_i),
        ("m_ii", s.m_ii),
        ("duration", s.duration),
    ] {
        if !pos(v) {
            return Err(cx.err(sec, k, "must be > 0"));
        }
    }
    if s.control_points < 7 || s.control_points > 60 {
        return Err(cx.err(
            sec,
            "control_points",
            "between 7 and 60 (six hold the end poses at rest)",
        ));
    }
    if s.grid_points < 2 || s.grid_points > 2000 {
        return Err(cx.err(sec, "grid_points", "between 2 and 2000"));
    }
    check_n(
        cx,
        sec,
        "sit",
        &s.sit,
        4,
        "absolute angles of shank, thigh, trunk, upper arm (rad)",
    )?;
    check_n(
        cx,
        sec,
        "stand",
        &s.stand,
        4,
        "absolute angles of shank, thigh, trunk, upper arm (rad)",
    )?;
    if let Some(h) = s.seat_height
        && !h.is_finite()
    {
        return Err(cx.err(sec, "seat_height", "must be a finite height (m)"));
    }
    if !(s.wrench_regularisation.is_finite() && s.wrench_regularisation >= 0.0) {
        return Err(cx.err(sec, "wrench_regularisation", "must be >= 0"));
    }
    if let Some(k) = s.knee_bound
        && !pos(k)
    {
        return Err(cx.err(sec, "knee_bound", "must be a positive force (N)"));
    }
    if s.starts == 0 || s.starts > 50 {
        return Err(cx.err(sec, "starts", "between 1 and 50"));
    }
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "between 1 and 100000"));
    }
    Ok(())
}

fn check_standing3d(cx: &Ctx, s: &Standing3dSpec) -> Result<()> {
    let sec = "standing3d";
    if !(s.mass.is_finite() && s.mass > 0.0) {
        return Err(cx.err(sec, "mass", "must be a positive number of kg"));
    }
    if !(s.height.is_finite() && (0.5..=2.6).contains(&s.height)) {
        return Err(cx.err(sec, "height", "must be between 0.5 and 2.6 m"));
    }
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= 20.0) {
        return Err(cx.err(sec, "duration", "must be between 0 and 20 s"));
    }
    if s.control_points < 7 || s.control_points > 30 {
        return Err(cx.err(
            sec,
            "control_points",
            "between 7 and 30 (four hold the end poses at rest)",
        ));
    }
    if s.grid_points < 3 || s.grid_points > 400 {
        return Err(cx.err(sec, "grid_points", "between 3 and 400"));
    }
    if let Some(c) = s.collocation_points
        && !(3..=400).contains(&c)
    {
        return Err(cx.err(sec, "collocation_points", "between 3 and 400"));
    }
    if !matches!(s.closure.as_str(), "collocation" | "exact") {
        return Err(cx.err(
            sec,
            "closure",
            format!("unknown `{}`: collocation or exact", s.closure),
        ));
    }
    for (k, v) in [("q0", &s.q0), ("qf", &s.qf)] {
        if let Some(v) = v {
            check_n(cx, sec, k, v, 11, "the eleven coordinates (rad)")?;
        }
    }
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "between 1 and 100000"));
    }
    if crate::problems::standing3d::table2(&s.weights).is_none() {
        return Err(cx.err(
            sec,
            "weights",
            format!(
                "unknown `{}`: intact, amputee_a1, amputee_a2, amputee_a3, amputee_a4 or amputee_a5",
                s.weights
            ),
        ));
    }
    let amputee = s.weights.starts_with("amputee");
    for (k, given) in [
        ("prosthesis_share", s.prosthesis_share.is_some()),
        ("prosthesis_axial_force", s.prosthesis_axial_force.is_some()),
        (
            "prosthesis_lateral_force",
            s.prosthesis_lateral_force.is_some(),
        ),
    ] {
        if given && !amputee {
            return Err(cx.err(
                sec,
                k,
                "only for amputee weights (`weights = \"amputee_a…\"`)",
            ));
        }
    }
    if let Some(v) = s.prosthesis_share
        && !(v.is_finite() && (0.0..=1.0).contains(&v))
    {
        return Err(cx.err(sec, "prosthesis_share", "must be between 0 and 1"));
    }
    if s.prosthesis_share.is_some() && s.prosthesis_axial_force.is_some() {
        return Err(cx.err(
            sec,
            "prosthesis_axial_force",
            "give prosthesis_share or prosthesis_axial_force, not both",
        ));
    }
    for (k, v) in [
        ("prosthesis_axial_force", &s.prosthesis_axial_force),
        ("prosthesis_lateral_force", &s.prosthesis_lateral_force),
    ] {
        if let Some(v) = v {
            check_n(cx, sec, k, v, 2, "[start, end] (N)")?;
        }
    }
    if let Some(v) = &s.prosthesis_axial_force
        && v.iter().any(|f| *f < 0.0)
    {
        return Err(cx.err(
            sec,
            "prosthesis_axial_force",
            "must not be negative: the ground pushes on the foot, it cannot pull",
        ));
    }
    Ok(())
}
