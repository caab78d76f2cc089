//! Seed 003 end to end: sit-to-stand as optimal feedback control, solved by
//! control-limited DDP, unassisted (healthy, elderly) and robot-assisted (maximal
//! assist at the upper trunk, moderate assist at the hands), with the handle path a
//! mobility-assistance robot must follow.

use super::{Progress, RunResult, Status, Summary};
use crate::dynamics::{self, Data, ExternalForce, SeatContact};
use crate::error::{Error, Result};
use crate::io::csv::Table;
// seed 003's handle robot lives in `devices`; its names stay reachable from here
use super::ddp_outcome::{
    DdpCheckInputs, SeatPhase, ddp_checks, seat_and_time_metrics, seat_phase,
};
use super::free_time::{FreeTime, solve_free_time};
pub use crate::devices::handle_robot::{
    HandleReport, ROBOT_BOX, ROBOT_THETA_MAX, handle_report, robot_arm_ik,
};
use crate::io::scenario::{
    AssistPoint, DdpSpec, FirstTorque, Horizon, IntegratorName, JointLimits, Refine, Scenario,
    ShootingName, SmoothnessName, WeightPreset,
};
use crate::model::Model;
use crate::ocp::{CostTerm, Stage, parse_cost_term};
use crate::problems::sts::{Assist, Integrator, SmoothnessTerm, StsProblem, StsScratch, Workspace};
use crate::solvers::al_newton::{self, AlNewtonSettings};
use crate::solvers::ddp::{
    Ddp, DdpSettings, DdpSolution, DdpStatus, OptimalControlProblem, Shooting,
};
use serde_json::{Map, Value, json};
use std::f64::consts::{FRAC_PI_2, PI};

pub use crate::papers::geravand2016::Table2;
use crate::papers::geravand2016::{self, Column};

/// Table 2 by column name.
pub fn table2(preset: &str) -> Option<Table2> {
    WeightPreset::from_name(preset).map(table2_column)
}

/// Table 2's column of a preset.
pub fn table2_column(preset: WeightPreset) -> Table2 {
    geravand2016::table2(match preset {
        WeightPreset::Healthy => Column::Healthy,
        WeightPreset::UnassistedElderly => Column::UnassistedElderly,
        WeightPreset::AssistedElderly => Column::AssistedElderly,
        // fitted presets are data (data/ioc_presets.toml), not Table 2 columns
        WeightPreset::StsSbNatural
        | WeightPreset::StsSbMomentumTransfer
        | WeightPreset::StsSbNaturalFour => {
            return super::ioc_presets::preset(preset.name())
                .expect("data/ioc_presets.toml holds every fitted preset");
        }
    })
}

/// Anatomical joint ranges (rad) in sitstand's coordinates (the person faces −x):
/// ankle = shank angle from +x, 30° dorsiflexion (shank forward, 120°) to 20°
/// plantarflexion (70°); knee 140° flexion (−140°) to straight (0); hip 20°
/// extension (−20°) to 120° flexion; shoulder from 180° flexion (0) to 50°
/// extension (230°); elbow 150° flexion (−150°) to straight (0).
/// `restricted_ankle` (maximal assist: knees and feet held) narrows the ankle to
/// 85°-125°.
pub fn joint_range(joint: &str, restricted_ankle: bool) -> Option<(f64, f64)> {
    let d = PI / 180.0;
    Some(match joint {
        "ankle" if restricted_ankle => (85.0 * d, 125.0 * d),
        "ankle" => (70.0 * d, 120.0 * d),
        "knee" => (-140.0 * d, 0.0),
        "hip" => (-20.0 * d, 120.0 * d),
        "shoulder" => (0.0, 230.0 * d),
        "elbow" => (-150.0 * d, 0.0),
        _ => return None,
    })
}

/// The problem a scenario describes, with its start state and first guess.
pub struct Setup {
    pub problem: StsProblem,
    pub x0: Vec<f64>,
    pub u0: Vec<f64>,
    pub q0: Vec<f64>,
    pub stand: Vec<f64>,
    pub body_weight: f64,
}

fn trunk_body(model: &Model) -> Option<usize> {
    ["trunk", "head_trunk", "hat"]
        .iter()
        .find_map(|n| model.body(n))
}

/// The scenario's `[[cost]]` terms, built from the library on its model; errors
/// say `file:line: cost[i]: key: what`.
fn user_terms(scenario: &Scenario) -> Result<Vec<(Stage, CostTerm)>> {
    let file = scenario.path.display();
    scenario
        .cost
        .iter()
        .enumerate()
        .map(|(i, e)| {
            parse_cost_term(&e.table, &scenario.human.model)
                .map_err(|msg| Error::input(format!("{file}:{}: cost[{i}]", e.line), msg))
        })
        .collect()
}

/// Table 2's column of the preset with the scenario's `[ddp.weight]` overrides:
/// a preset is the paper's, and each weight can still be tuned alone.
fn weights(spec: &DdpSpec) -> Table2 {
    let mut t2 = table2_column(spec.weights);
    let o = &spec.weight;
    if let Some(v) = o.zmp {
        t2.zmp = v;
    }
    if let Some(v) = o.smoothness {
        t2.smoothness = v;
    }
    if let Some(v) = o.torque_change {
        t2.torque_change = v;
    }
    if let Some(v) = &o.effort {
        t2.effort = [v[0], v[1], v[2]];
    }
    if let Some(v) = o.limits {
        t2.limits = v;
    }
    if let Some(v) = o.final_com_per_newton {
        t2.final_com_per_newton = v;
    }
    if let Some(v) = o.final_velocity_per_newton {
        t2.final_velocity_per_newton = v;
    }
    t2
}

