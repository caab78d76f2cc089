//! OpenSim storage files (`.mot`, `.sto`): a header ending in `endheader`, then a
//! tab-separated table with `time` first.
//!
//! Coordinates keep sitstand's names and signs (docs/models.md): `ankle` is the
//! shank's absolute angle from +x, the others relative, the person facing −x.
//! Angles are written in degrees (`inDegrees=yes`), as OpenSim's motion files are.

use crate::io::csv::Table;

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

/// `motion.mot`: the joint angles (degrees), named by joint (`q_knee` → `knee`).
pub fn motion_mot(t: &Table, name: &str) -> Option<String> {
    let (names, idx) = pick(t, |c| c.starts_with("q_"));
    if names.len() < 2 {
        return None;
    }
    let names: Vec<String> = names
        .iter()
        .map(|c| c.trim_start_matches("q_").to_string())
        .collect();
    let rows: Vec<Vec<f64>> = t
        .rows
        .iter()
        .map(|r| {
            idx.iter()
                .enumerate()
                .map(|(k, &j)| if k == 0 { r[j] } else { r[j].to_degrees() })
                .collect()
        })
        .collect();
    Some(storage(name, true, &names, &rows))
}

/// `forces.sto`: joint torques (N·m) and the other forces of the run (N, N·m).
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
    let rows: Vec<Vec<f64>> = t
        .rows
        .iter()
        .map(|r| idx.iter().map(|&j| r[j]).collect())
        .collect();
    Some(storage(name, false, &names, &rows))
}
