//! `[ddp]`: seed 003's sit-to-stand as optimal feedback control, solved by
//! control-limited DDP.

use super::{Ctx, MAX_DISTANCE, MAX_WEIGHT, check_n};
use crate::error::Result;
use crate::model::human::Human;
use serde::Deserialize;

choice! {
    /// Weight preset of seed 003, Table 2 (a column).
    pub enum WeightPreset ("preset") {
        /// Table 2's healthy subject, rising unassisted.
        Healthy = "healthy",
        /// Table 2's elderly subject, rising unassisted.
        UnassistedElderly = "unassisted_elderly",
        /// Table 2's elderly subject, rising with the assistive wrench of `[ddp.assist]`.
        AssistedElderly = "assisted_elderly",
        /// Fitted by `sitstand fit` on STS_SB's natural rises (data/ioc_presets.toml).
        StsSbNatural = "sts_sb_natural",
        /// Fitted on STS_SB's momentum-transfer rises.
        StsSbMomentumTransfer = "sts_sb_momentum_transfer",
        /// Four weights fitted on STS_SB's natural rises, from `sts_sb_natural`.
        StsSbNaturalFour = "sts_sb_natural_four",
    }
}

choice! {
    /// Whether the torque change at the first knot is penalised.
    pub enum FirstTorque ("rule") {
        /// Not penalised.
        Free = "free",
        /// Penalised against gravity compensation at the start pose.
        GravityCompensation = "gravity_compensation",
    }
}

choice! {
    /// The joint ranges.
    pub enum JointLimits ("limits") {
        /// The anatomical ranges of every joint.
        Anatomical = "anatomical",
        /// Maximal assist: knees and feet held, the ankle narrowed to 85°-125°.
        RestrictedAnkle = "restricted_ankle",
    }
}

choice! {
    /// Where the assistive wrench acts.
    pub enum AssistPoint ("point") {
        /// Under the shoulders (maximal assist).
        UpperTrunk = "upper_trunk",
        /// At the hands (moderate assist); needs a model with arms.
        Hands = "hands",
    }
}

/// The movement time: fixed seconds, or `"free"`, found by the optimiser
/// between the bounds of `[ddp.free_time]` against its time term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Horizon {
    /// A fixed movement time T (s).
    Fixed(f64),
    /// T chosen by the optimiser within `[ddp.free_time] bounds`.
    Free,
}

impl Horizon {
    /// The fixed time, or the free time's first guess.
    pub fn seconds_or(self, guess: f64) -> f64 {
        match self {
            Horizon::Fixed(t) => t,
            Horizon::Free => guess,
        }
    }
}

