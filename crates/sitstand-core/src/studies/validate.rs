//! Predictions against measured people: a template scenario run for every
//! subject of a dataset in the format of Holmes et al.'s STS_SB
//! (`subjects.csv`: subject, height_m, mass_kg, sex; `subjectK_S.csv`: time,
//! s_norm, com_x, com_y, com_vx, com_vy, …; docs/validation.md).
//!
//! Each subject is built from mass, height and sex alone (de Leva,
//! `three_link_foot`); the chair is placed so that the seated centre of mass
//! starts where the subject's measured one does (the measured start is an
//! input, as in seed 003); a fixed-horizon template takes the measured mean
//! duration. Everything after the start is predicted.
//!
//! Frames: the data's x points forward from the toes, y up from the floor;
//! sitstand's origin is the ankle with the person facing −x, so
//! `x_data = toe_x − x`, `y_data = y + ankle_height`.

use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::scenario::{ChairSpec, Horizon, Method, Scenario};
use crate::model::anthropometry::Sex;
use crate::model::human::{self, SegmentSet};
use crate::outcome::{Progress, Status};
use rayon::prelude::*;
use std::path::Path;

/// One measured subject.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    /// The subject's id in the data set.
    pub id: String,
    /// Body height (m).
    pub height: f64,
    /// Body mass (kg).
    pub mass: f64,
    /// Sex, which selects the anthropometric table.
    pub sex: Sex,
}

/// A measured CoM path on normalised time (data frame).
#[derive(Clone, Debug)]
pub struct Path2 {
    /// Normalised time of each sample, from 0 (start) to 1 (end of the rise).
    pub s: Vec<f64>,
    /// CoM x per sample (m).
    pub x: Vec<f64>,
    /// CoM y per sample (m).
    pub y: Vec<f64>,
    /// CoM x velocity per sample (m/s).
    pub vx: Vec<f64>,
    /// CoM y velocity per sample (m/s).
    pub vy: Vec<f64>,
    /// The movement's duration (s).
    pub duration: f64,
}

/// Reads `subjects.csv`.
pub fn read_subjects(dir: &Path) -> Result<Vec<Subject>> {
    let path = dir.join("subjects.csv");
    let text = crate::io::read_text(&path)?;
    let name = path.display().to_string();
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let head = rd
        .headers()
        .map_err(|e| Error::input(&name, e.to_string()))?
        .clone();
    let col = |c: &str| {
        head.iter()
            .position(|h| h == c)
            .ok_or_else(|| Error::input(format!("{name}:1"), format!("no column `{c}`")))
    };
    let (ci, ch, cm, cs) = (
        col("subject")?,
        col("height_m")?,
        col("mass_kg")?,
        col("sex")?,
    );
    let mut out = vec![];
    for (i, rec) in rd.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| Error::input(format!("{name}:{line}"), e.to_string()))?;
        let num = |j: usize, what: &str| -> Result<f64> {
            rec.get(j)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    Error::input(format!("{name}:{line}: {what}"), "not a positive number")
                })
        };
        let sex = match rec.get(cs).unwrap_or("") {
            "M" | "m" | "male" => Sex::Male,
            "F" | "f" | "female" => Sex::Female,
            other => {
                return Err(Error::input(
                    format!("{name}:{line}: sex"),
                    format!("`{other}` is not M or F"),
                ));
            }
        };
        out.push(Subject {
            id: rec.get(ci).unwrap_or("").to_string(),
            height: num(ch, "height_m")?,
            mass: num(cm, "mass_kg")?,
            sex,
        });
    }
    Ok(out)
}

/// Reads `<id>_<strategy>.csv`; `None` when the file is absent.
pub fn read_path(dir: &Path, id: &str, strategy: &str) -> Result<Option<Path2>> {
    let path = dir.join(format!("{id}_{strategy}.csv"));
    if !path.exists() {
        return Ok(None);
    }
    let t = Table::parse(&crate::io::read_text(&path)?, &path.display().to_string())?;
    let name = path.display().to_string();
    let col = |c: &str| {
        t.column(c)
            .ok_or_else(|| Error::input(&name, format!("no column `{c}`")))
    };
    let time = col("time")?;
    let duration = time.last().copied().unwrap_or(0.0) - time[0];
    if !(duration > 0.0) || time.len() < 3 {
        return Err(Error::input(
            &name,
            "needs at least 3 rows of increasing time",
        ));
    }
    Ok(Some(Path2 {
        s: time.iter().map(|t| (t - time[0]) / duration).collect(),
        x: col("com_x")?,
        y: col("com_y")?,
        vx: col("com_vx")?,
        vy: col("com_vy")?,
        duration,
    }))
}

