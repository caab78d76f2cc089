//! Seed 001, intact subjects and trans-femoral amputees: 3D standing-up of the
//! five-segment chain by quintic B-splines and SQP; the HAT's path and
//! orientation, joint angles and torques, both ankle wrenches and each leg's share
//! of the weight.

use crate::dynamics::spatial3d;
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{ClosureKind, Scenario, Standing3dSpec};
use crate::model::anthropometry::Sex;
use crate::model::human3d::{FiveSegment3d, Foot3d, feet, five_segment};
use crate::outcome::checks::{self, Check};
use crate::outcome::{RunResult, Status, Summary};
use crate::papers::kuzelicki2005::table2;
use crate::problems::standing3d::{
    Closure, LeftAnkle, Standing3dProblem, Weights3d, amputee, default_bounds, default_poses,
    intact, project_pose,
};
use crate::solvers::sqp::{NlpProblem, Sqp, SqpSettings, SqpSolution};
use crate::splines::BSpline;
use serde_json::{Map, Value, json};

fn ended_before_solving(scenario: &Scenario, message: String) -> RunResult {
    RunResult {
        summary: Summary::new(&scenario.name, "3d", Status::Infeasible).with_message(Some(message)),
        trajectory: None,
        extra: vec![],
    }
}

/// The prosthesis's load at the start and the end of the rise: compression along
/// the shank (by default `prosthesis_share` of the weight, 0.4) and a lateral
/// force (none by default). Unused for an intact subject.
struct ProsthesisLoad {
    axial: Vec<f64>,
    lateral: Vec<f64>,
}

fn prosthesis_load(spec: &Standing3dSpec, weight: f64) -> ProsthesisLoad {
    let axial = spec
        .prosthesis_axial_force
        .clone()
        .unwrap_or_else(|| vec![spec.prosthesis_share.unwrap_or(0.4) * weight; 2]);
    let lateral = spec
        .prosthesis_lateral_force
        .clone()
        .unwrap_or_else(|| vec![0.0; 2]);
    ProsthesisLoad { axial, lateral }
}

/// The start and end poses, `[q0, qf]`, and how far each was moved from the one
/// given or the default (rad, by field name).
struct EndPoses {
    poses: [[f64; 11]; 2],
    projection: Map<String, Value>,
}

/// The start and end poses, and how far each was moved (rad) by field name. A
/// given pose is moved the least that keeps the left ankle at its place; an
/// amputee's default poses also lean over the intact leg, the centre of mass
/// where static balance with no frontal ankle moments puts it for the
/// prosthesis's share of the weight. The error is the message a run ends with
/// before solving: a pose that is not this subject's, or one no projection
/// reaches.
fn end_poses(
    spec: &Standing3dSpec,
    chain: &FiveSegment3d,
    load: &ProsthesisLoad,
    weight: f64,
) -> std::result::Result<EndPoses, String> {
    let w = chain.half_hip_width;
    let target = [0.0, 0.0, -w];
    let is_amputee = spec.weights.is_amputee();
    let axial = &load.axial;
    let (dq0, dqf) = default_poses();
    let mut projection = Map::new();
    let mut poses = [[0.0; 11]; 2];
    for (k, (field, given, default)) in [("q0", &spec.q0, dq0), ("qf", &spec.qf, dqf)]
        .into_iter()
        .enumerate()
    {
        let q: [f64; 11] = given
            .as_ref()
            .map_or(default, |v| std::array::from_fn(|i| v[i]));
        let lean = (is_amputee && given.is_none()).then(|| (1.0 - 2.0 * axial[k] / weight) * w);
        if given.is_some() {
            let mut d = spatial3d::Data3::<f64>::new(&chain.model);
            spatial3d::forward_kinematics(&chain.model, &mut d, &q);
            let la = spatial3d::point_position(&d, chain.left_shank, chain.left_ankle);
            let e = ((la[0] - target[0]).powi(2)
                + (la[1] - target[1]).powi(2)
                + (la[2] - target[2]).powi(2))
            .sqrt();
            if e > 0.05 {
                return Err(format!(
                    "standing3d.{field}: this pose puts the left ankle {e:.3} m from its \
                     place (more than 5 cm): it is not a pose of this subject with the \
                     left ankle held"
                ));
            }
        }
        match project_pose(chain, &q, target, lean) {
            Ok(p) => {
                let moved = (0..11).fold(0.0f64, |a, i| a.max((p[i] - q[i]).abs()));
                projection.insert(field.into(), json!(moved));
                poses[k] = p;
            }
            Err(u) => {
                return Err(format!(
                    "standing3d.{field}: no pose near this one keeps the left ankle at its \
                     place{} (still {:.3e} m off after {} Gauss-Newton steps)",
                    if lean.is_some() {
                        " with the centre of mass over the prescribed share"
                    } else {
                        ""
                    },
                    u.residual,
                    u.iterations
                ));
            }
        }
    }
    Ok(EndPoses { poses, projection })
}

