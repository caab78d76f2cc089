//! One closed-loop run: the plant integrated by RK4 under the tracking
//! controller (continuous, or sampled and held), with its metrics and failures.

use super::Plan;
use crate::control::feedback_linearization::TrackingController;
use crate::dynamics::three_link::{ThreeLink, Trig};
use crate::planning::com_space::JointState;
use crate::solvers::qp::QpStatus;

/// How one closed-loop run went.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The run reached the plan's end time.
    Completed,
    /// The allocation QP had no solution at time `t`: no input meets A_τ u = b in the bounds.
    QpInfeasible {
        /// When (s).
        t: f64,
    },
    /// Non-finite state, a singular mass matrix or invalid parameters at time `t`.
    NumericalFailure {
        /// When (s).
        t: f64,
        /// What failed.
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
    /// The smallest vertical assisting force F_y over time (N).
    pub min_fy: f64,
    /// The largest vertical assisting force F_y over time (N).
    pub peak_fy: f64,
    /// The largest |τ₁| of the hip actuator (N·m).
    pub peak_abs_tau_hip: f64,
    /// The largest |τ₂| of the shoulder actuator (N·m).
    pub peak_abs_tau_shoulder: f64,
    /// The largest |F_x| of the assisting force (N).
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
    /// The allocation QP had no solution at some time.
    pub qp_infeasible: bool,
    /// The run stopped on a non-finite number or a singular mass matrix.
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
    /// Whether any failure test fired: the run is not a robust rise.
    pub fn any(&self) -> bool {
        self.qp_infeasible
            || self.numerical_failure
            || self.sit_back
            || self.step
            || self.hyperextension
            || self.not_near_final
    }
}

/// One closed-loop run: how it ended, its figures of merit, its failure tests and
/// its recorded signals.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// How the run ended.
    pub outcome: Outcome,
    /// Its figures of merit.
    pub metrics: RunMetrics,
    /// Its failure tests.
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
    /// The largest joint error from the final pose still "near" it (rad).
    pub final_tolerance: f64,
    /// Heel of the base of support along x (m); the person faces −x.
    pub heel_x: f64,
    /// Toe of the base of support along x (m).
    pub toe_x: f64,
}

/// Why an RK4 stage stopped: an infeasible allocation or a singular mass
/// matrix, at time (s).
enum StageError {
    Infeasible(f64),
    Singular(f64),
}

impl StageError {
    /// The run's outcome when a stage stops it.
    fn outcome(self) -> Outcome {
        match self {
            StageError::Infeasible(t) => Outcome::QpInfeasible { t },
            StageError::Singular(t) => Outcome::NumericalFailure {
                t,
                why: "the plant's mass matrix is not positive definite".into(),
            },
        }
    }
}

/// `x + s d`, per joint.
#[inline]
fn axpy(x: &[f64; 3], d: &[f64; 3], s: f64) -> [f64; 3] {
    [x[0] + s * d[0], x[1] + s * d[1], x[2] + s * d[2]]
}

/// The plant, its controller and the plan one run follows, and whether the
/// controller's input is held between samples (a digital controller).
struct Stepper<'a> {
    plant: &'a ThreeLink,
    ctrl: &'a TrackingController,
    plan: &'a Plan,
    held: bool,
}

impl Stepper<'_> {
    /// The plant's acceleration at an RK4 stage: the held input, or a fresh
    /// allocation at the stage's reference `half_steps[j]` (time `ts`).
    #[inline]
    fn stage(
        &self,
        (qs, vs): (&[f64; 3], &[f64; 3]),
        j: usize,
        ts: f64,
        held: &[f64; 4],
        qp_solves: &mut usize,
    ) -> Result<[f64; 3], StageError> {
        let tr = Trig::new(qs);
        let us = if self.held {
            *held
        } else {
            let a = self.ctrl.input_at(&tr, qs, vs, &self.plan.half_steps[j]);
            *qp_solves += 1;
            if a.status != QpStatus::Optimal {
                return Err(StageError::Infeasible(ts));
            }
            a.u
        };
        self.plant
            .forward_dynamics_at(&tr, vs, &us)
            .ok_or(StageError::Singular(ts))
    }

    /// One RK4 step of length `dt` from step `k`, the first stage with the
    /// step point's input `u`, the others from the controller unless held.
    #[inline]
    fn rk4(
        &self,
        k: usize,
        trig: &Trig,
        (q, v): (&mut [f64; 3], &mut [f64; 3]),
        u: &[f64; 4],
        qp_solves: &mut usize,
    ) -> Result<(), StageError> {
        let h = self.plan.dt;
        let t = k as f64 * h;
        let a1 = self
            .plant
            .forward_dynamics_at(trig, v, u)
            .ok_or(StageError::Singular(t))?;
        let (q2, v2) = (axpy(q, v, h / 2.0), axpy(v, &a1, h / 2.0));
        let a2 = self.stage((&q2, &v2), 2 * k + 1, t + h / 2.0, u, qp_solves)?;
        let (q3, v3) = (axpy(q, &v2, h / 2.0), axpy(v, &a2, h / 2.0));
        let a3 = self.stage((&q3, &v3), 2 * k + 1, t + h / 2.0, u, qp_solves)?;
        let (q4, v4) = (axpy(q, &v3, h), axpy(v, &a3, h));
        let a4 = self.stage((&q4, &v4), 2 * k + 2, t + h, u, qp_solves)?;
        for i in 0..3 {
            q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        Ok(())
    }
}