/// The joint ranges, `(q_min, q_max)`: the scenario's when given, else each joint's
/// anatomical range (the ankle's restricted one if asked), so that a model with a
/// joint of unknown range is refused rather than left unbounded.
fn joint_ranges(
    scenario: &Scenario,
    spec: &DdpSpec,
    names: &[String],
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let restricted = spec.joint_limits == JointLimits::RestrictedAnkle;
    let mut q_min = vec![0.0; n];
    let mut q_max = vec![0.0; n];
    for (j, name) in names.iter().enumerate() {
        if let (Some(lo), Some(hi)) = (&spec.q_min, &spec.q_max) {
            // given ranges need no anatomical default (a body given by its segments)
            q_min[j] = lo[j];
            q_max[j] = hi[j];
            continue;
        }
        let (lo, hi) = joint_range(name, restricted).ok_or_else(|| {
            scenario.method_error(format!(
                "no anatomical range for joint `{name}`: give ddp.q_min and ddp.q_max"
            ))
        })?;
        q_min[j] = spec.q_min.as_ref().map_or(lo, |v| v[j]);
        q_max[j] = spec.q_max.as_ref().map_or(hi, |v| v[j]);
    }
    Ok((q_min, q_max))
}

/// The assisting force's point of application (the forearm's tip for the hands,
/// a point up the trunk otherwise), its weights and bounds; none when the
/// scenario has no `[ddp.assist]`.
fn assist(spec: &DdpSpec, model: &Model) -> Result<Option<Assist>> {
    Ok(match &spec.assist {
        None => None,
        Some(a) => {
            let (body, point) = if a.at == AssistPoint::Hands {
                let b = model.body("forearm").ok_or_else(|| {
                    Error::Model("no `forearm` body for the assist at the hands".into())
                })?;
                (b, [model.bodies[b].length, 0.0])
            } else {
                let b = trunk_body(model).ok_or_else(|| {
                    Error::Model(
                        "no trunk body (`trunk`, `head_trunk` or `hat`) for the assist".into(),
                    )
                })?;
                let d = a.trunk_distance.unwrap_or(0.7 * model.bodies[b].length);
                (b, [d, 0.0])
            };
            let arr = |v: &Option<Vec<f64>>, dflt: f64| {
                v.as_ref().map_or([dflt; 3], |v| [v[0], v[1], v[2]])
            };
            Some(Assist {
                body,
                point,
                weights: [a.weights[0], a.weights[1], a.weights[2]],
                lower: arr(&a.lower, f64::NEG_INFINITY),
                upper: arr(&a.upper, f64::INFINITY),
            })
        }
    })
}

/// The knot spacing and count: the scenario's for a fixed horizon; for a free
/// one, `[ddp.free_time] knots` over the first guess of T.
pub fn grid(spec: &DdpSpec) -> (f64, usize) {
    match (spec.horizon, &spec.free_time) {
        (Horizon::Free, Some(f)) => {
            let t = f.guess.unwrap_or(0.5 * (f.bounds[0] + f.bounds[1]));
            (t / f.knots as f64, f.knots)
        }
        (h, _) => {
            let t = h.seconds_or(1.5);
            (spec.dt, (t / spec.dt).round() as usize)
        }
    }
}

/// The seat of the scenario's `[chair]`: a Hunt-Crossley contact at the hip
/// joint centre (the thigh's distal end), touching at `hip_above_seat` above the
/// seat surface.
fn seat(scenario: &Scenario) -> Result<Option<SeatContact>> {
    let Some(c) = &scenario.chair else {
        return Ok(None);
    };
    let human = &scenario.human;
    let chair = c.chair(human)?;
    let thigh = human
        .model
        .body("thigh")
        .ok_or_else(|| Error::Model("a chair needs a model with a `thigh` body".into()))?;
    Ok(Some(SeatContact {
        body: thigh,
        point: [human.model.bodies[thigh].length, 0.0],
        surface_y: chair.seat_y(human.foot.ankle_height) + chair.hip_above_seat,
        stiffness: c.stiffness,
        damping: c.damping,
        friction: c.friction,
        slip_speed: c.slip_speed,
    }))
}

/// The seated start of the scenario's `[chair]`, at rest, the seat compressed by
/// the load it carries there: the pose for a compression, the load of the pose,
/// repeated until the compression settles (a few micrometres after three rounds).
fn seated_start(scenario: &Scenario, problem: &StsProblem) -> Result<Vec<f64>> {
    let (Some(c), Some(seat)) = (&scenario.chair, &problem.seat) else {
        return Err(scenario.error_at("ddp", "q0", "no start pose and no [chair]"));
    };
    let human = &scenario.human;
    let chair = c.chair(human)?;
    let mut compression = 0.0;
    let mut q = vec![];
    for _ in 0..6 {
        q = chair
            .seated_pose(&human.model, human.foot.ankle_height, compression)
            .map_err(|(key, msg)| scenario.error_at("chair", key, msg))?
            .q;
        let (_, fy) = problem.rest_torques(&q);
        let next = seat.penetration_for(fy);
        let settled = (next - compression).abs() < 1e-7;
        compression = next;
        if settled {
            break;
        }
    }
    Ok(q)
}

