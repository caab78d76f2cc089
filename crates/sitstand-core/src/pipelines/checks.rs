//! Physics checks of a run: what a clinician or an engineer would ask of the
//! motion, beside what the solver says of itself. A solver can converge on a
//! motion that no person could make (a penalty is soft, a bound holds only where
//! it is imposed); each check states a quantity of the result, its limit and
//! whether it holds, and [`apply`] turns a converged (or completed) run with a
//! failed check into a run "with warnings".

use super::{Status, Summary};
use serde::Serialize;

/// One physics check of a run's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// A stable key, snake case (`zmp_inside_support`).
    pub name: String,
    /// What is checked, in words, for the report's verdict card.
    pub what: String,
    /// The value found and the limit it is held to, in `unit`.
    pub value: f64,
    pub limit: f64,
    pub unit: String,
    /// `value <= limit` for an upper limit, `value >= limit` for a lower one; a
    /// non-finite value never passes.
    pub passed: bool,
}

impl Check {
    /// Holds when `value ≤ limit`.
    pub fn at_most(name: &str, what: &str, value: f64, limit: f64, unit: &str) -> Check {
        Check::new(name, what, value, limit, unit, value <= limit)
    }

    /// Holds when `value ≥ limit`.
    pub fn at_least(name: &str, what: &str, value: f64, limit: f64, unit: &str) -> Check {
        Check::new(name, what, value, limit, unit, value >= limit)
    }

    fn new(name: &str, what: &str, value: f64, limit: f64, unit: &str, holds: bool) -> Check {
        Check {
            name: name.into(),
            what: what.into(),
            value,
            limit,
            unit: unit.into(),
            passed: holds && value.is_finite(),
        }
    }
}

/// Attach `checks` to the summary; a converged or completed run with a failed
/// check becomes `converged_with_warnings` / `completed_with_warnings` (still an
/// answer, exit code 3 on the command line), its message naming every failed check.
pub fn apply(summary: &mut Summary, checks: Vec<Check>) {
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| {
            format!(
                "{}: {:.4} {} against a limit of {:.4} {}",
                c.name, c.value, c.unit, c.limit, c.unit
            )
        })
        .collect();
    summary.checks = checks;
    if failed.is_empty() {
        return;
    }
    let warned = match summary.status {
        Status::Converged => Status::ConvergedWithWarnings,
        Status::Completed => Status::CompletedWithWarnings,
        other => other,
    };
    if warned != summary.status {
        summary.status = warned;
        let note = format!("physics checks failed: {}", failed.join("; "));
        summary.message = Some(match summary.message.take() {
            Some(m) => format!("{m}; {note}"),
            None => note,
        });
    }
}
