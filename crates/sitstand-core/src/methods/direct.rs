//! Seed 000 end to end: sit-to-stand holding an assistive device (device D or a
//! vertical lift, optionally with an injured knee), by B-spline transcription and
//! SQP; then the device's actuator wrenches from the hand path and the interaction
//! wrench, by the device's own inverse dynamics (`crate::devices`).

use crate::devices::{AnyDevice, Device, DeviceD, Parametric, PointMotion, VerticalLift};
use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{DirectSpec, LiftGuide, Scenario};
use crate::model::JointType;
use crate::outcome::balance::balance_metrics;
use crate::outcome::checks::Check;
use crate::outcome::ddp::{seat_checks, seat_phase};
use crate::outcome::{RunResult, Summary};
use crate::problems::device_sts::DeviceStsProblem;
use crate::solvers::sqp::{NlpProblem, Sqp, SqpSettings, SqpSolution, SqpStatus};
use crate::splines::BSpline;

mod checks;
mod scene;
use checks::{balance_checks, physics_checks};
pub(crate) use scene::scene_device;
use scene::{MAX_SEAT_PRESS, chair_sit, support};
use serde_json::{Map, Value, json};

fn build(
    scenario: &Scenario,
    spec: &DirectSpec,
    device: AnyDevice,
    knee: Option<f64>,
) -> Result<DeviceStsProblem> {
    let model = scenario.human.model.clone();
    let grid: Vec<f64> = (0..spec.grid_points)
        .map(|i| spec.duration * i as f64 / (spec.grid_points - 1) as f64)
        .collect();
    let arr4 = |v: &[f64]| [v[0], v[1], v[2], v[3]];
    let (sit, seat) = match &spec.sit {
        Some(sit) => (arr4(sit), None),
        None => chair_sit(scenario, &model)?,
    };
    let d = std::f64::consts::PI / 180.0;
    // the anatomical ranges of docs/models.md, and the method's torque_limits,
    // under the subject's stated limits
    let defaults = (
        [70.0 * d, -140.0 * d, -20.0 * d, 0.0, -150.0 * d],
        [120.0 * d, 0.0, 120.0 * d, 230.0 * d, 0.0],
    );
    let (q_min, q_max, tau_max) =
        scene::limits(scenario, &model, defaults, spec.torque_limits.as_deref())?;
    let mut p = DeviceStsProblem {
        model,
        spline: BSpline::new(3, spec.control_points, 0.0, spec.duration)?,
        grid,
        sit,
        stand: arr4(&spec.stand),
        device,
        seat_y: 0.0,
        seat,
        support: support(scenario),
        q_min,
        q_max,
        wrench_regularisation: spec.wrench_regularisation,
        knee_bound: knee,
        tau_max,
        max_angle_step: spec.max_step,
        cost: DeviceStsProblem::default_cost(scenario.human.model.nq)?,
    };
    let x0 = p.initial_guess();
    let mut data = p.scratch::<f64>();
    p.dynamics_at(&mut data, &x0, 0.0);
    let hip = dynamics::point_position(&data, 1, [p.model.bodies[1].length, 0.0]);
    // the seat: the sitting hip height, less a centimetre; on a chair's
    // compliant seat, as deep as the seat may be pressed in
    p.seat_y = match &p.seat {
        Some(s) => s.surface_y - MAX_SEAT_PRESS,
        None => spec.seat_height.unwrap_or(hip[1] - 0.01),
    };
    Ok(p)
}