pub fn setup(scenario: &Scenario) -> Result<Setup> {
    let spec = scenario
        .ddp()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [ddp] table"))?;
    let model = scenario.human.model.clone();
    let foot = scenario.human.foot;
    let n = model.nq;
    let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let w_body = model.total_mass() * model.gravity;
    let t2 = weights(spec);
    // per joint: ankle, knee, hip; the arm joints take the hip's weights
    let per_joint = |leg: [f64; 3]| -> Vec<f64> { (0..n).map(|j| leg[j.min(2)]).collect() };
    let (q_min, q_max) = joint_ranges(scenario, spec, &names, n)?;
    let stand: Vec<f64> = spec.stand.clone().unwrap_or_else(|| {
        (0..n)
            .map(|j| match names[j].as_str() {
                "ankle" => FRAC_PI_2,
                "shoulder" => PI,
                _ => 0.0,
            })
            .collect()
    });
    let assist = assist(spec, &model)?;
    let (tau_min, tau_max) = match (&spec.torque_limits, &spec.legs) {
        (Some(t), _) => (t.iter().map(|v| -v).collect(), t.clone()),
        // two legs: the lumped joint gives at most what both legs give together
        (None, Some(legs)) => {
            let hi: Vec<f64> = (0..n)
                .map(|j| {
                    match (
                        legs.left_torque_limits.get(j),
                        legs.right_torque_limits.get(j),
                    ) {
                        (Some(a), Some(b)) => a + b,
                        _ => f64::INFINITY,
                    }
                })
                .collect();
            (hi.iter().map(|v| -v).collect(), hi)
        }
        (None, None) => (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]),
    };
    let limited = spec.torque_limits.is_some() || spec.legs.is_some();
    let hard = spec.hard_limits.unwrap_or(limited || spec.assist.is_some());
    let (front, back) = foot.support();
    let zmp_window = spec
        .zmp_window
        .as_ref()
        .map_or([front, back], |v| [v[0], v[1]]);
    let (dt, knots) = grid(spec);
    let mut problem = StsProblem {
        model,
        dt,
        knots,
        integrator: integrator(spec.integrator),
        smoothness: smoothness(spec.smoothness),
        ground_y: -foot.ankle_height,
        zmp_window,
        com_target: [0.0, 0.0],
        w_zmp: t2.zmp,
        w_smooth: vec![t2.smoothness; n],
        w_torque_rate: vec![t2.torque_change; n],
        w_effort: per_joint(t2.effort),
        w_limits: t2.limits,
        w_final_com: t2.final_com_per_newton * w_body,
        w_final_velocity: t2.final_velocity_per_newton * w_body,
        q_ref: stand.clone(),
        w_q_ref: spec.regularise_q,
        w_q_ref_final: spec.regularise_q_final,
        w_tau_reg: spec.regularise_tau,
        q_min,
        q_max,
        v_min: vec![-spec.speed_limit; n],
        v_max: vec![spec.speed_limit; n],
        hard_limits: hard,
        tau_min,
        tau_max,
        penalise_first_torque_change: spec.first_torque == FirstTorque::GravityCompensation,
        workspace: None,
        seat: seat(scenario)?,
        assist,
        min_vertical_force: 0.05 * w_body,
        extra_terms: user_terms(scenario)?,
        replace_default_cost: spec.replace_default_cost,
        cost: Default::default(),
        design: Default::default(),
    };
    // the hands stay where the robot's handles can go (the paper's reachable box,
    // 0 < x < 0.5 m, 0 < y < 0.6 m in the robot frame), 1 cm inside it
    if let (Some(h), Some(a)) = (&spec.handles, &problem.assist)
        && h.keep_in_workspace.unwrap_or(true)
    {
        let m = 0.01;
        problem.workspace = Some(Workspace {
            body: a.body,
            point: a.point,
            lower: [h.origin[0] + m, h.origin[1] - ROBOT_BOX[1] + m],
            upper: [h.origin[0] + ROBOT_BOX[0] - m, h.origin[1] - m],
        });
    }
    let mut s = problem.scratch::<f64>();
    problem.com_target = match &spec.com_target {
        Some(c) => [c[0], c[1]],
        None => {
            // the person faces −x: forward is −x
            let c = problem.com(&mut s, &stand);
            [c[0] - spec.stand_com_forward, c[1]]
        }
    };
    problem
        .build_cost()
        .map_err(|e| scenario.cost_error(e.to_string()))?;
    let q0 = match &spec.q0 {
        Some(q0) => q0.clone(),
        None => seated_start(scenario, &problem)?,
    };
    let x0 = match &spec.v0 {
        Some(v0) => problem.initial_state_moving(&q0, v0),
        None => problem.initial_state(&q0),
    };
    let u0 = problem.initial_controls(&q0);
    Ok(Setup {
        problem,
        x0,
        u0,
        q0,
        stand,
        body_weight: w_body,
    })
}

fn status_of(s: &DdpStatus) -> (Status, Option<String>) {
    match s {
        DdpStatus::Converged => (Status::Converged, None),
        DdpStatus::IterationLimit => (
            Status::IterationLimit,
            Some("DDP reached its iteration limit before converging".into()),
        ),
        DdpStatus::ConstraintsUnmet { violation } => (
            Status::Infeasible,
            Some(format!(
                "infeasible: no motion was found that keeps the hard limits (the joint ranges, and the robot's workspace where one is imposed) within the torque limits, if any: \
                 largest violation {violation:.3e} (in the constraint's own unit: rad for a joint range) when the augmented-Lagrangian loop stopped (a local verdict)"
            )),
        ),
        DdpStatus::NumericalFailure(why) | DdpStatus::InvalidInput(why) => {
            (Status::NumericalFailure, Some(why.clone()))
        }
    }
}

/// Everything a run reports, from a solution.
pub struct Report {
    pub table: Table,
    pub gains: Table,
    pub metrics: Map<String, Value>,
    pub task_achieved: bool,
    pub final_com_error: f64,
}

