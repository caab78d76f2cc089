//! The recorded trials of a fit (studies::ioc): simple CSV recordings in the
//! model's frame, a directory in the STS_SB layout (data frame, one subject per
//! trial, the chair placed as `validate` places it), or synthetic recordings
//! the model makes with known weights.

use super::ioc::{Target, Trial};
use crate::error::{Error, Result};
use crate::io::scenario::{FitSpec, Horizon, Method, Scenario};
use crate::solvers::ddp::OptimalControlProblem;
use crate::strategies::continuation::{get_weight, set_weight};
use rand::{RngExt, SeedableRng};
use std::path::{Path, PathBuf};

/// A recording on its own time axis (model frame).
#[derive(Clone, Debug)]
pub(crate) struct Recording {
    pub source: String,
    pub time: Vec<f64>,
    pub com: Option<Vec<[f64; 2]>>,
    pub angles: Option<Vec<Vec<f64>>>,
}

/// `v` at `t` on the increasing grid `grid`, linearly interpolated.
fn interp(grid: &[f64], v: &[f64], t: f64) -> f64 {
    let j = grid.partition_point(|g| *g <= t).clamp(1, grid.len() - 1);
    let (a, b) = (grid[j - 1], grid[j]);
    let w = ((t - a) / (b - a)).clamp(0.0, 1.0);
    v[j - 1] + w * (v[j] - v[j - 1])
}

impl Recording {
    /// The recording over `[t0, t0 + duration]` on `m` samples of normalised time.
    pub fn target(&self, duration: f64, m: usize) -> Target {
        let t0 = self.time[0];
        let s: Vec<f64> = (0..m).map(|i| i as f64 / (m - 1) as f64).collect();
        let at = |col: &dyn Fn(usize) -> f64, si: f64| {
            let v: Vec<f64> = (0..self.time.len()).map(col).collect();
            interp(&self.time, &v, t0 + si * duration)
        };
        let com = self.com.as_ref().map(|c| {
            s.iter()
                .map(|&si| [at(&|i| c[i][0], si), at(&|i| c[i][1], si)])
                .collect()
        });
        let angles = self.angles.as_ref().map(|a| {
            let nq = a[0].len();
            s.iter()
                .map(|&si| (0..nq).map(|q| at(&|i| a[i][q], si)).collect())
                .collect()
        });
        Target { s, com, angles }
    }
}