/// The SQP problem: the spline over the scenario's duration, its cost and
/// collocation grids, the end poses, Table 2's weights and the left ankle's load,
/// within the default joint bounds.
fn problem(
    spec: &Standing3dSpec,
    chain: FiveSegment3d,
    [q0, qf]: [[f64; 11]; 2],
    weights: Weights3d,
    left_ankle: LeftAnkle,
) -> Result<Standing3dProblem> {
    let target = [0.0, 0.0, -chain.half_hip_width];
    let (lo, hi) = default_bounds();
    let t = spec.duration;
    let grid: Vec<f64> = (0..spec.grid_points)
        .map(|i| t * i as f64 / (spec.grid_points - 1) as f64)
        .collect();
    Ok(Standing3dProblem {
        chain,
        spline: BSpline::new(5, spec.control_points, 0.0, t)?,
        collocation: {
            let c = spec.collocation_points.unwrap_or(spec.grid_points);
            (0..c).map(|i| t * i as f64 / (c - 1) as f64).collect()
        },
        grid,
        q0,
        qf,
        weights,
        left_ankle,
        closure: match spec.closure {
            ClosureKind::Exact => Closure::Exact,
            ClosureKind::Collocation => Closure::Collocation,
        },
        left_ankle_world: target,
        q_min: lo,
        q_max: hi,
        tau_max: spec.torque_limit_array(),
    })
}

/// The subject's stated limits (`[subject.limits]`, each leg's from its side)
/// over the chain's default ranges and `3d.torque_limits`; a torque stated in
/// both places is an error.
fn subject_limits(scenario: &Scenario, p: &mut Standing3dProblem) -> Result<()> {
    if scenario.limits.is_empty() {
        return Ok(());
    }
    let bounds = scenario.limits.bounds_3d();
    for j in 0..11 {
        if let Some((lo, hi)) = bounds.stated_range(j) {
            (p.q_min[j], p.q_max[j]) = (lo, hi);
        }
        let Some(t) = bounds
            .symmetric_torque(j, "3d")
            .map_err(|e| scenario.method_error(e))?
        else {
            continue;
        };
        let mut lim = p.tau_max.unwrap_or([f64::INFINITY; 11]);
        if lim[j].is_finite() {
            return Err(scenario.method_error(format!(
                "the torque limit of `{}` is stated twice, in [subject.limits] and in 3d.torque_limits: keep the [subject.limits] one",
                bounds.coordinates[j]
            )));
        }
        lim[j] = t;
        p.tau_max = Some(lim);
    }
    Ok(())
}