impl<'de> Deserialize<'de> for Horizon {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Horizon;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a movement time in s or \"free\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Horizon, E> {
                Ok(Horizon::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Horizon, E> {
                Ok(Horizon::Fixed(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Horizon, E> {
                match v {
                    "free" => Ok(Horizon::Free),
                    _ => Err(E::custom(format!(
                        "unknown horizon `{v}`: a movement time in s or \"free\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `[ddp.free_time]`: the bounds, the time term and the grid of a free movement time.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FreeTimeSpec {
    /// `[T_min, T_max]` (s).
    #[serde(default = "default_time_bounds")]
    pub bounds: Vec<f64>,
    /// The time term `weight · (m g H)² · T`: a cost per second of movement in
    /// units of the squared weight moment `m g H` (N·m) of the subject (mass m,
    /// height H), so that it scales with the effort terms across subjects.
    pub weight: f64,
    /// Number of knots; `dt = T / knots`.
    #[serde(default = "default_free_knots")]
    pub knots: usize,
    /// First guess of T (s); the middle of the bounds if absent.
    pub guess: Option<f64>,
    /// Stop when the bracket of the optimal T is this narrow (s).
    #[serde(default = "default_time_tolerance")]
    pub tolerance: f64,
}

fn default_time_bounds() -> Vec<f64> {
    vec![0.6, 4.0]
}
fn default_free_knots() -> usize {
    150
}
fn default_time_tolerance() -> f64 {
    2e-3
}

/// When a DDP solve is refined by Newton steps on its KKT conditions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Refine {
    /// When the hard limits were active (the augmented Lagrangian raised its
    /// penalty): then the DDP ends feasible but not stationary.
    #[default]
    Auto,
    /// After every solve.
    Always,
    /// Never: the DDP's solution is the result.
    Never,
}

/// Settings of the `ddp` method (seed 003): sit-to-stand as optimal feedback
/// control, solved by control-limited DDP.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DdpSpec {
    /// Movement time T (s), or `"free"` with `[ddp.free_time]`.
    #[serde(default = "default_horizon")]
    pub horizon: Horizon,
    /// `[ddp.free_time]`, with `horizon = "free"` only: the bounds, time term
    /// and knots of the free movement time.
    pub free_time: Option<FreeTimeSpec>,
    /// Knot spacing Δt (s).
    #[serde(default = "default_ddp_dt")]
    pub dt: f64,
    /// How the dynamics are discretised over one knot: `euler` (the paper's),
    /// `semi_implicit_euler` or `rk4`.
    #[serde(default = "default_integrator")]
    pub integrator: IntegratorName,
    /// Start pose (rad), one angle per joint; solved from `[chair]` if absent.
    pub q0: Option<Vec<f64>>,
    /// Start joint rates (rad/s); at rest if absent.
    pub v0: Option<Vec<f64>>,
    /// The standing pose whose CoM is the target; upright (shank vertical, the rest
    /// straight) if absent.
    pub stand: Option<Vec<f64>>,
    /// The CoM target (m), instead of `stand`.
    pub com_target: Option<Vec<f64>>,
    /// The standing target's CoM this far in front of where `stand` puts it (m):
    /// in quiet standing the CoM lies a few cm in front of the ankle.
    #[serde(default)]
    pub stand_com_forward: f64,
    /// Weight preset: a Table 2 column (`healthy`, `unassisted_elderly`,
    /// `assisted_elderly`) or a set fitted by `sitstand fit` (`sts_sb_*`).
    #[serde(default = "default_weight_preset")]
    pub weights: WeightPreset,
    /// Overrides of single weights.
    #[serde(default)]
    pub weight: WeightOverrides,
    /// The C2 term: `acceleration` (|q̈|², as printed) or `jerk` (the true jerk).
    #[serde(default = "default_smoothness")]
    pub smoothness: SmoothnessName,
    /// Penalise the torque change at the first knot against gravity compensation
    /// (`gravity_compensation`) or not (`free`).
    #[serde(default = "default_first_torque")]
    pub first_torque: FirstTorque,
    /// ZMP window `[p_min, p_max]` (m); the base of support if absent.
    pub zmp_window: Option<Vec<f64>>,
    /// `anatomical` or `restricted_ankle` (maximal assist), or explicit limits below.
    #[serde(default = "default_limits")]
    pub joint_limits: JointLimits,
    /// Lower joint limits (rad), one per joint, overriding `joint_limits`.
    pub q_min: Option<Vec<f64>>,
    /// Upper joint limits (rad), one per joint, each above its `q_min`.
    pub q_max: Option<Vec<f64>>,
    /// Symmetric joint-speed limit (rad/s).
    #[serde(default = "default_speed_limit")]
    pub speed_limit: f64,
    /// Joint limits also as hard constraints (augmented Lagrangian). Default: on when
    /// torque limits or assistance are given.
    pub hard_limits: Option<bool>,
    /// `|τ_j| ≤ torque_limits[j]` (N·m), per lumped joint (both legs together).
    pub torque_limits: Option<Vec<f64>>,
    /// Running weight of the quadratic regularisation of `q` toward `stand`.
    #[serde(default)]
    pub regularise_q: f64,
    /// Terminal weight of the quadratic regularisation of `q` toward `stand`.
    #[serde(default)]
    pub regularise_q_final: f64,
    /// Running weight of the quadratic regularisation of `τ` toward zero.
    #[serde(default)]
    pub regularise_tau: f64,
    /// DDP iterations over all outer (augmented Lagrangian) loops.
    #[serde(default = "default_ddp_iterations")]
    pub max_iterations: usize,
    /// `single` (every iterate a rollout) or `multiple` (feasibility-driven
    /// multiple shooting, Crocoddyl's FDDP).
    #[serde(default)]
    pub shooting: ShootingName,
    /// The KKT stopping rule's tolerance (relative model decrease of the full
    /// step); 0 for the cost-change rule alone.
    pub kkt_tolerance: Option<f64>,
    /// The Newton refinement to a KKT point after the DDP
    /// (`solvers::al_newton`).
    #[serde(default)]
    pub refine: Refine,
    /// `[ddp.assist]`: the assistive wrench on the person and its weights.
    pub assist: Option<AssistSpec>,
    /// `[ddp.handles]`: the mobility-assistance robot's handle the hands hold
    /// (with `[ddp.assist] at = "hands"`).
    pub handles: Option<HandleSpec>,
    /// Two legs with their own torque limits (`problems::two_legs`).
    pub legs: Option<LegsSpec>,
    /// The user-listed `[[cost]]` terms replace the default cost of Table 2 instead
    /// of adding to it.
    #[serde(default)]
    pub replace_default_cost: bool,
}

choice! {
    /// How `ddp.integrator` discretises the dynamics over one knot (the problem's
    /// `Integrator`): explicit Euler as seed 003 does, its symplectic variant, or
    /// classical Runge-Kutta.
    pub enum IntegratorName ("integrator") {
        /// `q⁺ = q + Δt q̇`, `q̇⁺ = q̇ + Δt q̈` (seed 003's, Appendix A).
        Euler = "euler",
        /// `q̇⁺ = q̇ + Δt q̈`, `q⁺ = q + Δt q̇⁺` (symplectic).
        SemiImplicitEuler = "semi_implicit_euler",
        /// Classical Runge-Kutta, four forward dynamics per knot.
        Rk4 = "rk4",
    }
}

choice! {
    /// What `ddp.smoothness` penalises as C2: `|q̈|²` as seed 003 prints it, or the
    /// true jerk.
    pub enum SmoothnessName ("smoothness term") {
        /// `|q̈|²`, as seed 003 prints C2 (it calls it jerk).
        Acceleration = "acceleration",
        /// The true jerk `|(q̈ − q̈₋)/Δt|²`.
        Jerk = "jerk",
    }
}

choice! {
    /// `ddp.shooting`: every iterate a rollout of its controls (`single`), or
    /// feasibility-driven multiple shooting (`multiple`, Crocoddyl's FDDP).
    #[derive(Default)]
    pub enum ShootingName ("shooting") {
        /// Classical DDP: every iterate the rollout of its controls.
        #[default]
        Single = "single",
        /// Feasibility-driven multiple shooting (FDDP): gaps between knots
        /// allowed while iterating, closed by a full step.
        Multiple = "multiple",
    }
}

fn default_horizon() -> Horizon {
    Horizon::Fixed(1.5)
}
fn default_ddp_dt() -> f64 {
    0.01
}
fn default_integrator() -> IntegratorName {
    IntegratorName::Euler
}
fn default_weight_preset() -> WeightPreset {
    WeightPreset::Healthy
}
fn default_smoothness() -> SmoothnessName {
    SmoothnessName::Acceleration
}
fn default_first_torque() -> FirstTorque {
    FirstTorque::Free
}
fn default_limits() -> JointLimits {
    JointLimits::Anatomical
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
    /// W1, the ZMP window term.
    pub zmp: Option<f64>,
    /// W2, the smoothness term C2.
    pub smoothness: Option<f64>,
    /// W3, the torque-change term.
    pub torque_change: Option<f64>,
    /// W4 for ankle, knee, hip (arm joints take the hip's).
    pub effort: Option<Vec<f64>>,
    /// W5, the joint-limit hinges.
    pub limits: Option<f64>,
    /// W_f1 / w, the final CoM position term per newton of body weight w.
    pub final_com_per_newton: Option<f64>,
    /// W_f2 / w, the final CoM velocity term per newton of body weight w.
    pub final_velocity_per_newton: Option<f64>,
}

/// `[ddp.legs]`: the left and the right leg's own torque limits (N·m) at the
/// leg joints (the first joints of the chain: ankle, knee, hip), so that one
/// weak knee beside a strong one can be modelled.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LegsSpec {
    /// |τ| ≤ value (N·m) of the left leg alone, one per leg joint from the
    /// ankle up (1 to 3 values).
    pub left_torque_limits: Vec<f64>,
    /// The right leg's, as many as the left's.
    pub right_torque_limits: Vec<f64>,
}

/// The assistive wrench `(F_x, F_y, M_z)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AssistSpec {
    /// `upper_trunk` (maximal assist: under the shoulders) or `hands` (moderate assist).
    pub at: AssistPoint,
    /// Distance along the trunk from the hip (m), for `upper_trunk`; 0.7 of the trunk if absent.
    pub trunk_distance: Option<f64>,
    /// W6 (default diag(8, 8, 8)).
    #[serde(default = "default_w6")]
    pub weights: Vec<f64>,
    /// Lower bounds on `(F_x, F_y, M_z)` (N, N, N·m), `-inf` for none;
    /// unbounded if absent.
    pub lower: Option<Vec<f64>>,
    /// Upper bounds on `(F_x, F_y, M_z)`, each at or above its `lower`.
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

pub(super) fn check(cx: &Ctx, s: &DdpSpec, human: &Human, chair: bool) -> Result<()> {
    let sec = "ddp";
    let n = human.model.nq;
    check_foot(cx, s, human, chair)?;
    check_horizon(cx, s)?;
    check_start(cx, s, n, chair)?;
    if let Some(v) = s.kkt_tolerance {
        // a relative model decrease: beyond 1e-2 it would stop far from an optimum
        cx.range(sec, "kkt_tolerance", v, 0.0, 1e-2, "")?;
    }
    check_target(cx, s, n)?;
    check_limits(cx, s, n)?;
    if let Some(legs) = &s.legs {
        check_legs(cx, s, legs, n)?;
    }
    check_torque_limits(cx, s, n)?;
    check_regularisation(cx, s)?;
    if s.max_iterations == 0 || s.max_iterations > 100_000 {
        return Err(cx.err(sec, "max_iterations", "must be between 1 and 100000"));
    }
    check_weights(cx, &s.weight)?;
    if let Some(a) = &s.assist {
        check_assist(cx, a, human)?;
    }
    if let Some(h) = &s.handles {
        check_handles(cx, h, s.assist.as_ref())?;
    }
    Ok(())
}

/// The welded foot that seed 003's default cost (its ZMP window) and a
/// `[chair]` (its seated balance limits) need.
fn check_foot(cx: &Ctx, s: &DdpSpec, human: &Human, chair: bool) -> Result<()> {
    let welded = human.model.welded_root();
    // seed 003's cost needs the welded foot for its ZMP; a cost of the user's own
    // (`replace_default_cost`) may do without one
    if !welded && !s.replace_default_cost {
        return Err(cx.err(
            "subject",
            "preset",
            "the ddp method's default cost (its ZMP window) needs a foot welded to the floor: \
             `geravand2016_s1`, or segments `three_link_foot` or `six_body`; a model without a \
             foot needs `replace_default_cost = true` and [[cost]] terms",
        ));
    }
    if !welded && chair {
        return Err(cx.err(
            "subject",
            "preset",
            "a [chair] needs a foot welded to the floor (the seated balance limits use its ZMP)",
        ));
    }
    Ok(())
}

/// `horizon` and `dt`, or `horizon = "free"` with its `[ddp.free_time]`.
fn check_horizon(cx: &Ctx, s: &DdpSpec) -> Result<()> {
    match (s.horizon, &s.free_time) {
        (Horizon::Fixed(t), None) => check_fixed_horizon(cx, t, s.dt),
        (Horizon::Fixed(_), Some(_)) => Err(cx.err(
            "ddp.free_time",
            "weight",
            "[ddp.free_time] needs `horizon = \"free\"`",
        )),
        (Horizon::Free, None) => Err(cx.err(
            "ddp",
            "horizon",
            "`horizon = \"free\"` needs a [ddp.free_time] table with the time term's `weight`",
        )),
        (Horizon::Free, Some(f)) => check_free_time(cx, f),
    }
}

/// The start state: `q0` (or a `[chair]` to start seated on) and `v0`.
fn check_start(cx: &Ctx, s: &DdpSpec, n: usize, chair: bool) -> Result<()> {
    let sec = "ddp";
    match &s.q0 {
        Some(q0) => check_n(cx, sec, "q0", q0, n, "one angle per joint")?,
        None if !chair => {
            return Err(cx.err(
                sec,
                "q0",
                "a start pose is needed: give `q0`, or a [chair] to start seated on",
            ));
        }
        None => {}
    }
    if let Some(v0) = &s.v0 {
        check_n(cx, sec, "v0", v0, n, "one rate per joint (rad/s)")?;
        if v0.iter().any(|v| v.abs() > s.speed_limit) {
            return Err(cx.err(sec, "v0", "a start rate is beyond ddp.speed_limit"));
        }
    }
    if let Some(q0) = &s.q0 {
        cx.angles(sec, "q0", q0)?;
    }
    Ok(())
}

/// The standing target: `stand`, `com_target` and `stand_com_forward`.
fn check_target(cx: &Ctx, s: &DdpSpec, n: usize) -> Result<()> {
    let sec = "ddp";
    if let Some(v) = &s.stand {
        check_n(cx, sec, "stand", v, n, "one angle per joint")?;
        cx.angles(sec, "stand", v)?;
    }
    if let Some(v) = &s.com_target {
        check_n(cx, sec, "com_target", v, 2, "[x, y] in m")?;
        cx.range_all(sec, "com_target", v, -MAX_DISTANCE, MAX_DISTANCE, " m")?;
    }
    if !(s.stand_com_forward.is_finite() && s.stand_com_forward.abs() <= 0.2) {
        return Err(cx.err(sec, "stand_com_forward", "must be between -0.2 and 0.2 m"));
    }
    Ok(())
}

/// The bounds on the state: `q_min`/`q_max`, the ZMP window and the speed limit.
fn check_limits(cx: &Ctx, s: &DdpSpec, n: usize) -> Result<()> {
    let sec = "ddp";
    for (key, v) in [("q_min", &s.q_min), ("q_max", &s.q_max)] {
        if let Some(v) = v {
            check_n(cx, sec, key, v, n, "one angle per joint")?;
            cx.angles(sec, key, v)?;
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
        cx.range_all(sec, "zmp_window", v, -MAX_DISTANCE, MAX_DISTANCE, " m")?;
        if !(v[0] < v[1]) {
            return Err(cx.err(sec, "zmp_window", "p_min must be below p_max"));
        }
    }
    if !(s.speed_limit.is_finite() && s.speed_limit > 0.0) {
        return Err(cx.err(sec, "speed_limit", "must be a positive speed (rad/s)"));
    }
    cx.range(sec, "speed_limit", s.speed_limit, 0.0, 100.0, " rad/s")
}

/// The lumped `torque_limits`, one per joint.
fn check_torque_limits(cx: &Ctx, s: &DdpSpec, n: usize) -> Result<()> {
    let sec = "ddp";
    if let Some(t) = &s.torque_limits {
        check_n(cx, sec, "torque_limits", t, n, "one limit per joint (N m)")?;
        if t.iter().any(|v| !(*v >= 0.0)) {
            return Err(cx.err(sec, "torque_limits", "limits must be >= 0 N m"));
        }
        // 1e9 is the shipped examples' "no limit" for the arm joints
        cx.range_all(sec, "torque_limits", t, 0.0, 1e10, " N m")?;
    }
    Ok(())
}

/// The weights of the quadratic regularisation toward `stand`.
fn check_regularisation(cx: &Ctx, s: &DdpSpec) -> Result<()> {
    for (key, v) in [
        ("regularise_q", s.regularise_q),
        ("regularise_q_final", s.regularise_q_final),
        ("regularise_tau", s.regularise_tau),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.err("ddp", key, "must be >= 0"));
        }
        cx.range("ddp", key, v, 0.0, MAX_WEIGHT, "")?;
    }
    Ok(())
}

fn check_fixed_horizon(cx: &Ctx, horizon: f64, dt: f64) -> Result<()> {
    let sec = "ddp";
    if !(horizon.is_finite() && horizon > 0.0 && horizon <= 60.0) {
        return Err(cx.err(sec, "horizon", "must be between 0 and 60 s"));
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= horizon) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the horizon",
        ));
    }
    let knots = horizon / dt;
    if (knots - knots.round()).abs() > 1e-6 * knots || knots.round() > 20000.0 {
        return Err(cx.err(
            sec,
            "dt",
            format!("must divide the horizon {horizon} s into at most 20000 whole knots"),
        ));
    }
    Ok(())
}

fn check_free_time(cx: &Ctx, f: &FreeTimeSpec) -> Result<()> {
    let sec = "ddp.free_time";
    check_n(cx, sec, "bounds", &f.bounds, 2, "[T_min, T_max] in s")?;
    let [lo, hi] = [f.bounds[0], f.bounds[1]];
    if !(lo > 0.0 && lo < hi && hi <= 60.0) {
        return Err(cx.err(sec, "bounds", "needs 0 < T_min < T_max <= 60 s"));
    }
    if !(f.weight.is_finite() && f.weight >= 0.0 && f.weight <= 1e6) {
        return Err(cx.err(sec, "weight", "must be between 0 and 1e6"));
    }
    if !(10..=20000).contains(&f.knots) {
        return Err(cx.err(sec, "knots", "must be between 10 and 20000"));
    }
    if let Some(g) = f.guess
        && !(g >= lo && g <= hi)
    {
        return Err(cx.err(sec, "guess", "must lie within the bounds"));
    }
    if !(f.tolerance.is_finite() && f.tolerance > 0.0 && f.tolerance < hi - lo) {
        return Err(cx.err(
            sec,
            "tolerance",
            "must be a positive time below T_max - T_min",
        ));
    }
    Ok(())
}

fn check_weights(cx: &Ctx, w: &WeightOverrides) -> Result<()> {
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
        if let Some(v) = v {
            cx.range("ddp.weight", key, v, 0.0, MAX_WEIGHT, "")?;
        }
    }
    if let Some(e) = &w.effort {
        check_n(cx, "ddp.weight", "effort", e, 3, "W4 for ankle, knee, hip")?;
        // a negative effort weight rewards torque: the optimum is unbounded (issue 19)
        cx.range_all("ddp.weight", "effort", e, 0.0, MAX_WEIGHT, "")?;
    }
    Ok(())
}

fn check_assist(cx: &Ctx, a: &AssistSpec, human: &Human) -> Result<()> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let asec = "ddp.assist";
    if a.at == AssistPoint::Hands && human.model.body("forearm").is_none() {
        return Err(cx.err(
            asec,
            "at",
            "`hands` needs a model with arms (segments `six_body`)",
        ));
    }
    if let Some(d) = a.trunk_distance
        && !pos(d)
    {
        return Err(cx.err(asec, "trunk_distance", "must be a positive distance (m)"));
    }
    if let Some(d) = a.trunk_distance {
        cx.range(asec, "trunk_distance", d, 0.0, 2.0, " m")?;
    }
    check_n(cx, asec, "weights", &a.weights, 3, "W6 for Fx, Fy, Mz")?;
    if a.weights.iter().any(|v| *v < 0.0) {
        return Err(cx.err(asec, "weights", "must be >= 0"));
    }
    cx.range_all(asec, "weights", &a.weights, 0.0, MAX_WEIGHT, "")?;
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
    // the bounds meet in a clamp, which needs lower <= upper
    let inf = [f64::INFINITY; 3];
    let lo = a.lower.as_deref().unwrap_or(&[f64::NEG_INFINITY; 3]);
    let hi = a.upper.as_deref().unwrap_or(&inf);
    if let Some(i) = (0..3).find(|&i| !(lo[i] <= hi[i])) {
        return Err(cx.err_at(
            asec,
            "lower",
            &format!("lower[{i}]"),
            format!("{} is above {asec}.upper[{i}] = {}", lo[i], hi[i]),
        ));
    }
    Ok(())
}