/// The starts of a device problem: the plain first guess, `starts − 1`
/// perturbed ones (±0.3 rad at most, as before the global search), any `extra`
/// guesses, and `global` points of a Latin hypercube (seeded) over the box of the
/// free angle control points ([`search_box`]). The wrench starts at zero: for
/// given angles the torques are affine in it and the objective convex.
fn starts_of(
    p: &DeviceStsProblem,
    starts: usize,
    extra: &[Vec<f64>],
    global: usize,
    seed: u64,
    margin: f64,
) -> Vec<Vec<f64>> {
    let base = p.initial_guess();
    let nang = p.wrench_offset();
    let mut guesses: Vec<Vec<f64>> = (0..starts.max(1))
        .map(|k| {
            let mut x0 = base.clone();
            for (i, v) in x0.iter_mut().enumerate().take(nang) {
                *v +=
                    0.15 * (((i * 7 + k * 3) % 5) as f64 - 2.0) * (k as f64 / starts.max(2) as f64);
            }
            x0
        })
        .collect();
    guesses.extend(extra.iter().cloned());
    let (lo, hi) = search_box(p, margin);
    for u in crate::sampling::latin_hypercube(global, nang, seed) {
        // a point whose motion leaves the seat, the joint ranges or the device's
        // reach is drawn towards the plain guess (by halves) until it does not: the
        // starts spread over the feasible part of the box
        let mut x0 = base.clone();
        let mut s = 1.0;
        for _ in 0..8 {
            for i in 0..nang {
                x0[i] = base[i] + s * (lo[i] + u[i] * (hi[i] - lo[i]) - base[i]);
            }
            if p.kinematically_feasible(&x0) {
                break;
            }
            s *= 0.5;
        }
        guesses.push(x0);
    }
    guesses
}

/// The box of the global search over the free angle control points: each
/// absolute angle's control points within the range of its end poses widened by
/// `margin` on both sides. Not clipped to the joint ranges: those bound the
/// curve, and a control point lies outside the curve's range (the vertical lift's
/// best optimum has a shank control point at 136°, the ankle's range ending at 120°).
pub(crate) fn search_box(p: &DeviceStsProblem, margin: f64) -> (Vec<f64>, Vec<f64>) {
    let f = p.free_per_angle();
    let (mut lo, mut hi) = (vec![], vec![]);
    for j in 0..p.free_angles() {
        for _ in 0..f {
            lo.push(p.sit[j].min(p.stand[j]) - margin);
            hi.push(p.sit[j].max(p.stand[j]) + margin);
        }
    }
    (lo, hi)
}

/// Solve from every start, in parallel (rayon); each solve is sequential and
/// the results are collected in the starts' order, so the outcome is the same
/// bytes on any number of threads. The best: a solution to tolerance before one
/// to the acceptable level before any other, then the lowest objective, then the
/// first start.
pub(crate) fn solve<P: NlpProblem + Sync>(
    p: &P,
    guesses: &[Vec<f64>],
    max_iterations: usize,
) -> (SqpSolution, Vec<SqpSolution>) {
    use rayon::prelude::*;
    let settings = SqpSettings {
        max_iterations,
        active_set_qp: true,
        structured_hessian: true,
        ..SqpSettings::default()
    };
    let all: Vec<SqpSolution> = guesses
        .par_iter()
        .map(|x0| Sqp::new(p, settings.clone()).solve(x0))
        .collect();
    // the lowest optimum any start found, converged or at the acceptable
    // level: a fully converged start at a worse optimum is not the answer
    // (a chair's seated start gave 2.04e5 converged beside 3.27e4 acceptable);
    // within 1e-6 of each other (one optimum) the fully converged start is preferred
    let rank = |s: &SqpSolution| match s.status {
        SqpStatus::Converged => 0,
        SqpStatus::Acceptable { .. } => 1,
        _ => 2,
    };
    let better = |s: &SqpSolution, b: &SqpSolution| {
        let (sol_s, sol_b) = (rank(s) < 2, rank(b) < 2);
        if sol_s != sol_b {
            return sol_s;
        }
        let tie = (s.objective - b.objective).abs() <= 1e-6 * b.objective.abs().max(1.0);
        if tie {
            rank(s) < rank(b) || (rank(s) == rank(b) && s.objective < b.objective)
        } else {
            s.objective < b.objective
        }
    };
    let mut best = 0;
    for (i, s) in all.iter().enumerate() {
        if better(s, &all[best]) {
            best = i;
        }
    }
    (all[best].clone(), all)
}

