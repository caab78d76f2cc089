//! Seed 002 end to end: plan a rest-to-rest movement in centre-of-mass space, map it
//! to joint space with h(z, ż, z̈), track it with feedback linearisation (LQR gains)
//! and QP control allocation on a plant whose parameters may differ from the
//! controller's, and repeat over a Latin hypercube of parameter errors.
//!
//! The plant is integrated with RK4 at `dt`. By default the controller is evaluated
//! at every RK4 stage (a continuous-time controller); with `control_dt` it is sampled
//! and its input held (a digital controller).

use super::checks::{self, Check};
use super::{Progress, RunResult, Status, Summary};
use crate::control::feedback_linearization::{TrackingController, TrackingSettings};
use crate::dynamics::three_link::{ThreeLink, Trig};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{LcCenter, MonteCarloSpec, OrthosisSpec, Scenario};
use crate::model::human::Human;
use crate::model::presets::{NARVAEZ_2017, NARVAEZ_2017_UNCERTAINTY, ThreeLinkParams};
use crate::planning::com_space::{ComReference, ComSpaceMap, JointState};
use crate::sampling::latin_hypercube;
use crate::solvers::qp::QpStatus;
use rayon::prelude::*;
use serde_json::{Map, Value, json};
use std::time::Instant;

/// The signals recorded per run, in `trajectory.csv` and (as min/median/max) in
/// `ensemble.csv`: joint angles and rates, the plant's CoM and its velocity, and
/// the inputs `u = [τ₁ (hip), τ₂ (shoulder), F_x, F_y]`.
pub const SIGNALS: [&str; 14] = [
    "q_ankle",
    "q_knee",
    "q_hip",
    "qd_ankle",
    "qd_knee",
    "qd_hip",
    "com_x",
    "com_y",
    "com_vx",
    "com_vy",
    "tau_hip",
    "tau_shoulder",
    "f_x",
    "f_y",
];

/// The joint-space reference at every half step, `t = j dt / 2`, so that every RK4
/// stage has its exact reference point; and `z̄` at every step.
#[derive(Clone, Debug)]
pub struct Plan {
    pub dt: f64,
    pub steps: usize,
    pub q0: [f64; 3],
    pub half_steps: Vec<JointState>,
    pub z: Vec<[f64; 3]>,
}

/// Build the reference. Fails, with the time, where h is singular or unreachable.
pub fn plan(nominal: &ThreeLinkParams, spec: &OrthosisSpec) -> Result<Plan> {
    let model = nominal.model("nominal")?;
    let mut map = ComSpaceMap::new(&model)?;
    let q0 = [spec.q0[0], spec.q0[1], spec.q0[2]];
    let (z0, _, _) = map.to_com_space(&JointState {
        q: q0,
        v: [0.0; 3],
        a: [0.0; 3],
    });
    let reference = ComReference {
        z0,
        zf: [spec.z_final[0], spec.z_final[1], spec.z_final[2]],
        tf: spec.tf,
        profile: spec.profile,
    };
    let duration = spec.duration.unwrap_or(spec.tf);
    let steps = (duration / spec.dt).round() as usize;
    let mut half_steps = Vec::with_capacity(2 * steps + 1);
    let mut zs = Vec::with_capacity(steps + 1);
    for j in 0..=2 * steps {
        let t = j as f64 * spec.dt / 2.0;
        let (z, zd, zdd) = reference.at(t);
        let s = map.to_joint_space(z, zd, zdd).map_err(|e| {
            Error::Singular(format!(
                "the reference cannot be mapped to joint angles at t = {t:.4} s: {}",
                e.to_string().trim_start_matches("singular: ")
            ))
        })?;
        if j == 0 {
            let off = (0..3).map(|i| (s.q[i] - q0[i]).abs()).fold(0.0, f64::max);
            if off > 1e-6 {
                return Err(Error::Singular(format!(
                    "q0 lies on the hip-extended branch of h (h(z(0)) differs from q0 by {off:.3e} rad); the planner follows the hip-flexed branch"
                )));
            }
        }
        if j % 2 == 0 {
            zs.push(z);
        }
        half_steps.push(s);
    }
    Ok(Plan {
        dt: spec.dt,
        steps,
        q0,
        half_steps,
        z: zs,
    })
}

