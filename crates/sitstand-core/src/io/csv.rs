//! Minimal CSV for numeric tables: one header line of column names, then rows of
//! numbers separated by commas. Lines starting with `#` are comments.

use crate::error::{Error, Result};

/// A numeric table read from or written to CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub columns: Vec<String>,
    /// Row-major values.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(columns: Vec<String>) -> Self {
        Table {
            columns,
            rows: Vec::new(),
        }
    }

    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        self.column_index(name)
            .map(|i| self.rows.iter().map(|r| r[i]).collect())
    }

    /// Parse CSV text; `origin` names the file in errors. Every value must be a finite number.
    pub fn parse(text: &str, origin: &str) -> Result<Table> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (_, header) = lines.next().ok_or_else(|| {
            Error::input(origin, "empty file: expected a header line of column names")
        })?;
        let columns: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        if let Some(dup) = columns
            .iter()
            .enumerate()
            .find(|(i, c)| columns[..*i].contains(c))
        {
            return Err(Error::input(
                format!("{origin}:1"),
                format!("duplicate column `{}`", dup.1),
            ));
        }
        let mut rows = Vec::new();
        for (ln, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(Error::input(
                    format!("{origin}:{}", ln + 1),
                    format!(
                        "{} values, the header has {} columns",
                        fields.len(),
                        columns.len()
                    ),
                ));
            }
            let mut row = Vec::with_capacity(fields.len());
            for (f, c) in fields.iter().zip(&columns) {
                let v: f64 = f.parse().map_err(|_| {
                    Error::input(
                        format!("{origin}:{}", ln + 1),
                        format!("column `{c}`: `{f}` is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(Error::input(
                        format!("{origin}:{}", ln + 1),
                        format!("column `{c}`: `{f}` is not a finite number"),
                    ));
                }
                row.push(v);
            }
            rows.push(row);
        }
        Ok(Table { columns, rows })
    }

    /// CSV text; every number in its shortest form that reads back exactly.
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            for (k, v) in r.iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                s += &number(*v);
            }
            s.push('\n');
        }
        s
    }
}

/// Shortest round-trip form; scientific notation for very small or large magnitudes.
/// Undefined values (e.g. the ZMP with the feet unloaded) are written `nan`.
fn number(v: f64) -> String {
    let a = v.abs();
    if v.is_nan() {
        "nan".into()
    } else if a != 0.0 && !(1e-5..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
