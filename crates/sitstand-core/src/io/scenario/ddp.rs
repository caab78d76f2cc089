//! `[ddp]`: seed 003's sit-to-stand as optimal feedback control, solved by
//! control-limited DDP.

mod check;
pub(super) use check::check;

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
