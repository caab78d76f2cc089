//! What a DDP solution reports: the trajectory replayed knot by knot (with the
//! robot's handle path when the scenario has handles), the final state against
//! the task, each cost term's share, the summary's metrics and the feedback gains.

use crate::devices::handle_robot::{HandleReport, handle_report};
use crate::dynamics::{self, Data, ExternalForce};
use crate::io::csv::Table;
use crate::io::scenario::DdpSpec;
use crate::model::ranges::ClinicalAngle;
use crate::outcome::ddp::SeatPhase;
use crate::problems::sts::{StsProblem, StsScratch};
use crate::solvers::ddp::{DdpSolution, DdpStatus, OptimalControlProblem};
use crate::strategies::Setup;
use serde_json::{Map, Value, json};

/// Everything a run reports, from a solution.
pub(crate) struct Report {
    /// `trajectory.csv`: one row per knot ([`trajectory_columns`]).
    pub(crate) table: Table,
    /// `gains.csv`: the feedback gains per knot ([`gains_table`]).
    pub(crate) gains: Table,
    /// The summary's `metrics` ([`metrics`]).
    pub(crate) metrics: Map<String, Value>,
    /// Converged, and the end state within the task's tolerances ([`FinalState`]).
    pub(crate) task_achieved: bool,
    /// Distance of the final centre of mass from its target (m).
    pub(crate) final_com_error: f64,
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
    /// Per joint, the largest share of its limit used, each sign of τ against
    /// its own bound (a hip that may extend with 60 N·m and flex with 200 is
    /// judged by the bound on the side it pushes); 0 for an unbounded joint.
    limit_use: Vec<f64>,
    peak_force: f64,
    impulse: f64,
    /// The largest excursion past a joint range (negative when within).
    limit_excess: f64,
    /// Where it is: joint, knot, angle (rad).
    limit_worst: (usize, usize, f64),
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
    let mut limit_use = vec![0.0f64; n];
    let (mut peak_force, mut impulse) = (0.0f64, 0.0);
    let mut limit_excess = 0.0f64;
    let mut limit_worst = (0, 0, f64::NAN);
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
                let bound = if u[j] >= 0.0 {
                    p.tau_max[j]
                } else {
                    p.tau_min[j]
                };
                if bound.is_finite() && bound != 0.0 {
                    limit_use[j] = limit_use[j].max(u[j] / bound);
                }
            }
            let e = (q[j] - p.q_max[j]).max(p.q_min[j] - q[j]);
            if e > limit_excess {
                limit_excess = e;
                limit_worst = (j, k, q[j]);
            }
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
            limit_use,
            peak_force,
            impulse,
            limit_excess,
            limit_worst,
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
    let tau_within = ex.limit_use.iter().all(|&r| r <= 1.0 + 1e-12);
    // a range is part of the task only where the problem imposes it (hard
    // limits: the subject's precautions, or asked for); seed 003's W5 hinges
    // are a soft preference the optimum may overshoot, which the physics check
    // reports as a warning, never as "cannot rise" (issue 28)
    let task_achieved = sol.status == DdpStatus::Converged
        && final_com_error < 0.01
        && (limit_excess_deg <= 1.0 || !p.hard_limits)
        && tau_within;
    FinalState {
        com: cn,
        com_error: final_com_error,
        speed: final_speed,
        limit_excess_deg,
        task_achieved,
    }
}