/// A fresh input from the controller at the step point, or the outcome that
/// stops the run (an infeasible allocation, or the QP's iteration limit).
#[inline]
fn fresh_input(
    ctrl: &TrackingController,
    trig: &Trig,
    (q, v): (&[f64; 3], &[f64; 3]),
    r: &JointState,
    t: f64,
    qp_solves: &mut usize,
) -> Result<[f64; 4], Outcome> {
    let a = ctrl.input_at(trig, q, v, r);
    *qp_solves += 1;
    match a.status {
        QpStatus::Optimal => Ok(a.u),
        QpStatus::Infeasible => Err(Outcome::QpInfeasible { t }),
        QpStatus::IterationLimit => Err(Outcome::NumericalFailure {
            t,
            why: "the allocation QP hit its iteration limit".into(),
        }),
    }
}

/// The running metrics updated at a step point; returns the step's largest
/// joint tracking error (rad).
#[inline]
fn track(m: &mut RunMetrics, q: &[f64; 3], r: &JointState, u: &[f64; 4]) -> f64 {
    let err = (0..3).map(|i| (q[i] - r.q[i]).abs()).fold(0.0, f64::max);
    m.peak_tracking_error = m.peak_tracking_error.max(err);
    m.max_theta2 = m.max_theta2.max(q[1]);
    m.min_fy = m.min_fy.min(u[3]);
    m.peak_fy = m.peak_fy.max(u[3]);
    m.peak_abs_tau_hip = m.peak_abs_tau_hip.max(u[0].abs());
    m.peak_abs_tau_shoulder = m.peak_abs_tau_shoulder.max(u[1].abs());
    m.peak_abs_fx = m.peak_abs_fx.max(u[2].abs());
    err
}

/// One row of [`SIGNALS`] at a step point.
fn signals(plant: &ThreeLink, q: &[f64; 3], v: &[f64; 3], u: &[f64; 4]) -> [f64; 14] {
    let c = plant.com(q);
    let cv = plant.com_velocity(q, v);
    [
        q[0], q[1], q[2], v[0], v[1], v[2], c[0], c[1], cv[0], cv[1], u[0], u[1], u[2], u[3],
    ]
}

/// The failure tests of a run that ended with `outcome`.
fn failures(outcome: &Outcome, m: &RunMetrics, cfg: &LoopConfig) -> Failures {
    let done = *outcome == Outcome::Completed;
    Failures {
        qp_infeasible: matches!(outcome, Outcome::QpInfeasible { .. }),
        numerical_failure: matches!(outcome, Outcome::NumericalFailure { .. }),
        sit_back: done && m.final_com_x > cfg.heel_x,
        step: done && m.final_com_x < cfg.toe_x,
        hyperextension: m.max_theta2 > 0.0,
        not_near_final: !done || m.final_angle_error > cfg.final_tolerance,
    }
}

/// Simulate the plant under the controller along the plan: at each step point
/// a fresh (or held) input, the metrics and the recorded signals, then one RK4
/// step; the run stops at the plan's end or at the first failure.
pub fn closed_loop(
    plant: &ThreeLink,
    ctrl: &TrackingController,
    plan: &Plan,
    cfg: &LoopConfig,
) -> RunRecord {
    let stepper = Stepper {
        plant,
        ctrl,
        plan,
        held: cfg.hold_steps.is_some(),
    };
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
    for k in 0..=plan.steps {
        let t = k as f64 * plan.dt;
        let r = &plan.half_steps[2 * k];
        // the input at the step point: a fresh sample, or the held one
        let trig = Trig::new(&q);
        if cfg.hold_steps.is_none_or(|n| k % n == 0) {
            match fresh_input(ctrl, &trig, (&q, &v), r, t, &mut m.qp_solves) {
                Ok(u) => held = u,
                Err(o) => {
                    outcome = o;
                    break;
                }
            }
        }
        let u = held;
        if q.iter().chain(&v).chain(&u).any(|x| !x.is_finite()) {
            outcome = Outcome::NumericalFailure {
                t,
                why: "the state or the input became non-finite".into(),
            };
            break;
        }
        let err = track(&mut m, &q, r, &u);
        if let Some(e) = cfg.record_every
            && (k % e == 0 || k == plan.steps)
        {
            samples.push(signals(plant, &q, &v, &u));
        }
        if k == plan.steps {
            m.final_angle_error = err;
            m.final_rate_error = (0..3).map(|i| (v[i] - r.v[i]).abs()).fold(0.0, f64::max);
            m.final_com_x = plant.com(&q)[0];
            break;
        }
        let res = stepper.rk4(k, &trig, (&mut q, &mut v), &u, &mut m.qp_solves);
        m.steps = k + 1;
        if let Err(e) = res {
            outcome = e.outcome();
            break;
        }
    }
    RunRecord {
        failures: failures(&outcome, &m, cfg),
        outcome,
        metrics: m,
        samples,
    }
}
