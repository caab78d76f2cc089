//! CSV for numeric tables: one header line of column names, then rows of numbers
//! separated by commas. Lines starting with `#` are comments. Parsing goes through
//! the `csv` crate (quoted fields, a byte-order mark); OpenSim storage files
//! (`.mot`, `.sto`) are read by [`read_motion`].

use crate::error::{Error, Result};
use std::path::Path;

/// Read a motion or a trajectory: an OpenSim storage file (`.mot`, `.sto`, or any
/// file with an `endheader` line; angles per its `inDegrees`, OpenSim coordinate
/// names turned into sitstand's `q_<joint>`, see [`crate::io::opensim::read_storage`])
/// or a CSV file.
pub fn read_motion(path: &Path) -> Result<Table> {
    read_motion_lines(path).map(|(t, _)| t)
}

/// [`read_motion`] with the file line (1-based) of every row, for errors that
/// name `file:line: column`.
pub fn read_motion_lines(path: &Path) -> Result<(Table, Vec<usize>)> {
    let text = super::read_text(path)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    parse_motion(&text, &path.display().to_string(), ext.as_deref())
}

/// A trajectory that `sitstand run` wrote, as the simulated side of `compare`:
/// as [`read_motion`], but a CSV may hold `nan` (an undefined value, e.g. a device
/// angle where no device acts), which [`Table::parse`] refuses in recorded input.
pub fn read_run_motion(path: &Path) -> Result<Table> {
    let text = super::read_text(path)?;
    let origin = path.display().to_string();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("csv") => Table::parse_results(&text, &origin),
        _ => parse_motion(&text, &origin, ext.as_deref()).map(|(t, _)| t),
    }
}

/// A motion's text as [`read_motion_lines`] reads it; `ext` is the file's
/// extension (`mot`, `sto`, `csv`), lower case. The fuzz target of `id` and `compare`.
pub fn parse_motion(text: &str, origin: &str, ext: Option<&str>) -> Result<(Table, Vec<usize>)> {
    let storage = matches!(ext, Some("mot" | "sto"))
        || text
            .lines()
            .take(50)
            .any(|l| l.trim().eq_ignore_ascii_case("endheader"));
    if storage {
        let table = crate::io::opensim::read_storage(text, origin)?;
        Ok((table, storage_lines(text)))
    } else {
        Table::parse_with(text, origin, false)
    }
}

/// The lines of a storage file's rows: the non-blank lines after the column
/// labels that follow `endheader` (as [`crate::io::opensim::read_storage`] reads them).
fn storage_lines(text: &str) -> Vec<usize> {
    let mut it = text
        .lines()
        .enumerate()
        .skip_while(|(_, l)| !l.trim().eq_ignore_ascii_case("endheader"))
        .skip(1)
        .filter(|(_, l)| !l.trim().is_empty());
    it.next();
    it.map(|(i, _)| i + 1).collect()
}