/// `v` sampled at `s`, linearly interpolated on the grid `grid`.
fn resample(grid: &[f64], v: &[f64], s: &[f64]) -> Vec<f64> {
    let mut j = 0;
    s.iter()
        .map(|&t| {
            while j + 2 < grid.len() && grid[j + 1] < t {
                j += 1;
            }
            let (a, b) = (grid[j], grid[j + 1]);
            let w = ((t - a) / (b - a)).clamp(0.0, 1.0);
            v[j] + w * (v[j + 1] - v[j])
        })
        .collect()
}

impl Path2 {
    /// The path on `n` equal steps of normalised time.
    pub fn on(&self, n: usize) -> Path2 {
        let s: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
        Path2 {
            x: resample(&self.s, &self.x, &s),
            y: resample(&self.s, &self.y, &s),
            vx: resample(&self.s, &self.vx, &s),
            vy: resample(&self.s, &self.vy, &s),
            s,
            duration: self.duration,
        }
    }

    /// Forward CoM travel (m).
    pub fn excursion(&self) -> f64 {
        self.x[self.x.len() - 1] - self.x[0]
    }

    /// The first normalised time at which the CoM has risen `share` of its rise.
    pub fn rise_time(&self, share: f64) -> f64 {
        let (y0, y1) = (self.y[0], self.y[self.y.len() - 1]);
        let level = y0 + share * (y1 - y0);
        self.s
            .iter()
            .zip(&self.y)
            .find(|(_, y)| **y >= level)
            .map_or(1.0, |(s, _)| *s)
    }

    /// The share of the forward travel done when the CoM has risen 10 % of its
    /// rise: near 1 leans first, near 0 rises first.
    pub fn lean_first(&self) -> f64 {
        let s10 = self.rise_time(0.1);
        let x10 = resample(&self.s, &self.x, &[s10])[0];
        (x10 - self.x[0]) / self.excursion()
    }

    /// Normalised time of the peak forward CoM speed (the data's seat-off proxy).
    pub fn peak_forward_speed(&self) -> f64 {
        let i = (0..self.vx.len())
            .max_by(|a, b| self.vx[*a].total_cmp(&self.vx[*b]))
            .unwrap_or(0);
        self.s[i]
    }
}

