//! Seed 000 end to end: sit-to-stand holding an assistive device (device D or a
//! vertical lift, optionally with an injured knee), by B-spline transcription and
//! SQP; then the device's actuator wrenches from the hand path and the interaction
//! wrench, by the device's own inverse dynamics (`crate::devices`).

use super::{RunResult, Summary};
use crate::devices::{self, AnyDevice, Device, DeviceD, PointMotion, VerticalLift};
use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{DeviceSpec, LiftGuide, Scenario};
use crate::model::JointType;
use crate::problems::device_sts::DeviceStsProblem;
use crate::solvers::sqp::{NlpProblem, Sqp, SqpSettings, SqpSolution};
use crate::splines::BSpline;
use serde_json::{Map, Value, json};

fn build(
    scenario: &Scenario,
    spec: &DeviceSpec,
    device: AnyDevice,
    knee: Option<f64>,
) -> Result<DeviceStsProblem> {
    let model = scenario.human.model.clone();
    let grid: Vec<f64> = (0..spec.grid_points)
        .map(|i| spec.duration * i as f64 / (spec.grid_points - 1) as f64)
        .collect();
    let d = std::f64::consts::PI / 180.0;
    let arr4 = |v: &[f64]| [v[0], v[1], v[2], v[3]];
    let sit = arr4(&spec.sit);
    // the seat: the sitting hip height, less a centimetre
    let mut p = DeviceStsProblem {
        model,
        spline: BSpline::new(3, spec.control_points, 0.0, spec.duration)?,
        grid,
        sit,
        stand: arr4(&spec.stand),
        device,
        seat_y: 0.0,
        q_min: [70.0 * d, -140.0 * d, -20.0 * d, 0.0, -150.0 * d],
        q_max: [120.0 * d, 0.0, 120.0 * d, 230.0 * d, 0.0],
        wrench_regularisation: spec.wrench_regularisation,
        knee_bound: knee,
        cost: DeviceStsProblem::default_cost(scenario.human.model.nq)?,
    };
    let x0 = p.initial_guess();
    let mut data = p.scratch::<f64>();
    p.dynamics_at(&mut data, &x0, 0.0);
    let hip = dynamics::point_position(&data, 1, [p.model.bodies[1].length, 0.0]);
    p.seat_y = spec.seat_height.unwrap_or(hip[1] - 0.01);
    Ok(p)
}

/// Solve from the plain first guess, from `starts − 1` perturbed ones and from any
/// `extra` guesses; keep the lowest converged objective (a local SQP can land in a
/// worse minimum).
fn solve(
    p: &DeviceStsProblem,
    starts: usize,
    max_iterations: usize,
    extra: &[Vec<f64>],
) -> (SqpSolution, Vec<f64>) {
    let base = p.initial_guess();
    let nang = p.wrench_offset();
    let mut best: Option<SqpSolution> = None;
    let mut all = vec![];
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
    for x0 in guesses {
        let s = Sqp::new(
            p,
            SqpSettings {
                max_iterations,
                ..SqpSettings::default()
            },
        )
        .solve(&x0);
        all.push(if s.status.is_solution() {
            s.objective
        } else {
            f64::NAN
        });
        let better = match &best {
            None => true,
            Some(b) => {
                let (bc, sc) = (b.status.is_solution(), s.status.is_solution());
                (sc && !bc) || (sc == bc && s.objective < b.objective)
            }
        };
        if better {
            best = Some(s);
        }
    }
    (best.expect("at least one start"), all)
}

pub fn run(scenario: &Scenario) -> Result<RunResult> {
    let spec = scenario
        .device()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [device] table"))?;
    let solved = solve_scenario(scenario, spec)?;
    let (p, device, sol) = (&solved.problem, &solved.device, &solved.solution);
    let (status, message) = crate::pipelines::sqp_outcome(&sol.status);
    let (table, tally) = sample(p, device, &sol.x, spec, scenario.output.sample_dt);
    let m = metrics(&solved, spec, &tally, scenario.output.sample_dt);
    let seconds = solved.seconds;
    Ok(RunResult {
        summary: Summary {
            scenario: scenario.name.clone(),
            method: "device".into(),
            status,
            objective: Some(sol.objective),
            iterations: sol.iterations,
            solve_seconds: seconds,
            message,
            metrics: m,
            timing: Map::new(),
            checks: vec![],
        },
        trajectory: Some(table),
        extra: vec![],
    })
}

