//! Results people can look at: a self-contained `report.html` (animated stick
//! figure, snapshots, plots, summary), the same plots as SVG files, and OpenSim
//! model, motion and force files.
//!
//! A report is built from [`RunView`]s, each one run's summary, model, trajectory
//! and (for Monte Carlo) ensemble, either in memory after a run or read back from a
//! results folder, so `sitstand report DIR...` can overlay several runs.

mod html;
mod opensim;
mod osim;
mod plots;

pub use html::html;
pub use opensim::{
    COORDINATES, forces_sto, motion_mot, osim_coordinate, read_storage, sitstand_joint,
};
pub use osim::{Chair, model_osim};
pub use plots::{Plot, plots};

use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::read_text;
use crate::model::Model;
use crate::model::human::FootGeometry;
use serde_json::Value;
use std::path::Path;

/// One run, as a report sees it.
#[derive(Clone, Debug)]
pub struct RunView {
    pub label: String,
    pub summary: Value,
    /// Wall-clock times (`timing.json`), if known.
    pub timing: Option<Value>,
    pub model: Model,
    pub foot: Option<FootGeometry>,
    pub table: Table,
    /// True when the trajectory is that of a run that did not succeed.
    pub failed: bool,
    pub ensemble: Option<Table>,
}

impl RunView {
    /// Read a results folder written by `sitstand run`.
    pub fn load(dir: &Path) -> Result<RunView> {
        let json = |name: &str| -> Result<Value> {
            let p = dir.join(name);
            serde_json::from_str(&read_text(&p)?)
                .map_err(|e| Error::input(p.display().to_string(), format!("not JSON: {e}")))
        };
        let summary = json("summary.json")?;
        let model_json = json("model.json")?;
        let model = Model::from_json(&model_json, &dir.join("model.json").display().to_string())?;
        let foot = foot_from_json(&model_json["foot"]);
        let timing = json("timing.json").ok();
        let (good, bad) = (
            dir.join("trajectory.csv"),
            dir.join("trajectory.failed.csv"),
        );
        let (path, failed) = if good.exists() {
            (good, false)
        } else if bad.exists() {
            (bad, true)
        } else {
            return Err(Error::input(
                dir.display().to_string(),
                "no trajectory.csv or trajectory.failed.csv: nothing to show",
            ));
        };
        let table = Table::parse(&read_text(&path)?, &path.display().to_string())?;
        let ens = dir.join("ensemble.csv");
        let ensemble = if ens.exists() {
            Some(Table::parse(&read_text(&ens)?, &ens.display().to_string())?)
        } else {
            None
        };
        let label = summary["scenario"].as_str().unwrap_or("run").to_string();
        Ok(RunView {
            label,
            summary,
            timing,
            model,
            foot,
            table,
            failed,
            ensemble,
        })
    }

    pub fn status(&self) -> &str {
        self.summary["status"].as_str().unwrap_or("unknown")
    }

    pub fn succeeded(&self) -> bool {
        matches!(self.status(), "converged" | "completed") && !self.failed
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.table.columns.iter().position(|c| c == name)?;
        Some(self.table.rows.iter().map(|r| r[j]).collect())
    }
}

/// The `foot` object `model.json` carries.
pub fn foot_to_json(f: &FootGeometry) -> Value {
    serde_json::json!({"ankle_height_m": f.ankle_height, "heel_x_m": f.heel_x, "toe_x_m": f.toe_x})
}

fn foot_from_json(v: &Value) -> Option<FootGeometry> {
    Some(FootGeometry {
        ankle_height: v["ankle_height_m"].as_f64()?,
        heel_x: v["heel_x_m"].as_f64()?,
        toe_x: v["toe_x_m"].as_f64()?,
    })
}

/// The stick figure of one frame: a segment per moving body (joint to distal end),
/// the CoM, and the ZMP and the interaction force where the run has them.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Frame {
    pub t: f64,
    /// `[x0, y0, x1, y1]` per drawn body, in [`FigureGeometry::bodies`] order.
    pub segments: Vec<[f64; 4]>,
    pub com: [f64; 2],
    pub zmp: Option<f64>,
    /// `[x, y, fx, fy]`: where and what force acts.
    pub force: Option<[f64; 4]>,
}

