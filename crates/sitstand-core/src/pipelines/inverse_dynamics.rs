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

/// Inverse dynamics of every row of `motion`; `origin` names the file in errors.
pub fn inverse_dynamics(human: &Human, motion: &Table, origin: &str) -> Result<Table> {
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
    if rows < 5 {
        return Err(Error::input(
            origin,
            format!("{rows} rows: at least 5 samples are needed"),
        ));
    }
    for i in 1..rows {
        if !(time[i] > time[i - 1]) {
            return Err(Error::input(
                format!("{origin}:{}", i + 2),
                "column `time` must increase strictly",
            ));
        }
    }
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
                format!("{origin}:{}", i + 2),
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
        out.rows.push(row);
    }
    Ok(out)
}