/// A solved device scenario: the problem, its device, the best start's solution,
/// every start's objective and the solve time (s).
struct Solved {
    problem: DeviceStsProblem,
    device: AnyDevice,
    solution: SqpSolution,
    starts: Vec<f64>,
    seconds: f64,
}

/// Builds the problem a scenario describes and solves it from every start.
fn solve_scenario(scenario: &Scenario, spec: &DeviceSpec) -> Result<Solved> {
    // where the hand grips while seated: the sitting pose alone decides it (a
    // device-D layout, every angle a spline, reads it off the pose)
    let grip = {
        let probe_d = DeviceD::new([0.0, 0.0], spec.m_i, spec.l_i, spec.m_ii, spec.l_ii)?;
        let probe = build(scenario, spec, probe_d.into(), None)?;
        let mut data = probe.scratch::<f64>();
        probe.dynamics_at(&mut data, &probe.initial_guess(), 0.0).2
    };
    // the lift holds the sitting grip's x (exactly, or at the knots)
    let device = devices::from_spec(spec, grip)?;
    let mut p = build(scenario, spec, device.clone(), spec.knee_bound)?;
    // the end pose must meet the closure (the lift at the knots: θ₄ from its guide)
    device
        .end_pose(&p.model, &mut p.stand)
        .map_err(|e| Error::input(scenario.path.display().to_string(), format!("device: {e}")))?;
    let clock = std::time::Instant::now();
    // device D also starts from the vertical lift's optimum (its hand path is one D can follow)
    let mut extra = vec![];
    if device.starts_from_lift() {
        let exact = VerticalLift {
            x: grip[0],
            guide: LiftGuide::Exact,
        };
        let lift = build(scenario, spec, exact.into(), None)?;
        let (ls, _) = solve(&lift, 1, spec.max_iterations, &[]);
        if ls.status.is_solution() {
            extra.push(lift_to_d(&lift, &ls.x, &p));
        }
    }
    let (sol, starts) = solve(&p, spec.starts, spec.max_iterations, &extra);
    let seconds = clock.elapsed().as_secs_f64();
    Ok(Solved {
        problem: p,
        device,
        solution: sol,
        starts,
        seconds,
    })
}

/// Running peaks and sums over the output grid.
struct Tally {
    peak_tau: Vec<f64>,
    peak_fd: f64,
    peak_td: f64,
    closure: f64,
    knee_dense: f64,
    integral: f64,
    max_printed_diff: Option<[f64; 2]>,
}

