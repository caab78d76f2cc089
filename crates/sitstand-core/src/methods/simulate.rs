//! Forward simulation under a joint torque law: the smallest real job of `sitstand run`.
//! RK4 at the scenario's step, the torque law evaluated at every stage.

use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::integrators::Rk4;
use crate::io::csv::Table;
use crate::io::scenario::{ControllerSpec, Scenario, SimulateSpec};
use crate::model::Model;
use crate::outcome::checks::{self, Check};
use crate::outcome::{RunResult, Status, Summary};
use serde_json::json;
use std::time::Instant;

/// Joint torques of the law at state `(q, v)`, into `tau`.
pub(crate) fn torque_law(
    model: &Model,
    data: &mut Data<f64>,
    law: &ControllerSpec,
    q: &[f64],
    v: &[f64],
    tau: &mut [f64],
) {
    match law {
        ControllerSpec::Passive => tau.iter_mut().for_each(|t| *t = 0.0),
        ControllerSpec::GravityPd { target, kp, kd } => {
            // g(q): RNEA at rest; the joint velocities enter only through the damping
            let g = dynamics::gravity_torques(model, data, q);
            for k in 0..q.len() {
                tau[k] = g[k] + kp[k] * (target[k] - q[k]) - kd[k] * v[k];
            }
        }
    }
}

/// Clamp every torque to `±limits[j]` (a muscle, or a motor, gives no more than
/// its strength whatever the law asks); returns which joints were clamped.
pub(crate) fn saturate(tau: &mut [f64], limits: Option<&[f64]>, clamped: &mut [bool]) {
    let Some(l) = limits else { return };
    for j in 0..tau.len() {
        clamped[j] = tau[j].abs() > l[j];
        tau[j] = tau[j].clamp(-l[j], l[j]);
    }
}

/// Runs a `[simulate]` scenario: the model integrated from its start state
/// under the torque law, sampled every `output.sample_dt`.
pub fn run(scenario: &Scenario) -> Result<RunResult> {
    let spec = scenario
        .simulate()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [simulate] table"))?;
    simulate(scenario, spec)
}

/// The integration: at each step the law's (saturated) torques, the
/// accelerations, the ground reaction and ZMP, a sampled row; then one RK4
/// step with the law at every stage. A failure stops it with what it was.
fn simulate(scenario: &Scenario, spec: &SimulateSpec) -> Result<RunResult> {
    let human = &scenario.human;
    let model = &human.model;
    let n = model.nq;
    let names = model.joint_names();
    let mut data = Data::new(model);
    let mut rk = Rk4::new(2 * n);
    let mut x: Vec<f64> = spec
        .q0
        .iter()
        .copied()
        .chain(spec.v0.clone().unwrap_or(vec![0.0; n]))
        .collect();
    let steps = (spec.duration / spec.dt).round() as usize;
    let every = ((scenario.output.sample_dt / spec.dt).round() as usize).max(1);
    let ground_y = -human.foot.ankle_height;
    let mut table = Table::new(trajectory_columns(&names));
    let mut tau = vec![0.0; n];
    let mut tau_stage = vec![0.0; n];
    let mut tally = Tally::new(n);
    let limits = spec.torque_limits.as_deref();
    let mut clamped = vec![false; n];
    let mut clamped_stage = vec![false; n];
    let start = Instant::now();
    let mut failure: Option<String> = None;
    let mut done = 0;
    for k in 0..=steps {
        let t = k as f64 * spec.dt;
        // record (and accumulate metrics at) the current state
        let (q, v) = x.split_at(n);
        torque_law(model, &mut data, &spec.controller, q, v, &mut tau);
        saturate(&mut tau, limits, &mut clamped);
        let qdd = match dynamics::forward_dynamics(model, &mut data, q, v, &tau, &[]) {
            Ok(a) => a.to_vec(),
            Err(e) => {
                failure = Some(format!("t = {t:.4} s: {e}"));
                break;
            }
        };
        if qdd.iter().chain(x.iter()).any(|z| !z.is_finite()) {
            failure = Some(format!("t = {t:.4} s: the state became non-finite"));
            break;
        }
        if k < steps {
            tally.effort += spec.dt * tau.iter().map(|t| t * t).sum::<f64>();
        }
        tally.record(q, &tau, &clamped);
        let (grf, zmp) = ground_reaction(model, &mut data, (q, v, &qdd), ground_y, &mut tally);
        if k % every == 0 || k == steps {
            let mut row = vec![t];
            row.extend_from_slice(q);
            row.extend_from_slice(v);
            row.extend_from_slice(&qdd);
            row.extend_from_slice(&tau);
            row.extend(body_columns(model, &mut data, (q, v, &qdd), grf, zmp));
            table.rows.push(row);
        }
        if k == steps {
            done = k;
            break;
        }
        let law = &spec.controller;
        let res = rk.step(t, spec.dt, &mut x, |_, s, ds| {
            let (q, v) = s.split_at(n);
            torque_law(model, &mut data, law, q, v, &mut tau_stage);
            saturate(&mut tau_stage, limits, &mut clamped_stage);
            let qdd = dynamics::forward_dynamics(model, &mut data, q, v, &tau_stage, &[])?;
            ds[..n].copy_from_slice(v);
            ds[n..].copy_from_slice(qdd);
            Ok::<(), Error>(())
        });
        if let Err(e) = res {
            failure = Some(format!("t = {t:.4} s: {e}"));
            break;
        }
        done = k + 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    let end = End {
        q: &x[..n],
        done,
        failure,
        seconds,
    };
    Ok(result(scenario, spec, end, &tally, table))
}

/// The ground reaction from inverse dynamics at the realised accelerations
/// `(q, q̇, q̈)`, and the ZMP on the floor at `ground_y` (none without a
/// positive vertical reaction), its range kept in `tally`.
#[inline]
fn ground_reaction(
    model: &Model,
    data: &mut Data<f64>,
    (q, v, qdd): (&[f64], &[f64], &[f64]),
    ground_y: f64,
    tally: &mut Tally,
) -> (dynamics::GroundReaction<f64>, Option<f64>) {
    dynamics::rnea(model, data, q, v, qdd);
    let grf = dynamics::ground_reaction(model, data);
    let zmp = dynamics::zmp(model, data, ground_y).ok();
    match zmp {
        Some(p) => {
            tally.zmp_lo = tally.zmp_lo.min(p);
            tally.zmp_hi = tally.zmp_hi.max(p);
        }
        None => tally.zmp_undefined += 1,
    }
    (grf, zmp)
}

/// A sampled row's whole-body columns: the centre of mass and its velocity,
/// the ground reaction, the ZMP (NaN where undefined) and the mechanical energy.
fn body_columns(
    model: &Model,
    data: &mut Data<f64>,
    (q, v, qdd): (&[f64], &[f64], &[f64]),
    grf: dynamics::GroundReaction<f64>,
    zmp: Option<f64>,
) -> [f64; 8] {
    dynamics::update_kinematics(model, data, q, v, qdd);
    let c = dynamics::center_of_mass(model, data);
    let cv = dynamics::com_velocity(model, data);
    let e = dynamics::mechanical_energy(model, data);
    [
        c[0],
        c[1],
        cv[0],
        cv[1],
        grf.fx,
        grf.fy,
        zmp.unwrap_or(f64::NAN),
        e,
    ]
}

/// Where the integration stopped: the last pose (rad), the steps done, the
/// failure that stopped it early, and its wall-clock time (s).
struct End<'a> {
    q: &'a [f64],
    done: usize,
    failure: Option<String>,
    seconds: f64,
}

