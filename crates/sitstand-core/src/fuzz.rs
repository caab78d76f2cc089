//! The properties every input must keep, as functions the fuzzers call: the
//! cargo-fuzz targets in `fuzz/` feed them libFuzzer's bytes, and the seeded
//! mutation test (`tests/fuzz_scenarios.rs`) feeds them mutated shipped examples.
//! Each returns `Err(finding)` when the property fails; a panic inside is a
//! finding too (the fuzzers catch it).
//!
//! The properties (issue 19):
//! - a scenario either loads, or fails with one line `file:line: field: what`;
//! - a motion either reads, or fails with an error that starts with `file`;
//! - what loads and is solved (where a solve is cheap) either succeeds with
//!   finite numbers or ends with a status that says it did not succeed;
//! - inverse dynamics of a motion that reads gives finite torques or an error.

use crate::error::Error;
use crate::io::csv::{Table, parse_motion};
use crate::io::scenario::{Method, Scenario};
use std::path::Path;

/// The file name the targets give their input, as errors must name it.
pub const SCENARIO_FILE: &str = "fuzz.toml";

/// What a scenario input came to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Refused at load with a located error.
    Refused,
    /// Loaded; not solved (too costly for a fuzz case, or `solve` was false).
    Loaded,
    /// Loaded and solved; the run succeeded with finite numbers.
    Solved,
    /// Loaded and solved; the run reported that it did not succeed.
    Unsuccessful,
}

/// Whether `e` reads `file:line: field: what` for `file`.
pub fn located(e: &Error, file: &str) -> bool {
    let Error::Input { place, msg } = e else {
        return false;
    };
    let Some(rest) = place.strip_prefix(file).and_then(|r| r.strip_prefix(':')) else {
        return false;
    };
    let Some((line, field)) = rest.split_once(": ") else {
        return false;
    };
    line.parse::<usize>().is_ok_and(|l| l >= 1)
        && !field.trim().is_empty()
        && !msg.trim().is_empty()
        && !e.to_string().contains('\n')
}

/// Load `src` as a scenario; with `solve`, run it when that is cheap (a short
/// simulation, a small DDP with its iterations capped), and check the result.
pub fn scenario(src: &str, solve: bool) -> Result<Outcome, String> {
    // what only a built problem can refuse is refused by the method's check,
    // before any solve, located like a parse error
    let parsed = Scenario::parse(src, Path::new(SCENARIO_FILE))
        .and_then(|sc| crate::pipelines::check(&sc).map(|_| sc));
    let sc = match parsed {
        Ok(sc) => sc,
        Err(e) if located(&e, SCENARIO_FILE) => return Ok(Outcome::Refused),
        Err(e) => {
            return Err(format!(
                "an error not of the form file:line: field: what: {e}"
            ));
        }
    };
    let Some(sc) = solve.then(|| cheap(sc)).flatten() else {
        return Ok(Outcome::Loaded);
    };
    let r = crate::pipelines::run(&sc).map_err(|e| format!("loaded, then the run failed: {e}"))?;
    if !r.summary.status.is_success() {
        return Ok(Outcome::Unsuccessful);
    }
    if let Some(o) = r.summary.objective
        && !o.is_finite()
    {
        return Err(format!("success with objective {o}"));
    }
    let Some(t) = &r.trajectory else {
        return Err("success without a trajectory".into());
    };
    finite_motion_columns(t).map_err(|e| format!("success with {e}"))?;
    Ok(Outcome::Solved)
}

/// The scenario with its work bounded for a fuzz case, if it is cheap to solve.
fn cheap(mut sc: Scenario) -> Option<Scenario> {
    let task = sc.task.clone();
    match &mut sc.method {
        Method::Simulate(s) => (s.duration / s.dt <= 5000.0).then_some(sc),
        Method::Ddp(s) => {
            s.max_iterations = s.max_iterations.min(20);
            let knots = match (task.horizon, &task.free_time) {
                (crate::io::scenario::Horizon::Fixed(t), _) => t / s.dt,
                (_, Some(f)) => f.knots as f64,
                _ => f64::INFINITY,
            };
            // a free time is several solves, and so is a fitted preset (a
            // continuation of ten from its Table 2 column): not cheap
            use crate::io::scenario::WeightPreset as W;
            let table2 = matches!(
                task.weights,
                W::Healthy | W::UnassistedElderly | W::AssistedElderly
            );
            (knots <= 200.0 && s.assist.is_none() && task.free_time.is_none() && table2)
                .then_some(sc)
        }
        Method::Controller(s) => {
            if let Some(mc) = &mut s.monte_carlo {
                mc.runs = mc.runs.min(2);
            }
            (s.duration.unwrap_or(s.tf) / s.dt <= 20_000.0).then_some(sc)
        }
        Method::Direct(s) => {
            s.starts = 1;
            s.max_iterations = s.max_iterations.min(5);
            (s.grid_points <= 100 && s.control_points <= 12).then_some(sc)
        }
        Method::Standing3d(s) => {
            s.max_iterations = s.max_iterations.min(3);
            (s.grid_points <= 40 && s.control_points <= 10).then_some(sc)
        }
    }
}

/// `time` and every `q_`, `qd_`, `tau_` column finite and not empty.
fn finite_motion_columns(t: &Table) -> Result<(), String> {
    if t.rows.is_empty() {
        return Err("no rows".into());
    }
    for (k, c) in t.columns.iter().enumerate() {
        let motion = c == "time" || ["q_", "qd_", "tau_"].iter().any(|p| c.starts_with(p));
        if motion && let Some(r) = t.rows.iter().position(|r| !r[k].is_finite()) {
            return Err(format!("column `{c}` = {} at row {r}", t.rows[r][k]));
        }
    }
    Ok(())
}

/// Read `text` as a motion file named `origin` (`ext` its extension) and, if it
/// reads, take its inverse dynamics on seed 002's three-link model and compare it
/// with itself.
pub fn motion(text: &str, origin: &str, ext: Option<&str>) -> Result<Outcome, String> {
    let starts = |e: &Error| e.to_string().starts_with(origin);
    let (table, lines) = match parse_motion(text, origin, ext) {
        Ok(x) => x,
        Err(e) if starts(&e) => return Ok(Outcome::Refused),
        Err(e) => return Err(format!("an error that does not name the file: {e}")),
    };
    if lines.len() != table.rows.len() {
        return Err(format!(
            "{} rows but {} row lines",
            table.rows.len(),
            lines.len()
        ));
    }
    let human = crate::model::presets::by_name("narvaez2017").map_err(|e| e.to_string())?;
    let out =
        match crate::studies::inverse_dynamics::inverse_dynamics_at(&human, &table, &lines, origin)
        {
            Ok(out) => out,
            Err(e @ (Error::Input { .. } | Error::Numerical(_)))
                if starts(&e) || e.to_string().contains(origin) =>
            {
                return Ok(Outcome::Refused);
            }
            Err(e) => {
                return Err(format!(
                    "inverse dynamics: an error that does not name the file: {e}"
                ));
            }
        };
    finite_motion_columns(&out).map_err(|e| format!("inverse dynamics gave {e}"))?;
    if let Ok(ev) = crate::analysis::compare_tables(&table, origin, &table, origin, None)
        && let Some((c, e)) = ev.iter().find(|(_, e)| !e.is_finite())
    {
        return Err(format!("compare of the motion with itself: e_v({c}) = {e}"));
    }
    Ok(Outcome::Solved)
}