/// A numeric table read from or written to CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, as the header line writes them.
    pub columns: Vec<String>,
    /// Row-major values.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(columns: Vec<String>) -> Self {
        Table {
            columns,
            rows: Vec::new(),
        }
    }

    /// Index of the column called `name`, if there is one.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The values of the column called `name`, top to bottom.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        self.column_index(name)
            .map(|i| self.rows.iter().map(|r| r[i]).collect())
    }

    /// Removes the column called `name` if every value in it is NaN (a quantity
    /// this run does not have), so that no output holds a column of `nan`;
    /// whether it was removed.
    pub fn drop_if_undefined(&mut self, name: &str) -> bool {
        let Some(i) = self.column_index(name) else {
            return false;
        };
        if !self.rows.iter().all(|r| r[i].is_nan()) {
            return false;
        }
        self.columns.remove(i);
        for r in &mut self.rows {
            r.remove(i);
        }
        true
    }

    /// Removes the column called `name` (a quantity this run does not have),
    /// whatever it holds; false if there is none.
    pub fn drop_column(&mut self, name: &str) -> bool {
        let Some(i) = self.column_index(name) else {
            return false;
        };
        self.columns.remove(i);
        for r in &mut self.rows {
            r.remove(i);
        }
        true
    }

    /// Parse CSV text; `origin` names the file in errors. Every value must be a finite number.
    ///
    /// Read with the `csv` crate: a UTF-8 byte-order mark is skipped, fields may be
    /// quoted (`"time"`), spaces around fields are trimmed, and blank lines and lines
    /// starting with `#` are skipped. Errors give the line and the column.
    pub fn parse(text: &str, origin: &str) -> Result<Table> {
        Self::parse_with(text, origin, false).map(|(t, _)| t)
    }

    /// As [`Table::parse`], for a table that `sitstand run` wrote: `nan` (what
    /// [`Table::to_csv`] writes for an undefined value, e.g. the ZMP with the feet
    /// unloaded or a device angle where the device is not used) is read back as NaN.
    /// Infinities and other text are still refused. Recorded input (`id`,
    /// `compare`) goes through [`Table::parse`], where a NaN is an error.
    pub fn parse_results(text: &str, origin: &str) -> Result<Table> {
        Self::parse_with(text, origin, true).map(|(t, _)| t)
    }

    /// The table and the file line of every row.
    fn parse_with(text: &str, origin: &str, allow_nan: bool) -> Result<(Table, Vec<usize>)> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut reader = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(::csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        let mut record = ::csv::StringRecord::new();
        loop {
            let more = reader.read_record(&mut record).map_err(|e| {
                let line = e.position().map(|p| p.line()).unwrap_or(0);
                let what = match e.kind() {
                    ::csv::ErrorKind::Utf8 { .. } => "invalid UTF-8".to_string(),
                    _ => e.to_string(),
                };
                Error::input(format!("{origin}:{line}"), what)
            })?;
            if !more {
                break;
            }
            let line = record.position().map(|p| p.line()).unwrap_or(0);
            // a line of spaces only (or only commas) is as blank as an empty one
            if record.iter().all(str::is_empty) {
                continue;
            }
            // comment lines indented by spaces
            if record.get(0).is_some_and(|f| f.starts_with('#')) && header.is_none() {
                continue;
            }
            let Some(columns) = &header else {
                let columns: Vec<String> = record.iter().map(str::to_string).collect();
                if let Some((k, dup)) = columns
                    .iter()
                    .enumerate()
                    .find(|(i, c)| columns[..*i].contains(c))
                {
                    return Err(Error::input(
                        format!("{origin}:{line}"),
                        format!("duplicate column `{dup}` (column {})", k + 1),
                    ));
                }
                if let Some(k) = columns.iter().position(String::is_empty) {
                    return Err(Error::input(
                        format!("{origin}:{line}"),
                        format!("column {} has no name", k + 1),
                    ));
                }
                header = Some(columns);
                continue;
            };
            if record.get(0).is_some_and(|f| f.starts_with('#')) {
                continue;
            }
            if record.len() != columns.len() {
                return Err(Error::input(
                    format!("{origin}:{line}"),
                    format!(
                        "{} values, the header has {} columns",
                        record.len(),
                        columns.len()
                    ),
                ));
            }
            let mut row = Vec::with_capacity(record.len());
            for (f, c) in record.iter().zip(columns) {
                let v: f64 = f.parse().map_err(|_| {
                    Error::input(
                        format!("{origin}:{line}"),
                        format!("column `{c}`: `{f}` is not a number"),
                    )
                })?;
                let undefined = allow_nan && f.eq_ignore_ascii_case("nan");
                if !(v.is_finite() || undefined) {
                    return Err(Error::input(
                        format!("{origin}:{line}"),
                        format!("column `{c}`: `{f}` is not a finite number"),
                    ));
                }
                row.push(v);
            }
            rows.push(row);
            lines.push(line as usize);
        }
        let columns = header.ok_or_else(|| {
            Error::input(origin, "empty file: expected a header line of column names")
        })?;
        Ok((Table { columns, rows }, lines))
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
