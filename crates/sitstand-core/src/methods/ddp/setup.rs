//! The problem a `[ddp]` scenario describes ([`setup`]), and the solver's
//! settings and free-time search it asks for.

use super::{joint_range, table2_column};
use crate::devices::handle_robot::ROBOT_BOX;
use crate::devices::{self, Placement};
use crate::dynamics::SeatContact;
use crate::error::{Error, Result};
use crate::io::scenario::{
    AssistPoint, DdpSpec, FirstTorque, Horizon, IntegratorName, JointLimits, Scenario,
    ShootingName, SmoothnessName, TaskSpec,
};
use crate::model::Model;
use crate::model::limits::{Bounds, Side};
use crate::ocp::{CostTerm, Stage, parse_cost_term};
use crate::papers::geravand2016::Table2;
use crate::problems::sts::{
    Assist, HeldDevice, Integrator, SmoothnessTerm, StsProblem, StsScratch, StsWeights, Workspace,
};
use crate::solvers::ddp::{DdpSettings, OptimalControlProblem, Shooting};
use crate::strategies::Setup;
use crate::strategies::free_time::FreeTime;
use std::f64::consts::{FRAC_PI_2, PI};

/// The trunk body a trunk-side assist pulls on: `trunk` in every model
/// (docs/models.md; a body given by its segments names its own).
fn trunk_body(model: &Model) -> Option<usize> {
    model.body("trunk")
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

/// Table 2's column of the preset with the scenario's `[task.weight]` overrides:
/// a preset is the paper's, and each weight can still be tuned alone.
fn weights(task: &TaskSpec) -> Table2 {
    let mut t2 = table2_column(task.weights);
    let o = &task.weight;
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

/// The joint ranges, `(q_min, q_max)`: the subject's stated range
/// (`[subject.limits]`, clinical degrees mapped to the joint) where there is one,
/// else `ddp.q_min`/`q_max` when given, else each joint's anatomical range (the
/// ankle's restricted one if asked), so that a model with a joint of unknown
/// range is refused rather than left unbounded. A range stated both ways is an
/// error: the scene says it once.
fn joint_ranges(
    scenario: &Scenario,
    spec: &DdpSpec,
    names: &[String],
    n: usize,
    bounds: &Bounds,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let restricted = spec.joint_limits == JointLimits::RestrictedAnkle;
    let mut q_min = vec![0.0; n];
    let mut q_max = vec![0.0; n];
    for (j, name) in names.iter().enumerate() {
        if let Some((lo, hi)) = bounds.range(j).filter(|_| bounds.range_stated[j]) {
            if spec.q_min.is_some() || spec.q_max.is_some() {
                return Err(scenario.method_error(format!(
                    "the range of `{name}` is stated twice, in [subject.limits] and in ddp.q_min/q_max: keep the [subject.limits] one (clinical degrees, docs/scenario.md)"
                )));
            }
            q_min[j] = lo;
            q_max[j] = hi;
            continue;
        }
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
                        "no body named `trunk` for the assist (name the trunk segment `trunk`)"
                            .into(),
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
/// one, `[task.free_time] knots` over the first guess of T.
pub(crate) fn grid(spec: &DdpSpec, task: &TaskSpec) -> (f64, usize) {
    match (task.horizon, &task.free_time) {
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
    let law = [c.stiffness, c.damping, c.friction, c.slip_speed];
    SeatContact::of_chair(&human.model, &chair, human.foot.ankle_height, law)
        .map(Some)
        .ok_or_else(|| Error::Model("a chair needs a model with a `thigh` body".into()))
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

/// The problem a scenario's `[ddp]` describes: Table 2's weights (with the
/// scenario's overrides) scaled per joint, the joint and torque ranges, the
/// seat and the assist, the centre-of-mass target in front of the standing
/// pose, and the seated start at rest with its gravity-compensating first guess.
/// Every error is bad input at its line (`file:line: field: what`): what the
/// model cannot give (a `thigh` for the chair, a `forearm` for the hands) is
/// placed on `[ddp]`, so that this build is the method's check before a run.
pub fn setup(scenario: &Scenario) -> Result<Setup> {
    build(scenario).map_err(|e| match e {
        e @ Error::Input { .. } => e,
        e => scenario.method_error(e.to_string()),
    })
}

fn build(scenario: &Scenario) -> Result<Setup> {
    let spec = scenario
        .ddp()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [ddp] table"))?;
    let model = scenario.human.model.clone();
    let n = model.nq;
    let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let w_body = model.total_mass() * model.gravity;
    // the subject's limits, lumped over both legs as the planar model is
    let bounds = scenario
        .limits
        .bounds(&model, Side::Both)
        .map_err(|e| scenario.method_error(format!("subject.limits: {e}")))?;
    let (q_min, q_max) = joint_ranges(scenario, spec, &names, n, &bounds)?;
    let stand = standing_pose(&scenario.task, &names);
    let assist = assist(spec, &model)?;
    let (tau_min, tau_max) = torque_bounds(scenario, spec, n, &bounds)?;
    let ranges = Ranges {
        q_min,
        q_max,
        tau_min,
        tau_max,
        stated: bounds.range_stated.iter().any(|&s| s)
            || bounds.tau_max.iter().any(Option::is_some),
    };
    let mut problem = sts_problem(scenario, spec, model, &stand, ranges, assist, w_body)?;
    problem.workspace = hands_workspace(spec, &problem);
    let mut s = problem.scratch::<f64>();
    problem.com_target = com_target(&scenario.task, &problem, &mut s, &stand);
    let q0 = match &spec.q0 {
        Some(q0) => q0.clone(),
        None => seated_start(scenario, &problem)?,
    };
    // a joint device (a spring across a joint) joins the torque balance; any
    // other device is held at the hands
    let spring = scenario
        .device
        .as_ref()
        .and_then(|e| devices::joint_device(e, &problem.model, &scenario.path))
        .transpose()?;
    if let Some(spring) = spring {
        problem.design.springs.push(spring);
    } else if let Some(held) = held_device(scenario, spec, &problem, &q0)? {
        let w6 = scenario
            .task
            .weight
            .assist
            .as_ref()
            .map_or([8.0; 3], |w| [w[0], w[1], w[2]]);
        problem.hold_device(held, w6);
    }
    problem
        .build_cost()
        .map_err(|e| scenario.cost_error(e.to_string()))?;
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

/// The scene's `[device]`, held by the hands (the forearm's tip) where they are
/// in the start pose `q0`: any device, built from its own keys; its wrench on
/// the person is the control's assist and its hold rows are hard constraints.
/// Seed 003's `[ddp.assist]` is the other way to help the person (a wrench
/// with no device), so the two are not given together.
fn held_device(
    scenario: &Scenario,
    spec: &DdpSpec,
    problem: &StsProblem,
    q0: &[f64],
) -> Result<Option<HeldDevice>> {
    let Some(entry) = &scenario.device else {
        return Ok(None);
    };
    if spec.assist.is_some() {
        return Err(scenario.error_at(
            "ddp.assist",
            "at",
            "the scene's [device] is held, its wrench is the assist: give [device] or [ddp.assist], not both",
        ));
    }
    let model = &problem.model;
    let hand = model.body("forearm").ok_or_else(|| {
        scenario.error_at(
            "device",
            "kind",
            "the person holds the device by the hands: the ddp method needs a model with arms (segments = \"six_body\")",
        )
    })?;
    let point = [model.bodies[hand].length, 0.0];
    let mut data = crate::dynamics::Data::new(model);
    crate::dynamics::forward_kinematics(model, &mut data, q0);
    let grip = crate::dynamics::point_position(&data, hand, point);
    let place = Placement {
        human: model,
        grip,
        seat: None,
    };
    let device = devices::from_entry(entry, &place, &scenario.path)?;
    Ok(Some(HeldDevice {
        device,
        body: hand,
        point,
    }))
}

/// The standing pose (rad): the scenario's `task.stand`, else upright (shank
/// vertical, every other joint straight, the arms hanging).
fn standing_pose(task: &TaskSpec, names: &[String]) -> Vec<f64> {
    task.stand.clone().unwrap_or_else(|| {
        names
            .iter()
            .map(|name| match name.as_str() {
                "ankle" => FRAC_PI_2,
                "shoulder" => PI,
                _ => 0.0,
            })
            .collect()
    })
}

/// The human's torque bounds `(τ_min, τ_max)` (N·m): the subject's stated ones
/// (`[subject.limits]`, both legs' together at each lumped joint, in the joint's
/// sign) where there are some; else the scenario's symmetric `torque_limits`; for
/// two legs, what both legs give together at each lumped joint; else unbounded.
fn torque_bounds(
    scenario: &Scenario,
    spec: &DdpSpec,
    n: usize,
    bounds: &Bounds,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (mut lo, mut hi) = match (&spec.torque_limits, &spec.legs) {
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
    for j in 0..n {
        let (Some(a), Some(b)) = (bounds.tau_min[j], bounds.tau_max[j]) else {
            continue;
        };
        let name = &bounds.coordinates[j];
        if spec.legs.is_some() {
            return Err(scenario.method_error(format!(
                "[subject.limits] states a torque of `{name}`, and [ddp.legs] splits the torques by its own left_/right_torque_limits: give the legs' limits there (per-side limits under two legs are not read yet)"
            )));
        }
        if spec.torque_limits.as_ref().is_some_and(|t| t[j] < 1e9) {
            return Err(scenario.method_error(format!(
                "the torque limit of `{name}` is stated twice, in [subject.limits] and in ddp.torque_limits: keep the [subject.limits] one"
            )));
        }
        lo[j] = a;
        hi[j] = b;
    }
    Ok((lo, hi))
}

/// The joint ranges `(q_min, q_max)` (rad) and torque bounds `(τ_min, τ_max)`
/// (N·m) the problem is built with, and whether the subject stated any of them.
struct Ranges {
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    tau_min: Vec<f64>,
    tau_max: Vec<f64>,
    stated: bool,
}
/// The problem with its weights, ranges, seat, assist and the scenario's own
/// cost terms, before the hands' workspace and the centre-of-mass target are
/// set and the cost is built.
fn sts_problem(
    scenario: &Scenario,
    spec: &DdpSpec,
    model: Model,
    stand: &[f64],
    ranges: Ranges,
    assist: Option<Assist>,
    w_body: f64,
) -> Result<StsProblem> {
    let foot = scenario.human.foot;
    let n = model.nq;
    let t2 = weights(&scenario.task);
    // per joint: ankle, knee, hip; the arm joints take the hip's weights
    let per_joint = |leg: [f64; 3]| -> Vec<f64> { (0..n).map(|j| leg[j.min(2)]).collect() };
    // a limit the subject states is a precaution: hard, never a penalty
    let limited = spec.torque_limits.is_some() || spec.legs.is_some() || ranges.stated;
    let hard = spec.hard_limits.unwrap_or(limited || spec.assist.is_some());
    let (front, back) = foot.support();
    let support = spec
        .zmp_window
        .as_ref()
        .map_or([front, back], |v| [v[0], v[1]]);
    // a stated margin is kept by the cost: its window is the foot less it
    let margin = scenario.task.balance_margin.unwrap_or(0.0);
    if scenario.task.balance_margin.is_some() && !model.welded_root() {
        // without a foot the ankle is pinned to the world: no balance to keep
        return Err(scenario.error_at(
            "task",
            "balance_margin",
            "needs a foot on the floor: a model with a foot (segments = \"three_link_foot\" or \"six_body\")",
        ));
    }
    if support[1] - support[0] <= 2.0 * margin {
        return Err(scenario.error_at(
            "task",
            "balance_margin",
            format!(
                "{margin} m on each side leaves nothing of the {:.3} m base of support",
                support[1] - support[0]
            ),
        ));
    }
    let zmp_window = [support[0] + margin, support[1] - margin];
    let (dt, knots) = grid(spec, &scenario.task);
    Ok(StsProblem {
        model,
        dt,
        knots,
        integrator: integrator(spec.integrator),
        smoothness: smoothness(spec.smoothness),
        ground_y: -foot.ankle_height,
        zmp_window,
        support,
        com_target: [0.0, 0.0],
        weights: StsWeights {
            zmp: t2.zmp,
            smoothness: vec![t2.smoothness; n],
            torque_change: vec![t2.torque_change; n],
            effort: per_joint(t2.effort),
            limits: t2.limits,
            final_com: t2.final_com_per_newton * w_body,
            final_velocity: t2.final_velocity_per_newton * w_body,
            posture: spec.regularise_q,
            posture_final: spec.regularise_q_final,
            torque_regularisation: spec.regularise_tau,
            body_weight: w_body,
        },
        q_ref: stand.to_vec(),
        q_min: ranges.q_min,
        q_max: ranges.q_max,
        v_min: vec![-spec.speed_limit; n],
        v_max: vec![spec.speed_limit; n],
        hard_limits: hard,
        tau_min: ranges.tau_min,
        tau_max: ranges.tau_max,
        penalise_first_torque_change: spec.first_torque == FirstTorque::GravityCompensation,
        workspace: None,
        seat: seat(scenario)?,
        assist,
        min_vertical_force: 0.05 * w_body,
        extra_terms: user_terms(scenario)?,
        replace_default_cost: scenario.task.replace_default_cost,
        cost: Default::default(),
        design: Default::default(),
    })
}

/// Where the hands must stay: the robot's reachable box (the paper's,
/// 0 < x < 0.5 m, 0 < y < 0.6 m in the robot frame), 1 cm inside it, when the
/// scenario has handles and an assist and does not say otherwise.
fn hands_workspace(spec: &DdpSpec, problem: &StsProblem) -> Option<Workspace> {
    if let (Some(h), Some(a)) = (&spec.handles, &problem.assist)
        && h.keep_in_workspace.unwrap_or(true)
    {
        let m = 0.01;
        return Some(Workspace {
            body: a.body,
            point: a.point,
            lower: [h.origin[0] + m, h.origin[1] - ROBOT_BOX[1] + m],
            upper: [h.origin[0] + ROBOT_BOX[0] - m, h.origin[1] - m],
        });
    }
    None
}

/// The final centre-of-mass target (m): the scenario's `com_target`, else the
/// standing pose's centre of mass moved `stand_com_forward` forward (−x: the
/// person faces −x).
fn com_target(
    task: &TaskSpec,
    problem: &StsProblem,
    s: &mut StsScratch<f64>,
    stand: &[f64],
) -> [f64; 2] {
    match &task.com_target {
        Some(c) => [c[0], c[1]],
        None => {
            // the person faces −x: forward is −x
            let c = problem.com(s, stand);
            [c[0] - task.stand_com_forward, c[1]]
        }
    }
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
pub(crate) fn free_time(task: &TaskSpec, setup: &Setup) -> Option<FreeTime> {
    match (task.horizon, &task.free_time) {
        (Horizon::Free, Some(f)) => Some(FreeTime {
            bounds: [f.bounds[0], f.bounds[1]],
            guess: f.guess.unwrap_or(0.5 * (f.bounds[0] + f.bounds[1])),
            weight: f.weight * weight_moment(setup).powi(2),
            tolerance: f.tolerance,
        }),
        _ => None,
    }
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