/// The trajectory table's columns: time, then per joint `q`, `qd`, `qdd`, `tau`,
/// the centre of mass, ZMP and ground reaction; the assisting force and its point
/// when assisted; the robot's handle and arm angles when the scenario has handles.
fn trajectory_columns(p: &StsProblem, handles: bool) -> Vec<String> {
    let names = p.model.joint_names();
    let mut cols = vec!["time".to_string()];
    for pre in ["q", "qd", "qdd", "tau"] {
        cols.extend(names.iter().map(|j| format!("{pre}_{j}")));
    }
    cols.extend(
        [
            "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "grf_x", "grf_y", "seat_fx", "seat_fy",
        ]
        .map(String::from),
    );
    if p.assist.is_some() {
        cols.extend(
            [
                "assist_fx",
                "assist_fy",
                "assist_mz",
                "assist_point_x",
                "assist_point_y",
            ]
            .map(String::from),
        );
    }
    if handles {
        cols.extend(
            [
                "handle_x",
                "handle_y",
                "handle_vx",
                "handle_vy",
                "robot_theta1",
                "robot_theta2",
            ]
            .map(String::from),
        );
    }
    cols
}

/// The solution replayed knot by knot: one table row per knot (without the
/// handle columns, which need the whole hand path), and the extremes the metrics
/// report, gathered on the way so the dynamics are evaluated once per knot.
struct Replay {
    rows: Vec<Vec<f64>>,
    /// The hands' position and velocity per knot, when assisted.
    hand_path: Vec<[f64; 4]>,
    extremes: Extremes,
}

/// What the metrics take from the replayed trajectory.
struct Extremes {
    zmp_lo: f64,
    zmp_hi: f64,
    /// Per joint, the largest |τ| over the controlled knots.
    peak_tau: Vec<f64>,
    peak_force: f64,
    impulse: f64,
    /// The largest excursion past a joint range (negative when within).
    limit_excess: f64,
}

/// Replays the solution: forward dynamics for `q̈`, inverse dynamics for the
/// ground reaction and ZMP, kinematics for the centre of mass and the assisted
/// point, at every knot (the last knot repeats the last control).
fn replay(p: &StsProblem, sol: &DdpSolution) -> Replay {
    let model = &p.model;
    let n = p.nq();
    let nx = p.state_dim();
    let nu = p.control_dim();
    let mut data = Data::new(model);
    let mut zmp_lo = f64::INFINITY;
    let mut zmp_hi = f64::NEG_INFINITY;
    let mut peak_tau = vec![0.0f64; n];
    let (mut peak_force, mut impulse) = (0.0f64, 0.0);
    let mut limit_excess = 0.0f64;
    let mut hand_path = vec![];
    let mut rows = vec![];
    for k in 0..=p.knots {
        let x = sol.state(k, nx);
        let u = sol.control(k.min(p.knots - 1), nu);
        let (q, v) = (&x[..n], &x[n..2 * n]);
        let f = p.assist.as_ref().map(|a| ExternalForce {
            body: a.body,
            point: a.point,
            force: [u[n], u[n + 1]],
            moment: u[n + 2],
        });
        let seat = p.seat_force(&mut data, q, v);
        let fext: Vec<ExternalForce<f64>> = f.into_iter().chain(seat).collect();
        let seat_f = seat.map_or([0.0, 0.0], |s| s.force);
        // the human's torques and any passive spring's: what the dynamics saw
        let tau = p.joint_torques(x, u);
        let qdd = dynamics::forward_dynamics(model, &mut data, q, v, &tau, &fext)
            .map(|a| a.to_vec())
            .unwrap_or(vec![f64::NAN; n]);
        dynamics::rnea_with_fext(model, &mut data, q, v, &qdd, &fext);
        let g = dynamics::ground_reaction(model, &data);
        let zmp = dynamics::zmp(model, &data, p.ground_y).unwrap_or(f64::NAN);
        if zmp.is_finite() {
            zmp_lo = zmp_lo.min(zmp);
            zmp_hi = zmp_hi.max(zmp);
        }
        dynamics::update_kinematics(model, &mut data, q, v, &qdd);
        let c = dynamics::center_of_mass(model, &data);
        let cv = dynamics::com_velocity(model, &data);
        for j in 0..n {
            if k < p.knots {
                peak_tau[j] = peak_tau[j].max(u[j].abs());
            }
            limit_excess = limit_excess.max(q[j] - p.q_max[j]).max(p.q_min[j] - q[j]);
        }
        let mut row = vec![k as f64 * p.dt];
        row.extend_from_slice(q);
        row.extend_from_slice(v);
        row.extend_from_slice(&qdd);
        row.extend_from_slice(&u[..n]);
        row.extend_from_slice(&[
            c[0], c[1], cv[0], cv[1], zmp, g.fx, g.fy, seat_f[0], seat_f[1],
        ]);
        if let Some(a) = &p.assist {
            let fm = (u[n] * u[n] + u[n + 1] * u[n + 1]).sqrt();
            if k < p.knots {
                peak_force = peak_force.max(fm);
                impulse += fm * p.dt;
            }
            let pt = dynamics::point_position(&data, a.body, a.point);
            let pv = dynamics::point_velocity(&data, a.body, a.point);
            row.extend_from_slice(&[u[n], u[n + 1], u[n + 2], pt[0], pt[1]]);
            hand_path.push([pt[0], pt[1], pv[0], pv[1]]);
        }
        rows.push(row);
    }
    Replay {
        rows,
        hand_path,
        extremes: Extremes {
            zmp_lo,
            zmp_hi,
            peak_tau,
            peak_force,
            impulse,
            limit_excess,
        },
    }
}

