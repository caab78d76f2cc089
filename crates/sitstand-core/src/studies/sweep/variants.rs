//! The variants file: device variants and impairments, each a set of overrides
//! of the template.

use crate::error::{Error, Result};
use crate::io::cohort;
use crate::io::line_at;
use serde::Deserialize;
use std::path::Path;

/// One device variant or impairment: overrides of the template.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Its id, the case id's last (variant) or middle (impairment) part.
    pub id: String,
    /// What it is, in words; copied into the case's scenario as a comment.
    pub description: Option<String>,
    /// Tables merged into the template, key by key (a value replaces, a table merges).
    pub set: toml::Table,
    /// Dotted paths removed from the template first (`ddp.assist`).
    pub unset: Vec<String>,
    /// `(joint, N·m per kg of body mass)`: torque limits that scale with the subject.
    pub torque_limits_per_kg: Vec<(String, f64)>,
    /// `file:line` of its table, for errors.
    pub place: String,
}

impl Variant {
    /// The template as it is: no overrides.
    fn plain(id: &str) -> Variant {
        Variant {
            id: id.into(),
            description: None,
            set: toml::Table::new(),
            unset: vec![],
            torque_limits_per_kg: vec![],
            place: String::new(),
        }
    }

    /// The overrides in one line, for the cohort table's `design` column.
    pub(super) fn design(&self) -> String {
        let mut parts: Vec<String> = self.unset.iter().map(|p| format!("-{p}")).collect();
        flatten("", &self.set, &mut parts);
        for (j, v) in &self.torque_limits_per_kg {
            parts.push(format!("torque_limits_per_kg.{j}={v}"));
        }
        parts.join("; ")
    }
}

/// `t`'s leaves as `key.sub=value` lines under `prefix`.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(&key, sub, out),
            v => out.push(format!("{key}={v}")),
        }
    }
}

/// The variants file: `[[variant]]` and `[[impairment]]` tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Variants {
    /// The device variants (`[[variant]]`), in the file's order.
    pub variants: Vec<Variant>,
    /// The impairments (`[[impairment]]`), in the file's order.
    pub impairments: Vec<Variant>,
}

impl Default for Variants {
    /// The template alone: one variant `template`, one impairment `none`.
    fn default() -> Self {
        Variants {
            variants: vec![Variant::plain("template")],
            impairments: vec![Variant::plain("none")],
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
/// The variants file as written.
struct RawVariants {
    #[serde(default)]
    variant: Vec<toml::Spanned<RawVariant>>,
    #[serde(default)]
    impairment: Vec<toml::Spanned<RawVariant>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
/// One `[[variant]]` or `[[impairment]]` table as written.
struct RawVariant {
    id: String,
    description: Option<String>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    unset: Vec<String>,
    #[serde(default)]
    torque_limits_per_kg: toml::Table,
}

impl Variants {
    /// Reads and parses a variants file ([`Variants::parse`]).
    pub fn load(path: &Path) -> Result<Variants> {
        Self::parse(&crate::io::read_text(path)?, &path.display().to_string())
    }

    /// Parses a variants file; `file` names it in errors. A file without
    /// `[[variant]]` (or `[[impairment]]`) tables has the template's one.
    pub fn parse(src: &str, file: &str) -> Result<Variants> {
        let raw: RawVariants = toml::from_str(src).map_err(|e| {
            let line = e.span().map_or(1, |s| line_at(src, s.start));
            // the key written on that line names the field (toml keeps its path private)
            let text = src.lines().nth(line - 1).unwrap_or("").trim();
            let field = match text.split_once('=') {
                Some((k, _)) => k.trim().to_string(),
                None => text.trim_matches(['[', ']']).to_string(),
            };
            Error::input(
                format!("{file}:{line}: {field}"),
                e.message().trim().replace('\n', " "),
            )
        })?;
        let list = |raw: Vec<toml::Spanned<RawVariant>>, what: &str| -> Result<Vec<Variant>> {
            let mut out: Vec<Variant> = vec![];
            for r in raw {
                let place = format!("{file}:{}", line_at(src, r.span().start));
                let r = r.into_inner();
                if !cohort::is_id(&r.id) {
                    return Err(Error::input(
                        format!("{place}: {what}.id"),
                        format!("`{}` is not an id: 1-64 letters, digits, `_` or `-`", r.id),
                    ));
                }
                if out.iter().any(|v| v.id == r.id) {
                    return Err(Error::input(
                        format!("{place}: {what}.id"),
                        format!("`{}` is given twice", r.id),
                    ));
                }
                let mut per_kg = vec![];
                for (j, v) in &r.torque_limits_per_kg {
                    let x = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                    match x {
                        Some(x) if (0.0..=100.0).contains(&x) => per_kg.push((j.clone(), x)),
                        _ => {
                            return Err(Error::input(
                                format!("{place}: {what}.torque_limits_per_kg.{j}"),
                                format!("{v} is not a number between 0 and 100 N·m/kg"),
                            ));
                        }
                    }
                }
                out.push(Variant {
                    id: r.id,
                    description: r.description,
                    set: r.set,
                    unset: r.unset,
                    torque_limits_per_kg: per_kg,
                    place,
                });
            }
            Ok(out)
        };
        let mut v = Variants {
            variants: list(raw.variant, "variant")?,
            impairments: list(raw.impairment, "impairment")?,
        };
        let plain = Variants::default();
        if v.variants.is_empty() {
            v.variants = plain.variants;
        }
        if v.impairments.is_empty() {
            v.impairments = plain.impairments;
        }
        Ok(v)
    }
}