/// What does not move: names of the drawn bodies, floor, foot, chair.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FigureGeometry {
    pub bodies: Vec<String>,
    pub floor_y: f64,
    /// Heel, toe (x) of the base of support.
    pub foot: Option<[f64; 2]>,
    /// Seat `[x_front, x_back, y_top]` under the start pose, if the run starts seated.
    pub chair: Option<[f64; 3]>,
}

/// The stick figure of every trajectory row.
pub fn frames(view: &RunView) -> Result<(FigureGeometry, Vec<Frame>)> {
    let m = &view.model;
    let names = m.joint_names();
    let cols: Option<Vec<usize>> = names
        .iter()
        .map(|j| {
            view.table
                .columns
                .iter()
                .position(|c| *c == format!("q_{j}"))
        })
        .collect();
    // a trajectory of another model (a 3D run): plots, but no planar stick figure
    let Some(cols) = cols else {
        let geometry = FigureGeometry {
            bodies: vec![],
            floor_y: 0.0,
            foot: None,
            chair: None,
        };
        return Ok((geometry, vec![]));
    };
    let drawn: Vec<usize> = (0..m.bodies.len())
        .filter(|&b| m.bodies[b].joint != crate::model::JointType::Fixed || view.foot.is_none())
        .collect();
    let find = |name: &str| view.table.columns.iter().position(|c| c == name);
    let zmp_col = find("zmp_x");
    let force_cols = match (
        find("assist_fx"),
        find("assist_fy"),
        find("assist_point_x"),
        find("assist_point_y"),
    ) {
        (Some(a), Some(b), Some(c), Some(d)) => Some((a, b, Some((c, d)))),
        _ => match (find("f_x"), find("f_y")) {
            // the orthosis's crutch force acts at the shoulder: the last body's end
            (Some(a), Some(b)) => Some((a, b, None)),
            _ => None,
        },
    };
    let last = m.bodies.len() - 1;
    let mut data = Data::new(m);
    let mut out = Vec::with_capacity(view.table.rows.len());
    let mut q = vec![0.0; m.nq];
    for row in &view.table.rows {
        for (k, c) in cols.iter().enumerate() {
            q[k] = row[*c];
        }
        if q.iter().any(|v| !v.is_finite()) {
            continue;
        }
        dynamics::forward_kinematics(m, &mut data, &q);
        let segments = drawn
            .iter()
            .map(|&b| {
                let o = dynamics::point_position(&data, b, [0.0, 0.0]);
                let e = dynamics::point_position(&data, b, [m.bodies[b].length, 0.0]);
                [o[0], o[1], e[0], e[1]]
            })
            .collect();
        let com = dynamics::center_of_mass(m, &data);
        let zmp = zmp_col.map(|c| row[c]).filter(|z| z.is_finite());
        let force = force_cols.map(|(a, b, at)| {
            let p = match at {
                Some((c, d)) => [row[c], row[d]],
                None => dynamics::point_position(&data, last, [m.bodies[last].length, 0.0]),
            };
            [p[0], p[1], row[a], row[b]]
        });
        out.push(Frame {
            t: row[0],
            segments,
            com,
            zmp,
            force,
        });
    }
    let floor_y = -view.foot.map_or(0.0, |f| f.ankle_height);
    // a chair under the start pose when the hips start low
    let chair = m.body("thigh").and_then(|thigh| {
        let first = out.first()?;
        let k = drawn.iter().position(|&b| b == thigh)?;
        let s = first.segments[k];
        let (hip_x, hip_y) = (s[2], s[3]);
        let knee_x = s[0];
        let standing = m
            .bodies
            .iter()
            .filter(|b| b.joint != crate::model::JointType::Fixed)
            .map(|b| b.length)
            .take(2)
            .sum::<f64>();
        (hip_y - floor_y < 0.8 * standing).then_some([
            knee_x.min(hip_x) + 0.05,
            hip_x.max(knee_x) + 0.15,
            hip_y - 0.06,
        ])
    });
    Ok((
        FigureGeometry {
            bodies: drawn.iter().map(|&b| m.bodies[b].name.clone()).collect(),
            floor_y,
            foot: view.foot.map(|f| [f.heel_x, f.toe_x]),
            chair,
        },
        out,
    ))
}