/// RMS distance (m) between two paths on the same grid.
fn rms(a: &Path2, b: &Path2) -> f64 {
    let n = a.x.len() as f64;
    (a.x.iter()
        .zip(&b.x)
        .zip(a.y.iter().zip(&b.y))
        .map(|((ax, bx), (ay, by))| (ax - bx).powi(2) + (ay - by).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

/// The template with this subject's body and a chair that seats the CoM at
/// `start` (data frame): Newton on (seat height, front) with a finite-difference
/// Jacobian, clamped to a plausible chair (0.3-0.7 m high, front 0.01-0.4 m),
/// then on (seat height, seated trunk lean within -0.2..0.6 rad) for what the
/// foot placement could not reach.
pub(crate) fn subject_scenario(
    template: &Scenario,
    sub: &Subject,
    start: [f64; 2],
    duration: f64,
) -> Result<Scenario> {
    let mut sc = template.clone();
    sc.name = format!("{}_{}", template.name, sub.id);
    sc.human = human::build(sub.mass, sub.height, sub.sex, SegmentSet::ThreeLinkFoot)?;
    if let Method::Ddp(d) = &sc.method
        && let Horizon::Fixed(_) = sc.task.horizon
    {
        sc.task.horizon = Horizon::Fixed((duration / d.dt).round() * d.dt);
    }
    let base = sc.chair.clone().ok_or_else(|| {
        Error::input(
            template.path.display().to_string(),
            "validate needs a template with a [chair]",
        )
    })?;
    let foot = sc.human.foot;
    let seated = |c: &ChairSpec| -> Result<[f64; 2]> {
        let mut s2 = sc.clone();
        s2.chair = Some(c.clone());
        let st = crate::methods::ddp::setup(&s2)?;
        let mut scratch = crate::solvers::ddp::OptimalControlProblem::scratch::<f64>(&st.problem);
        let c = st.problem.com(&mut scratch, &st.q0);
        Ok([foot.toe_x - c[0], c[1] + foot.ankle_height])
    };
    // first the seat height and the foot placement; when the feet cannot come
    // nearer the seat, the seated trunk's lean moves the CoM the rest of the way
    let mut c = base.clone();
    type Knob = fn(&mut ChairSpec) -> &mut f64;
    let knobs: [(Knob, [f64; 2]); 2] = [
        (|c| &mut c.front, [0.01, 0.4]),
        (|c| &mut c.trunk_lean, [-0.2, 0.6]),
    ];
    for (knob, range) in knobs {
        for _ in 0..8 {
            let f = seated(&c)?;
            let r = [f[0] - start[0], f[1] - start[1]];
            if r[0].abs() < 1e-4 && r[1].abs() < 1e-4 {
                break;
            }
            let h = 1e-4;
            let mut ch = c.clone();
            ch.height += h;
            let fh = seated(&ch)?;
            let mut cf = c.clone();
            *knob(&mut cf) += h;
            let ff = seated(&cf)?;
            let j = [
                [(fh[0] - f[0]) / h, (ff[0] - f[0]) / h],
                [(fh[1] - f[1]) / h, (ff[1] - f[1]) / h],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !(det.abs() > 1e-12) {
                break;
            }
            let dh = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let dk = (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
            c.height = (c.height - dh).clamp(0.3, 0.7);
            let k = knob(&mut c);
            *k = (*k - dk).clamp(range[0], range[1]);
        }
    }
    sc.chair = Some(c);
    Ok(sc)
}

/// One subject and strategy, predicted and measured.
#[derive(Clone, Debug)]
pub struct Row {
    /// The subject's id.
    pub subject: String,
    /// The rising strategy of the measured trial.
    pub strategy: String,
    /// The prediction's run status.
    pub status: Status,
    /// RMS distance of the predicted CoM path from the measured one, on
    /// normalised time (m); NaN without a prediction.
    pub rms_m: f64,
    /// The same distance of the baseline, the mean of the other subjects'
    /// measured paths (m): what a prediction must beat.
    pub baseline_rms_m: f64,
    /// The validation error `e_v` of the CoM path, the mean of its x and y parts.
    pub e_v: f64,
    /// Forward CoM travel (m): predicted, measured.
    pub excursion: [f64; 2],
    /// Normalised time of half the rise: predicted, measured.
    pub half_rise: [f64; 2],
    /// Share of the forward travel done at 10 % of the rise: predicted, measured.
    pub lean_first: [f64; 2],
    /// Movement time (s): predicted, measured.
    pub duration: [f64; 2],
    /// The prediction's seat-off time (s), NaN without a seat.
    pub seat_off_s: f64,
    /// Time of the measured peak forward CoM speed (s), the data's seat-off proxy.
    pub peak_forward_speed_s: f64,
    /// The chair: seat height (m), front edge (m), seated trunk lean (rad).
    pub chair: [f64; 3],
    /// The predicted CoM path, resampled on 200 steps; none without a trajectory.
    pub predicted: Option<Path2>,
    /// The measured CoM path.
    pub measured: Path2,
}

/// The prediction of a run's trajectory, in the data frame.
fn predicted_path(t: &Table, foot: human::FootGeometry) -> Option<Path2> {
    let time = t.column("time")?;
    let d = time.last()? - time[0];
    Some(Path2 {
        s: time.iter().map(|v| (v - time[0]) / d).collect(),
        x: t.column("com_x")?.iter().map(|x| foot.toe_x - x).collect(),
        y: t.column("com_y")?
            .iter()
            .map(|y| y + foot.ankle_height)
            .collect(),
        vx: t.column("com_vx")?.iter().map(|v| -v).collect(),
        vy: t.column("com_vy")?,
        duration: d,
    })
}

/// Runs the template for every subject and strategy found in `dir`.
pub fn validate(
    template: &Scenario,
    dir: &Path,
    strategies: &[String],
    progress: &dyn Progress,
) -> Result<Vec<Row>> {
    let subjects = read_subjects(dir)?;
    let mut cases = vec![];
    for st in strategies {
        let mut paths = vec![];
        for sub in &subjects {
            if let Some(p) = read_path(dir, &sub.id, st)? {
                paths.push((sub.clone(), p.on(200)));
            }
        }
        for i in 0..paths.len() {
            // the baseline: the mean of the other subjects' measured paths
            let others: Vec<&Path2> = (0..paths.len())
                .filter(|j| *j != i)
                .map(|j| &paths[j].1)
                .collect();
            let mean = |f: fn(&Path2) -> &Vec<f64>| -> Vec<f64> {
                (0..=200)
                    .map(|k| {
                        others.iter().map(|p| f(p)[k]).sum::<f64>() / others.len().max(1) as f64
                    })
                    .collect()
            };
            let base = Path2 {
                s: paths[i].1.s.clone(),
                x: mean(|p| &p.x),
                y: mean(|p| &p.y),
                vx: mean(|p| &p.vx),
                vy: mean(|p| &p.vy),
                duration: 0.0,
            };
            cases.push((paths[i].0.clone(), st.clone(), paths[i].1.clone(), base));
        }
    }
    progress.start(cases.len() as u64, "subjects");
    let rows: Vec<Result<Row>> = cases
        .par_iter()
        .map(|(sub, st, meas, base)| {
            let r = predict(template, sub, st, meas, base);
            progress.advance();
            r
        })
        .collect();
    progress.finish();
    rows.into_iter().collect()
}

fn predict(
    template: &Scenario,
    sub: &Subject,
    st: &str,
    meas: &Path2,
    base: &Path2,
) -> Result<Row> {
    let sc = subject_scenario(template, sub, [meas.x[0], meas.y[0]], meas.duration)?;
    let chair = sc
        .chair
        .as_ref()
        .map_or([f64::NAN; 3], |c| [c.height, c.front, c.trunk_lean]);
    let res = super::run::run(&sc)?;
    let pred = res
        .trajectory
        .as_ref()
        .and_then(|t| predicted_path(t, sc.human.foot))
        .map(|p| p.on(200));
    let nan2 = [f64::NAN; 2];
    let (rms_m, e_v, excursion, half_rise, lean_first, dur) = match &pred {
        Some(p) => {
            let ev = |a: &[f64], b: &[f64]| {
                crate::analysis::validation_error(&meas.s, a, &p.s, b).unwrap_or(f64::NAN)
            };
            (
                rms(p, meas),
                0.5 * (ev(&meas.x, &p.x) + ev(&meas.y, &p.y)),
                [p.excursion(), meas.excursion()],
                [p.rise_time(0.5), meas.rise_time(0.5)],
                [p.lean_first(), meas.lean_first()],
                [p.duration, meas.duration],
            )
        }
        None => (f64::NAN, f64::NAN, nan2, nan2, nan2, nan2),
    };
    Ok(Row {
        subject: sub.id.clone(),
        strategy: st.to_string(),
        status: res.summary.status,
        rms_m,
        baseline_rms_m: rms(base, meas),
        e_v,
        excursion,
        half_rise,
        lean_first,
        duration: dur,
        seat_off_s: res
            .summary
            .metrics
            .get("seat_off_s")
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN),
        peak_forward_speed_s: meas.peak_forward_speed() * meas.duration,
        chair,
        predicted: pred,
        measured: meas.clone(),
    })
}

/// The data's citation, for every table and figure that shows it.
pub const CITATION: &str = "Measured paths: Holmes, Danforth, Fu, Moore, Vasudevan, arXiv:1908.01876, \
     data github.com/pdholmes/STS_SB (CC BY 4.0)";

/// A status as `summary.json` writes it.
fn status_name(status: Status) -> String {
    serde_json::to_value(status)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

/// The rows as CSV.
pub fn rows_csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "subject,strategy,status,rms_m,baseline_rms_m,e_v,excursion_pred_m,excursion_meas_m,half_rise_pred,half_rise_meas,lean_first_pred,lean_first_meas,duration_pred_s,duration_meas_s,seat_off_pred_s,peak_forward_speed_meas_s,chair_height_m,chair_front_m,seated_trunk_lean_rad\n",
    );
    for r in rows {
        let status = status_name(r.status);
        s += &format!(
            "{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
            r.subject,
            r.strategy,
            status,
            r.rms_m,
            r.baseline_rms_m,
            r.e_v,
            r.excursion[0],
            r.excursion[1],
            r.half_rise[0],
            r.half_rise[1],
            r.lean_first[0],
            r.lean_first[1],
            r.duration[0],
            r.duration[1],
            r.seat_off_s,
            r.peak_forward_speed_s,
            r.chair[0],
            r.chair[1],
            r.chair[2]
        );
    }
    s
}

/// The rows as a Markdown table with the means.
pub fn rows_markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| subject | strategy | status | CoM RMS (m) | baseline RMS (m) | e_v | forward travel pred / meas (m) | half rise s pred / meas | lean-first pred / meas | duration pred / meas (s) | seat-off pred (s) | peak fwd speed meas (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let status = status_name(r.status);
        s += &format!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} | {:.2} |\n",
            r.subject,
            r.strategy,
            status,
            r.rms_m,
            r.baseline_rms_m,
            r.e_v,
            r.excursion[0],
            r.excursion[1],
            r.half_rise[0],
            r.half_rise[1],
            r.lean_first[0],
            r.lean_first[1],
            r.duration[0],
            r.duration[1],
            r.seat_off_s,
            r.peak_forward_speed_s
        );
    }
    // over the rows whose solve is an answer (a failed solve's path is shown in
    // its row, not averaged); the label counts them
    let ok: Vec<&Row> = rows
        .iter()
        .filter(|r| r.status.is_success() && r.rms_m.is_finite())
        .collect();
    let mean =
        |f: &dyn Fn(&Row) -> f64| ok.iter().map(|r| f(r)).sum::<f64>() / ok.len().max(1) as f64;
    s += &format!(
        "| **mean** ({} of {} solved) | | | **{:.3}** | **{:.3}** | {:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} | {:.2} |\n",
        ok.len(),
        rows.len(),
        mean(&|r| r.rms_m),
        mean(&|r| r.baseline_rms_m),
        mean(&|r| r.e_v),
        mean(&|r| r.excursion[0]),
        mean(&|r| r.excursion[1]),
        mean(&|r| r.half_rise[0]),
        mean(&|r| r.half_rise[1]),
        mean(&|r| r.lean_first[0]),
        mean(&|r| r.lean_first[1]),
        mean(&|r| r.duration[0]),
        mean(&|r| r.duration[1]),
        mean(&|r| r.seat_off_s),
        mean(&|r| r.peak_forward_speed_s)
    );
    s
}

