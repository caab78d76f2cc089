//! Results people can look at: a self-contained `report.html` (animated stick
//! figure, snapshots, plots, summary), the same plots as SVG files, and OpenSim
//! model, motion and force files.
//!
//! A report is built from [`RunView`]s, each one run's summary, model, trajectory
//! and (for Monte Carlo) ensemble, either in memory after a run or read back from a
//! results folder, so `sitstand report DIR...` can overlay several runs.

mod answer;
mod html;
mod osim;
mod plots;

pub use crate::io::opensim::{forces_sto, motion_mot, read_storage};
pub use answer::answer;
pub use html::{Criterion, ensemble_verdict, html};
pub use osim::{Chair, model_osim};
pub use plots::{Plot, plots};

/// A number rounded to five significant digits, for the report's embedded data
/// (JSON `null` for a value that is not finite).
pub(crate) fn round5(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    let k = 4 - x.abs().log10().floor() as i32;
    if k >= 0 {
        let p = 10f64.powi(k.min(22));
        (x * p).round() / p
    } else {
        let p = 10f64.powi((-k).min(22));
        (x / p).round() * p
    }
}

use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::foot_from_json;
pub use crate::io::foot_to_json;
use crate::io::read_text;
use crate::model::Model;
use crate::model::human::FootGeometry;
use crate::model::human3d::{FiveSegment3d, five_segment};
use serde_json::Value;
use std::path::Path;

/// One run, as a report sees it.
#[derive(Clone, Debug)]
pub struct RunView {
    /// The run's name in legends and titles: the scenario name of `summary.json`.
    pub label: String,
    /// `summary.json`: status, method, metrics, physics checks.
    pub summary: Value,
    /// Wall-clock times (`timing.json`), if known.
    pub timing: Option<Value>,
    /// The planar model of `model.json` (for a 3D run, the model written there;
    /// the report rebuilds its 3D chain from the subject in `summary.json`).
    pub model: Model,
    /// The foot under the ankle (m; the ankle above the floor, heel and toe x), if
    /// `model.json` has one; without it the floor is at the model's origin.
    pub foot: Option<FootGeometry>,
    /// The trajectory (`trajectory.csv`, or `trajectory.failed.csv`): `time` (s)
    /// first, then `q_<joint>` (rad or m), `qd_`, `tau_` and the run's other
    /// signals, SI units; `nan` where a value is undefined.
    pub table: Table,
    /// True when the trajectory is that of a run that did not succeed.
    pub failed: bool,
    /// A Monte Carlo study's `ensemble.csv`: `time` first, the number of `runs`
    /// defined there, then `<signal>_min`, `_median`, `_max` over the runs.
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
        // `nan` marks undefined values the run wrote itself (issue 19: 3 of the
        // shipped examples could not be re-reported)
        let table = Table::parse_results(&read_text(&path)?, &path.display().to_string())?;
        let ens = dir.join("ensemble.csv");
        let ensemble = if ens.exists() {
            Some(Table::parse_results(
                &read_text(&ens)?,
                &ens.display().to_string(),
            )?)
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

    /// The run's status as `summary.json` writes it (`converged`,
    /// `completed_with_warnings`, `failed`, …); `unknown` if it has none.
    pub fn status(&self) -> &str {
        self.summary["status"].as_str().unwrap_or("unknown")
    }

    /// Whether the run gave an answer: converged or completed (with or without
    /// failed physics checks), its trajectory not that of a failed run.
    pub fn succeeded(&self) -> bool {
        matches!(
            self.status(),
            "converged" | "completed" | "converged_with_warnings" | "completed_with_warnings"
        ) && !self.failed
    }

    /// The physics checks of `summary.checks` (none for a run written before them).
    pub fn checks(&self) -> &[Value] {
        self.summary["checks"]
            .as_array()
            .map_or(&[], |a| a.as_slice())
    }

    /// A trajectory column by name (`q_knee`, `com_x`, …), one value per row;
    /// `None` if the run has no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.table.columns.iter().position(|c| c == name)?;
        Some(self.table.rows.iter().map(|r| r[j]).collect())
    }
}

/// The stick figure of one frame: a segment per moving body (joint to distal end),
/// the CoM, and the ZMP and the interaction force where the run has them.
#[derive(Clone, Debug, serde::Serialize)]
pub(crate) struct Frame {
    /// Time (s).
    pub t: f64,
    /// `[x0, y0, x1, y1]` per drawn body, in [`FigureGeometry::bodies`] order.
    pub segments: Vec<[f64; 4]>,
    /// The whole-body centre of mass `[x, y]` (m, world frame: the origin at the
    /// root joint, the ankle; y up; the person facing −x).
    pub com: [f64; 2],
    /// The zero-moment point's x on the floor (m), where the run has it.
    pub zmp: Option<f64>,
    /// `[x, y, fx, fy]`: where and what force acts.
    pub force: Option<[f64; 4]>,
    /// `[x, y, fx, fy]`: the ground reaction on the body, at the ZMP on the floor.
    pub grf: Option<[f64; 4]>,
}

