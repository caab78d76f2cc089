//! OpenSim storage files (`.mot`, `.sto`): a header ending in `endheader`, then a
//! tab-separated table with `time` first.
//!
//! Coordinates take the names and signs of a standard OpenSim model's sagittal
//! coordinates (gait2392 / the full-body models, see [`COORDINATES`] and
//! docs/models.md): `ankle_angle_r` (dorsiflexion > 0, 0 with the shank upright),
//! `knee_angle_r` (flexion < 0), `hip_flexion_r`, `arm_flex_r`, `elbow_flex_r`
//! (flexion > 0). Angles are written in degrees (`inDegrees=yes`), as OpenSim's
//! motion files are; the generalised forces in `forces.sto` are named as OpenSim's
//! inverse dynamics names them (`knee_angle_r_moment`).

use crate::error::{Error, Result};
use crate::io::csv::Table;
use std::f64::consts::{FRAC_PI_2, PI};

/// sitstand joint → OpenSim coordinate: `q_osim = sign · q + offset` (rad), and
/// the generalised force `tau_osim = sign · tau`. Joints not listed keep their name.
pub const COORDINATES: [(&str, &str, f64, f64); 5] = [
    ("ankle", "ankle_angle_r", 1.0, -FRAC_PI_2),
    ("knee", "knee_angle_r", 1.0, 0.0),
    ("hip", "hip_flexion_r", 1.0, 0.0),
    ("shoulder", "arm_flex_r", -1.0, PI),
    ("elbow", "elbow_flex_r", -1.0, 0.0),
];

/// The OpenSim coordinate of a sitstand joint: its name, sign and offset.
pub fn osim_coordinate(joint: &str) -> (String, f64, f64) {
    COORDINATES
        .iter()
        .find(|c| c.0 == joint)
        .map(|c| (c.1.to_string(), c.2, c.3))
        .unwrap_or_else(|| (joint.to_string(), 1.0, 0.0))
}

/// The sitstand joint of an OpenSim coordinate name, with its sign and offset.
pub fn sitstand_joint(osim: &str) -> Option<(&'static str, f64, f64)> {
    COORDINATES
        .iter()
        .find(|c| c.1 == osim)
        .map(|c| (c.0, c.2, c.3))
}

/// Whether a storage column holds an angle (converted by `inDegrees`): every
/// column but time, translations (`_tx`, `_ty`, `_tz`), forces and moments.
fn is_angle(c: &str) -> bool {
    !(c == "time"
        || ["_tx", "_ty", "_tz", "_force", "_moment", "_torque"]
            .iter()
            .any(|s| c.ends_with(s))
        || ["tau_", "grf_", "assist_", "com_", "zmp", "f_", "rx_", "ry_"]
            .iter()
            .any(|p| c.starts_with(p)))
}

/// Read an OpenSim storage file (`.mot`, `.sto`, version 1 with `endheader`): the
/// table with angles in radians (converted when the header says `inDegrees=yes`),
/// OpenSim coordinate names turned back into sitstand's (`knee_angle_r` → `q_knee`,
/// `knee_angle_r_moment` → `tau_knee`, with their signs and offsets); other columns
/// keep their names.
pub fn read_storage(text: &str, origin: &str) -> Result<Table> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let in_degrees = storage_header(&mut lines, origin)?;
    let (hl, header) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| Error::input(origin, "no column labels after `endheader`"))?;
    let labels: Vec<&str> = header.split('\t').map(str::trim).collect();
    if labels.first() != Some(&"time") {
        return Err(Error::input(
            format!("{origin}:{}", hl + 1),
            format!(
                "the first column must be `time`, found `{}`",
                labels.first().copied().unwrap_or("")
            ),
        ));
    }
    let (columns, maps) = storage_columns(&labels, in_degrees);
    if let Some((k, dup)) = columns
        .iter()
        .enumerate()
        .find(|(i, c)| columns[..*i].contains(c))
    {
        return Err(Error::input(
            format!("{origin}:{}", hl + 1),
            format!("duplicate column `{dup}` (column {})", k + 1),
        ));
    }
    let rows = storage_rows(lines, origin, &labels, &maps)?;
    Ok(Table { columns, rows })
}

/// Reads a storage file's header up to its `endheader` line: whether the
/// angles are in degrees (`inDegrees=yes`).
fn storage_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    origin: &str,
) -> Result<bool> {
    let mut in_degrees = false;
    for (_, l) in lines {
        let l = l.trim();
        if l.eq_ignore_ascii_case("endheader") {
            return Ok(in_degrees);
        }
        if let Some((k, v)) = l.split_once('=')
            && k.trim().eq_ignore_ascii_case("inDegrees")
        {
            in_degrees = v.trim().eq_ignore_ascii_case("yes");
        }
    }
    Err(Error::input(
        origin,
        "not an OpenSim storage file: no `endheader` line",
    ))
}