/// Reads a recording: a CSV with `time` (or `t`), and `com_x, com_y` and/or
/// `q_<joint>` columns (radians) in the model's frame (what `sitstand run`
/// writes). A NaN or a missing value is an error naming its line and column.
pub(crate) fn read_recording(path: &Path, joints: &[&str], spec: &FitSpec) -> Result<Recording> {
    let name = path.display().to_string();
    let text = crate::io::read_text(path)?;
    let (t, lines) = crate::io::csv::parse_motion(&text, &name, Some("csv"))?;
    let time = t
        .column("time")
        .or_else(|| t.column("t"))
        .ok_or_else(|| Error::input(format!("{name}:1"), "no column `time` (or `t`)"))?;
    if time.len() < 3 {
        return Err(Error::input(format!("{name}:1"), "needs at least 3 rows"));
    }
    if let Some(i) = (1..time.len()).find(|&i| !(time[i] > time[i - 1])) {
        return Err(Error::input(
            format!("{name}:{}: time", lines[i]),
            format!("{} does not increase", time[i]),
        ));
    }
    let com = if spec.com_weight > 0.0 {
        let (x, y) = (t.column("com_x"), t.column("com_y"));
        match (x, y) {
            (Some(x), Some(y)) => Some(x.iter().zip(&y).map(|(a, b)| [*a, *b]).collect()),
            _ => {
                return Err(Error::input(
                    format!("{name}:1"),
                    "no columns `com_x`, `com_y` (fit.com_weight > 0)",
                ));
            }
        }
    } else {
        None
    };
    let angles = if spec.angle_weight > 0.0 {
        let cols = joints
            .iter()
            .map(|j| {
                t.column(&format!("q_{j}")).ok_or_else(|| {
                    Error::input(
                        format!("{name}:1"),
                        format!("no column `q_{j}` (fit.angle_weight > 0)"),
                    )
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Some(
            (0..time.len())
                .map(|i| cols.iter().map(|c| c[i]).collect())
                .collect(),
        )
    } else {
        None
    };
    Ok(Recording {
        source: name,
        time,
        com,
        angles,
    })
}

/// The scenario with a fixed horizon of `duration` (rounded to its knot spacing).
fn with_horizon(sc: &Scenario, duration: f64) -> Scenario {
    let mut sc = sc.clone();
    if let Method::Ddp(d) = &sc.method {
        sc.task.horizon = Horizon::Fixed((duration / d.dt).round().max(1.0) * d.dt);
        sc.task.free_time = None;
    }
    sc
}

/// A trial from a scenario and a target over `duration`.
fn trial(name: String, sc: &Scenario, target: Target) -> Result<Trial> {
    let setup = crate::methods::ddp::setup(sc)?;
    let w_body = setup.body_weight;
    Ok(Trial {
        name,
        setup,
        target,
        w_body,
    })
}

/// The trials of recording files: each predicted by the scenario over the
/// scenario's fixed horizon (the recording must cover it) or, for
/// `horizon = "free"`, over the recording's duration.
pub(crate) fn file_trials(sc: &Scenario, files: &[PathBuf], spec: &FitSpec) -> Result<Vec<Trial>> {
    let joints = sc.human.model.joint_names();
    let d = sc
        .ddp()
        .ok_or_else(|| Error::input(sc.path.display().to_string(), "no [ddp] table"))?;
    let mut out = vec![];
    for f in files {
        let rec = read_recording(f, &joints, spec)?;
        let span = rec.time.last().copied().unwrap_or(0.0) - rec.time[0];
        let duration = match sc.task.horizon {
            Horizon::Fixed(h) => {
                if span < h - 0.5 * d.dt {
                    let text = crate::io::read_text(f)?;
                    let lines: Vec<&str> = text.lines().collect();
                    let last = lines
                        .iter()
                        .rposition(|l| !l.trim().is_empty())
                        .unwrap_or(0)
                        + 1;
                    return Err(Error::input(
                        format!("{}:{last}: time", rec.source),
                        format!(
                            "the recording lasts {span:.3} s, shorter than the horizon {h} s (task.horizon)"
                        ),
                    ));
                }
                h
            }
            Horizon::Free => span,
        };
        let sc1 = with_horizon(sc, duration);
        let name = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.push(trial(name, &sc1, rec.target(duration, spec.samples))?);
    }
    Ok(out)
}

/// One subject's trial of an STS_SB-layout directory: their body from mass,
/// height and sex, the chair placed so that the seated CoM starts at the
/// measured start (as `validate` does), the horizon their duration.
pub fn subject_trial(
    sc: &Scenario,
    sub: &super::validate::Subject,
    path: &super::validate::Path2,
    spec: &FitSpec,
) -> Result<Trial> {
    let sc1 = super::validate::subject_scenario(
        &with_horizon(sc, path.duration),
        sub,
        [path.x[0], path.y[0]],
        path.duration,
    )?;
    let foot = sc1.human.foot;
    // data frame → model frame: x_data = toe_x − x, y_data = y + ankle_height
    let rec = Recording {
        source: sub.id.clone(),
        time: path.s.iter().map(|s| s * path.duration).collect(),
        com: Some(
            path.x
                .iter()
                .zip(&path.y)
                .map(|(x, y)| [foot.toe_x - x, y - foot.ankle_height])
                .collect(),
        ),
        angles: None,
    };
    let duration = match sc1.ddp().map(|_| sc1.task.horizon) {
        Some(Horizon::Fixed(h)) => h,
        _ => path.duration,
    };
    trial(sub.id.clone(), &sc1, rec.target(duration, spec.samples))
}

/// The trials of an STS_SB-layout directory for the fit's strategy.
pub(crate) fn directory_trials(sc: &Scenario, dir: &Path, spec: &FitSpec) -> Result<Vec<Trial>> {
    let subjects = super::validate::read_subjects(dir)?;
    let mut out = vec![];
    for sub in &subjects {
        if let Some(p) = super::validate::read_path(dir, &sub.id, &spec.strategy)? {
            out.push(subject_trial(sc, sub, &p, spec)?);
        }
    }
    if out.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            format!("no `<subject>_{}.csv` trial", spec.strategy),
        ));
    }
    Ok(out)
}

/// A synthetic trial: the scenario solved with the weights `truth`, its CoM and
/// angles at the samples with seeded Gaussian noise; the problem is left at the
/// template's weights.
pub fn synthetic_trial(
    sc: &Scenario,
    spec: &FitSpec,
    truth: &[(String, f64)],
    noise: [f64; 2],
    seed: u64,
) -> Result<Trial> {
    let (mut t, _) = synthetic_trials(sc, spec, truth, &[noise], seed)?;
    Ok(t.remove(0))
}

/// Copies a trial (the setup has no `Clone`: its fields are copied).
pub fn copy_trial(t: &Trial) -> Trial {
    let s = &t.setup;
    Trial {
        name: t.name.clone(),
        setup: crate::strategies::Setup {
            problem: s.problem.clone(),
            x0: s.x0.clone(),
            u0: s.u0.clone(),
            q0: s.q0.clone(),
            stand: s.stand.clone(),
            body_weight: s.body_weight,
        },
        target: t.target.clone(),
        w_body: t.w_body,
    }
}

/// Synthetic trials of one true weight set from one solve: one per noise
/// level (`[CoM m, angle rad]`, the same seed for each), and the optimal
/// controls at the truth (a warm start that is already the optimum there).
pub(crate) fn synthetic_trials(
    sc: &Scenario,
    spec: &FitSpec,
    truth: &[(String, f64)],
    noises: &[[f64; 2]],
    seed: u64,
) -> Result<(Vec<Trial>, Vec<f64>)> {
    let mut t = trial(
        format!("synthetic_{seed}"),
        sc,
        Target {
            s: vec![],
            com: None,
            angles: None,
        },
    )?;
    let template: Vec<(String, f64)> = truth
        .iter()
        .map(|(n, _)| {
            (
                n.clone(),
                get_weight(&t.setup.problem, n, t.w_body).unwrap_or(f64::NAN),
            )
        })
        .collect();
    for (n, v) in truth {
        set_weight(&mut t.setup.problem, n, *v, t.w_body);
    }
    let settings = crate::strategies::continuation::lower_settings(&crate::methods::ddp::settings(
        sc.ddp().expect("ddp"),
    ));
    // the recording is the optimum the fit's lower level reaches (solve, then
    // polish), so that the true weights give a zero residual without noise
    let (sol, _) = crate::strategies::continuation::lower_solve(
        &t.setup.problem,
        &t.setup.x0,
        &t.setup.u0,
        &settings,
    )
    .map_err(|e| Error::Numerical(format!("the synthetic recording's solve failed: {e}")))?;
    let p = &t.setup.problem;
    let (nx, nq, n) = (p.state_dim(), p.nq(), p.knots());
    let mut s = p.scratch::<f64>();
    let time: Vec<f64> = (0..=n).map(|k| k as f64 * p.dt).collect();
    let rec = Recording {
        source: t.name.clone(),
        com: Some(
            (0..=n)
                .map(|k| p.com(&mut s, &sol.x[k * nx..k * nx + nq]))
                .collect(),
        ),
        angles: Some(
            (0..=n)
                .map(|k| sol.x[k * nx..k * nx + nq].to_vec())
                .collect(),
        ),
        time,
    };
    let duration = n as f64 * p.dt;
    let clean = rec.target(duration, spec.samples);
    for (n, v) in &template {
        set_weight(&mut t.setup.problem, n, *v, t.w_body);
    }
    let trials = noises
        .iter()
        .map(|noise| {
            let mut c = copy_trial(&t);
            c.target = noisy_target(&clean, spec, *noise, seed);
            c
        })
        .collect();
    Ok((trials, sol.u))
}

/// `clean` with seeded Gaussian noise (m on the CoM, rad on the angles) on
/// every sample but the start (an input of the problem, not data), the kinds
/// of data the fit does not weigh dropped.
fn noisy_target(clean: &Target, spec: &FitSpec, noise: [f64; 2], seed: u64) -> Target {
    let mut target = clean.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Box-Muller: two uniforms, one standard normal
    let mut gauss = |sd: f64| {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    if let Some(c) = &mut target.com {
        for v in c.iter_mut().skip(1) {
            v[0] += gauss(noise[0]);
            v[1] += gauss(noise[0]);
        }
    }
    if let Some(a) = &mut target.angles {
        for v in a.iter_mut().skip(1) {
            v.iter_mut().for_each(|q| *q += gauss(noise[1]));
        }
    }
    if spec.com_weight == 0.0 {
        target.com = None;
    }
    if spec.angle_weight == 0.0 {
        target.angles = None;
    }
    target
}