/// How one closed-loop run went.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Completed,
    /// The allocation QP had no solution at time `t`: no input meets A_τ u = b in the bounds.
    QpInfeasible {
        t: f64,
    },
    /// Non-finite state, a singular mass matrix or invalid parameters at time `t`.
    NumericalFailure {
        t: f64,
        why: String,
    },
}

/// Per-run figures of merit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunMetrics {
    /// max_i |θ_i − θ̄_i| at the end (rad).
    pub final_angle_error: f64,
    /// max_i |θ̇_i − θ̄̇_i| at the end (rad/s).
    pub final_rate_error: f64,
    /// max over time and joints of |θ_i − θ̄_i| (rad).
    pub peak_tracking_error: f64,
    /// max over time of θ₂; positive is knee hyperextension (rad).
    pub max_theta2: f64,
    pub min_fy: f64,
    pub peak_fy: f64,
    pub peak_abs_tau_hip: f64,
    pub peak_abs_tau_shoulder: f64,
    pub peak_abs_fx: f64,
    /// CoM x at the end (m).
    pub final_com_x: f64,
    /// Controller evaluations (QP solves).
    pub qp_solves: usize,
    /// Steps integrated.
    pub steps: usize,
}

/// Failure tests of one run (the report's: sit-back, step, hyperextension, not ending
/// near the final state; and an infeasible allocation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Failures {
    pub qp_infeasible: bool,
    pub numerical_failure: bool,
    /// The CoM ends behind the heel (x > heel_x: the person faces −x).
    pub sit_back: bool,
    /// The CoM ends in front of the toes (x < toe_x).
    pub step: bool,
    /// θ₂ > 0 at some time.
    pub hyperextension: bool,
    /// Some |θ_i(end) − θ̄_i| above the tolerance.
    pub not_near_final: bool,
}

impl Failures {
    pub fn any(&self) -> bool {
        self.qp_infeasible
            || self.numerical_failure
            || self.sit_back
            || self.step
            || self.hyperextension
            || self.not_near_final
    }
}

#[derive(Clone, Debug)]
pub struct RunRecord {
    pub outcome: Outcome,
    pub metrics: RunMetrics,
    pub failures: Failures,
    /// Rows of [`SIGNALS`] every `record_every` steps (empty if not recorded).
    pub samples: Vec<[f64; 14]>,
}

/// Settings of one closed-loop run.
#[derive(Clone, Copy, Debug)]
pub struct LoopConfig {
    /// Controller sample period in steps; `None`: at every RK4 stage.
    pub hold_steps: Option<usize>,
    /// Record every this many steps; `None`: metrics only.
    pub record_every: Option<usize>,
    pub final_tolerance: f64,
    /// Base of support along x (m): heel and toe.
    pub heel_x: f64,
    pub toe_x: f64,
}

enum StageError {
    Infeasible(f64),
    Singular(f64),
}