/// sitstand's names of the storage columns `labels`, and for each its
/// `(scale, offset)`: value_sitstand = scale · (value − offset).
fn storage_columns(labels: &[&str], in_degrees: bool) -> (Vec<String>, Vec<(f64, f64)>) {
    let mut columns = Vec::with_capacity(labels.len());
    let mut maps = Vec::with_capacity(labels.len());
    for &c in labels {
        let deg = if in_degrees && is_angle(c) {
            PI / 180.0
        } else {
            1.0
        };
        if let Some((j, sign, off)) = sitstand_joint(c) {
            columns.push(format!("q_{j}"));
            maps.push((sign * deg, off / deg));
        } else if let Some((j, sign, _)) = c.strip_suffix("_moment").and_then(sitstand_joint) {
            columns.push(format!("tau_{j}"));
            maps.push((sign, 0.0));
        } else {
            columns.push(c.to_string());
            maps.push((deg, 0.0));
        }
    }
    (columns, maps)
}

/// The data rows after the column labels, each value mapped by its column's
/// `(scale, offset)`; blank lines skipped.
fn storage_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    origin: &str,
    labels: &[&str],
    maps: &[(f64, f64)],
) -> Result<Vec<Vec<f64>>> {
    let mut rows = Vec::new();
    for (ln, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = l.split('\t').map(str::trim).collect();
        if fields.len() != labels.len() {
            return Err(Error::input(
                format!("{origin}:{}", ln + 1),
                format!(
                    "{} values, the header has {} columns",
                    fields.len(),
                    labels.len()
                ),
            ));
        }
        let mut row = Vec::with_capacity(fields.len());
        for (k, f) in fields.iter().enumerate() {
            let v: f64 = f
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    Error::input(
                        format!("{origin}:{}", ln + 1),
                        format!("column `{}`: `{f}` is not a finite number", labels[k]),
                    )
                })?;
            let (scale, off) = maps[k];
            row.push(scale * (v - off));
        }
        rows.push(row);
    }
    Ok(rows)
}

fn storage(name: &str, in_degrees: bool, columns: &[String], rows: &[Vec<f64>]) -> String {
    let mut s = format!(
        "{name}\nversion=1\nnRows={}\nnColumns={}\ninDegrees={}\nendheader\n",
        rows.len(),
        columns.len(),
        if in_degrees { "yes" } else { "no" }
    );
    s += &columns.join("\t");
    s.push('\n');
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{v:.10e}")).collect();
        s += &line.join("\t");
        s.push('\n');
    }
    s
}

fn pick(t: &Table, keep: impl Fn(&str) -> bool) -> (Vec<String>, Vec<usize>) {
    let mut names = vec!["time".to_string()];
    let mut idx = vec![0];
    for (j, c) in t.columns.iter().enumerate() {
        if j > 0 && keep(c) {
            names.push(c.clone());
            idx.push(j);
        }
    }
    (names, idx)
}

/// `motion.mot`: the joint angles (degrees) as OpenSim coordinates
/// (`q_knee` → `knee_angle_r`, [`COORDINATES`]).
pub fn motion_mot(t: &Table, name: &str) -> Option<String> {
    let (names, idx) = pick(t, |c| c.starts_with("q_"));
    if names.len() < 2 {
        return None;
    }
    let map: Vec<(String, f64, f64)> = names
        .iter()
        .map(|c| match c.strip_prefix("q_") {
            Some(j) => osim_coordinate(j),
            None => (c.clone(), 1.0, 0.0),
        })
        .collect();
    let names: Vec<String> = map.iter().map(|m| m.0.clone()).collect();
    let rows: Vec<Vec<f64>> = t
        .rows
        .iter()
        .map(|r| {
            idx.iter()
                .enumerate()
                .map(|(k, &j)| {
                    if k == 0 {
                        r[j]
                    } else {
                        (map[k].1 * r[j] + map[k].2).to_degrees()
                    }
                })
                .collect()
        })
        .collect();
    Some(storage(name, true, &names, &rows))
}

/// `forces.sto`: joint torques (N·m) named as OpenSim's inverse dynamics names the
/// generalised forces (`tau_knee` → `knee_angle_r_moment`, signed as the
/// coordinate), and the other forces of the run (N, N·m) under sitstand's names.
pub fn forces_sto(t: &Table, name: &str) -> Option<String> {
    let (names, idx) = pick(t, |c| {
        c.starts_with("tau_")
            || c.starts_with("grf_")
            || c.starts_with("assist_f")
            || c == "assist_mz"
            || c == "f_x"
            || c == "f_y"
    });
    if names.len() < 2 {
        return None;
    }
    let map: Vec<(String, f64)> = names
        .iter()
        .map(|c| match c.strip_prefix("tau_") {
            Some(j) => {
                let (n, sign, _) = osim_coordinate(j);
                (format!("{n}_moment"), sign)
            }
            None => (c.clone(), 1.0),
        })
        .collect();
    let names: Vec<String> = map.iter().map(|m| m.0.clone()).collect();
    let rows: Vec<Vec<f64>> = t
        .rows
        .iter()
        .map(|r| {
            idx.iter()
                .enumerate()
                .map(|(k, &j)| map[k].1 * r[j])
                .collect()
        })
        .collect();
    Some(storage(name, false, &names, &rows))
}