/// Where a joint went furthest past its range, in the clinic's words: the
/// angle's name (`hip flexion`), its value and the limit it passed (degrees),
/// the time (s).
fn worst_excursion(p: &StsProblem, ex: &Extremes) -> Value {
    let (j, k, q) = ex.limit_worst;
    let name = p.model.joint_names()[j].to_string();
    let over = q > p.q_max[j];
    let bound = if over { p.q_max[j] } else { p.q_min[j] };
    let (angle, value, limit) = ClinicalAngle::describe(&name, q, bound);
    json!({"joint": name, "angle": angle, "value_deg": value, "limit_deg": limit, "time_s": k as f64 * p.dt, "hard": p.hard_limits})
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
    if fin.limit_excess_deg > 0.0 {
        m.insert("joint_limit_worst".into(), worst_excursion(p, ex));
    }
    let peaks: Map<String, Value> = names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let (lo, hi) = (p.tau_min[j], p.tau_max[j]);
            let bounded = lo.is_finite() || hi.is_finite();
            // a symmetric bound is one number, as before; an asymmetric one both
            let limit = if !bounded {
                Value::Null
            } else if lo == -hi {
                json!(hi)
            } else {
                json!([lo, hi])
            };
            let use_ = if bounded {
                json!(ex.limit_use[j])
            } else {
                Value::Null
            };
            (
                name.to_string(),
                json!({"peak_abs_Nm": ex.peak_tau[j], "limit_Nm": limit, "limit_use": use_}),
            )
        })
        .collect();
    m.insert("human_torques".into(), Value::Object(peaks));
    m.insert("cost_terms".into(), Value::Object(terms));
    let (front, back) = (p.support[0], p.support[1]);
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
    if let Some(springs) = spring_metrics(p, sol) {
        m.insert("springs".into(), springs);
    }
    if let Some(held) = held_metrics(p, sol) {
        m.insert("device".into(), held);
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
/// `metrics.springs`: each passive spring's joint, stiffness and rest angle
/// (when held, not designed) and its peak torque on the joint over the
/// knots, the torque the dynamics saw less the person's.
fn spring_metrics(p: &StsProblem, sol: &DdpSolution) -> Option<Value> {
    if p.design.springs.is_empty() {
        return None;
    }
    let (nx, nu) = (p.state_dim(), p.control_dim());
    let names = p.model.joint_names();
    let mut peak = vec![0.0f64; p.nq()];
    for k in 0..p.knots {
        let (x, u) = (sol.state(k, nx), sol.control(k, nu));
        let tau = p.joint_torques(x, u);
        for (j, t) in tau.iter().enumerate() {
            peak[j] = peak[j].max((t - u[j]).abs());
        }
    }
    let values = p.design.values();
    let list: Vec<Value> = p
        .design
        .springs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut e = json!({"joint": names[s.joint], "peak_torque_Nm": peak[s.joint]});
            // a designed spring's parameters are the co-design's to report
            if p.design.free.is_none() {
                e["stiffness_Nm_per_rad"] = json!(values[2 * i]);
                e["rest_rad"] = json!(values[2 * i + 1]);
            }
            e
        })
        .collect();
    Some(Value::Array(list))
}

/// `metrics.device` of a held device: its name, its actuators' peak force or
/// torque (by its own inverse dynamics along the solution), the peak moment it
/// bears and how far the hand strayed from where the device holds it.
fn held_metrics(p: &StsProblem, sol: &DdpSolution) -> Option<Value> {
    use crate::devices::Device;
    let held = p.design.held.as_ref()?;
    let acts = p.held_actuation(&sol.x, &sol.u)?;
    let mut peaks = Map::new();
    for a in &acts {
        for j in &a.joints {
            let e = peaks.entry(j.name.to_string()).or_insert(json!(0.0));
            let v = e.as_f64().unwrap_or(0.0).max(j.force.abs());
            *e = json!(v);
        }
    }
    let moment = acts.iter().fold(0.0f64, |m, a| m.max(a.moment.abs()));
    let closure = acts.iter().fold(0.0f64, |m, a| m.max(a.closure));
    Some(json!({
        "kind": held.device.name(),
        "peak_actuator": peaks,
        "peak_moment_Nm": moment,
        "hold_residual_m": closure,
    }))
}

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
pub(crate) fn report(setup: &Setup, spec: &DdpSpec, sol: &DdpSolution) -> Report {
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
pub(super) fn not_achieved(rep: &Report, seat: Option<SeatPhase>) -> String {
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