/// Where the motion ended, and whether it did the task: converged, the centre of
/// mass within 1 cm of its target, no joint more than 1° past its range and no
/// torque past its limit.
struct FinalState {
    /// The centre of mass at the last knot.
    com: [f64; 2],
    com_error: f64,
    speed: f64,
    limit_excess_deg: f64,
    task_achieved: bool,
}

fn final_state(
    p: &StsProblem,
    sol: &DdpSolution,
    s: &mut StsScratch<f64>,
    ex: &Extremes,
) -> FinalState {
    let n = p.nq();
    let xn = sol.state(p.knots, p.state_dim());
    let cn = p.com(s, &xn[..n]);
    let final_com_error =
        ((cn[0] - p.com_target[0]).powi(2) + (cn[1] - p.com_target[1]).powi(2)).sqrt();
    let final_speed = xn[n..2 * n].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let limit_excess_deg = ex.limit_excess.max(0.0).to_degrees();
    let peak_tau = &ex.peak_tau;
    let tau_within = (0..n).all(|j| peak_tau[j] <= p.tau_max[j].max(-p.tau_min[j]) * (1.0 + 1e-12));
    // joint ranges are part of the task where the problem imposes them (seed
    // 003's W5 hinges, or hard limits); a cost of the user's own without them
    // leaves the ranges to the physics checks
    let ranges_posed = !p.replace_default_cost || p.hard_limits;
    let task_achieved = sol.status == DdpStatus::Converged
        && final_com_error < 0.01
        && (limit_excess_deg <= 1.0 || !ranges_posed)
        && tau_within;
    FinalState {
        com: cn,
        com_error: final_com_error,
        speed: final_speed,
        limit_excess_deg,
        task_achieved,
    }
}

/// Each cost term's weighted sum of squares over the horizon and its share of the
/// total, terms of the same name (running and terminal) added: which term the
/// optimum trades against which.
fn cost_term_shares(
    p: &StsProblem,
    sol: &DdpSolution,
    s: &mut StsScratch<f64>,
) -> Map<String, Value> {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let xn = sol.state(p.knots, nx);
    let mut terms: Map<String, Value> = Map::new();
    let mut r = vec![0.0; p.running_dim()];
    let mut w = vec![0.0; p.running_dim()];
    let mut sums: Vec<(String, f64)> = vec![];
    let add = |sums: &mut Vec<(String, f64)>, name: &str, v: f64| match sums
        .iter_mut()
        .find(|(n, _)| n == name)
    {
        Some(e) => e.1 += v,
        None => sums.push((name.to_string(), v)),
    };
    for k in 0..p.knots {
        p.running(s, k, sol.state(k, nx), sol.control(k, nu), &mut r);
        p.running_weights(k, &mut w);
        for (name, range) in p.cost.running.ranges() {
            if !range.is_empty() {
                add(&mut sums, name, range.map(|i| w[i] * r[i] * r[i]).sum());
            }
        }
    }
    let mut rt = vec![0.0; p.terminal_dim()];
    let mut wt = vec![0.0; p.terminal_dim()];
    p.terminal(s, xn, &mut rt);
    p.terminal_weights(&mut wt);
    for (name, range) in p.cost.terminal.ranges() {
        let v = range.map(|i| wt[i] * rt[i] * rt[i]).sum();
        add(&mut sums, name, v);
    }
    let total: f64 = sums.iter().map(|e| e.1).sum();
    for (name, v) in &sums {
        terms.insert(
            name.to_string(),
            json!({"value": v, "share": if total > 0.0 { v / total } else { 0.0 }}),
        );
    }
    terms
}

/// The summary's metrics: the task, the final state, joint torques against their
/// limits, cost-term shares, the ZMP's range against its window, the assist's peak
/// and impulse, the handle's violations, and the solver's outer loop.
fn metrics(
    p: &StsProblem,
    sol: &DdpSolution,
    ex: &Extremes,
    fin: &FinalState,
    terms: Map<String, Value>,
    handle: Option<&HandleReport>,
) -> Map<String, Value> {
    let n = p.nq();
    let names = p.model.joint_names();
    let xn = sol.state(p.knots, p.state_dim());
    let (zmp_lo, zmp_hi) = (ex.zmp_lo, ex.zmp_hi);
    let mut m = Map::new();
    m.insert("task_achieved".into(), json!(fin.task_achieved));
    m.insert("final_com_error_m".into(), json!(fin.com_error));
    m.insert("com_target_m".into(), json!(p.com_target));
    m.insert("final_com_m".into(), json!(fin.com));
    m.insert(
        "final_joint_speeds_rad_s".into(),
        json!(
            names
                .iter()
                .zip(&xn[n..2 * n])
                .map(|(j, v)| (j.to_string(), json!(v)))
                .collect::<Map<_, _>>()
        ),
    );
    m.insert("max_final_joint_speed_rad_s".into(), json!(fin.speed));
    m.insert("joint_limit_excess_deg".into(), json!(fin.limit_excess_deg));
    let peaks: Map<String, Value> = names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let lim = p.tau_max[j];
            (
                name.to_string(),
                json!({"peak_abs_Nm": ex.peak_tau[j], "limit_Nm": if lim.is_finite() { json!(lim) } else { Value::Null }}),
            )
        })
        .collect();
    m.insert("human_torques".into(), Value::Object(peaks));
    m.insert("cost_terms".into(), Value::Object(terms));
    let (front, back) = (p.zmp_window[0], p.zmp_window[1]);
    m.insert("zmp_range_m".into(), json!([zmp_lo, zmp_hi]));
    m.insert(
        "zmp_excursion_m".into(),
        json!((front - zmp_lo).max(zmp_hi - back).max(0.0)),
    );
    m.insert("zmp_window_m".into(), json!([front, back]));
    if p.assist.is_some() {
        m.insert("peak_assist_force_N".into(), json!(ex.peak_force));
        m.insert("assist_impulse_Ns".into(), json!(ex.impulse));
    }
    if let Some(h) = handle {
        m.insert(
            "handle_violations".into(),
            json!({"outside_box_knots": h.outside_box, "unreachable_knots": h.unreachable, "robot_joint_limit_knots": h.joint_limit, "knots": h.rows.len()}),
        );
    }
    m.insert("outer_iterations".into(), json!(sol.outer_iterations));
    m.insert(
        "constraint_violation".into(),
        json!(sol.constraint_violation),
    );
    m.insert("hard_limits".into(), json!(p.hard_limits));
    m.insert(
        "hands_kept_in_workspace".into(),
        json!(p.workspace.is_some()),
    );
    m.insert("knots".into(), json!(p.knots));
    m.insert("cost_history".into(), json!(sol.cost_history));
    m
}

