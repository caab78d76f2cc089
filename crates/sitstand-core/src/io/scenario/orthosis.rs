//! `[controller]`: seed 002's powered orthosis, a reference planned in centre-of-mass
//! space tracked by feedback linearisation.

use super::{Ctx, MAX_DISTANCE, check_n};
use crate::error::Result;
use crate::model::human::Human;
use crate::model::presets::ThreeLinkParams;
use serde::Deserialize;

choice! {
    /// `orthosis.profile`, the time law of the rest-to-rest reference (the
    /// planner's `Profile`): `3 s² − 2 s³` as the report has it, or the quintic
    /// `10 s³ − 15 s⁴ + 6 s⁵` with zero acceleration at both ends too.
    #[derive(Default)]
    pub enum ProfileName ("profile") {
        /// `3 s² − 2 s³`: zero velocity at both ends (the report's).
        #[default]
        Cubic = "cubic",
        /// `10 s³ − 15 s⁴ + 6 s⁵`: zero velocity and acceleration at both ends.
        Quintic = "quintic",
    }
}

/// Settings of the `orthosis` method (seed 002): a rest-to-rest reference planned in
/// centre-of-mass space, tracked by feedback linearisation with LQR gains and
/// QP control allocation, on a plant that may differ from the controller's model.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OrthosisSpec {
    /// Movement time t_f of the reference (s): the task's `horizon`, copied
    /// here at load (a file writes it in `[task]`).
    #[serde(skip)]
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
    pub profile: ProfileName,
    /// Controller sample period (s), a multiple of `dt`, input held in between
    /// (zero-order hold). Absent: the controller runs at every integrator stage.
    pub control_dt: Option<f64>,
    /// A run "ends near the final pose" when every |θ_i(end) − θ̄_i(t_f)| is below this (rad).
    #[serde(default = "default_final_tolerance")]
    pub final_tolerance: f64,
    /// `[orthosis.lqr]`: the LQR weights of the tracking gains.
    #[serde(default)]
    pub lqr: LqrSpec,
    /// `[orthosis.allocation]`: the QP sharing the control law's generalised
    /// forces among hip torque, shoulder torque and the orthosis's force.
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
    /// State weight q of `Q = q I₆` (default 1), in [1e-12, 1e12].
    pub q: f64,
    /// Input weight r of `R = r I₃` (default 0.01), in [1e-12, 1e12].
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
    /// Diagonal of W (4 values, all > 0).
    pub weights: Vec<f64>,
    /// Lower bounds lb (N·m, N·m, N, N); `-inf` for none.
    pub lower: Vec<f64>,
    /// Upper bounds ub (N·m, N·m, N, N); `inf` for none.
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
    /// Number of Latin hypercube samples (1 to 100000).
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// Seed of the sampler (ChaCha8): the same seed gives the same samples on
    /// any thread count.
    pub seed: u64,
    /// Where l_ci is centred; absent: `sampled_half_length` for seed 002's
    /// presets (Table 1's rule), `nominal` (the subject's own CoM) for any other
    /// subject, whose centres of mass are not at half the link.
    pub lc_center: Option<LcCenter>,
    /// Half-widths of the uniform ranges, absolute; absent: Table 1's ± values
    /// for seed 002's presets, and for any other subject the same values as
    /// fractions of seed 002's nominal parameters, applied to the subject's own
    /// (docs/scenario.md).
    pub half_widths: Option<HalfWidths>,
}

fn default_runs() -> usize {
    200
}

/// ± half-widths per link: masses (kg), inertias (kg m²), lengths (m), CoM distances (m).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HalfWidths {
    /// Of the link masses m_i (kg), shank, thigh, trunk.
    pub m: Vec<f64>,
    /// Of the link inertias I_i about their centres of mass (kg·m²).
    pub i: Vec<f64>,
    /// Of the link lengths l_i (m).
    pub l: Vec<f64>,
    /// Of the centre-of-mass distances l_ci from each link's lower joint (m).
    pub lc: Vec<f64>,
}

/// The orthosis's settings, and a subject that is seed 002's three-link chain.
/// Most integrator steps of one study, every Monte Carlo run and the nominal one
/// together (a time budget: a few minutes on a laptop).
pub const MAX_STEPS: f64 = 1e8;

