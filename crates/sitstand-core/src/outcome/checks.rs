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
    /// The value found, in `unit`.
    pub value: f64,
    /// The limit the value is held to, in `unit`.
    pub limit: f64,
    /// The unit of `value` and `limit` as written in the summary (`m`, `N`,
    /// `rad`, `knots`).
    pub unit: String,
    /// Whether `limit` is an upper (`at_most`) or a lower (`at_least`) limit.
    pub bound: Bound,
    /// `value <= limit` for an upper limit, `value >= limit` for a lower one; a
    /// non-finite value never passes.
    pub passed: bool,
}

/// Which side of its limit a check's value must stay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// An upper limit: the check holds when `value ≤ limit`.
    AtMost,
    /// A lower limit: the check holds when `value ≥ limit`.
    AtLeast,
}

impl Check {
    /// Holds when `value ≤ limit`.
    pub fn at_most(name: &str, what: &str, value: f64, limit: f64, unit: &str) -> Check {
        Check::new(name, what, value, limit, unit, Bound::AtMost)
    }

    /// Holds when `value ≥ limit`.
    pub fn at_least(name: &str, what: &str, value: f64, limit: f64, unit: &str) -> Check {
        Check::new(name, what, value, limit, unit, Bound::AtLeast)
    }

    fn new(name: &str, what: &str, value: f64, limit: f64, unit: &str, bound: Bound) -> Check {
        let holds = match bound {
            Bound::AtMost => value <= limit,
            Bound::AtLeast => value >= limit,
        };
        Check {
            name: name.into(),
            what: what.into(),
            value,
            limit,
            unit: unit.into(),
            bound,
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
                "{}: {} {} against a limit of {} {}",
                c.name,
                fmt_number(c.value),
                c.unit,
                fmt_number(c.limit),
                c.unit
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

/// How far (m) a point may lie outside the base of support before the check
/// fails: the foot's outline comes from de Leva's length ratios and a heel placed
/// at a round 25 % of the foot behind the ankle, so a centimetre is within what
/// the model knows of the foot.
pub(crate) const SUPPORT_TOLERANCE: f64 = 0.01;

/// How far (rad) a joint may pass its range before the check fails: half a
/// degree, below what a goniometer resolves.
pub(crate) const RANGE_TOLERANCE: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The distance (m, ≥ 0) by which the interval `[lo, hi]` a point swept leaves
/// the support `[front, back]`; 0 when it stays inside, infinite for an empty or
/// non-finite sweep (no point to judge: never a pass).
pub fn excursion(lo: f64, hi: f64, front: f64, back: f64) -> f64 {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return f64::INFINITY;
    }
    (front - lo).max(hi - back).max(0.0)
}

/// `name` for a point that must stay inside the base of support, with the
/// tolerance [`SUPPORT_TOLERANCE`].
pub(crate) fn inside_support(
    name: &str,
    what: &str,
    lo: f64,
    hi: f64,
    front: f64,
    back: f64,
) -> Check {
    Check::at_most(
        name,
        what,
        excursion(lo, hi, front, back),
        SUPPORT_TOLERANCE,
        "m",
    )
}

/// One check per joint with a finite limit: the peak |τ| against it (N·m).
/// `peaks` and `limits` are in joint order; a joint without a limit (infinite)
/// has no check.
pub(crate) fn torques_within(names: &[&str], peaks: &[f64], limits: &[f64]) -> Vec<Check> {
    names
        .iter()
        .zip(peaks.iter().zip(limits))
        .filter(|(_, (_, l))| l.is_finite())
        .map(|(j, (p, l))| {
            Check::at_most(
                &format!("torque_{j}"),
                &format!("peak |torque| at the {j} within the subject's limit"),
                *p,
                *l,
                "N·m",
            )
        })
        .collect()
}

/// One check per joint with a range: by how much (rad, ≥ 0) the swept interval
/// `[lo, hi]` leaves `[q_min, q_max]`, held to [`RANGE_TOLERANCE`].
pub(crate) fn ranges_within(
    names: &[&str],
    swept: &[[f64; 2]],
    ranges: &[Option<(f64, f64)>],
) -> Vec<Check> {
    names
        .iter()
        .zip(swept.iter().zip(ranges))
        .filter_map(|(j, (s, r))| {
            let (q_min, q_max) = (*r)?;
            let out = excursion(s[0], s[1], q_min, q_max);
            Some(Check::at_most(
                &format!("range_{j}"),
                &format!(
                    "largest excursion of the {j} beyond its range [{:.0}°, {:.0}°]",
                    q_min.to_degrees(),
                    q_max.to_degrees()
                ),
                out,
                RANGE_TOLERANCE,
                "rad",
            ))
        })
        .collect()
}

/// The failed checks, one line each (`name: value unit against a limit of …`).
pub fn failed_lines(checks: &[Check]) -> Vec<String> {
    checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| {
            format!(
                "{}: {} {} against a limit of {} {} ({})",
                c.name,
                fmt_number(c.value),
                c.unit,
                fmt_number(c.limit),
                c.unit,
                c.what
            )
        })
        .collect()
}

/// A number as the verdict prints it: four significant decimals, scientific
/// outside [1e-3, 1e5).
pub(crate) fn fmt_number(x: f64) -> String {
    if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e9 {
        format!("{x:.0}")
    } else if x != 0.0 && x.is_finite() && (x.abs() < 1e-3 || x.abs() >= 1e5) {
        format!("{x:.4e}")
    } else if x.is_finite() {
        format!("{x:.4}")
    } else {
        format!("{x}")
    }
}