/// The feedback gains, one row per knot, `k_i_j` the gain of control `i` on
/// state `j`: the policy a controller tracking the motion would apply.
fn gains_table(p: &StsProblem, sol: &DdpSolution) -> Table {
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let mut gcols = vec!["knot".to_string()];
    for i in 0..nu {
        for j in 0..nx {
            gcols.push(format!("k_{i}_{j}"));
        }
    }
    let mut gains = Table::new(gcols);
    for k in 0..p.knots {
        let mut row = vec![k as f64];
        row.extend_from_slice(&sol.gains[k * nu * nx..(k + 1) * nu * nx]);
        gains.rows.push(row);
    }
    gains
}

/// Everything a run reports from a solution, in phases: the trajectory replayed
/// (with the robot's handle path when the scenario has handles), the final state,
/// the cost-term shares, the metrics and the gains.
pub fn report(setup: &Setup, spec: &DdpSpec, sol: &DdpSolution) -> Report {
    let p = &setup.problem;
    let handles = spec.handles.as_ref();
    let mut table = Table::new(trajectory_columns(p, handles.is_some()));
    let mut s = p.scratch::<f64>();
    let Replay {
        mut rows,
        hand_path,
        extremes,
    } = replay(p, sol);
    let handle = handles.map(|h| {
        let l = h
            .link_lengths
            .as_ref()
            .map_or([0.285, 0.285], |l| [l[0], l[1]]);
        handle_report(&hand_path, [h.origin[0], h.origin[1]], l)
    });
    if let Some(h) = &handle {
        for (row, hr) in rows.iter_mut().zip(&h.rows) {
            row.extend_from_slice(hr);
        }
    }
    table.rows = rows;
    let fin = final_state(p, sol, &mut s, &extremes);
    let terms = cost_term_shares(p, sol, &mut s);
    Report {
        table,
        gains: gains_table(p, sol),
        metrics: metrics(p, sol, &extremes, &fin, terms, handle.as_ref()),
        task_achieved: fin.task_achieved,
        final_com_error: fin.com_error,
    }
}

/// Why a converged run did not do the task: a seat that still carries the
/// person says they could not rise; otherwise where the end state falls short.
fn not_achieved(rep: &Report, seat: Option<SeatPhase>) -> String {
    let excess = rep.metrics["joint_limit_excess_deg"]
        .as_f64()
        .unwrap_or(f64::NAN);
    match seat {
        Some(s) if s.seat_off.is_none() => format!(
            "the subject cannot rise from this chair: the best motion DDP found never leaves \
             the seat (it still carries {:.0} N at the end; final CoM {:.3} m from standing)",
            s.last, rep.final_com_error
        ),
        _ => format!(
            "DDP converged, but the task is not achieved: final CoM error {:.4} m (limit 0.01 m), joint-limit excess {excess:.2} deg (limit 1 deg)",
            rep.final_com_error
        ),
    }
}

/// The Newton refinement of a DDP solution (`solvers::al_newton`), when the
/// scenario's `refine` asks for it: the refined solution replaces the DDP's
/// only when it converged (the KKT tests held) and is no costlier, or when the
/// DDP's point violated the limits beyond the refinement's tolerance (then the
/// higher cost is the price of feasibility); otherwise the DDP's stands and the
/// metrics say why. Returns the solution, and the `refinement` metrics with
/// the refinement's time.
fn refine_solution(
    setup: &Setup,
    when: Refine,
    sol: DdpSolution,
    progress: &dyn Progress,
) -> (DdpSolution, Option<(serde_json::Value, f64)>) {
    // the augmented Lagrangian raised its penalty: the limits were active
    let active = sol.outer_iterations > 1;
    let wanted = match when {
        Refine::Never => false,
        Refine::Always => true,
        Refine::Auto => active,
    };
    if !wanted || sol.x.is_empty() || !matches!(sol.status, DdpStatus::Converged) {
        return (sol, None);
    }
    progress.message("Newton refinement of the DDP solution to its KKT conditions");
    let set = AlNewtonSettings::default();
    let p = &setup.problem;
    match al_newton::refine(p, &setup.x0, &sol, &set) {
        Ok((r, rep)) => {
            // a costlier refined point is better only when it buys feasibility
            // the DDP's point lacked (its hard limits hold to 1e-3 rad, the
            // refinement's to 1e-7)
            let cheaper = r.cost <= sol.cost * (1.0 + 1e-9);
            let feasible = sol.constraint_violation > set.constraint_tolerance;
            let accepted = r.status == DdpStatus::Converged && (cheaper || feasible);
            let meta = json!({
                "status": format!("{:?}", r.status),
                "accepted": accepted,
                "ddp_objective": sol.cost,
                "ddp_constraint_violation": sol.constraint_violation,
                "objective": r.cost,
                "constraint_violation": rep.violation,
                "newton_decrement": rep.stationarity,
                "complementarity": rep.complementarity,
                "outer_iterations": rep.outer_iterations,
                "newton_steps": rep.newton_steps,
            });
            (if accepted { r } else { sol }, Some((meta, rep.seconds)))
        }
        Err(why) => {
            let meta = json!({"status": "failed", "accepted": false, "message": why});
            (sol, Some((meta, 0.0)))
        }
    }
}