/// The distinct local optima among the converged starts, lowest first: two
/// starts share an optimum when their objectives agree to 1e-5 relative and their
/// angle control points to 0.01 rad (a start stopped by the step test a little
/// short of the optimum is not another optimum). Each: objective, the starts that reached it
/// (count) and the first of them (index into `starts_objectives`).
fn local_optima(p: &DeviceStsProblem, all: &[SqpSolution]) -> Vec<Value> {
    let nang = p.wrench_offset();
    let mut order: Vec<usize> = (0..all.len())
        .filter(|&i| all[i].status.is_solution())
        .collect();
    order.sort_by(|&a, &b| {
        all[a]
            .objective
            .total_cmp(&all[b].objective)
            .then(a.cmp(&b))
    });
    let mut reps: Vec<(usize, usize)> = vec![];
    for i in order {
        let s = &all[i];
        let same = reps.iter_mut().find(|(r, _)| {
            let o = &all[*r];
            (o.objective - s.objective).abs() <= 1e-5 * o.objective.abs()
                && (0..nang).all(|k| (o.x[k] - s.x[k]).abs() <= 1e-2)
        });
        match same {
            Some(r) => r.1 += 1,
            None => reps.push((i, 1)),
        }
    }
    reps.iter()
        .map(|&(i, c)| json!({"objective": all[i].objective, "starts": c, "first_start": i}))
        .collect()
}

/// Runs a `direct` scenario: the motion and the device's wrench solved by SQP
/// from every start, then sampled and checked (a `[codesign]` of device D is
/// the study `studies::codesign_device_d`).
pub fn run(scenario: &Scenario) -> Result<RunResult> {
    let spec = scenario
        .direct()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [direct] table"))?;
    let solved = solve_scenario(scenario, spec)?;
    Ok(result(scenario, spec, &solved, Extra::default()))
}

/// What a pipeline built on the device's adds to its summary: another method
/// name, metrics and checks.
#[derive(Default)]
pub(crate) struct Extra {
    pub method: Option<&'static str>,
    pub metrics: Map<String, Value>,
    pub checks: Vec<Check>,
}

/// The run's result from a solved device scenario: the trajectory, the metrics
/// and the physics checks.
pub(crate) fn result(
    scenario: &Scenario,
    spec: &DirectSpec,
    solved: &Solved,
    extra: Extra,
) -> RunResult {
    let (p, device, sol) = (&solved.problem, &solved.device, &solved.solution);
    let (status, message) = crate::outcome::sqp_outcome(&sol.status);
    let ground_y = -scenario.human.foot.ankle_height;
    let (mut table, tally) = sample(
        p,
        device,
        &sol.x,
        (spec, ground_y),
        scenario.output.sample_dt,
    );
    // the actuators a device has: a lift has no rotary one, only device D the
    // printed equations
    for c in DEVICE_COLUMNS {
        table.drop_if_undefined(c);
    }
    if p.seat.is_none() {
        // seed 000's problem has no seat: no seat columns
        table.drop_column("seat_fx");
        table.drop_column("seat_fy");
    }
    let mut m = metrics(solved, spec, &tally);
    let (front, back) = scenario.human.foot.support();
    let w_body = p.model.total_mass() * p.model.gravity;
    balance_metrics(&mut m, &table, [front, back], w_body);
    m.insert("zmp_window_m".into(), json!([front, back]));
    let seat = p.seat.and_then(|_| seat_phase(&table));
    if let Some(s) = seat {
        m.insert("seat_off_s".into(), json!(s.seat_off));
        m.insert("peak_seat_force_N".into(), json!(s.peak));
    }
    m.extend(extra.metrics);
    let seconds = solved.seconds;
    let mut checks = physics_checks(solved, tally.closure);
    checks.extend(balance_checks(&table, &m, [front, back], w_body, scenario));
    checks.extend(seat.map(seat_checks).into_iter().flatten());
    checks.extend(extra.checks);
    let summary = Summary::new(&scenario.name, extra.method.unwrap_or("direct"), status)
        .with_objective(Some(sol.objective))
        .with_iterations(sol.iterations)
        .with_seconds(seconds)
        .with_message(message)
        .with_metrics(m)
        .checked(checks);
    RunResult {
        summary,
        trajectory: Some(table),
        extra: vec![],
    }
}