/// The trajectory on the output grid (every `dt` s): the human's angles, rates,
/// torques, CoM and knee reaction, the wrench, and the device's actuators by its
/// own inverse dynamics along the hand's path.
fn sample(
    p: &DeviceStsProblem,
    device: &AnyDevice,
    x: &[f64],
    spec: &DeviceSpec,
    dt: f64,
) -> (Table, Tally) {
    let rows = (spec.duration / dt).round() as usize + 1;
    let names = p.model.joint_names();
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
            "device_theta",
            "device_x",
            "device_torque",
            "device_force",
            "device_torque_printed",
            "device_force_printed",
        ]
        .map(String::from),
    );
    let mut table = Table::new(cols);
    let mut data = Data::new(&p.model);
    let (mut peak_tau, mut peak_fd, mut peak_td) = (vec![0.0f64; 5], 0.0f64, 0.0f64);
    let mut closure = 0.0f64;
    let mut knee_dense = 0.0f64;
    let mut integral = 0.0;
    let mut max_printed_diff: Option<[f64; 2]> = None;
    for k in 0..rows {
        let t = (k as f64 * dt).min(spec.duration);
        let (tau, knee, hand, q, _) = p.dynamics_at(&mut data, x, t);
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
            peak_tau[j] = peak_tau[j].max(tau[j].abs());
        }
        integral += dt
            * tau.iter().map(|v| v * v).sum::<f64>()
            * if k == 0 || k == rows - 1 { 0.5 } else { 1.0 };
        if spec.knee_bound.is_some() {
            knee_dense = knee_dense.max(knee[0].abs()).max(knee[1].abs());
        }
        let mut row = vec![t];
        row.extend_from_slice(&q);
        row.extend_from_slice(&v);
        row.extend_from_slice(&tau);
        row.extend_from_slice(&[
            com[0], com[1], w[0], w[1], w[2], hand[0], hand[1], knee[0], knee[1],
        ]);
        // the device's actuators by its inverse dynamics along the hand's path
        let path = PointMotion {
            p: hand,
            v: hv,
            a: ha,
        };
        let act = device.actuator_wrenches(&path, w);
        let (rot, lin) = (
            act.first(JointType::Revolute),
            act.first(JointType::Prismatic),
        );
        closure = closure.max(act.closure);
        peak_td = peak_td.max(act.moment.abs());
        peak_fd = peak_fd.max(lin[1].abs());
        let printed = act.printed.unwrap_or([f64::NAN; 2]);
        if let Some([pt, pf]) = act.printed {
            let d = max_printed_diff.get_or_insert([0.0; 2]);
            d[0] = d[0].max((pt - rot[1]).abs());
            d[1] = d[1].max((pf - lin[1]).abs());
        }
        row.extend_from_slice(&[rot[0], lin[0], rot[1], lin[1], printed[0], printed[1]]);
        table.rows.push(row);
    }
    let tally = Tally {
        peak_tau,
        peak_fd,
        peak_td,
        closure,
        knee_dense,
        integral,
        max_printed_diff,
    };
    (table, tally)
}

/// The summary's metrics of a solved device scenario.
fn metrics(solved: &Solved, spec: &DeviceSpec, tally: &Tally, dt: f64) -> Map<String, Value> {
    let (p, device, sol, starts) = (
        &solved.problem,
        &solved.device,
        &solved.solution,
        &solved.starts,
    );
    let x = &sol.x;
    let names = p.model.joint_names();
    let mut data = Data::new(&p.model);
    let Tally {
        ref peak_tau,
        peak_fd,
        peak_td,
        closure,
        knee_dense,
        integral,
        max_printed_diff,
    } = *tally;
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
    let mut m = Map::new();
    m.insert("device".into(), json!(spec.kind));
    m.insert("objective_on_grid_N2m2".into(), json!(sol.objective - reg));
    m.insert("grid_points".into(), json!(p.grid.len()));
    m.insert("objective_at_knots_N2m2".into(), json!(at_knots));
    m.insert("objective_integral_N2m2s".into(), json!(integral));
    m.insert(
        "wrench_regularisation_share".into(),
        json!(reg / sol.objective),
    );
    m.insert("kkt_residual".into(), json!(sol.kkt_residual));
    m.insert(
        "constraint_violation".into(),
        json!(sol.constraint_violation),
    );
    m.insert("closure_residual_m".into(), json!(closure));
    // the device's own entries (the lift: the hand's largest departure from its guide)
    device.summary(closure, &mut m);
    m.insert(
        "starts_objectives".into(),
        json!(
            starts
                .iter()
                .map(|v| if v.is_finite() { json!(v) } else { Value::Null })
                .collect::<Vec<_>>()
        ),
    );
    m.insert(
        "peak_abs_tau_Nm".into(),
        json!(
            names
                .iter()
                .zip(peak_tau)
                .map(|(j, v)| (j.to_string(), json!(v)))
                .collect::<Map<_, _>>()
        ),
    );
    m.insert("peak_device_force_N".into(), json!(peak_fd));
    m.insert("peak_device_torque_Nm".into(), json!(peak_td));
    if let Some(d) = max_printed_diff {
        m.insert("max_difference_printed_eq15_Nm".into(), json!(d[0]));
        m.insert("max_difference_printed_eq14_N".into(), json!(d[1]));
    }
    if let Some(b) = spec.knee_bound {
        let ko = p.knee_offset();
        let ctrl_max = x[ko..ko + 2 * p.spline.n_ctrl]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        m.insert(
            "knee_bound".into(),
            json!({"bound_N": b, "max_control_point_N": ctrl_max, "max_on_dense_grid_N": knee_dense, "dense_grid_dt_s": dt}),
        );
    }
    m
}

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
