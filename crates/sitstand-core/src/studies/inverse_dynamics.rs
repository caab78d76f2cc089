//! Inverse dynamics of a recorded motion (`sitstand id`).
//!
//! Input: a table with `time` and one `q_<joint>` column per joint (rad); optional
//! `qd_<joint>` and `qdd_<joint>` columns are used as given. Where they are absent,
//! velocities and accelerations come from fourth-order finite differences on the
//! (uniform) time grid: five-point central stencils inside, five-point one-sided
//! stencils at the two ends on each side, exact for polynomials up to degree 4.
//! Filter noisy data before (the seeds' labs used a 5 Hz low-pass).
//!
//! Output: `time`, `tau_<joint>` (N·m, or N for a prismatic joint), the joint
//! reaction force on each body from its parent `rx_<joint>`, `ry_<joint>` (N, world
//! axes), centre of mass, ground reaction and zero-moment point.

use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::model::human::Human;

/// First and second derivatives of uniformly sampled data, fourth order.
pub fn differentiate(f: &[f64], h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = f.len();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    let (a, b) = (12.0 * h, 12.0 * h * h);
    for i in 2..n - 2 {
        d1[i] = (-f[i + 2] + 8.0 * f[i + 1] - 8.0 * f[i - 1] + f[i - 2]) / a;
        d2[i] = (-f[i + 2] + 16.0 * f[i + 1] - 30.0 * f[i] + 16.0 * f[i - 1] - f[i - 2]) / b;
    }
    let ends = |g: &dyn Fn(usize) -> f64, sign: f64| {
        let s = [g(0), g(1), g(2), g(3), g(4)];
        (
            sign * (-25.0 * s[0] + 48.0 * s[1] - 36.0 * s[2] + 16.0 * s[3] - 3.0 * s[4]) / a,
            sign * (-3.0 * s[0] - 10.0 * s[1] + 18.0 * s[2] - 6.0 * s[3] + s[4]) / a,
            (35.0 * s[0] - 104.0 * s[1] + 114.0 * s[2] - 56.0 * s[3] + 11.0 * s[4]) / b,
            (11.0 * s[0] - 20.0 * s[1] + 6.0 * s[2] + 4.0 * s[3] - s[4]) / b,
        )
    };
    let l = ends(&|k| f[k], 1.0);
    let r = ends(&|k| f[n - 1 - k], -1.0);
    (d1[0], d1[1], d2[0], d2[1]) = l;
    (d1[n - 1], d1[n - 2], d2[n - 1], d2[n - 2]) = r;
    (d1, d2)
}

/// Fewest samples a motion may have: the five-point differences need five.
pub const MIN_ROWS: usize = 5;
/// Most samples a motion may have: a bound on the memory a file can ask for.
pub const MAX_ROWS: usize = 1_000_000;

/// Shortest time step (s): 1 MHz, far past any motion capture. Below it the
/// finite differences divide by nearly nothing (issue 19: steps of 1e-300 s gave
/// infinite torques and exit code 0).
pub const MIN_STEP: f64 = 1e-6;

/// Largest |time| (s).
pub const MAX_TIME: f64 = 1e6;

/// Largest |q| of a revolute joint (rad), |q̇| (rad/s) and |q̈| (rad/s²) given in
/// the file; a prismatic joint's position is bounded by [`MAX_SLIDE`] (m).
pub const MAX_ANGLE: f64 = std::f64::consts::TAU;
/// Largest |q̇| given in the file (rad/s, or m/s for a prismatic joint).
pub const MAX_SPEED: f64 = 1e3;
/// Largest |q̈| given in the file (rad/s², or m/s² for a prismatic joint).
pub const MAX_ACCELERATION: f64 = 1e6;
/// Largest |q| of a prismatic joint (m).
pub const MAX_SLIDE: f64 = 10.0;

/// Inverse dynamics of every row of `motion`; `origin` names the file in errors,
/// whose lines are taken as the header's line 1 and one row per line after it.
pub fn inverse_dynamics(human: &Human, motion: &Table, origin: &str) -> Result<Table> {
    let lines: Vec<usize> = (0..motion.rows.len()).map(|i| i + 2).collect();
    inverse_dynamics_at(human, motion, &lines, origin)
}