/// The trajectory table's columns: time, `q` and `tau` per coordinate, the HAT's
/// path and orientation, both ankle wrenches, each leg's share of the weight and
/// the closure error, then the endpoints of every segment with mass (the report's
/// 3D views), whose bodies come second.
fn trajectory_columns(p: &Standing3dProblem) -> (Vec<String>, Vec<usize>) {
    let mut cols = vec!["time".to_string()];
    for pre in ["q", "tau"] {
        cols.extend(p.chain.coordinates.iter().map(|c| format!("{pre}_{c}")));
    }
    cols.extend(
        [
            "hat_com_x",
            "hat_com_y",
            "hat_com_z",
            "hat_sagittal",
            "hat_transverse",
            "hat_frontal",
            "left_fx",
            "left_fy",
            "left_fz",
            "right_fx",
            "right_fy",
            "right_fz",
            "left_mx",
            "left_my",
            "left_mz",
            "right_mx",
            "right_my",
            "right_mz",
            "left_weight_share",
            "right_weight_share",
            "closure_m",
        ]
        .map(String::from),
    );
    // segment endpoints of the bodies with mass, for the report's 3D views
    let drawn: Vec<usize> = (0..p.chain.model.bodies.len())
        .filter(|&b| p.chain.model.bodies[b].mass > 0.0)
        .collect();
    for k in 0..drawn.len() {
        for e in ["x0", "y0", "z0", "x1", "y1", "z1"] {
            cols.push(format!("seg{k}_{e}"));
        }
    }
    (cols, drawn)
}

/// What the metrics take from the sampled trajectory: the largest closure error
/// between collocation points, lateral HAT motion and leg asymmetry, and the
/// range of each of the HAT's six path and orientation columns.
struct Extremes {
    closure: f64,
    lateral: f64,
    asym: f64,
    hat_range: [[f64; 2]; 6],
}

/// The solution sampled every `dt` over `[0, t]` into the trajectory table.
fn sample(p: &Standing3dProblem, x: &[f64], t: f64, dt: f64, weight: f64) -> (Table, Extremes) {
    let w = p.chain.half_hip_width;
    let (cols, drawn) = trajectory_columns(p);
    let mut table = Table::new(cols);
    let mut d = p.scratch::<f64>();
    let rows = (t / dt).round() as usize + 1;
    let (mut closure, mut lateral, mut asym) = (0.0f64, 0.0f64, 0.0f64);
    let mut hat_range = [[f64::INFINITY, f64::NEG_INFINITY]; 6];
    for k in 0..rows {
        let tk = (k as f64 * dt).min(t);
        let sm = p.dynamics_at(&mut d, x, tk);
        let (tau, lr, l, la) = (sm.tau, sm.lambda_r, sm.lambda_l, sm.left_ankle);
        let ([q, ..], _) = p.state(x, tk);
        spatial3d::forward_kinematics(&p.chain.model, &mut d, &q);
        let hat = 6;
        // the HAT's centre of mass, and its frame's axes
        let o = spatial3d::point_position(&d, hat, p.chain.model.bodies[hat].com);
        let r = d.rotation[hat];
        // the HAT's long axis (its local y) projected on the three planes: angles from vertical
        let yh = [r[0][1], r[1][1], r[2][1]];
        let sag = (-yh[0]).atan2(yh[1]); // forward lean, in the x-y plane
        let fro = yh[2].atan2(yh[1]); // sideways lean, in the y-z plane
        let xh = [r[0][0], r[1][0], r[2][0]];
        let trans = (-xh[2]).atan2(xh[0]); // twist about the vertical, in the x-z plane
        let e = (la[0].powi(2) + la[1].powi(2) + (la[2] + w).powi(2)).sqrt();
        closure = closure.max(e);
        lateral = lateral.max(o[2].abs());
        asym = asym.max((q[4] - q[9]).abs()).max((q[3] - q[10]).abs());
        let share = l[1] / weight;
        let mut row = vec![tk];
        row.extend_from_slice(&q);
        row.extend_from_slice(&tau);
        let vals = [o[0], o[1], o[2], sag, trans, fro];
        for (i, v) in vals.iter().enumerate() {
            hat_range[i][0] = hat_range[i][0].min(*v);
            hat_range[i][1] = hat_range[i][1].max(*v);
        }
        row.extend_from_slice(&vals);
        row.extend_from_slice(&[l[0], l[1], l[2], lr[0], lr[1], lr[2]]);
        row.extend_from_slice(&[l[3], l[4], l[5], lr[3], lr[4], lr[5]]);
        row.extend_from_slice(&[share, lr[1] / weight, e]);
        segment_endpoints(p, &d, &drawn, &mut row);
        table.rows.push(row);
    }
    let extremes = Extremes {
        closure,
        lateral,
        asym,
        hat_range,
    };
    (table, extremes)
}