/// A solved device scenario: the problem, its device, the best start's solution,
/// every start's objective and the solve time (s).
pub(crate) struct Solved {
    pub problem: DeviceStsProblem,
    pub device: AnyDevice,
    pub solution: SqpSolution,
    pub starts: Vec<SqpSolution>,
    pub seconds: f64,
    /// The best solution's excursions on the grid and on the dense grid.
    on_grid: Excursions,
    dense: Excursions,
}

impl Solved {
    /// A solved problem with its excursions.
    pub fn new(
        problem: DeviceStsProblem,
        device: AnyDevice,
        solution: SqpSolution,
        starts: Vec<SqpSolution>,
        seconds: f64,
    ) -> Solved {
        let on_grid = excursions(&problem, &solution.x, problem.grid.len());
        let dense = excursions(&problem, &solution.x, DENSE_POINTS);
        Solved {
            problem,
            device,
            solution,
            starts,
            seconds,
            on_grid,
            dense,
        }
    }
}

/// Builds the problem a scenario describes and solves it from every start.
fn solve_scenario(scenario: &Scenario, spec: &DirectSpec) -> Result<Solved> {
    let clock = std::time::Instant::now();
    let prep = prepare(scenario, spec, None)?;
    let (sol, starts) = solve(&prep.problem, &prep.guesses, spec.max_iterations);
    let seconds = clock.elapsed().as_secs_f64();
    Ok(Solved::new(prep.problem, prep.device, sol, starts, seconds))
}

/// A device problem and its starts.
pub(crate) struct Prepared {
    pub problem: DeviceStsProblem,
    pub device: AnyDevice,
    pub guesses: Vec<Vec<f64>>,
}

/// The problem a scenario describes, its device's parameters replaced by
/// `design` where given (co-design), and its starts: [`starts_of`]'s, with the
/// vertical lift's optimum among them where the device can start from it.
pub(crate) fn prepare(
    scenario: &Scenario,
    spec: &DirectSpec,
    design: Option<&[f64]>,
) -> Result<Prepared> {
    // where the hand grips while seated: the sitting pose alone decides it (a
    // device-D layout, every angle a spline, reads it off the pose)
    let grip = {
        let probe_d = DeviceD::new([0.0, 0.0], 12.0, 0.85, 6.0, 0.8)?;
        let probe = build(scenario, spec, probe_d.into(), None)?;
        let mut data = probe.scratch::<f64>();
        probe.dynamics_at(&mut data, &probe.initial_guess(), 0.0).2
    };
    // the lift holds the sitting grip's x (exactly, or at the knots)
    let mut device = scene_device(scenario, grip)?;
    if let Some(d) = design {
        device.set_parameters(d);
    }
    let mut p = build(scenario, spec, device.clone(), spec.knee_bound)?;
    // the end pose must meet the closure (the lift at the knots: θ₄ from its guide)
    device
        .end_pose(&p.model, &mut p.stand)
        .map_err(|e| Error::input(scenario.path.display().to_string(), format!("device: {e}")))?;
    // device D also starts from the vertical lift's optimum (its hand path is one D can follow)
    let mut extra = vec![];
    if device.starts_from_lift() {
        let exact = VerticalLift {
            x: grip[0],
            guide: LiftGuide::Exact,
        };
        let lift = build(scenario, spec, exact.into(), None)?;
        let (ls, _) = solve(&lift, &[lift.initial_guess()], spec.max_iterations);
        if ls.status.is_solution() {
            extra.push(lift_to_d(&lift, &ls.x, &p));
        }
    }
    let guesses = starts_of(
        &p,
        spec.starts,
        &extra,
        spec.global_starts,
        spec.seed,
        spec.search_margin,
    );
    Ok(Prepared {
        problem: p,
        device,
        guesses,
    })
}