fn check_handles(cx: &Ctx, h: &HandleSpec, assist: Option<&AssistSpec>) -> Result<()> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if assist.map(|a| a.at) != Some(AssistPoint::Hands) {
        return Err(cx.err(
            "ddp.handles",
            "origin",
            "robot handles need `[ddp.assist] at = \"hands\"`",
        ));
    }
    check_n(cx, "ddp.handles", "origin", &h.origin, 2, "[x, y] in m")?;
    cx.range_all(
        "ddp.handles",
        "origin",
        &h.origin,
        -MAX_DISTANCE,
        MAX_DISTANCE,
        " m",
    )?;
    if let Some(l) = &h.link_lengths {
        check_n(cx, "ddp.handles", "link_lengths", l, 2, "two lengths (m)")?;
        if l.iter().any(|v| !pos(*v)) {
            return Err(cx.err("ddp.handles", "link_lengths", "must be positive"));
        }
        cx.range_all("ddp.handles", "link_lengths", l, 0.0, 5.0, " m")?;
    }
    Ok(())
}

fn check_legs(cx: &Ctx, s: &DdpSpec, legs: &LegsSpec, n: usize) -> Result<()> {
    let sec = "ddp.legs";
    let l = legs.left_torque_limits.len();
    if l == 0 || l > n.min(3) {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            format!(
                "one limit per leg joint (ankle, knee, hip): 1 to {}, got {l}",
                n.min(3)
            ),
        ));
    }
    if legs.right_torque_limits.len() != l {
        return Err(cx.err(
            sec,
            "right_torque_limits",
            format!(
                "as many limits as left_torque_limits ({l}), got {}",
                legs.right_torque_limits.len()
            ),
        ));
    }
    for key in ["left_torque_limits", "right_torque_limits"] {
        let v = if key == "left_torque_limits" {
            &legs.left_torque_limits
        } else {
            &legs.right_torque_limits
        };
        cx.range_all(sec, key, v, 0.0, 1e10, " N m")?;
    }
    if s.torque_limits.is_some() {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            "give the leg joints' limits per leg here, or the lumped `ddp.torque_limits`, not both",
        ));
    }
    if s.horizon == Horizon::Free {
        return Err(cx.err(
            sec,
            "left_torque_limits",
            "two legs need a fixed horizon (not yet with `horizon = \"free\"`)",
        ));
    }
    Ok(())
}