/// What does not move: names of the drawn bodies, floor, foot, chair.
#[derive(Clone, Debug, serde::Serialize)]
pub(crate) struct FigureGeometry {
    /// The drawn bodies' names, in the order of [`Frame::segments`]: the moving
    /// ones (the fixed foot is drawn from [`FigureGeometry::foot`] instead).
    pub bodies: Vec<String>,
    /// The floor's height in the world frame (m): minus the ankle height, 0
    /// without a foot.
    pub floor_y: f64,
    /// Heel, toe (x) of the base of support.
    pub foot: Option<[f64; 2]>,
    /// Seat `[x_front, x_back, y_top]` under the start pose, if the run starts seated.
    pub chair: Option<[f64; 3]>,
}

/// Where a trajectory holds what a stick figure draws: the joint angles in the
/// model's joint order, the ZMP (x on the floor), the interaction force with its
/// point of application (none: the end of the last body) and the ground reaction.
struct FrameColumns {
    q: Vec<usize>,
    zmp: Option<usize>,
    force: Option<ForceColumns>,
    grf: Option<(usize, usize)>,
}

/// The columns of an interaction force: its components `fx`, `fy` (N) and,
/// where the run writes it, its point of application `(x, y)` (m).
#[derive(Clone, Copy)]
struct ForceColumns {
    fx: usize,
    fy: usize,
    at: Option<(usize, usize)>,
}

impl FrameColumns {
    /// The columns of `view`'s trajectory; `None` when it lacks a `q_<joint>` of
    /// the model (a trajectory of another model, e.g. a 3D run).
    fn find(view: &RunView) -> Option<FrameColumns> {
        let find = |name: &str| view.table.columns.iter().position(|c| c == name);
        let q: Vec<usize> = view
            .model
            .joint_names()
            .iter()
            .map(|j| find(&format!("q_{j}")))
            .collect::<Option<_>>()?;
        let force = match (
            find("assist_fx"),
            find("assist_fy"),
            find("assist_point_x"),
            find("assist_point_y"),
        ) {
            (Some(fx), Some(fy), Some(x), Some(y)) => Some(ForceColumns {
                fx,
                fy,
                at: Some((x, y)),
            }),
            _ => match (find("f_x"), find("f_y")) {
                // the orthosis's crutch force acts at the shoulder: the last body's end
                (Some(fx), Some(fy)) => Some(ForceColumns { fx, fy, at: None }),
                _ => None,
            },
        };
        Some(FrameColumns {
            q,
            zmp: find("zmp_x"),
            force,
            grf: find("grf_x").zip(find("grf_y")),
        })
    }
}

/// The stick figure of one trajectory row whose joint angles `q` are finite: the
/// drawn bodies from the forward kinematics (`data`, updated), the CoM, and the
/// ZMP, ground reaction and interaction force where the row has them.
fn frame_at(
    m: &Model,
    data: &mut Data<f64>,
    drawn: &[usize],
    cols: &FrameColumns,
    floor_y: f64,
    row: &[f64],
    q: &[f64],
) -> Frame {
    dynamics::forward_kinematics(m, data, q);
    let data = &*data;
    let segments = drawn
        .iter()
        .map(|&b| {
            let o = dynamics::point_position(data, b, [0.0, 0.0]);
            let e = dynamics::point_position(data, b, [m.bodies[b].length, 0.0]);
            [o[0], o[1], e[0], e[1]]
        })
        .collect();
    let com = dynamics::center_of_mass(m, data);
    let zmp = cols.zmp.map(|c| row[c]).filter(|z| z.is_finite());
    let grf = match (zmp, cols.grf) {
        (Some(z), Some((a, b))) if row[a].is_finite() && row[b].is_finite() => {
            Some([z, floor_y, row[a], row[b]])
        }
        _ => None,
    };
    let last = m.bodies.len() - 1;
    let force = cols.force.map(|f| {
        let p = match f.at {
            Some((x, y)) => [row[x], row[y]],
            None => dynamics::point_position(data, last, [m.bodies[last].length, 0.0]),
        };
        [p[0], p[1], row[f.fx], row[f.fy]]
    });
    Frame {
        t: row[0],
        segments,
        com,
        zmp,
        force,
        grf,
    }
}

/// A chair under the start pose when the hips start low (below 80 % of the
/// standing height of the first two moving segments above the floor): seat
/// `[x_front, x_back, y_top]` from the first frame's thigh.
fn chair_under(
    m: &Model,
    drawn: &[usize],
    first: Option<&Frame>,
    floor_y: f64,
) -> Option<[f64; 3]> {
    let thigh = m.body("thigh")?;
    let first = first?;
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
}