/// Running peaks and sums over the output grid.
struct Tally {
    /// Per human joint, the peak |τ| (N·m).
    peak_tau: Vec<f64>,
    /// The device's peak linear actuator force (N).
    peak_fd: f64,
    /// The device's peak actuator moment (N·m).
    peak_td: f64,
    /// The largest loop-closure residual of the device's inverse dynamics (m).
    closure: f64,
    /// `∫ Σ τ² dt` by the trapezoidal rule (N²·m²·s).
    integral: f64,
    /// The largest differences between the printed and the derived actuator
    /// equations (torque, force), where the device has printed ones.
    max_printed_diff: Option<[f64; 2]>,
}

/// The trajectory table's columns: time, per joint `q`, `qd`, `tau`, then the
/// centre of mass, the wrench and its point, the knee reaction and the device.
fn sample_columns(names: &[&str]) -> Vec<String> {
    let mut cols = vec!["time".to_string()];
    for pre in ["q", "qd", "tau"] {
        cols.extend(names.iter().map(|j| format!("{pre}_{j}")));
    }
    cols.extend(
        [
            "com_x",
            "com_y",
            "assist_fx",
            "assist_fy",
            "assist_mz",
            "assist_point_x",
            "assist_point_y",
            "knee_fx",
            "knee_fy",
            "grf_x",
            "grf_y",
            "zmp_x",
            "seat_fx",
            "seat_fy",
        ]
        .map(String::from),
    );
    cols.extend(DEVICE_COLUMNS.map(String::from));
    cols
}

/// The device's actuator columns: its first revolute and first prismatic
/// joint's position and effort, and seed 000's printed equations' efforts; those
/// a device does not have are dropped from the written table.
const DEVICE_COLUMNS: [&str; 6] = [
    "device_theta",
    "device_x",
    "device_torque",
    "device_force",
    "device_torque_printed",
    "device_force_printed",
];

/// The trajectory on the output grid (every `dt` s): the human's angles, rates,
/// torques, CoM and knee reaction, the floor's reaction and its zero-moment
/// point on the floor `ground_y` (a massless foot at the ankle), the wrench,
/// and the device's actuators by its own inverse dynamics along the hand's path.
fn sample(
    p: &DeviceStsProblem,
    device: &AnyDevice,
    x: &[f64],
    (spec, ground_y): (&DirectSpec, f64),
    dt: f64,
) -> (Table, Tally) {
    let rows = (spec.duration / dt).round() as usize + 1;
    let names = p.model.joint_names();
    let mut table = Table::new(sample_columns(&names));
    let mut data = Data::new(&p.model);
    let mut tally = Tally {
        peak_tau: vec![0.0f64; 5],
        peak_fd: 0.0,
        peak_td: 0.0,
        closure: 0.0,
        integral: 0.0,
        max_printed_diff: None,
    };
    for k in 0..rows {
        let t = (k as f64 * dt).min(spec.duration);
        let st = p.state(&mut data, x, t);
        let (tau, knee, hand, q, seat) = (st.tau, st.knee, st.hand, st.q, st.seat);
        // the floor's reaction is the ankle's, through the root joint
        let floor = dynamics::ground_reaction(&p.model, &data);
        let zmp = dynamics::zmp(&p.model, &data, ground_y).unwrap_or(f64::NAN);
        let (_, thd, thdd, _) = p.absolute(x, t);
        let mut v = [0.0; 5];
        let mut acc = [0.0; 5];
        for j in 0..5 {
            v[j] = thd[j] - if j > 0 { thd[j - 1] } else { 0.0 };
            acc[j] = thdd[j] - if j > 0 { thdd[j - 1] } else { 0.0 };
        }
        dynamics::update_kinematics(&p.model, &mut data, &q, &v, &acc);
        let hl = [p.model.bodies[4].length, 0.0];
        let hv = dynamics::point_velocity(&data, 4, hl);
        let ha = dynamics::point_acceleration(&data, 4, hl);
        let com = dynamics::center_of_mass(&p.model, &data);
        let w = p.wrench(x, t);
        for j in 0..5 {
            tally.peak_tau[j] = tally.peak_tau[j].max(tau[j].abs());
        }
        tally.integral += dt
            * tau.iter().map(|v| v * v).sum::<f64>()
            * if k == 0 || k == rows - 1 { 0.5 } else { 1.0 };
        let mut row = vec![t];
        row.extend_from_slice(&q);
        row.extend_from_slice(&v);
        row.extend_from_slice(&tau);
        row.extend_from_slice(&[
            com[0], com[1], w[0], w[1], w[2], hand[0], hand[1], knee[0], knee[1], floor.fx,
            floor.fy, zmp, seat[0], seat[1],
        ]);
        // the device's actuators by its inverse dynamics along the hand's path
        let path = PointMotion {
            p: hand,
            v: hv,
            a: ha,
        };
        row.extend_from_slice(&actuators(device, &path, w, &mut tally));
        table.rows.push(row);
    }
    (table, tally)
}