/// Appends both endpoints of each drawn segment, in the world, at the pose whose
/// kinematics `d` holds.
fn segment_endpoints(
    p: &Standing3dProblem,
    d: &spatial3d::Data3<f64>,
    drawn: &[usize],
    row: &mut Vec<f64>,
) {
    for &bi in drawn {
        // from the body's joint to its far end along its long axis (local y)
        let bodies = &p.chain.model.bodies;
        let len = if bi == p.chain.left_shank {
            p.chain.left_ankle[1]
        } else if bi == 6 {
            // the HAT: drawn from the right hip to twice its CoM height
            2.0 * bodies[bi].com[1]
        } else {
            // a leg segment: up to the next joint on the chain
            bodies[bi + 1].placement[1]
        };
        // the HAT from its mid-hip, w from its frame at the right hip
        let z0 = if bi == 6 {
            -p.chain.half_hip_width
        } else {
            0.0
        };
        let a = spatial3d::point_position(d, bi, [0.0, 0.0, z0]);
        let b = spatial3d::point_position(d, bi, [0.0, len, z0]);
        row.extend_from_slice(&[a[0], a[1], a[2], b[0], b[1], b[2]]);
    }
}

/// The summary's metrics: the subject, the solver's residuals, the extremes of
/// the sampled motion, the pose projections and, for an amputee, the prosthesis's
/// load and the left leg's share of the weight at both ends.
fn metrics(
    spec: &Standing3dSpec,
    s: &SqpSolution,
    ex: &Extremes,
    projection: Map<String, Value>,
    table: &Table,
    load: &ProsthesisLoad,
) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "subject".into(),
        json!({"mass_kg": spec.mass, "height_m": spec.height, "sex": spec.sex.unwrap_or(Sex::Male)}),
    );
    m.insert("kkt_residual".into(), json!(s.kkt_residual));
    m.insert("constraint_violation".into(), json!(s.constraint_violation));
    m.insert(
        "closure_between_collocation_points_m".into(),
        json!(ex.closure),
    );
    m.insert("leg_asymmetry_rad".into(), json!(ex.asym));
    let names = [
        "com_x_m",
        "com_y_m",
        "com_z_m",
        "sagittal_rad",
        "transverse_rad",
        "frontal_rad",
    ];
    m.insert(
        "hat_ranges".into(),
        json!(
            names
                .iter()
                .zip(&ex.hat_range)
                .map(|(n, r)| (n.to_string(), json!(r)))
                .collect::<Map<_, _>>()
        ),
    );
    m.insert("hat_lateral_motion_m".into(), json!(ex.lateral));
    m.insert("weights".into(), json!(spec.weights));
    m.insert("pose_projection_rad".into(), json!(projection));
    let share_col = table.columns.iter().position(|c| c == "left_weight_share");
    let share = |r: Option<&Vec<f64>>| r.zip(share_col).map(|(r, c)| r[c]);
    if spec.weights.is_amputee() {
        m.insert(
            "prosthesis".into(),
            json!({
                "axial_force_n": load.axial,
                "lateral_force_n": load.lateral,
                "weight_share_start": share(table.rows.first()),
                "weight_share_end": share(table.rows.last()),
            }),
        );
    }
    m
}