/// Simulate the plant under the controller along the plan.
pub fn closed_loop(
    plant: &ThreeLink,
    ctrl: &TrackingController,
    plan: &Plan,
    cfg: &LoopConfig,
) -> RunRecord {
    let h = plan.dt;
    let (mut q, mut v) = (plan.q0, [0.0; 3]);
    let mut m = RunMetrics {
        min_fy: f64::INFINITY,
        peak_fy: f64::NEG_INFINITY,
        max_theta2: f64::NEG_INFINITY,
        ..Default::default()
    };
    let mut samples = Vec::new();
    if let Some(e) = cfg.record_every {
        samples.reserve(plan.steps / e + 1);
    }
    let mut held = [0.0; 4];
    let mut outcome = Outcome::Completed;
    let add =
        |x: &[f64; 3], d: &[f64; 3], s: f64| [x[0] + s * d[0], x[1] + s * d[1], x[2] + s * d[2]];
    'steps: for k in 0..=plan.steps {
        let t = k as f64 * h;
        let r = &plan.half_steps[2 * k];
        // the input at the step point: a fresh sample, or the held one
        let fresh = cfg.hold_steps.is_none_or(|n| k % n == 0);
        let trig = Trig::new(&q);
        if fresh {
            let a = ctrl.input_at(&trig, &q, &v, r);
            m.qp_solves += 1;
            match a.status {
                QpStatus::Optimal => held = a.u,
                QpStatus::Infeasible => {
                    outcome = Outcome::QpInfeasible { t };
                    break 'steps;
                }
                QpStatus::IterationLimit => {
                    outcome = Outcome::NumericalFailure {
                        t,
                        why: "the allocation QP hit its iteration limit".into(),
                    };
                    break 'steps;
                }
            }
        }
        let u = held;
        if q.iter().chain(&v).chain(&u).any(|x| !x.is_finite()) {
            outcome = Outcome::NumericalFailure {
                t,
                why: "the state or the input became non-finite".into(),
            };
            break 'steps;
        }
        // metrics at the step point
        let err = (0..3).map(|i| (q[i] - r.q[i]).abs()).fold(0.0, f64::max);
        m.peak_tracking_error = m.peak_tracking_error.max(err);
        m.max_theta2 = m.max_theta2.max(q[1]);
        m.min_fy = m.min_fy.min(u[3]);
        m.peak_fy = m.peak_fy.max(u[3]);
        m.peak_abs_tau_hip = m.peak_abs_tau_hip.max(u[0].abs());
        m.peak_abs_tau_shoulder = m.peak_abs_tau_shoulder.max(u[1].abs());
        m.peak_abs_fx = m.peak_abs_fx.max(u[2].abs());
        if let Some(e) = cfg.record_every
            && (k % e == 0 || k == plan.steps)
        {
            let c = plant.com(&q);
            let cv = plant.com_velocity(&q, &v);
            samples.push([
                q[0], q[1], q[2], v[0], v[1], v[2], c[0], c[1], cv[0], cv[1], u[0], u[1], u[2],
                u[3],
            ]);
        }
        if k == plan.steps {
            m.final_angle_error = err;
            m.final_rate_error = (0..3).map(|i| (v[i] - r.v[i]).abs()).fold(0.0, f64::max);
            m.final_com_x = plant.com(&q)[0];
            break;
        }
        // one RK4 step; stage inputs from the controller unless held
        let mut stage = |qs: &[f64; 3], vs: &[f64; 3], j: usize, ts: f64| {
            let tr = Trig::new(qs);
            let us = if cfg.hold_steps.is_some() {
                held
            } else {
                let a = ctrl.input_at(&tr, qs, vs, &plan.half_steps[j]);
                m.qp_solves += 1;
                if a.status != QpStatus::Optimal {
                    return Err(StageError::Infeasible(ts));
                }
                a.u
            };
            plant
                .forward_dynamics_at(&tr, vs, &us)
                .ok_or(StageError::Singular(ts))
        };
        let res = (|| {
            let a1 = plant
                .forward_dynamics_at(&trig, &v, &u)
                .ok_or(StageError::Singular(t))?;
            let (q2, v2) = (add(&q, &v, h / 2.0), add(&v, &a1, h / 2.0));
            let a2 = stage(&q2, &v2, 2 * k + 1, t + h / 2.0)?;
            let (q3, v3) = (add(&q, &v2, h / 2.0), add(&v, &a2, h / 2.0));
            let a3 = stage(&q3, &v3, 2 * k + 1, t + h / 2.0)?;
            let (q4, v4) = (add(&q, &v3, h), add(&v, &a3, h));
            let a4 = stage(&q4, &v4, 2 * k + 2, t + h)?;
            for i in 0..3 {
                q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
            }
            Ok(())
        })();
        m.steps = k + 1;
        match res {
            Ok(()) => {}
            Err(StageError::Infeasible(t)) => {
                outcome = Outcome::QpInfeasible { t };
                break;
            }
            Err(StageError::Singular(t)) => {
                outcome = Outcome::NumericalFailure {
                    t,
                    why: "the plant's mass matrix is not positive definite".into(),
                };
                break;
            }
        }
    }
    let failures = Failures {
        qp_infeasible: matches!(outcome, Outcome::QpInfeasible { .. }),
        numerical_failure: matches!(outcome, Outcome::NumericalFailure { .. }),
        sit_back: outcome == Outcome::Completed && m.final_com_x > cfg.heel_x,
        step: outcome == Outcome::Completed && m.final_com_x < cfg.toe_x,
        hyperextension: m.max_theta2 > 0.0,
        not_near_final: outcome != Outcome::Completed || m.final_angle_error > cfg.final_tolerance,
    };
    RunRecord {
        outcome,
        metrics: m,
        failures,
        samples,
    }
}