/// The device's actuators along the hand's path under wrench `w`: its rotary
/// and linear joints' positions and efforts, and the printed equations' efforts
/// (NaN without them); the peaks and differences kept in `tally`.
fn actuators(device: &AnyDevice, path: &PointMotion, w: [f64; 3], tally: &mut Tally) -> [f64; 6] {
    let act = device.actuator_wrenches(path, w);
    let (rot, lin) = (
        act.first(JointType::Revolute),
        act.first(JointType::Prismatic),
    );
    tally.closure = tally.closure.max(act.closure);
    tally.peak_td = tally.peak_td.max(act.moment.abs());
    tally.peak_fd = tally.peak_fd.max(lin[1].abs());
    let printed = act.printed.unwrap_or([f64::NAN; 2]);
    if let Some([pt, pf]) = act.printed {
        let d = tally.max_printed_diff.get_or_insert([0.0; 2]);
        d[0] = d[0].max((pt - rot[1]).abs());
        d[1] = d[1].max((pf - lin[1]).abs());
    }
    [rot[0], lin[0], rot[1], lin[1], printed[0], printed[1]]
}

/// The summary's metrics of a solved device scenario.
fn metrics(solved: &Solved, spec: &DirectSpec, tally: &Tally) -> Map<String, Value> {
    let mut m = Map::new();
    objective_metrics(solved, tally, &mut m);
    peak_metrics(solved, spec, tally, &mut m);
    starts_metrics(solved, &mut m);
    m
}

/// The objective as solved (less the wrench's regularisation), at the spline's
/// knots (as the paper reports it) and as a time integral; the solver's
/// residuals, and the device's own entries.
fn objective_metrics(solved: &Solved, tally: &Tally, m: &mut Map<String, Value>) {
    let (p, device, sol) = (&solved.problem, &solved.device, &solved.solution);
    let x = &sol.x;
    let mut data = Data::new(&p.model);
    // the objective at the six knots of an 8-point cubic, for comparison with the paper
    let mut at_knots = 0.0;
    for &t in &p.spline.breakpoints() {
        let (tau, ..) = p.dynamics_at(&mut data, x, t);
        at_knots += tau.iter().map(|v| v * v).sum::<f64>();
    }
    let o = p.wrench_offset();
    let reg = p.wrench_regularisation
        * x[o..o + 3 * p.spline.n_ctrl]
            .iter()
            .map(|v| v * v)
            .sum::<f64>();
    m.insert("device".into(), json!(solved.device.name()));
    m.insert("objective_on_grid_N2m2".into(), json!(sol.objective - reg));
    m.insert("grid_points".into(), json!(p.grid.len()));
    m.insert("objective_at_knots_N2m2".into(), json!(at_knots));
    m.insert("objective_integral_N2m2s".into(), json!(tally.integral));
    m.insert(
        "wrench_regularisation_share".into(),
        json!(reg / sol.objective),
    );
    m.insert("kkt_residual".into(), json!(sol.kkt_residual));
    m.insert(
        "constraint_violation".into(),
        json!(sol.constraint_violation),
    );
    m.insert("closure_residual_m".into(), json!(tally.closure));
    // the device's own entries (the lift: the hand's largest departure from its guide)
    device.summary(tally.closure, m);
}