/// The stick figure of every trajectory row (rows with an undefined joint angle
/// skipped; no frame at all for a trajectory of another model).
pub(crate) fn frames(view: &RunView) -> Result<(FigureGeometry, Vec<Frame>)> {
    let m = &view.model;
    // a trajectory of another model (a 3D run): plots, but no planar stick figure
    let Some(cols) = FrameColumns::find(view) else {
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
    let floor_y = -view.foot.map_or(0.0, |f| f.ankle_height);
    let mut data = Data::new(m);
    let mut out = Vec::with_capacity(view.table.rows.len());
    let mut q = vec![0.0; m.nq];
    for row in &view.table.rows {
        for (k, c) in cols.q.iter().enumerate() {
            q[k] = row[*c];
        }
        if q.iter().any(|v| !v.is_finite()) {
            continue;
        }
        out.push(frame_at(m, &mut data, &drawn, &cols, floor_y, row, &q));
    }
    let chair = chair_under(m, &drawn, out.first(), floor_y);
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

/// One instant of a 3D run: the eleven joint positions of the chain (the origin of
/// each coordinate's body, in the trajectory's coordinate order, so the three
/// revolutes of an ankle or a hip share a point), the left ankle (the chain's free
/// end), the top of the head-arms-trunk, and the forces at both ankles.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Frame3 {
    /// Time (s).
    pub t: f64,
    /// The origin of each coordinate's body `[x, y, z]` (m, world frame: y up,
    /// the person facing −x, the right leg at +z), in the trajectory's order.
    pub joints: Vec<[f64; 3]>,
    /// The left ankle, the chain's free end (m, world frame).
    pub left_ankle: [f64; 3],
    /// The top of the head-arms-trunk above the mid-hip (m, world frame; NaN if
    /// the chain has no `hat` body).
    pub head: [f64; 3],
    /// `[fx, fy, fz]` on the body at the right and the left ankle, where the run has them.
    pub right_force: Option<[f64; 3]>,
    /// `[fx, fy, fz]` (N) on the body at the left ankle, where the run has it.
    pub left_force: Option<[f64; 3]>,
}

/// The five-segment chain of a 3D run, rebuilt from its subject (the mass and
/// stature `summary.json` records; seed 001's chain is male).
pub(crate) fn chain3d(view: &RunView) -> Option<FiveSegment3d> {
    let s = &view.summary["metrics"]["subject"];
    let (mass, height) = (s["mass_kg"].as_f64()?, s["height_m"].as_f64()?);
    five_segment(mass, height, crate::model::anthropometry::Sex::Male).ok()
}

/// The 3D stick figure of every row of a `3d` trajectory (none for another run;
/// `standing3d` is the method's name in results written before the scene).
pub fn frames3d(view: &RunView) -> Vec<Frame3> {
    use crate::spatial3d::{Data3, forward_kinematics, point_position};
    if !matches!(view.summary["method"].as_str(), Some("3d" | "standing3d")) {
        return vec![];
    }
    let Some(chain) = chain3d(view) else {
        return vec![];
    };
    let find = |name: &str| view.table.columns.iter().position(|c| c == name);
    let cols: Option<Vec<usize>> = chain
        .coordinates
        .iter()
        .map(|c| find(&format!("q_{c}")))
        .collect();
    let Some(cols) = cols else {
        return vec![];
    };
    if cols.len() != chain.model.bodies.len() {
        return vec![];
    }
    let force = |side: &str| -> Option<[usize; 3]> {
        Some([
            find(&format!("{side}_fx"))?,
            find(&format!("{side}_fy"))?,
            find(&format!("{side}_fz"))?,
        ])
    };
    let (right, left) = (force("right"), force("left"));
    let pick = |row: &[f64], c: Option<[usize; 3]>| {
        c.map(|c| c.map(|j| row[j]))
            .filter(|f| f.iter().all(|v| v.is_finite()))
    };
    let hat = chain.model.bodies.iter().position(|b| b.name == "trunk");
    let mut d = Data3::<f64>::new(&chain.model);
    let mut q = vec![0.0; cols.len()];
    let mut out = Vec::with_capacity(view.table.rows.len());
    for row in &view.table.rows {
        for (k, c) in cols.iter().enumerate() {
            q[k] = row[*c];
        }
        if q.iter().any(|v| !v.is_finite()) {
            continue;
        }
        forward_kinematics(&chain.model, &mut d, &q);
        let joints = (0..q.len())
            .map(|b| point_position(&d, b, [0.0; 3]))
            .collect();
        // the HAT's frame is at the right hip: its top above the mid-hip, twice its CoM height
        let head = hat.map_or([f64::NAN; 3], |h| {
            let c = chain.model.bodies[h].com;
            point_position(&d, h, [0.0, 2.0 * c[1], -chain.half_hip_width])
        });
        out.push(Frame3 {
            t: row[0],
            joints,
            left_ankle: point_position(&d, chain.left_shank, chain.left_ankle),
            head,
            right_force: pick(row, right),
            left_force: pick(row, left),
        });
    }
    out
}
