//! `[task]`: what the rise must do and what it costs, whatever method solves it:
//! the movement time (`horizon`, fixed or `"free"` with `[task.free_time]`), the
//! standing target, and the cost (a weight preset, single-weight overrides in
//! `[task.weight]`, and the `[[cost]]` terms, which add to the preset's cost or,
//! with `replace_default_cost`, replace it).
//!
//! Each method reads what it can honour (docs/scenario.md has the table); a key
//! written here that the scenario's method does not read is an error naming it,
//! so that a setting is never silently ignored.

use super::{Ctx, MAX_DISTANCE, MAX_WEIGHT, check_n};
use crate::error::Result;
use serde::Deserialize;

choice! {
    /// Weight preset of seed 003, Table 2 (a column).
    pub enum WeightPreset ("preset") {
        /// Table 2's healthy subject, rising unassisted.
        Healthy = "healthy",
        /// Table 2's elderly subject, rising unassisted.
        UnassistedElderly = "unassisted_elderly",
        /// Table 2's elderly subject, rising with the assistive wrench of `[device]`.
        AssistedElderly = "assisted_elderly",
        /// Fitted by `sitstand fit` on STS_SB's natural rises (data/ioc_presets.toml).
        StsSbNatural = "sts_sb_natural",
        /// Fitted on STS_SB's momentum-transfer rises.
        StsSbMomentumTransfer = "sts_sb_momentum_transfer",
        /// Four weights fitted on STS_SB's natural rises, from `sts_sb_natural`.
        StsSbNaturalFour = "sts_sb_natural_four",
    }
}

/// The movement time: fixed seconds, or `"free"`, found by the optimiser
/// between the bounds of `[task.free_time]` against its time term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Horizon {
    /// A fixed movement time T (s).
    Fixed(f64),
    /// T chosen by the optimiser within `[task.free_time] bounds`.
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

/// `[task.free_time]`: the bounds, the time term and the grid of a free movement time.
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
    /// W6 for `(F_x, F_y, M_z)` of a held device's wrench on the person (the
    /// cost of the help it gives); seed 003's moderate assist, `[8, 8, 8]`, if
    /// absent.
    pub assist: Option<Vec<f64>>,
}

/// `[task]` as written, every key optional.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTask {
    horizon: Option<Horizon>,
    free_time: Option<FreeTimeSpec>,
    weights: Option<WeightPreset>,
    #[serde(default)]
    weight: WeightOverrides,
    stand: Option<Vec<f64>>,
    com_target: Option<Vec<f64>>,
    stand_com_forward: Option<f64>,
    #[serde(default)]
    replace_default_cost: bool,
    balance_margin: Option<f64>,
}

/// The task: what the rise must do and what it costs, with the method's
/// defaults filled in where `[task]` is silent.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    /// Movement time T (s), or `"free"` with [`TaskSpec::free_time`]. Default:
    /// the method's (`ddp` 1.5 s, `direct` 4 s, `3d` 1.6 s; `controller` needs it).
    pub horizon: Horizon,
    /// `[task.free_time]`, with `horizon = "free"` only (`ddp`): the bounds, the
    /// time term and the knots of the free movement time.
    pub free_time: Option<FreeTimeSpec>,
    /// Weight preset (`ddp`): a Table 2 column (`healthy`, `unassisted_elderly`,
    /// `assisted_elderly`) or a set fitted by `sitstand fit` (`sts_sb_*`).
    pub weights: WeightPreset,
    /// `[task.weight]`: overrides of single weights of the preset (`ddp`).
    pub weight: WeightOverrides,
    /// The standing pose whose CoM is the target (rad, one angle per joint);
    /// upright (shank vertical, the rest straight) if absent (`ddp`).
    pub stand: Option<Vec<f64>>,
    /// The CoM target (m), instead of `stand` (`ddp`).
    pub com_target: Option<Vec<f64>>,
    /// The standing target's CoM this far in front of where `stand` puts it (m):
    /// in quiet standing the CoM lies a few cm in front of the ankle (`ddp`).
    pub stand_com_forward: f64,
    /// The `[[cost]]` terms replace the preset's cost instead of adding to it (`ddp`).
    pub replace_default_cost: bool,
    /// The least distance (m) the zero-moment point must keep inside the foot
    /// wherever the floor carries the person (`ddp`, `direct`): a stated
    /// minimum is checked (`balance_margin`), and under `ddp` the cost's
    /// support window is the foot less it. `None`: the foot's edge, with the
    /// margin reported but not held to a minimum.
    pub balance_margin: Option<f64>,
    /// The keys `[task]` wrote (with `weight.` and `free_time.` for the
    /// sub-tables), so that a method can refuse the ones it does not read.
    pub written: Vec<String>,
}