/// The peak torques and device efforts, the printed equations' differences,
/// and the knee bound and torque limits against their peaks on both grids.
fn peak_metrics(solved: &Solved, spec: &DirectSpec, tally: &Tally, m: &mut Map<String, Value>) {
    let p = &solved.problem;
    let names = p.model.joint_names();
    m.insert(
        "peak_abs_tau_Nm".into(),
        json!(
            names
                .iter()
                .zip(&tally.peak_tau)
                .map(|(j, v)| (j.to_string(), json!(v)))
                .collect::<Map<_, _>>()
        ),
    );
    m.insert("peak_device_force_N".into(), json!(tally.peak_fd));
    m.insert("peak_device_torque_Nm".into(), json!(tally.peak_td));
    if let Some(d) = tally.max_printed_diff {
        m.insert("max_difference_printed_eq15_Nm".into(), json!(d[0]));
        m.insert("max_difference_printed_eq14_N".into(), json!(d[1]));
    }
    let dense = &solved.dense;
    if let Some(b) = spec.knee_bound {
        m.insert(
            "knee_bound".into(),
            json!({"bound_N": b, "max_on_grid_N": solved.on_grid.knee, "max_on_dense_grid_N": dense.knee, "dense_grid_dt_s": dense.dt}),
        );
    }
    if p.tau_max.iter().any(|v| v.is_finite()) {
        let lim: Map<String, Value> = names
            .iter()
            .enumerate()
            .filter(|&(j, _)| p.tau_max[j].is_finite())
            .map(|(j, n)| (n.to_string(), json!({"limit_Nm": p.tau_max[j], "peak_on_grid_Nm": solved.on_grid.tau[j], "peak_on_dense_grid_Nm": dense.tau[j]})))
            .collect();
        m.insert("torque_limits".into(), Value::Object(lim));
    }
}

/// Every start's objective (null where it found no solution), status and
/// iterations, how many converged, and the distinct local optima they reached.
fn starts_metrics(solved: &Solved, m: &mut Map<String, Value>) {
    let (p, starts) = (&solved.problem, &solved.starts);
    m.insert(
        "starts_objectives".into(),
        json!(
            starts
                .iter()
                .map(|s| if s.status.is_solution() {
                    json!(s.objective)
                } else {
                    Value::Null
                })
                .collect::<Vec<_>>()
        ),
    );
    m.insert("local_optima".into(), json!(local_optima(p, starts)));
    m.insert(
        "starts_status".into(),
        json!(
            starts
                .iter()
                .map(|s| crate::outcome::sqp_outcome(&s.status).0)
                .collect::<Vec<_>>()
        ),
    );
    m.insert(
        "starts_iterations".into(),
        json!(starts.iter().map(|s| s.iterations).collect::<Vec<_>>()),
    );
    m.insert(
        "starts_converged_to_tolerance".into(),
        json!(
            starts
                .iter()
                .filter(|s| s.status == SqpStatus::Converged)
                .count()
        ),
    );
}