pub(super) fn check(cx: &Ctx, s: &OrthosisSpec, human: &Human) -> Result<()> {
    let nominal = match ThreeLinkParams::from_model(&human.model) {
        Ok(p) => p,
        Err(e) => {
            let msg = e.to_string();
            return Err(cx.err(
                "subject",
                "preset",
                msg.trim_start_matches("model: ").to_string(),
            ));
        }
    };
    let sec = "controller";
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !(pos(s.tf) && s.tf <= 600.0) {
        return Err(cx.err("task", "horizon", "must be between 0 and 600 s"));
    }
    let duration = s.duration.unwrap_or(s.tf);
    if !(duration.is_finite() && duration >= s.tf && duration <= 600.0) {
        return Err(cx.err(
            sec,
            "duration",
            format!(
                "must be at least the task's horizon {} s (and at most 600 s)",
                s.tf
            ),
        ));
    }
    if !(pos(s.dt) && s.dt <= s.tf) {
        return Err(cx.err(
            sec,
            "dt",
            "must be a positive step no longer than the task's horizon",
        ));
    }
    let runs = s.monte_carlo.as_ref().map_or(0, |m| m.runs) as f64;
    if (runs + 1.0) * duration / s.dt > MAX_STEPS {
        return Err(cx.err(
            sec,
            "dt",
            format!(
                "{:.3e} integrator steps over the nominal run and {runs} Monte Carlo runs: at most {MAX_STEPS:e} (a larger step or fewer runs)",
                (runs + 1.0) * duration / s.dt
            ),
        ));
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
        && !(pos(c) && c >= s.dt && c <= duration && whole(c / s.dt))
    {
        return Err(cx.err(
            sec,
            "control_dt",
            format!("must be a whole multiple of dt = {} s", s.dt),
        ));
    }
    check_n(cx, sec, "q0", &s.q0, 3, "the three joint angles")?;
    cx.angles(sec, "q0", &s.q0)?;
    check_n(cx, sec, "z_final", &s.z_final, 3, "[theta2, x_com, y_com]")?;
    cx.angles(sec, "z_final", &s.z_final[..1])?;
    cx.range_all(
        sec,
        "z_final",
        &s.z_final,
        -MAX_DISTANCE,
        MAX_DISTANCE,
        " (rad, m, m)",
    )?;
    if !pos(s.final_tolerance) {
        return Err(cx.err(sec, "final_tolerance", "must be a positive angle (rad)"));
    }
    cx.range(
        sec,
        "final_tolerance",
        s.final_tolerance,
        0.0,
        std::f64::consts::PI,
        " rad",
    )?;
    check_lqr_and_allocation(cx, s)?;
    if let Some(mc) = &s.monte_carlo {
        // the centre the run will use (its default depends on the subject)
        let centre = mc
            .lc_center
            .unwrap_or(if crate::model::presets::is_seed002(human) {
                LcCenter::SampledHalfLength
            } else {
                LcCenter::Nominal
            });
        check_monte_carlo(cx, mc, &nominal, centre)?;
    }
    Ok(())
}

fn check_lqr_and_allocation(cx: &Ctx, s: &OrthosisSpec) -> Result<()> {
    let l = "controller.lqr";
    // The gains grow like sqrt(q / r): beyond 1e12 (or below 1e-12) either weight
    // gives gains of 1e6 and more, far past any actuator, and the Hamiltonian's
    // entries approach the overflow limit where the CARE solver cannot converge.
    let sane = |v: f64| v.is_finite() && (1e-12..=1e12).contains(&v);
    for (key, v) in [("q", s.lqr.q), ("r", s.lqr.r)] {
        if !sane(v) {
            return Err(cx.err(
                l,
                key,
                format!("{} is not between 1e-12 and 1e12", crate::io::show(v)),
            ));
        }
    }
    // whether the Riccati equation has a solution is the method's to say, when
    // it computes the gains (`pipelines::check`): io solves nothing
    let a = "controller.allocation";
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
    // the QP's Hessian is diag(w²): 1e-300 squared is zero (issue 19: "allocation
    // weights must be positive" for positive weights, with no file or field)
    cx.range_all(a, "weights", &al.weights, 1e-6, 1e6, "")?;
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
    Ok(())
}

fn check_monte_carlo(
    cx: &Ctx,
    mc: &MonteCarloSpec,
    nominal: &ThreeLinkParams,
    centre: LcCenter,
) -> Result<()> {
    let m = "controller.monte_carlo";
    if mc.runs == 0 || mc.runs > 100_000 {
        return Err(cx.err(
            m,
            "runs",
            "between 1 and 100000 runs (leave out [orthosis.monte_carlo] for the nominal run only)",
        ));
    }
    if let Some(h) = &mc.half_widths {
        let h_sec = "controller.monte_carlo.half_widths";
        for (key, v) in [("m", &h.m), ("i", &h.i), ("l", &h.l), ("lc", &h.lc)] {
            check_n(cx, h_sec, key, v, 3, "one half-width per link")?;
            if v.iter().any(|x| *x < 0.0) {
                return Err(cx.err(h_sec, key, "half-widths must be >= 0"));
            }
        }
        check_half_widths(cx, h, nominal, centre)?;
    }
    Ok(())
}

/// Every sampled mass, inertia, length and CoM distance stays positive: a
/// half-width is below its nominal value (issue 19: absurd half-widths were
/// accepted, and sampled negative inertias).
fn check_half_widths(
    cx: &Ctx,
    h: &HalfWidths,
    nominal: &ThreeLinkParams,
    lc_center: LcCenter,
) -> Result<()> {
    let h_sec = "controller.monte_carlo.half_widths";
    // the smallest sampled length bounds the CoM distance when it is centred on l/2
    let lc_centre = |k: usize| match lc_center {
        LcCenter::SampledHalfLength => (nominal.l[k] - h.l[k]) / 2.0,
        LcCenter::Nominal => nominal.lc[k],
    };
    for (key, v, nom) in [
        ("m", &h.m, nominal.m),
        ("i", &h.i, nominal.i),
        ("l", &h.l, nominal.l),
        ("lc", &h.lc, std::array::from_fn(lc_centre)),
    ] {
        if let Some(k) = (0..3).find(|&k| !(v[k] < nom[k])) {
            return Err(cx.err_at(
                h_sec,
                key,
                &format!("{key}[{k}]"),
                format!(
                    "{} is not below the smallest centre value {:.6} of link {}: samples would not be positive",
                    v[k],
                    nom[k],
                    k + 1
                ),
            ));
        }
    }
    Ok(())
}