/// The run's result: status, the effort as objective, the metrics and checks.
fn result(
    scenario: &Scenario,
    spec: &SimulateSpec,
    end: End<'_>,
    tally: &Tally,
    table: Table,
) -> RunResult {
    let (status, message) = match end.failure {
        None => (Status::Completed, None),
        Some(m) => (Status::NumericalFailure, Some(m)),
    };
    let q = end.q;
    let metrics = metrics(spec, scenario, q, end.done, tally);
    let summary = Summary::new(&scenario.name, "simulate", status)
        .with_objective(Some(tally.effort))
        .with_iterations(end.done)
        .with_seconds(end.seconds)
        .with_message(message)
        .with_metrics(metrics)
        .checked(physics_checks(spec, scenario, q, tally));
    RunResult {
        summary,
        trajectory: Some(table),
        extra: vec![],
    }
}

/// The run's physics checks: the ZMP inside the foot (with a positive vertical
/// ground reaction, without which it is undefined), every torque within the
/// subject's limits, every joint in its anatomical range (where one is known)
/// and, for a PD law, the target pose reached.
fn physics_checks(
    spec: &SimulateSpec,
    scenario: &Scenario,
    q: &[f64],
    tally: &Tally,
) -> Vec<Check> {
    let names = scenario.human.model.joint_names();
    let (front, back) = scenario.human.foot.support();
    let mut out = vec![
        checks::inside_support(
            "zmp_inside_support",
            "largest distance of the zero-moment point outside the foot (heel to toe)",
            tally.zmp_lo,
            tally.zmp_hi,
            front,
            back,
        ),
        Check::at_most(
            "ground_reaction_pushes",
            "steps at which the floor would have to pull (vertical reaction ≤ 0, ZMP undefined)",
            tally.zmp_undefined as f64,
            0.0,
            "steps",
        ),
    ];
    if let Some(l) = &spec.torque_limits {
        out.extend(checks::torques_within(&names, &tally.peak_tau, l));
    }
    let ranges: Vec<Option<(f64, f64)>> = names
        .iter()
        .map(|j| crate::model::ranges::anatomical_range(j, false))
        .collect();
    out.extend(checks::ranges_within(&names, &tally.q_range, &ranges));
    if let ControllerSpec::GravityPd { target, .. } = &spec.controller {
        let err = q
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        out.push(Check::at_most(
            "target_pose_reached",
            "largest joint error from the target pose at the end: whether the subject stands up",
            if q.iter().all(|x| x.is_finite()) {
                err
            } else {
                f64::NAN
            },
            spec.final_tolerance,
            "rad",
        ));
    }
    out
}