/// timing.json of a solve: its time, per iteration and per phase.
fn timing_of(sol: &DdpSolution) -> Map<String, Value> {
    let mut timing = Map::new();
    timing.insert("solve_seconds".into(), json!(sol.seconds));
    timing.insert(
        "seconds_per_iteration".into(),
        json!(sol.seconds / sol.iterations.max(1) as f64),
    );
    timing.insert(
        "phase_seconds".into(),
        json!({"expansions": sol.phase_seconds[0], "backward_passes": sol.phase_seconds[1], "line_searches": sol.phase_seconds[2]}),
    );
    timing
}

/// The DDP settings of a scenario.
pub fn settings(spec: &DdpSpec) -> DdpSettings {
    DdpSettings {
        max_iterations: spec.max_iterations,
        // hard joint limits to 1e-3 rad (0.06°), well inside the task's 1°
        constraint_tolerance: 1e-3,
        shooting: match spec.shooting {
            ShootingName::Single => Shooting::Single,
            ShootingName::Multiple => Shooting::Multiple,
        },
        kkt_tolerance: spec
            .kkt_tolerance
            .unwrap_or(DdpSettings::default().kkt_tolerance),
        ..DdpSettings::default()
    }
}

/// The weight moment `m g h` (N·m) that scales the time term: body weight times
/// the standing centre of mass's height above the floor.
pub fn weight_moment(setup: &Setup) -> f64 {
    let p = &setup.problem;
    setup.body_weight * (p.com_target[1] - p.ground_y)
}

/// The free-time search of a `horizon = "free"` scenario, its weight scaled to
/// the subject (`weight · (m g h)²` per second).
pub fn free_time(spec: &DdpSpec, setup: &Setup) -> Option<FreeTime> {
    match (spec.horizon, &spec.free_time) {
        (Horizon::Free, Some(f)) => Some(FreeTime {
            bounds: [f.bounds[0], f.bounds[1]],
            guess: f.guess.unwrap_or(0.5 * (f.bounds[0] + f.bounds[1])),
            weight: f.weight * weight_moment(setup).powi(2),
            tolerance: f.tolerance,
        }),
        _ => None,
    }
}

/// For a weight preset fitted by `sitstand fit`, the controls of its optimum
/// reached by continuation from the Table 2 column it was fitted from
/// ([`super::ioc::solve_by_continuation`], the fit's lower level), at the
/// horizon of the first solve (the free time's guess): the start of the run's
/// own solve. Why: the fitted presets lie far from Table 2 (the natural one at
/// 10⁻² × two of its weights), where a cold solve from the seated controls
/// reached the DDP's iteration limit for two of the six STS_SB subjects
/// (docs/validation.md), while the fit had reached the same weights by short
/// steps. None for a Table 2 column; the continuation's steps, or why it failed.
pub fn fitted_preset_start(
    spec: &DdpSpec,
    setup: &Setup,
    settings: &DdpSettings,
) -> Option<std::result::Result<(Vec<f64>, usize), String>> {
    use super::ioc::{WEIGHT_NAMES, get_weight, set_weight};
    let base = super::ioc_presets::base(spec.weights.name())?;
    let mut p = setup.problem.clone();
    if let Some(ft) = free_time(spec, setup) {
        p.dt = ft.guess / p.knots as f64;
    }
    let wb = setup.body_weight;
    let mut target = vec![];
    for name in WEIGHT_NAMES {
        let (Some(now), Some(from)) = (
            get_weight(&p, name, wb),
            super::ioc_presets::table2_weight(&base, name),
        ) else {
            continue;
        };
        if (now - from).abs() > 1e-12 * from.abs() && now > 0.0 && from > 0.0 {
            target.push((name.to_string(), now));
            set_weight(&mut p, name, from, wb);
        }
    }
    if target.is_empty() {
        return None;
    }
    Some((|| {
        p.build_cost()?;
        let lower = super::ioc::lower_settings(settings);
        let (x0, u0) = (&setup.x0, &setup.u0);
        let (sol, _, steps) =
            super::ioc::solve_by_continuation(&mut p, (x0, u0), wb, &target, &lower)?;
        Ok((sol.u, steps))
    })())
}

/// [`fitted_preset_start`] as the run's start: `setup.u0` replaced, and what
/// `metrics.preset_continuation` says.
fn start_fitted_preset(
    spec: &DdpSpec,
    setup: &mut Setup,
    settings: &DdpSettings,
) -> Option<serde_json::Value> {
    match fitted_preset_start(spec, setup, settings)? {
        Ok((u, steps)) => {
            setup.u0 = u;
            Some(json!({ "from": "table2", "steps": steps }))
        }
        Err(why) => Some(json!({ "failed": why })),
    }
}