/// Seed 001's run, in phases: the subject and its weights, the end poses, the
/// problem, the SQP solve, the sampled trajectory and the metrics. A scenario
/// whose poses or bounds cannot be met ends before solving, as infeasible.
pub fn run(scenario: &Scenario) -> Result<RunResult> {
    let spec: &Standing3dSpec = scenario
        .standing3d()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [3d] table"))?;
    // the sex is filled in from [subject] at load; male (seed 001's) otherwise
    let sex = spec.sex.unwrap_or(Sex::Male);
    let chain = five_segment(spec.mass, spec.height, sex)?;
    // the weight carried at the ankles (the feet are not modelled)
    let weight = chain.model.total_mass() * chain.model.gravity[1].abs();
    let row = table2(spec.weights.name()).ok_or_else(|| {
        Error::input(
            scenario.path.display().to_string(),
            format!("standing3d.weights: no Table 2 row `{}`", spec.weights),
        )
    })?;
    let load = prosthesis_load(spec, weight);
    let (weights, left_ankle) = if spec.weights.is_amputee() {
        // the spline components run along the shank's local y, from knee to ankle:
        // compression is negative there
        let (axial, lateral_force) = (&load.axial, &load.lateral);
        (
            amputee(&row),
            LeftAnkle::Prosthesis {
                start: [-axial[0], lateral_force[0]],
                end: [-axial[1], lateral_force[1]],
            },
        )
    } else {
        (intact(&row), LeftAnkle::Intact)
    };
    let EndPoses { poses, projection } = match end_poses(spec, &chain, &load, weight) {
        Ok(found) => found,
        Err(message) => return Ok(ended_before_solving(scenario, message)),
    };
    let [q0, qf] = poses;
    let mut p = problem(spec, chain, poses, weights, left_ankle)?;
    subject_limits(scenario, &mut p)?;
    let (lo, hi) = (&p.q_min, &p.q_max);
    // the bounds must admit the end poses
    if let Some(j) =
        (0..11).find(|&j| q0[j] < lo[j] || q0[j] > hi[j] || qf[j] < lo[j] || qf[j] > hi[j])
    {
        return Ok(ended_before_solving(
            scenario,
            format!(
                "the joint bounds exclude an end pose at coordinate {} ({})",
                j, p.chain.coordinates[j]
            ),
        ));
    }
    let s = Sqp::new(
        &p,
        SqpSettings {
            max_iterations: spec.max_iterations,
            // the cost runs to 1e4 in N²m²: unscaled, the elastic penalty and the
            // tolerances would mean little against it
            scale_objective: true,
            ..SqpSettings::default()
        },
    )
    .solve(&p.initial_guess());
    let (status, message) = crate::outcome::sqp_outcome(&s.status);
    let (table, extremes) = sample(&p, &s.x, spec.duration, scenario.output.sample_dt, weight);
    let mut m = metrics(spec, &s, &extremes, projection, &table, &load);
    let foot = feet(spec.mass, spec.height, sex);
    let (found, cop) = physics_checks(&p, &table, &foot);
    m.insert("centre_of_pressure".into(), cop);
    let summary = Summary::new(&scenario.name, "3d", status)
        .with_objective(Some(s.objective))
        .with_iterations(s.iterations)
        .with_seconds(s.seconds)
        .with_message(message)
        .with_metrics(m)
        .checked(found);
    Ok(RunResult {
        summary,
        trajectory: Some(table),
        extra: vec![],
    })
}

/// The centre of pressure of a foot, `(x, z)` about its ankle, from the ground's
/// wrench on it (force `f`, moment `m` about the ankle) with the sole `h` below
/// the ankle: the force acts at `p = (x, −h, z)` with only a free moment about
/// the vertical, so `m_z = x f_y + h f_x` and `m_x = −h f_z − z f_y`. `None` when
/// the foot carries no weight (`f_y ≤ 0`: no centre of pressure).
pub fn centre_of_pressure(f: [f64; 3], m: [f64; 3], h: f64) -> Option<[f64; 2]> {
    (f[1] > 0.0).then(|| [(m[2] - h * f[0]) / f[1], (-h * f[2] - m[0]) / f[1]])
}