/// The trajectory table's columns: time, per joint `q`, `qd`, `qdd`, `tau`, then
/// the centre of mass, ground reaction, ZMP and mechanical energy.
fn trajectory_columns(names: &[&str]) -> Vec<String> {
    let mut cols = vec!["time".to_string()];
    for p in ["q", "qd", "qdd", "tau"] {
        cols.extend(names.iter().map(|j| format!("{p}_{j}")));
    }
    cols.extend(
        [
            "com_x", "com_y", "com_vx", "com_vy", "grf_x", "grf_y", "zmp_x", "energy",
        ]
        .map(String::from),
    );
    cols
}

/// What the metrics accumulate over every step (not only the recorded ones).
struct Tally {
    /// `∫ Σ τ² dt` by the left rectangle rule: the run's objective.
    effort: f64,
    peak_tau: Vec<f64>,
    zmp_lo: f64,
    zmp_hi: f64,
    /// Steps at which the ZMP is undefined.
    zmp_undefined: usize,
    /// `[min, max]` of every joint angle over the steps (rad).
    q_range: Vec<[f64; 2]>,
    /// Steps at which each joint's torque was clamped to its limit.
    saturated: Vec<usize>,
}

impl Tally {
    fn new(n: usize) -> Self {
        Tally {
            effort: 0.0,
            peak_tau: vec![0.0f64; n],
            zmp_lo: f64::INFINITY,
            zmp_hi: f64::NEG_INFINITY,
            zmp_undefined: 0,
            q_range: vec![[f64::INFINITY, f64::NEG_INFINITY]; n],
            saturated: vec![0; n],
        }
    }

    fn record(&mut self, q: &[f64], tau: &[f64], clamped: &[bool]) {
        for j in 0..q.len() {
            self.peak_tau[j] = self.peak_tau[j].max(tau[j].abs());
            self.q_range[j][0] = self.q_range[j][0].min(q[j]);
            self.q_range[j][1] = self.q_range[j][1].max(q[j]);
            self.saturated[j] += clamped[j] as usize;
        }
    }
}

/// The summary's metrics: how far the simulation got, the effort, the final pose
/// (and its error against a PD law's target), the peak torques and the ZMP's
/// excursion past the foot.
fn metrics(
    spec: &SimulateSpec,
    scenario: &Scenario,
    q: &[f64],
    done: usize,
    tally: &Tally,
) -> serde_json::Map<String, serde_json::Value> {
    let names = scenario.human.model.joint_names();
    let mut metrics = serde_json::Map::new();
    metrics.insert("simulated_seconds".into(), json!(done as f64 * spec.dt));
    metrics.insert("integrator".into(), json!("rk4"));
    metrics.insert("dt".into(), json!(spec.dt));
    metrics.insert("effort_integral_N2m2s".into(), json!(tally.effort));
    metrics.insert("final_q".into(), json!(q));
    if let ControllerSpec::GravityPd { target, .. } = &spec.controller {
        let err = q
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        metrics.insert("final_pose_error_rad".into(), json!(err));
    }
    let peak: serde_json::Map<_, _> = names
        .iter()
        .zip(&tally.peak_tau)
        .map(|(j, t)| (j.to_string(), json!(t)))
        .collect();
    metrics.insert("peak_abs_tau_Nm".into(), json!(peak));
    if let Some(l) = &spec.torque_limits {
        let sat: serde_json::Map<_, _> = names
            .iter()
            .zip(&tally.saturated)
            .map(|(j, k)| (j.to_string(), json!(k)))
            .collect();
        // inf is no JSON number: a joint without a limit is written as null
        let lim: serde_json::Map<_, _> = names
            .iter()
            .zip(l)
            .map(|(j, x)| {
                (
                    j.to_string(),
                    if x.is_finite() { json!(x) } else { json!(null) },
                )
            })
            .collect();
        metrics.insert("torque_limits_Nm".into(), json!(lim));
        metrics.insert("saturated_steps".into(), json!(sat));
    }
    let (zmp_lo, zmp_hi) = (tally.zmp_lo, tally.zmp_hi);
    if zmp_lo.is_finite() {
        let (front, back) = scenario.human.foot.support();
        let exc = (front - zmp_lo).max(zmp_hi - back).max(0.0);
        metrics.insert("zmp_range_m".into(), json!([zmp_lo, zmp_hi]));
        metrics.insert("zmp_excursion_m".into(), json!(exc));
    }
    metrics.insert("zmp_undefined_steps".into(), json!(tally.zmp_undefined));
    metrics
}