pub fn run(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    let spec = scenario
        .ddp()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [ddp] table"))?;
    let mut setup = setup(scenario)?;
    let settings = settings(spec);
    let continuation = start_fitted_preset(spec, &mut setup, &settings);
    let mut per_leg = None;
    let mut refinement = None;
    let (sol, free) = match free_time(spec, &setup) {
        Some(ft) => {
            let line = |m: &str| progress.message(m);
            match solve_free_time(
                &mut setup.problem,
                &settings,
                &setup.x0,
                &setup.u0,
                &ft,
                &line,
            ) {
                Ok(r) => {
                    let meta = json!({
                        "bounds_s": ft.bounds,
                        "time_weight_per_s": ft.weight,
                        "status": format!("{:?}", r.status),
                        "evaluations": r.samples,
                        "ddp_iterations": r.iterations,
                    });
                    let mut sol = r.best.solution;
                    sol.iterations = r.iterations;
                    sol.seconds = r.seconds;
                    (sol, Some(meta))
                }
                Err(failed) => (*failed, None),
            }
        }
        None => {
            let report_line = |it: &crate::solvers::ddp::IterationLog| {
                progress.message(&format!(
                    "DDP iteration {} (outer {}): cost {:.6e}, step {:.3}, regularisation {:.1e}, constraint violation {:.1e}",
                    it.iteration, it.outer, it.cost, it.step, it.regularization, it.violation
                ))
            };
            match &spec.legs {
                Some(legs) => {
                    let (sol, split) = super::ddp_legs::solve(&setup, legs, settings, &report_line)
                        .map_err(|e| Error::input(scenario.path.display().to_string(), e))?;
                    per_leg = Some(split);
                    (sol, None)
                }
                None => {
                    let mut ddp = Ddp::new(&setup.problem, settings);
                    ddp.observer = Some(&report_line);
                    let sol = ddp.solve(&setup.x0, &setup.u0);
                    let (sol, meta) = refine_solution(&setup, spec.refine, sol, progress);
                    refinement = meta;
                    (sol, None)
                }
            }
        }
    };
    progress.finish();
    let (mut status, mut message) = status_of(&sol.status);
    let mut timing = timing_of(&sol);
    if sol.x.is_empty() {
        return Ok(RunResult {
            summary: Summary {
                scenario: scenario.name.clone(),
                method: "ddp".into(),
                status,
                objective: None,
                iterations: sol.iterations,
                solve_seconds: sol.seconds,
                message,
                metrics: Map::new(),
                timing,
                checks: vec![],
            },
            trajectory: None,
            extra: vec![],
        });
    }
    let mut rep = report(&setup, spec, &sol);
    let p = &setup.problem;
    if let (Some(legs), Some(split)) = (&spec.legs, &per_leg) {
        super::ddp_legs::add_to_report(&mut rep.table, &mut rep.metrics, p, legs, split);
    }
    let seat = p.seat.and_then(|_| seat_phase(&rep.table));
    let duration = p.knots as f64 * p.dt;
    let time_term = free_time(spec, &setup).map_or(0.0, |f| f.weight * duration);
    seat_and_time_metrics(&mut rep.metrics, seat, duration, free);
    if let Some(c) = continuation {
        rep.metrics.insert("preset_continuation".into(), c);
    }
    if let Some((r, seconds)) = refinement {
        // the time in timing.json: summary.json is the same bytes on any machine
        timing.insert("refinement_seconds".into(), json!(seconds));
        rep.metrics.insert("refinement".into(), r);
    }
    let checks = ddp_checks(&DdpCheckInputs {
        table: &rep.table,
        metrics: &rep.metrics,
        zmp_window: p.zmp_window,
        body_weight: setup.body_weight,
        seat,
        welded_foot: p.model.welded_root(),
    });
    let never_left = seat.is_some_and(|s| s.seat_off.is_none());
    if status == Status::Converged && !rep.task_achieved {
        // every penalty is soft: a converged solver is not a person standing up
        status = Status::Infeasible;
        message = Some(not_achieved(&rep, seat));
    } else if status == Status::Infeasible && never_left {
        // limits that cannot be met by someone who never left the seat: the
        // finding is that they cannot rise, the violation is the detail
        let detail = message.take().unwrap_or_default();
        message = Some(format!("{}; {detail}", not_achieved(&rep, seat)));
    }
    let mut summary = Summary {
        scenario: scenario.name.clone(),
        method: "ddp".into(),
        status,
        objective: Some(sol.cost + time_term),
        iterations: sol.iterations,
        solve_seconds: sol.seconds,
        message,
        metrics: rep.metrics,
        timing,
        checks: vec![],
    };
    if status.is_success() {
        super::checks::apply(&mut summary, checks);
    } else {
        summary.checks = checks;
    }
    let ok = summary.status.is_success();
    Ok(RunResult {
        summary,
        trajectory: Some(rep.table),
        // the feedback gains only of an answer
        extra: if ok {
            vec![("gains.csv".into(), rep.gains)]
        } else {
            vec![]
        },
    })
}

/// The problem's integrator that `ddp.integrator` names.
fn integrator(name: IntegratorName) -> Integrator {
    match name {
        IntegratorName::Euler => Integrator::Euler,
        IntegratorName::SemiImplicitEuler => Integrator::SemiImplicitEuler,
        IntegratorName::Rk4 => Integrator::Rk4,
    }
}

/// The problem's C2 that `ddp.smoothness` names.
fn smoothness(name: SmoothnessName) -> SmoothnessTerm {
    match name {
        SmoothnessName::Acceleration => SmoothnessTerm::Acceleration,
        SmoothnessName::Jerk => SmoothnessTerm::Jerk,
    }
}