/// [`inverse_dynamics`] with the file line of every row (from
/// [`crate::io::csv::parse_motion`]), so that an error names `file:line: column`.
pub fn inverse_dynamics_at(
    human: &Human,
    motion: &Table,
    lines: &[usize],
    origin: &str,
) -> Result<Table> {
    let model = &human.model;
    let names = model.joint_names();
    let n = model.nq;
    let time = motion
        .column("time")
        .ok_or_else(|| Error::input(origin, "missing column `time`"))?;
    let rows = time.len();
    let mut q = Vec::with_capacity(n);
    for j in &names {
        q.push(motion.column(&format!("q_{j}")).ok_or_else(|| {
            Error::input(
                origin,
                format!(
                    "missing column `q_{j}` (the model's joints are {})",
                    names.join(", ")
                ),
            )
        })?);
    }
    if !(MIN_ROWS..=MAX_ROWS).contains(&rows) {
        return Err(Error::input(
            origin,
            format!("{rows} rows: between {MIN_ROWS} and {MAX_ROWS} samples are needed"),
        ));
    }
    let line = |i: usize| lines.get(i).copied().unwrap_or(i + 2);
    check_time(&time, origin, &line)?;
    check_ranges(human, motion, origin, &line)?;
    let h = (time[rows - 1] - time[0]) / (rows - 1) as f64;
    let mut qd = Vec::with_capacity(n);
    let mut qdd = Vec::with_capacity(n);
    for (k, j) in names.iter().enumerate() {
        let given_v = motion.column(&format!("qd_{j}"));
        let given_a = motion.column(&format!("qdd_{j}"));
        if (given_v.is_none() || given_a.is_none())
            && let Some(i) =
                (1..rows).find(|&i| ((time[i] - time[i - 1]) - h).abs() > 1e-6 * h.max(1e-9))
        {
            return Err(Error::input(
                format!("{origin}:{}: time", line(i)),
                format!(
                    "time steps are not uniform: differentiating `q_{j}` needs a uniform grid (or give `qd_{j}` and `qdd_{j}`)"
                ),
            ));
        }
        let (d1, d2) = differentiate(&q[k], h);
        qd.push(given_v.unwrap_or(d1));
        qdd.push(given_a.unwrap_or(d2));
    }
    let mut cols = vec!["time".to_string()];
    cols.extend(names.iter().map(|j| format!("tau_{j}")));
    for j in &names {
        cols.push(format!("rx_{j}"));
        cols.push(format!("ry_{j}"));
    }
    cols.extend(["com_x", "com_y", "grf_x", "grf_y", "zmp_x"].map(String::from));
    let mut out = Table::new(cols);
    let mut data = Data::new(model);
    let (mut qs, mut vs, mut as_) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for r in 0..rows {
        for k in 0..n {
            qs[k] = q[k][r];
            vs[k] = qd[k][r];
            as_[k] = qdd[k][r];
        }
        let tau = dynamics::rnea(model, &mut data, &qs, &vs, &as_).to_vec();
        let mut row = vec![time[r]];
        row.extend(tau);
        for k in 0..n {
            let w = dynamics::joint_wrench(model, &data, model.body_of_coordinate(k));
            row.push(w.fx);
            row.push(w.fy);
        }
        let c = dynamics::center_of_mass(model, &data);
        let g = dynamics::ground_reaction(model, &data);
        let z = dynamics::zmp(model, &data, -human.foot.ankle_height).unwrap_or(f64::NAN);
        row.extend([c[0], c[1], g.fx, g.fy, z]);
        // the ZMP is undefined (NaN) with the feet unloaded; anything else that is
        // not finite is a failure, not a result
        if let Some(k) = row[..row.len() - 1].iter().position(|v| !v.is_finite()) {
            return Err(Error::Numerical(format!(
                "{origin}:{}: column `{}` of the result is {} (the motion's derivatives overflow): nothing written",
                line(r),
                out.columns[k],
                row[k]
            )));
        }
        out.rows.push(row);
    }
    Ok(out)
}

/// `time` finite, within [`MAX_TIME`], rising by at least [`MIN_STEP`].
fn check_time(time: &[f64], origin: &str, line: &dyn Fn(usize) -> usize) -> Result<()> {
    for (i, t) in time.iter().enumerate() {
        if !(t.abs() <= MAX_TIME) {
            return Err(Error::input(
                format!("{origin}:{}: time", line(i)),
                format!(
                    "{} is not between -{MAX_TIME:e} and {MAX_TIME:e} s",
                    crate::io::show(*t)
                ),
            ));
        }
        if i > 0 && !(time[i] > time[i - 1]) {
            return Err(Error::input(
                format!("{origin}:{}: time", line(i)),
                "column `time` must increase strictly",
            ));
        }
        if i > 0 && !(time[i] - time[i - 1] >= MIN_STEP) {
            return Err(Error::input(
                format!("{origin}:{}: time", line(i)),
                format!(
                    "a step of {:e} s from the previous row: at least {MIN_STEP:e} s",
                    time[i] - time[i - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// The given positions, speeds and accelerations within their ranges.
fn check_ranges(
    human: &Human,
    motion: &Table,
    origin: &str,
    line: &dyn Fn(usize) -> usize,
) -> Result<()> {
    let model = &human.model;
    for (k, j) in model.joint_names().iter().enumerate() {
        let slide =
            model.bodies[model.body_of_coordinate(k)].joint == crate::model::JointType::Prismatic;
        let (pos, unit) = if slide {
            (MAX_SLIDE, "m")
        } else {
            (MAX_ANGLE, "rad")
        };
        for (col, max, unit) in [
            (format!("q_{j}"), pos, unit.to_string()),
            (format!("qd_{j}"), MAX_SPEED, format!("{unit}/s")),
            (format!("qdd_{j}"), MAX_ACCELERATION, format!("{unit}/s^2")),
        ] {
            let Some(c) = motion.column_index(&col) else {
                continue;
            };
            if let Some(i) = motion.rows.iter().position(|r| !(r[c].abs() <= max)) {
                return Err(Error::input(
                    format!("{origin}:{}: {col}", line(i)),
                    format!(
                        "{} is not between -{max} and {max} {unit}",
                        crate::io::show(motion.rows[i][c])
                    ),
                ));
            }
        }
    }
    Ok(())
}
