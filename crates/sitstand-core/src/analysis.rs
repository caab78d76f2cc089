//! Comparing simulations with measurements.

use crate::error::{Error, Result};
use crate::io::csv::Table;

/// Seed 003's validation error (Sec. 3.4) of a simulated signal against a recorded one,
///
/// ```text
/// e_v = ∫ |v_exp(t) − v_sim(t)| dt / ∫ |v_exp,max − v_exp,min| dt,
/// ```
///
/// over the recorded time span, trapezoidal, with the simulation interpolated
/// linearly onto the recorded times (it must cover them). The denominator is the
/// recorded range times the span, so `e_v` is the mean absolute error as a fraction
/// of the recorded range.
pub fn validation_error(t_exp: &[f64], v_exp: &[f64], t_sim: &[f64], v_sim: &[f64]) -> Result<f64> {
    if t_exp.len() != v_exp.len()
        || t_sim.len() != v_sim.len()
        || t_exp.len() < 2
        || t_sim.len() < 2
    {
        return Err(Error::Numerical(
            "e_v needs at least two samples of each signal, with as many times as values".into(),
        ));
    }
    let increasing = |t: &[f64]| t.windows(2).all(|w| w[1] > w[0]);
    if !increasing(t_exp) || !increasing(t_sim) {
        return Err(Error::Numerical("e_v: times must increase strictly".into()));
    }
    let (t0, t1) = (t_exp[0], t_exp[t_exp.len() - 1]);
    if t_sim[0] > t0 + 1e-9 || t_sim[t_sim.len() - 1] < t1 - 1e-9 {
        return Err(Error::Numerical(format!(
            "e_v: the simulation covers [{}, {}] s, the recording [{t0}, {t1}] s",
            t_sim[0],
            t_sim[t_sim.len() - 1]
        )));
    }
    let mut j = 0;
    let interp = |t: f64, j: &mut usize| {
        while *j + 2 < t_sim.len() && t_sim[*j + 1] < t {
            *j += 1;
        }
        let (a, b) = (t_sim[*j], t_sim[*j + 1]);
        let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
        v_sim[*j] + s * (v_sim[*j + 1] - v_sim[*j])
    };
    let err: Vec<f64> = t_exp
        .iter()
        .zip(v_exp)
        .map(|(t, v)| (v - interp(*t, &mut j)).abs())
        .collect();
    let num: f64 = (1..t_exp.len())
        .map(|i| 0.5 * (err[i] + err[i - 1]) * (t_exp[i] - t_exp[i - 1]))
        .sum();
    let (lo, hi) = v_exp
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let den = (hi - lo) * (t1 - t0);
    if !(den > 0.0) {
        return Err(Error::Numerical(
            "e_v: the recorded signal is constant, its range is zero".into(),
        ));
    }
    Ok(num / den)
}

/// `e_v` for every column the two tables share (except `time`), or the named ones.
/// `rec_name` and `sim_name` (file names) locate the errors.
pub fn compare_tables(
    recorded: &Table,
    rec_name: &str,
    simulated: &Table,
    sim_name: &str,
    columns: Option<&[String]>,
) -> Result<Vec<(String, f64)>> {
    let col = |t: &Table, name: &str, which: &str| -> Result<Vec<f64>> {
        let j = t
            .columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| Error::input(which, format!("no column `{name}`")))?;
        Ok(t.rows.iter().map(|r| r[j]).collect())
    };
    let te = col(recorded, "time", rec_name)?;
    let ts = col(simulated, "time", sim_name)?;
    let names: Vec<String> = match columns {
        Some(c) => c.to_vec(),
        None => recorded
            .columns
            .iter()
            .filter(|c| *c != "time" && simulated.columns.contains(c))
            .cloned()
            .collect(),
    };
    if names.is_empty() {
        return Err(Error::input(
            sim_name,
            format!("shares no column besides `time` with {rec_name}"),
        ));
    }
    names
        .into_iter()
        .map(|n| {
            let e = validation_error(
                &te,
                &col(recorded, &n, rec_name)?,
                &ts,
                &col(simulated, &n, sim_name)?,
            )
            .map_err(|e| {
                Error::input(
                    format!("{rec_name} vs {sim_name}: column `{n}`"),
                    e.to_string()
                        .trim_start_matches("numerical failure: e_v: ")
                        .to_string(),
                )
            })?;
            Ok((n, e))
        })
        .collect()
}

/// How to bring a simulation into a recording's frame before comparing them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Alignment {
    /// Compare on normalised time `s = (t − t₀)/(t_end − t₀)` of each table.
    pub normalise_time: bool,
    /// Negate the simulation's x columns (`*_x`, `*_vx`, `*_ax`): sitstand's
    /// people face −x, most labs' face +x.
    pub mirror_x: bool,
    /// Add to the simulation's `*_x` and `*_y` position columns (m; not the
    /// ground reaction's `grf_x`, `grf_y`), after mirroring.
    pub shift: [f64; 2],
    /// Instead of `shift`, shift by what makes the simulation's `com_x`, `com_y`
    /// start where the recording's do.
    pub align_start: bool,
}

fn normalise_time(t: &mut Table) -> Result<()> {
    let j = t
        .column_index("time")
        .ok_or_else(|| Error::Numerical("no `time` column to normalise".into()))?;
    let (t0, t1) = match (t.rows.first(), t.rows.last()) {
        (Some(a), Some(b)) => (a[j], b[j]),
        _ => {
            return Err(Error::Numerical(
                "an empty table has no time to normalise".into(),
            ));
        }
    };
    if !(t1 > t0) {
        return Err(Error::Numerical(
            "time does not advance: nothing to normalise".into(),
        ));
    }
    for r in &mut t.rows {
        r[j] = (r[j] - t0) / (t1 - t0);
    }
    Ok(())
}

/// The recording and the simulation as [`Alignment`] says; the columns and
/// their meaning are kept, only their values move.
pub fn align(recorded: &Table, simulated: &Table, a: &Alignment) -> Result<(Table, Table)> {
    let (mut rec, mut sim) = (recorded.clone(), simulated.clone());
    if a.normalise_time {
        normalise_time(&mut rec)?;
        normalise_time(&mut sim)?;
    }
    let is_x = |c: &str| c.ends_with("_x") || c.ends_with("_vx") || c.ends_with("_ax");
    if a.mirror_x {
        for (j, c) in sim.columns.clone().iter().enumerate() {
            if is_x(c) {
                sim.rows.iter_mut().for_each(|r| r[j] = -r[j]);
            }
        }
    }
    let shift = if a.align_start {
        let first = |t: &Table, c: &str| {
            t.column_index(c)
                .and_then(|j| t.rows.first().map(|r| r[j]))
                .ok_or_else(|| {
                    Error::Numerical(format!("--align start needs a `{c}` column in both"))
                })
        };
        [
            first(&rec, "com_x")? - first(&sim, "com_x")?,
            first(&rec, "com_y")? - first(&sim, "com_y")?,
        ]
    } else {
        a.shift
    };
    for (j, c) in sim.columns.clone().iter().enumerate() {
        // positions only: the ground reaction's components end in _x, _y too
        if c.starts_with("grf") {
            continue;
        }
        let d = if c.ends_with("_x") {
            shift[0]
        } else if c.ends_with("_y") {
            shift[1]
        } else {
            continue;
        };
        sim.rows.iter_mut().for_each(|r| r[j] += d);
    }
    Ok((rec, sim))
}