/// A figure: one panel per row, the measured CoM path (solid) and the
/// prediction (dashed), y against x in the data frame, with the citation.
pub fn rows_svg(rows: &[Row]) -> String {
    let (pw, ph, cols) = (260.0, 220.0, 3usize);
    let nrows = rows.len().div_ceil(cols).max(1);
    let (w, h) = (pw * cols as f64, ph * nrows as f64 + 30.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    // common axes: x in [-0.6, 0.1] m, y in [0.5, 1.1] m
    let (x0, x1, y0, y1) = (-0.6, 0.1, 0.5, 1.1);
    for (i, r) in rows.iter().enumerate() {
        let (ox, oy) = ((i % cols) as f64 * pw, (i / cols) as f64 * ph);
        let map = |x: f64, y: f64| {
            (
                ox + 30.0 + (x - x0) / (x1 - x0) * (pw - 45.0),
                oy + ph - 25.0 - (y - y0) / (y1 - y0) * (ph - 45.0),
            )
        };
        let line = |p: &Path2, style: &str| {
            let pts: Vec<String> =
                p.x.iter()
                    .zip(&p.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(x, y)| {
                        let (a, b) = map(*x, *y);
                        format!("{a:.1},{b:.1}")
                    })
                    .collect();
            format!(
                "<polyline fill=\"none\" {style} points=\"{}\"/>\n",
                pts.join(" ")
            )
        };
        let (ax, ay) = map(x0, y0);
        let (bx, by) = map(x1, y1);
        s += &format!(
            "<rect x=\"{ax:.1}\" y=\"{by:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#999\"/>\n",
            bx - ax,
            ay - by
        );
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\">{} {}: RMS {:.3} m (baseline {:.3})</text>\n",
            ox + 30.0,
            oy + 14.0,
            r.subject,
            r.strategy,
            r.rms_m,
            r.baseline_rms_m
        );
        s += &line(&r.measured, "stroke=\"#1f77b4\" stroke-width=\"2\"");
        if let Some(p) = &r.predicted {
            s += &line(
                p,
                "stroke=\"#d62728\" stroke-width=\"2\" stroke-dasharray=\"5,3\"",
            );
        }
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#555\">x (m, forward of the toes) from {x0} to {x1}; y {y0}-{y1} m</text>\n",
            ox + 30.0,
            oy + ph - 8.0
        );
    }
    s += &format!(
        "<text x=\"10\" y=\"{:.1}\">solid: measured CoM path; dashed: sitstand's prediction. {CITATION}</text>\n</svg>\n",
        h - 10.0
    );
    s
}
