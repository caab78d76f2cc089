//! Cohort tables: the people a sweep runs a template for (docs/sweep.md).
//!
//! A CSV with a header line: `id`, `mass` (kg), `height` (m), `sex` (`male`,
//! `female`, or `M`/`F`), and optionally `<joint>_torque_limit` (N·m, the
//! subject's own weakness at that joint, lumped over both legs as the scenario's
//! `torque_limits`; an empty cell: none from the cohort), `age` (years) and
//! free-text columns `note` or `note_*`. Lines starting with `#` are comments
//! (where the numbers come from). Every error names `file:line: column`.
//!
//! The joint names of the torque-limit columns are checked against the
//! template's model when the sweep is planned ([`crate::studies::sweep`]),
//! where the model is known; here only their form.

use crate::error::{Error, Result};
use crate::model::anthropometry::Sex;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One person of a cohort.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Subject {
    /// The row's `id`: names the subject in results and messages.
    pub id: String,
    /// Body mass (kg), 15-300.
    pub mass: f64,
    /// Stature (m), 0.5-2.6.
    pub height: f64,
    /// Selects de Leva's column of segment parameters.
    pub sex: Sex,
    /// Years, when the table gives it (informational).
    pub age: Option<f64>,
    /// `(joint, limit in N·m)` from the `<joint>_torque_limit` columns, in column order.
    pub torque_limits: Vec<(String, f64)>,
    /// Line of the subject's row in the file (1-based), for later errors.
    pub line: usize,
}

/// A cohort read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Cohort {
    /// The file as given (for messages).
    pub file: String,
    /// The subjects in row order.
    pub subjects: Vec<Subject>,
}

/// Range of a subject's mass (kg), as `[subject] mass`.
const MASS: [f64; 2] = [15.0, 300.0];
/// Range of a subject's stature (m), as `[subject] height`.
const HEIGHT: [f64; 2] = [0.5, 2.6];
/// Range of a torque limit (N·m), as `[ddp] torque_limits`.
const TORQUE: [f64; 2] = [0.0, 1e10];

/// Whether `id` can name a case folder: letters, digits, `_` and `-`.
pub fn is_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// What a header column is.
enum Column {
    Id,
    Mass,
    Height,
    Sex,
    Age,
    Note,
    TorqueLimit(String),
}

fn column(name: &str) -> Option<Column> {
    Some(match name {
        "id" => Column::Id,
        "mass" => Column::Mass,
        "height" => Column::Height,
        "sex" => Column::Sex,
        "age" => Column::Age,
        n if n == "note" || n.starts_with("note_") => Column::Note,
        n => {
            let joint = n.strip_suffix("_torque_limit")?;
            if !is_id(joint) {
                return None;
            }
            Column::TorqueLimit(joint.to_string())
        }
    })
}

/// Reads a cohort file.
pub fn read(path: &Path) -> Result<Cohort> {
    let text = crate::io::read_text(path)?;
    parse(&text, &path.display().to_string())
}

/// Parses a cohort table; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Cohort> {
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let head = rd
        .headers()
        .map_err(|e| Error::input(format!("{file}:1"), e.to_string()))?
        .clone();
    // the header's line: comments before it are skipped by the reader
    let head_line = rd.position().line().max(1) as usize;
    let head_line = text
        .lines()
        .position(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map_or(head_line, |i| i + 1);
    let mut cols = Vec::with_capacity(head.len());
    for (j, name) in head.iter().enumerate() {
        let c = column(name).ok_or_else(|| {
            Error::input(
                format!("{file}:{head_line}: {name}"),
                "unknown column (known: id, mass, height, sex, age, note, note_*, <joint>_torque_limit)",
            )
        })?;
        if head.iter().take(j).any(|h| h == name) {
            return Err(Error::input(
                format!("{file}:{head_line}: {name}"),
                "column given twice",
            ));
        }
        cols.push(c);
    }
    for need in ["id", "mass", "height", "sex"] {
        if !head.iter().any(|h| h == need) {
            return Err(Error::input(
                format!("{file}:{head_line}: {need}"),
                "missing column (needed: id, mass, height, sex)",
            ));
        }
    }
    let mut subjects: Vec<Subject> = vec![];
    for rec in rd.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            Error::input(format!("{file}:{line}"), e.to_string())
        })?;
        let line = rec.position().map_or(0, |p| p.line()) as usize;
        subjects.push(row(&rec, &cols, &head, file, line)?);
        let s = subjects.last().expect("pushed");
        if let Some(first) = subjects[..subjects.len() - 1].iter().find(|o| o.id == s.id) {
            return Err(Error::input(
                format!("{file}:{line}: id"),
                format!("`{}` is already the id of line {}", s.id, first.line),
            ));
        }
    }
    if subjects.is_empty() {
        return Err(Error::input(
            format!("{file}:{head_line}"),
            "no subjects (the table has a header and no rows)",
        ));
    }
    Ok(Cohort {
        file: file.to_string(),
        subjects,
    })
}