/// Whether the subject is one of seed 002's presets, unchanged: Table 1's
/// absolute half-widths and its l_i/2 centring were written for that body.
pub fn is_seed002_preset(human: &Human) -> bool {
    crate::model::presets::is_seed002(human)
}

/// The half-widths and the l_c centring a Monte Carlo study uses: the given
/// ones; else, for seed 002's presets, Table 1's absolute ± values about l_i/2;
/// for any other subject Table 1's values as fractions of seed 002's nominal
/// (±0.1 kg of 9.68 kg is ±1.0 % of the shank's mass), applied to the subject's
/// own parameters, about the subject's own centres of mass. Table 1's ±0.1 kg m²
/// on a small subject's shank (0.06 kg m² for 60 kg, 1.60 m) would sample
/// negative inertias, and l_i/2 puts a de Leva trunk's CoM 8 cm off its own.
pub fn sampling_rule(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
) -> (ThreeLinkParams, LcCenter) {
    let centre = mc.lc_center.unwrap_or(if preset {
        LcCenter::SampledHalfLength
    } else {
        LcCenter::Nominal
    });
    let w = match &mc.half_widths {
        Some(h) => ThreeLinkParams {
            m: [h.m[0], h.m[1], h.m[2]],
            i: [h.i[0], h.i[1], h.i[2]],
            l: [h.l[0], h.l[1], h.l[2]],
            lc: [h.lc[0], h.lc[1], h.lc[2]],
        },
        None if preset => NARVAEZ_2017_UNCERTAINTY,
        None => {
            let (u, s) = (NARVAEZ_2017_UNCERTAINTY, NARVAEZ_2017);
            let rel = |w: [f64; 3], base: [f64; 3], own: [f64; 3]| {
                std::array::from_fn(|k| w[k] / base[k] * own[k])
            };
            ThreeLinkParams {
                m: rel(u.m, s.m, nominal.m),
                i: rel(u.i, s.i, nominal.i),
                l: rel(u.l, s.l, nominal.l),
                lc: rel(u.lc, s.lc, nominal.lc),
            }
        }
    };
    (w, centre)
}

/// The parameters of Monte Carlo run `k`: the 12 parameters from row `k` of the
/// Latin hypercube, `p = p̄ + (2u − 1) w`, with the half-widths `w` and the l_ci
/// centring of [`sampling_rule`].
pub fn sample_parameters(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
) -> Vec<ThreeLinkParams> {
    let (w, lc_center) = sampling_rule(nominal, mc, preset);
    latin_hypercube(mc.runs, 12, mc.seed)
        .into_iter()
        .map(|u| {
            let s = |j: usize| 2.0 * u[j] - 1.0;
            let mut p = *nominal;
            for i in 0..3 {
                p.m[i] = nominal.m[i] + s(i) * w.m[i];
                p.i[i] = nominal.i[i] + s(3 + i) * w.i[i];
                p.l[i] = nominal.l[i] + s(6 + i) * w.l[i];
                let centre = match lc_center {
                    LcCenter::SampledHalfLength => p.l[i] / 2.0,
                    LcCenter::Nominal => nominal.lc[i],
                };
                p.lc[i] = centre + s(9 + i) * w.lc[i];
            }
            p
        })
        .collect()
}

fn metrics_json(m: &RunMetrics, f: &Failures) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("final_angle_error".into(), json!(m.final_angle_error));
    o.insert("final_rate_error".into(), json!(m.final_rate_error));
    o.insert("peak_tracking_error".into(), json!(m.peak_tracking_error));
    o.insert("max_theta2".into(), json!(m.max_theta2));
    o.insert("min_fy".into(), json!(m.min_fy));
    o.insert("peak_fy".into(), json!(m.peak_fy));
    o.insert("peak_abs_tau_hip".into(), json!(m.peak_abs_tau_hip));
    o.insert(
        "peak_abs_tau_shoulder".into(),
        json!(m.peak_abs_tau_shoulder),
    );
    o.insert("peak_abs_fx".into(), json!(m.peak_abs_fx));
    o.insert("final_com_x".into(), json!(m.final_com_x));
    o.insert("qp_solves".into(), json!(m.qp_solves));
    o.insert(
        "failures".into(),
        json!({
            "qp_infeasible": f.qp_infeasible, "numerical_failure": f.numerical_failure,
            "sit_back": f.sit_back, "step": f.step, "hyperextension": f.hyperextension,
            "not_near_final": f.not_near_final,
        }),
    );
    o
}

