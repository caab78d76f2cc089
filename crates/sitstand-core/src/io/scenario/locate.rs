//! Locating a scenario's errors: the line of a key in the TOML text, and the
//! checks of numbers that report `file:line: section.key: message`.

use super::MAX_ANGLE;
use crate::error::{Error, Result};
use crate::io::line_at;

/// Line (1-based) of `key = ...` inside `[section]` ("" for the top level).
pub fn locate(src: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, line) in src.lines().enumerate() {
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[') {
            current = h.trim_end_matches(']').trim().to_string();
            if current == section && key.is_empty() {
                return Some(i + 1);
            }
            continue;
        }
        if current == section
            && let Some(rest) = t.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            return Some(i + 1);
        }
    }
    None
}

/// Where a scenario's errors point: its file name and its text, to find the
/// line of a key.
pub(super) struct Ctx<'a> {
    pub(super) file: &'a str,
    pub(super) src: &'a str,
}

/// A [`Ctx`] that owns its file name and shares the scenario's text.
pub(super) struct OwnedCtx {
    pub(super) file: String,
    pub(super) src: std::sync::Arc<str>,
}

impl OwnedCtx {
    /// The borrowed context every error helper takes.
    pub(super) fn ctx(&self) -> Ctx<'_> {
        Ctx {
            file: &self.file,
            src: &self.src,
        }
    }
}

impl Ctx<'_> {
    pub(super) fn err(&self, section: &str, key: &str, msg: impl Into<String>) -> Error {
        // a whole table is named by itself (`device`, not `device.`)
        let field = match (section.is_empty(), key.is_empty()) {
            (true, _) => key.to_string(),
            (false, true) => section.to_string(),
            (false, false) => format!("{section}.{key}"),
        };
        self.err_field(section, key, &field, msg)
    }

    /// As [`Ctx::err`], on the line of `key` but naming `field` (e.g. `lower[0]`).
    pub(super) fn err_at(
        &self,
        section: &str,
        key: &str,
        field: &str,
        msg: impl Into<String>,
    ) -> Error {
        self.err_field(section, key, &format!("{section}.{field}"), msg)
    }

    /// `file:line: field: msg`, the line that of `key` in `section`, else of the
    /// nearest table that holds it (a default value has no line of its own), else
    /// of the `method` key: every error has a line (issue 19).
    pub(super) fn err_field(
        &self,
        section: &str,
        key: &str,
        field: &str,
        msg: impl Into<String>,
    ) -> Error {
        let line = self.line_of(section, key);
        Error::input(format!("{}:{line}: {field}", self.file), msg)
    }

    fn line_of(&self, section: &str, key: &str) -> usize {
        if let Some(l) = locate(self.src, section, key).or_else(|| locate(self.src, section, "")) {
            return l;
        }
        // `[a.b]` may be written as `b = { … }` inside `[a]`, or be absent
        let mut sec = section;
        while !sec.is_empty() {
            let (parent, last) = sec.rsplit_once('.').unwrap_or(("", sec));
            if let Some(l) = locate(self.src, parent, last) {
                return l;
            }
            if !parent.is_empty()
                && let Some(l) = locate(self.src, parent, "")
            {
                return l;
            }
            sec = parent;
        }
        locate(self.src, "", "method").unwrap_or(1)
    }

    pub(super) fn finite(&self, section: &str, key: &str, v: &[f64]) -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(self.err(section, key, format!("element {i} is not a finite number"))),
            None => Ok(()),
        }
    }

    /// A TOML or serde error as `file:line: field: message`.
    pub(super) fn toml_err(&self, e: &toml::de::Error) -> Error {
        let line = e.span().map(|s| line_at(self.src, s.start));
        let msg = e.message().trim().replace('\n', " ");
        // toml keeps the path of the failing key private, but writes it as the last
        // line `in `a.b`` when it has no input to quote
        let mut bare = e.clone();
        bare.set_input(None);
        let text = bare.to_string();
        let field = text
            .trim_end()
            .lines()
            .last()
            .and_then(|l| l.strip_prefix("in `"))
            .and_then(|l| l.strip_suffix('`'))
            .filter(|_| text.trim_end().lines().count() > 1);
        let field = match (field, missing_field(&msg)) {
            // `missing field `q0`` is an error of the table: the field is the key
            (Some(f), Some(k)) => Some(format!("{f}.{k}")),
            (None, Some(k)) => Some(k.to_string()),
            (Some(f), None) => Some(f.to_string()),
            // a syntax error (or a type error toml does not place) names no key:
            // the key or table written at the error's position stands for it
            (None, None) => e.span().map(|s| field_at(self.src, s.start)),
        };
        let line = line.unwrap_or_else(|| locate(self.src, "", "method").unwrap_or(1));
        let field = field.unwrap_or_else(|| "(top level)".into());
        Error::input(format!("{}:{line}: {field}", self.file), msg)
    }
}