/// One row as a subject.
fn row(
    rec: &csv::StringRecord,
    cols: &[Column],
    head: &csv::StringRecord,
    file: &str,
    line: usize,
) -> Result<Subject> {
    let at = |j: usize| format!("{file}:{line}: {}", &head[j]);
    let number = |j: usize, v: &str, range: [f64; 2], unit: &str| -> Result<f64> {
        let x: f64 = v
            .parse()
            .map_err(|_| Error::input(at(j), format!("`{v}` is not a number")))?;
        if !(x >= range[0] && x <= range[1]) {
            return Err(Error::input(
                at(j),
                format!(
                    "{} is not between {} and {}{unit}",
                    crate::io::show(x),
                    crate::io::show(range[0]),
                    crate::io::show(range[1])
                ),
            ));
        }
        Ok(x)
    };
    let (mut id, mut mass, mut height, mut sex, mut age) = (None, None, None, None, None);
    let mut torque_limits = vec![];
    for (j, c) in cols.iter().enumerate() {
        let v = rec.get(j).unwrap_or("");
        match c {
            Column::Id => {
                if !is_id(v) {
                    return Err(Error::input(
                        at(j),
                        format!(
                            "`{v}` is not an id: 1-64 letters, digits, `_` or `-` (it names a folder)"
                        ),
                    ));
                }
                id = Some(v.to_string());
            }
            Column::Mass => {
                mass = Some(number(j, v, MASS, " kg")?);
            }
            Column::Height => height = Some(number(j, v, HEIGHT, " m")?),
            Column::Sex => {
                sex = Some(match v {
                    "male" | "M" | "m" => Sex::Male,
                    "female" | "F" | "f" => Sex::Female,
                    _ => {
                        return Err(Error::input(
                            at(j),
                            format!("`{v}` is not male or female (or M, F)"),
                        ));
                    }
                })
            }
            Column::Age if !v.is_empty() => age = Some(number(j, v, [0.0, 130.0], " years")?),
            Column::Age | Column::Note => {}
            Column::TorqueLimit(joint) => {
                if !v.is_empty() {
                    torque_limits.push((joint.clone(), number(j, v, TORQUE, " N·m")?));
                }
            }
        }
    }
    let missing = |what: &str| Error::input(format!("{file}:{line}: {what}"), "empty");
    Ok(Subject {
        id: id.ok_or_else(|| missing("id"))?,
        mass: mass.ok_or_else(|| missing("mass"))?,
        height: height.ok_or_else(|| missing("height"))?,
        sex: sex.ok_or_else(|| missing("sex"))?,
        age,
        torque_limits,
        line,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "# a comment\nid,mass,height,sex,age,knee_torque_limit,note\nA,60,1.6,female,80,40,weak knee\nB,70.5,1.75,M,,,\n";

    #[test]
    fn reads_subjects_with_optional_columns() {
        let c = parse(GOOD, "c.csv").unwrap();
        assert_eq!(c.subjects.len(), 2);
        let a = &c.subjects[0];
        assert_eq!(
            (a.id.as_str(), a.mass, a.height, a.sex),
            ("A", 60.0, 1.6, Sex::Female)
        );
        assert_eq!(a.torque_limits, vec![("knee".to_string(), 40.0)]);
        assert_eq!((a.age, a.line), (Some(80.0), 3));
        let b = &c.subjects[1];
        assert_eq!((b.sex, b.age, b.line), (Sex::Male, None, 4));
        assert!(b.torque_limits.is_empty());
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let err = |src: &str| parse(src, "c.csv").unwrap_err().to_string();
        assert_eq!(
            err(&GOOD.replace("70.5", "7e5")),
            "c.csv:4: mass: 700000 is not between 15 and 300 kg"
        );
        assert_eq!(
            err(&GOOD.replace(",M,", ",X,")),
            "c.csv:4: sex: `X` is not male or female (or M, F)"
        );
        assert!(
            err(&GOOD.replace("knee_torque", "knee_torqe"))
                .starts_with("c.csv:2: knee_torqe_limit: unknown column")
        );
        assert_eq!(
            err(&GOOD.replace("B,", "A,")),
            "c.csv:4: id: `A` is already the id of line 3"
        );
        assert_eq!(
            err(&GOOD.replace(",40,", ",-1,")),
            "c.csv:3: knee_torque_limit: -1 is not between 0 and 1e10 N·m"
        );
        assert!(err(&GOOD.replace("A,", "a/b,")).starts_with("c.csv:3: id: `a/b` is not an id"));
        assert!(err("id,mass,sex\nA,60,male\n").starts_with("c.csv:1: height: missing column"));
        assert!(err("id,mass,height,sex\n").contains("no subjects"));
        assert!(
            err(&GOOD.replace("1.6,", "nan,")).starts_with("c.csv:3: height: NaN is not between")
        );
        // a row with a missing cell is the csv reader's error, on its line
        assert!(err("id,mass,height,sex\nA,60,1.6\n").starts_with("c.csv:2"));
    }
}
