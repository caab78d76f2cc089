//! `[ddp]`: seed 003's sit-to-stand as optimal feedback control, solved by
//! control-limited DDP.

mod check;
pub(super) use check::check;

use serde::Deserialize;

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

fn default_ddp_dt() -> f64 {
    0.01
}
fn default_integrator() -> IntegratorName {
    IntegratorName::Euler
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