/// The key of `missing field `key`` in a serde message.
fn missing_field(msg: &str) -> Option<&str> {
    msg.strip_prefix("missing field `")?.split('`').next()
}

/// The field written at byte `offset`: `section.key` for a `key = …` line inside
/// `[section]`, the section for its header line, `(top level)` otherwise.
fn field_at(src: &str, offset: usize) -> String {
    let line = line_at(src, offset);
    let mut section = String::new();
    let mut field = None;
    for (i, l) in src.lines().enumerate().take(line) {
        let t = l.trim();
        if let Some(h) = t.strip_prefix('[') {
            section = h
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string();
            field = (i + 1 == line).then(|| section.clone());
        } else if i + 1 == line {
            let key = t.split('=').next().unwrap_or("").trim().trim_matches('"');
            let key_ok = !key.is_empty()
                && t.contains('=')
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
            field = Some(match (key_ok, section.is_empty()) {
                (true, true) => key.to_string(),
                (true, false) => format!("{section}.{key}"),
                (false, false) => section.clone(),
                (false, true) => "(top level)".to_string(),
            });
        }
    }
    field
        .filter(|f| !f.is_empty())
        .unwrap_or_else(|| "(top level)".into())
}

impl Ctx<'_> {
    /// `v` in `[lo, hi]` (a NaN is outside).
    pub(super) fn range(
        &self,
        section: &str,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<()> {
        if v >= lo && v <= hi {
            return Ok(());
        }
        Err(self.err(
            section,
            key,
            format!(
                "{} is not between {} and {}{unit}",
                crate::io::show(v),
                crate::io::show(lo),
                crate::io::show(hi)
            ),
        ))
    }

    /// Every element of `v` in `[lo, hi]`.
    pub(super) fn range_all(
        &self,
        section: &str,
        key: &str,
        v: &[f64],
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<()> {
        match v.iter().position(|x| !(*x >= lo && *x <= hi)) {
            Some(i) => Err(self.err_at(
                section,
                key,
                &format!("{key}[{i}]"),
                format!(
                    "{} is not between {} and {}{unit}",
                    crate::io::show(v[i]),
                    crate::io::show(lo),
                    crate::io::show(hi)
                ),
            )),
            None => Ok(()),
        }
    }

    /// Angles within a full turn.
    pub(super) fn angles(&self, section: &str, key: &str, v: &[f64]) -> Result<()> {
        self.range_all(section, key, v, -MAX_ANGLE, MAX_ANGLE, " rad (a full turn)")
    }
}

/// `v` has `n` finite values (`what` says which, for the message).
pub(super) fn check_n(
    cx: &Ctx,
    section: &str,
    key: &str,
    v: &[f64],
    n: usize,
    what: &str,
) -> Result<()> {
    if v.len() != n {
        return Err(cx.err(
            section,
            key,
            format!("has {} values, needs {n} ({what})", v.len()),
        ));
    }
    cx.finite(section, key, v)
}