/// The largest excursions of a solution, over a set of times: the knee reaction
/// component, each joint's |τ|, the joint ranges' excess (rad), the seat's
/// (hip below it, m) and the device's path inequalities (m, its reach).
pub(crate) struct Excursions {
    /// The largest knee reaction component (N).
    pub knee: f64,
    /// Per joint, the largest |τ| (N·m).
    pub tau: [f64; 5],
    /// The largest excess past a joint range (rad).
    pub range: f64,
    /// The largest depth of the hip below the seat (m).
    pub seat: f64,
    /// The largest violation of the device's path inequalities (m).
    pub device: f64,
    /// Spacing of the times (s).
    pub dt: f64,
}

/// [`Excursions`] at `points` evenly spaced times over the movement (both ends
/// included): a check between the grid points where the constraints are imposed.
pub(crate) fn excursions(p: &DeviceStsProblem, x: &[f64], points: usize) -> Excursions {
    let t1 = *p.grid.last().expect("a grid");
    let mut e = Excursions {
        knee: 0.0,
        tau: [0.0; 5],
        range: f64::NEG_INFINITY,
        seat: f64::NEG_INFINITY,
        device: f64::NEG_INFINITY,
        dt: t1 / (points - 1) as f64,
    };
    let mut data = Data::new(&p.model);
    let np = p.device.n_path();
    let mut dev = vec![0.0; np];
    for k in 0..points {
        let t = t1 * k as f64 / (points - 1) as f64;
        let st = p.state(&mut data, x, t);
        e.knee = e.knee.max(st.knee[0].abs()).max(st.knee[1].abs());
        for j in 0..5 {
            e.tau[j] = e.tau[j].max(st.tau[j].abs());
            e.range = e.range.max(st.q[j] - p.q_max[j]).max(p.q_min[j] - st.q[j]);
        }
        let hip = dynamics::point_position(&data, 1, [p.model.bodies[1].length, 0.0]);
        e.seat = e.seat.max(p.seat_y - hip[1]);
        p.device.path(st.hand, st.reach, &mut dev);
        e.device = dev.iter().fold(e.device, |a, v| a.max(*v));
    }
    e
}

/// Points of the dense grid the constraints are verified on between the grid
/// points: 4000 intervals (1 ms over 4 s).
const DENSE_POINTS: usize = 4001;

/// Device D's variables from a vertical-lift solution: the same θ₁…θ₃ and wrench
/// control points, and θ₄'s free control points fitted (least squares on the grid)
/// to the lift's θ₄(t) between D's own end poses.
fn lift_to_d(lift: &DeviceStsProblem, xl: &[f64], d: &DeviceStsProblem) -> Vec<f64> {
    let f = d.spline.n_ctrl - 6;
    let mut x = vec![0.0; d.n()];
    x[..3 * f].copy_from_slice(&xl[..3 * f]);
    let (wo_l, wo_d) = (lift.wrench_offset(), d.wrench_offset());
    let nw = 3 * d.spline.n_ctrl;
    x[wo_d..wo_d + nw].copy_from_slice(&xl[wo_l..wo_l + nw]);
    // least squares for the free points of θ₄: rows of the basis on the grid
    let nc = d.spline.n_ctrl;
    let mut ata = vec![0.0; f * f];
    let mut atb = vec![0.0; f];
    for &t in &d.grid {
        let (th, ..) = lift.absolute(xl, t);
        let row = d.spline.row(t, 0);
        let fixed: f64 = (0..3)
            .map(|i| row[i] * d.sit[3] + row[nc - 1 - i] * d.stand[3])
            .sum();
        let r = th[3] - fixed;
        for a in 0..f {
            atb[a] += row[3 + a] * r;
            for b in 0..f {
                ata[a * f + b] += row[3 + a] * row[3 + b];
            }
        }
    }
    for a in 0..f {
        ata[a * f + a] += 1e-9;
    }
    if crate::dynamics::linalg::lu_solve(&mut ata, f, &mut atb, 1e-14) {
        x[3 * f..4 * f].copy_from_slice(&atb);
    } else {
        let g = d.initial_guess();
        x[3 * f..4 * f].copy_from_slice(&g[3 * f..4 * f]);
    }
    x
}