/// min / median / max of a set of numbers (median of an even count: the mean of the middle two).
pub fn min_median_max(v: &mut [f64]) -> [f64; 3] {
    if v.is_empty() {
        return [f64::NAN; 3];
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    [v[0], med, v[n - 1]]
}

/// Per-time min / median / max of every signal across the runs that reached that time.
pub fn ensemble_table(records: &[RunRecord], dt_sample: f64) -> Table {
    let mut cols = vec!["time".to_string(), "runs".to_string()];
    for s in SIGNALS {
        for stat in ["min", "median", "max"] {
            cols.push(format!("{s}_{stat}"));
        }
    }
    let mut t = Table::new(cols);
    let rows = records.iter().map(|r| r.samples.len()).max().unwrap_or(0);
    let mut buf = Vec::with_capacity(records.len());
    for i in 0..rows {
        let alive: Vec<&RunRecord> = records.iter().filter(|r| r.samples.len() > i).collect();
        let mut row = vec![i as f64 * dt_sample, alive.len() as f64];
        for s in 0..SIGNALS.len() {
            buf.clear();
            buf.extend(alive.iter().map(|r| r.samples[i][s]));
            row.extend(min_median_max(&mut buf));
        }
        t.rows.push(row);
    }
    t
}

pub fn run(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    let spec = scenario
        .orthosis()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [orthosis] table"))?;
    let start = Instant::now();
    let nominal = ThreeLinkParams::from_model(&scenario.human.model)?;
    let settings = TrackingSettings {
        lqr_q: spec.lqr.q,
        lqr_r: spec.lqr.r,
        weights: arr4(&spec.allocation.weights),
        lower: arr4(&spec.allocation.lower),
        upper: arr4(&spec.allocation.upper),
    };
    let nominal_model = ThreeLink::new(nominal)?;
    let ctrl = TrackingController::new(nominal_model, settings)?;
    let mut metrics = Map::new();
    metrics.insert(
        "gains".into(),
        json!({"kp": ctrl.kp[0][0], "kd": ctrl.kd[0][0], "kp_matrix": ctrl.kp, "kd_matrix": ctrl.kd}),
    );
    let summary = |status, message: Option<String>, metrics, iterations, secs| Summary {
        scenario: scenario.name.clone(),
        method: "orthosis".into(),
        status,
        objective: None,
        iterations,
        solve_seconds: secs,
        message,
        metrics,
        timing: Map::new(),
        checks: vec![],
    };
    let plan = match plan(&nominal, spec) {
        Ok(p) => p,
        Err(e) => {
            return Ok(RunResult {
                summary: summary(
                    Status::Infeasible,
                    Some(e.to_string()),
                    metrics,
                    0,
                    start.elapsed().as_secs_f64(),
                ),
                trajectory: None,
                extra: vec![],
            });
        }
    };
    let dt = spec.dt;
    let every = ((scenario.output.sample_dt / dt).round() as usize).max(1);
    let cfg = LoopConfig {
        hold_steps: spec.control_dt.map(|c| (c / dt).round() as usize),
        record_every: Some(every),
        final_tolerance: spec.final_tolerance,
        heel_x: scenario.human.foot.heel_x,
        toe_x: scenario.human.foot.toe_x,
    };
    let t0 = Instant::now();
    let rec = closed_loop(&nominal_model, &ctrl, &plan, &cfg);
    let nominal_seconds = t0.elapsed().as_secs_f64();

    // nominal trajectory with its reference
    let mut cols: Vec<String> = vec!["time".into()];
    cols.extend(SIGNALS.iter().map(|s| s.to_string()));
    for p in ["qref", "qdref"] {
        cols.extend(["ankle", "knee", "hip"].iter().map(|j| format!("{p}_{j}")));
    }
    cols.extend(["comref_x", "comref_y"].map(String::from));
    let mut traj = Table::new(cols);
    for (i, s) in rec.samples.iter().enumerate() {
        let k = (i * every).min(plan.steps);
        let r = &plan.half_steps[2 * k];
        let mut row = vec![k as f64 * dt];
        row.extend_from_slice(s);
        row.extend_from_slice(&r.q);
        row.extend_from_slice(&r.v);
        row.extend_from_slice(&plan.z[k][1..]);
        traj.rows.push(row);
    }
    metrics.insert(
        "nominal".into(),
        Value::Object(metrics_json(&rec.metrics, &rec.failures)),
    );
    let (status, message) = match &rec.outcome {
        Outcome::Completed => (Status::Completed, None),
        Outcome::QpInfeasible { t } => (
            Status::Infeasible,
            Some(format!(
                "the control-allocation QP is infeasible at t = {t:.4} s: no input within the bounds gives the feedback law's generalised force"
            )),
        ),
        Outcome::NumericalFailure { t, why } => (
            Status::NumericalFailure,
            Some(format!("t = {t:.4} s: {why}")),
        ),
    };
    let mut timing = Map::new();
    timing.insert("nominal_seconds".into(), json!(nominal_seconds));
    let mut extra = vec![];
    if status == Status::Completed
        && let Some(mc) = &spec.monte_carlo
    {
        let t1 = Instant::now();
        let preset = is_seed002_preset(&scenario.human);
        let (mut ens, table) = monte_carlo(&nominal, mc, preset, &ctrl, &plan, &cfg, progress);
        // the report's verdict says how far "near the final pose" is
        ens.insert("final_tolerance".into(), json!(cfg.final_tolerance));
        timing.insert("ensemble_seconds".into(), json!(t1.elapsed().as_secs_f64()));
        metrics.insert("ensemble".into(), Value::Object(ens));
        extra.push(("ensemble.csv".to_string(), table));
    }
    let iterations = rec.metrics.qp_solves;
    let mut found = nominal_checks(&rec, &cfg, scenario);
    if let Some(Value::Object(ens)) = metrics.get("ensemble") {
        found.extend(ensemble_checks(ens));
    }
    let mut s = summary(
        status,
        message,
        metrics,
        iterations,
        start.elapsed().as_secs_f64(),
    );
    s.timing = timing;
    checks::apply(&mut s, found);
    Ok(RunResult {
        summary: s,
        trajectory: Some(traj),
        extra,
    })
}

/// The ensemble: runs in parallel (rayon), collected in run order, so the result does
/// not depend on the thread count.
pub fn monte_carlo(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
    ctrl: &TrackingController,
    plan: &Plan,
    cfg: &LoopConfig,
    progress: &dyn Progress,
) -> (Map<String, Value>, Table) {
    let params = sample_parameters(nominal, mc, preset);
    let (widths, lc_center) = sampling_rule(nominal, mc, preset);
    progress.start(params.len() as u64, "Monte Carlo runs");
    let records: Vec<RunRecord> = params
        .par_iter()
        .map(|p| {
            let r = match ThreeLink::new(*p) {
                Ok(plant) => closed_loop(&plant, ctrl, plan, cfg),
                Err(e) => RunRecord {
                    outcome: Outcome::NumericalFailure {
                        t: 0.0,
                        why: e.to_string(),
                    },
                    metrics: RunMetrics::default(),
                    failures: Failures {
                        numerical_failure: true,
                        not_near_final: true,
                        ..Default::default()
                    },
                    samples: vec![],
                },
            };
            progress.advance();
            r
        })
        .collect();
    progress.finish();
    let mut o = Map::new();
    o.insert("runs".into(), json!(records.len()));
    o.insert("seed".into(), json!(mc.seed));
    o.insert(
        "lc_center".into(),
        json!(match lc_center {
            LcCenter::SampledHalfLength => "sampled_half_length",
            LcCenter::Nominal => "nominal",
        }),
    );
    o.insert(
        "half_widths".into(),
        json!({"m": widths.m, "i": widths.i, "l": widths.l, "lc": widths.lc,
            "rule": if mc.half_widths.is_some() { "given" } else if preset { "seed002_absolute" } else { "relative_to_subject" }}),
    );
    let completed: Vec<&RunRecord> = records
        .iter()
        .filter(|r| r.outcome == Outcome::Completed)
        .collect();
    o.insert("completed".into(), json!(completed.len()));
    let count = |f: fn(&Failures) -> bool| records.iter().filter(|r| f(&r.failures)).count();
    o.insert(
        "failures".into(),
        json!({
            "any": count(|f| f.any()),
            "qp_infeasible": count(|f| f.qp_infeasible),
            "numerical_failure": count(|f| f.numerical_failure),
            "sit_back": count(|f| f.sit_back),
            "step": count(|f| f.step),
            "hyperextension": count(|f| f.hyperextension),
            "not_near_final": count(|f| f.not_near_final),
        }),
    );
    let infeasible_at: Vec<f64> = records
        .iter()
        .filter_map(|r| match r.outcome {
            Outcome::QpInfeasible { t } => Some(t),
            _ => None,
        })
        .collect();
    o.insert("qp_infeasible_at".into(), json!(infeasible_at));
    type Get = fn(&RunMetrics) -> f64;
    let stats: [(&str, Get); 9] = [
        ("final_angle_error", |m| m.final_angle_error),
        ("final_rate_error", |m| m.final_rate_error),
        ("peak_tracking_error", |m| m.peak_tracking_error),
        ("max_theta2", |m| m.max_theta2),
        ("min_fy", |m| m.min_fy),
        ("peak_fy", |m| m.peak_fy),
        ("peak_abs_tau_hip", |m| m.peak_abs_tau_hip),
        ("peak_abs_tau_shoulder", |m| m.peak_abs_tau_shoulder),
        ("peak_abs_fx", |m| m.peak_abs_fx),
    ];
    for (name, get) in stats {
        let mut v: Vec<f64> = completed.iter().map(|r| get(&r.metrics)).collect();
        let [lo, med, hi] = min_median_max(&mut v);
        o.insert(name.into(), json!({"min": lo, "median": med, "max": hi}));
    }
    let every = cfg.record_every.unwrap_or(1);
    (o, ensemble_table(&records, every as f64 * plan.dt))
}

/// The nominal run's checks: no knee hyperextension, the final pose reached, the
/// centre of mass ending over the foot.
fn nominal_checks(rec: &RunRecord, cfg: &LoopConfig, scenario: &Scenario) -> Vec<Check> {
    let m = &rec.metrics;
    let done = rec.outcome == Outcome::Completed;
    let (front, back) = scenario.human.foot.support();
    let end_x = if done { m.final_com_x } else { f64::NAN };
    vec![
        Check::at_most(
            "nominal_knee_hyperextension",
            "the nominal run's largest knee angle θ₂ (positive is hyperextension)",
            m.max_theta2,
            0.0,
            "rad",
        ),
        Check::at_most(
            "nominal_final_pose",
            "the nominal run's largest joint error from the final pose",
            if done { m.final_angle_error } else { f64::NAN },
            cfg.final_tolerance,
            "rad",
        ),
        checks::inside_support(
            "nominal_com_over_foot",
            "distance of the nominal run's final centre of mass outside the foot (sit-back or step)",
            end_x,
            end_x,
            front,
            back,
        ),
    ]
}

/// The ensemble's criteria as counts of runs, each held to zero: every run of a
/// robust design must end near the final pose, without hyperextension, without
/// sitting back or stepping, with a feasible allocation and finite numbers.
fn ensemble_checks(ens: &Map<String, Value>) -> Vec<Check> {
    let f = &ens["failures"];
    let runs = ens["runs"].as_u64().unwrap_or(0);
    let criteria: [(&str, &str, &str); 6] = [
        (
            "not_near_final",
            "ensemble_missing_final_pose",
            "runs ending farther than the final tolerance from the final pose",
        ),
        (
            "hyperextension",
            "ensemble_knee_hyperextension",
            "runs hyperextending the knee (θ₂ > 0)",
        ),
        (
            "numerical_failure",
            "ensemble_numerical_failures",
            "runs failing numerically (non-finite state, singular mass matrix)",
        ),
        (
            "qp_infeasible",
            "ensemble_allocation_infeasible",
            "runs meeting an infeasible allocation QP",
        ),
        (
            "sit_back",
            "ensemble_sit_back",
            "runs whose CoM ends behind the heel",
        ),
        (
            "step",
            "ensemble_step",
            "runs whose CoM ends ahead of the toes",
        ),
    ];
    criteria
        .iter()
        .map(|(key, name, what)| {
            let n = f[*key].as_u64().map_or(f64::NAN, |n| n as f64);
            Check::at_most(name, &format!("{what}, of {runs}"), n, 0.0, "runs")
        })
        .collect()
}

fn arr4(v: &[f64]) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}