/// The physics checks of the sampled motion, and the centre-of-pressure figures
/// of the metrics. The chain has no seat: the ankles carry the whole weight from
/// t = 0, so seat-off is the first sample and every sample is "at seat-off or
/// after". Each foot's centre of pressure must stay on its foot (heel to toe,
/// and within its breadth) and its vertical force must push; each limited torque
/// stay within its limit; each coordinate within its bounds.
fn physics_checks(p: &Standing3dProblem, table: &Table, foot: &Foot3d) -> (Vec<Check>, Value) {
    let col = |n: &str| table.columns.iter().position(|c| c == n);
    let mut out = vec![];
    let mut cop = Map::new();
    for side in ["right", "left"] {
        let ix = |k: &str| col(&format!("{side}_{k}"));
        let idx: Vec<Option<usize>> = ["fx", "fy", "fz", "mx", "my", "mz"]
            .iter()
            .map(|k| ix(k))
            .collect();
        let (mut worst, mut min_fy, mut at_start) = (0.0f64, f64::INFINITY, None);
        let mut swept = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for (r, row) in table.rows.iter().enumerate() {
            let v = |i: usize| idx[i].map_or(f64::NAN, |c| row[c]);
            let (f, m) = ([v(0), v(1), v(2)], [v(3), v(4), v(5)]);
            min_fy = min_fy.min(f[1]);
            let c = centre_of_pressure(f, m, foot.ankle_height);
            let out_by = c.map_or(f64::INFINITY, |c| {
                let x = checks::excursion(c[0], c[0], foot.toe_x, foot.heel_x);
                let z = checks::excursion(c[1], c[1], -foot.half_width, foot.half_width);
                x.max(z)
            });
            // a NaN row (failed sample) is never inside
            worst = if out_by.is_nan() {
                f64::INFINITY
            } else {
                worst.max(out_by)
            };
            if let Some(c) = c {
                for k in 0..2 {
                    swept[k] = [swept[k][0].min(c[k]), swept[k][1].max(c[k])];
                }
            }
            if r == 0 {
                at_start = c;
            }
        }
        cop.insert(
            side.into(),
            json!({"x_range_m": swept[0], "z_range_m": swept[1], "at_seat_off_m": at_start,
                "largest_distance_outside_foot_m": if worst.is_finite() { json!(worst) } else { json!(null) }}),
        );
        out.push(Check::at_most(
            &format!("cop_{side}_inside_foot"),
            &format!(
                "largest distance of the {side} foot's centre of pressure outside the foot, from seat-off (t = 0) on"
            ),
            worst,
            checks::SUPPORT_TOLERANCE,
            "m",
        ));
        out.push(Check::at_least(
            &format!("{side}_foot_pushes"),
            &format!("the least vertical force under the {side} foot (the floor cannot pull)"),
            min_fy,
            0.0,
            "N",
        ));
    }
    cop.insert(
        "foot".into(),
        json!({"ankle_height_m": foot.ankle_height, "heel_x_m": foot.heel_x, "toe_x_m": foot.toe_x, "half_width_m": foot.half_width}),
    );
    let names: Vec<&str> = p.chain.coordinates.iter().map(String::as_str).collect();
    let extreme = |pre: &str, abs: bool| -> Vec<[f64; 2]> {
        names
            .iter()
            .map(|n| {
                let c = col(&format!("{pre}_{n}"));
                table
                    .rows
                    .iter()
                    .fold([f64::INFINITY, f64::NEG_INFINITY], |a, r| {
                        let x = c.map_or(f64::NAN, |c| if abs { r[c].abs() } else { r[c] });
                        if x.is_nan() {
                            [f64::NAN; 2]
                        } else {
                            [a[0].min(x), a[1].max(x)]
                        }
                    })
            })
            .collect()
    };
    if let Some(l) = p.tau_max {
        let peaks: Vec<f64> = extreme("tau", true).iter().map(|e| e[1]).collect();
        out.extend(checks::torques_within(&names, &peaks, &l));
    }
    let ranges: Vec<Option<(f64, f64)>> = (0..11).map(|j| Some((p.q_min[j], p.q_max[j]))).collect();
    out.extend(checks::ranges_within(&names, &extreme("q", false), &ranges));
    (out, Value::Object(cop))
}