impl TaskSpec {
    /// The task of a scenario whose `[task]` is `raw`, with the method's default
    /// movement time; its keys checked on their own (a method checks what it
    /// reads against its model).
    pub(super) fn build(
        cx: &Ctx,
        raw: RawTask,
        table: Option<&toml::Table>,
        default_horizon: Option<f64>,
    ) -> Result<TaskSpec> {
        let mut written = vec![];
        if let Some(t) = table {
            for (k, v) in t {
                match v {
                    toml::Value::Table(sub) if k != "horizon" => {
                        written.extend(sub.keys().map(|s| format!("{k}.{s}")))
                    }
                    _ => written.push(k.clone()),
                }
            }
        }
        let horizon = match (raw.horizon, default_horizon) {
            (Some(h), _) => h,
            (None, Some(t)) => Horizon::Fixed(t),
            (None, None) => {
                return Err(cx.err(
                    "task",
                    "horizon",
                    "this method needs the movement time: `horizon = <s>`",
                ));
            }
        };
        let task = TaskSpec {
            horizon,
            free_time: raw.free_time,
            weights: raw.weights.unwrap_or(WeightPreset::Healthy),
            weight: raw.weight,
            stand: raw.stand,
            com_target: raw.com_target,
            stand_com_forward: raw.stand_com_forward.unwrap_or(0.0),
            replace_default_cost: raw.replace_default_cost,
            balance_margin: raw.balance_margin,
            written,
        };
        task.check(cx)?;
        Ok(task)
    }

    /// Refuses every written key outside `reads` (a key, or a sub-table's
    /// prefix `weight.`): `method` does not honour it.
    pub(super) fn only(&self, cx: &Ctx, method: &str, reads: &[&str]) -> Result<()> {
        for k in &self.written {
            let read = reads
                .iter()
                .any(|r| k == r || (r.ends_with('.') && k.starts_with(r)));
            if !read {
                let (sec, key) = match k.split_once('.') {
                    Some((a, b)) => (format!("task.{a}"), b.to_string()),
                    None => ("task".to_string(), k.clone()),
                };
                return Err(cx.err(
                    &sec,
                    &key,
                    format!(
                        "the {method} method does not read it (it reads {} from [task])",
                        if reads.is_empty() {
                            "nothing".to_string()
                        } else {
                            reads.join(", ")
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The movement time (s) of a fixed horizon; an error at `task.horizon` for
    /// `"free"`, which only `ddp` solves.
    pub(super) fn fixed(&self, cx: &Ctx, method: &str) -> Result<f64> {
        match self.horizon {
            Horizon::Fixed(t) if t.is_finite() && t > 0.0 && t <= 60.0 => Ok(t),
            Horizon::Fixed(_) => Err(cx.err("task", "horizon", "must be between 0 and 60 s")),
            Horizon::Free => Err(cx.err(
                "task",
                "horizon",
                format!("the {method} method needs a fixed movement time (`horizon = \"free\"` is for ddp)"),
            )),
        }
    }

    /// The keys that need no model: the free time, the weights, the target's
    /// CoM and offset. `stand` is checked by the method against its joints.
    fn check(&self, cx: &Ctx) -> Result<()> {
        match (self.horizon, &self.free_time) {
            (Horizon::Fixed(_), Some(_)) => {
                return Err(cx.err(
                    "task.free_time",
                    "weight",
                    "[task.free_time] needs `horizon = \"free\"`",
                ));
            }
            (Horizon::Free, None) => {
                return Err(cx.err(
                    "task",
                    "horizon",
                    "`horizon = \"free\"` needs a [task.free_time] table with the time term's `weight`",
                ));
            }
            (Horizon::Free, Some(f)) => check_free_time(cx, f)?,
            (Horizon::Fixed(_), None) => {}
        }
        check_weights(cx, &self.weight)?;
        if let Some(v) = &self.stand {
            cx.angles("task", "stand", v)?;
        }
        if let Some(v) = &self.com_target {
            check_n(cx, "task", "com_target", v, 2, "[x, y] in m")?;
            cx.range_all("task", "com_target", v, -MAX_DISTANCE, MAX_DISTANCE, " m")?;
        }
        if !(self.stand_com_forward.is_finite() && self.stand_com_forward.abs() <= 0.2) {
            return Err(cx.err(
                "task",
                "stand_com_forward",
                "must be between -0.2 and 0.2 m",
            ));
        }
        if let Some(b) = self.balance_margin
            && !(b.is_finite() && (0.0..=0.1).contains(&b))
        {
            return Err(cx.err(
                "task",
                "balance_margin",
                "must be between 0 and 0.1 m (a foot is about 0.25 m long)",
            ));
        }
        Ok(())
    }
}

fn check_free_time(cx: &Ctx, f: &FreeTimeSpec) -> Result<()> {
    let sec = "task.free_time";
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
            return Err(cx.err("task.weight", key, "weights must be >= 0"));
        }
        if let Some(v) = v {
            cx.range("task.weight", key, v, 0.0, MAX_WEIGHT, "")?;
        }
    }
    if let Some(e) = &w.effort {
        check_n(cx, "task.weight", "effort", e, 3, "W4 for ankle, knee, hip")?;
        // a negative effort weight rewards torque: the optimum is unbounded (issue 19)
        cx.range_all("task.weight", "effort", e, 0.0, MAX_WEIGHT, "")?;
    }
    if let Some(a) = &w.assist {
        check_n(cx, "task.weight", "assist", a, 3, "W6 for F_x, F_y, M_z")?;
        cx.range_all("task.weight", "assist", a, 0.0, MAX_WEIGHT, "")?;
    }
    Ok(())
}
