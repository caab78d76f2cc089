//! Balance over a rise: how far inside the base of support the zero-moment
//! point stayed where the floor carried the person (`balance_margin_m`), how
//! long it stood at the edge, and the check of a stated least margin
//! (`task.balance_margin`). Every method with a floor reaction reads these.

use super::checks::Check;
use crate::io::csv::Table;
use serde_json::{Map, Value, json};

/// How far inside its base of support a rise kept its balance: the smallest
/// distance (m) of the ZMP inside `window` over the knots where the floor
/// carries at least `min_load` (N), negative where it left the window, and how
/// long (s) it stayed within [`EDGE`] of the window's edge (or beyond it).
/// `None` without `zmp_x`/`grf_y` columns or with no loaded knot.
pub(crate) fn balance(table: &Table, window: [f64; 2], min_load: f64) -> Option<(f64, f64)> {
    let t = table.column("time")?;
    let z = table.column("zmp_x")?;
    let fy = table.column("grf_y")?;
    let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    let inside: Vec<f64> = z
        .iter()
        .zip(&fy)
        .filter(|(z, f)| z.is_finite() && **f >= min_load)
        .map(|(z, _)| (z - window[0]).min(window[1] - z))
        .collect();
    let least = inside.iter().cloned().reduce(f64::min)?;
    let edge = inside.iter().filter(|&&m| m < EDGE).count() as f64 * dt;
    Some((least, edge))
}

/// Within this distance (m) of the foot's edge a ZMP is "at the edge": the
/// centimetre the model's foot outline is uncertain by
/// ([`super::checks::SUPPORT_TOLERANCE`]).
pub const EDGE: f64 = 0.01;

/// How far (m) a balance margin may fall short of the stated minimum: the
/// window is a hinge penalty of the cost, which its optimum overshoots by
/// millimetres.
pub(crate) const MARGIN_TOLERANCE: f64 = 0.005;

/// The balance metrics of a trajectory with `time`, `zmp_x` and `grf_y`: `balance_margin_m` (the least
/// distance of the ZMP inside the base of support `support` where the floor
/// carries ≥ 5 % of the weight, negative outside) and `balance_at_edge_s` (how
/// long it was within a centimetre of the edge, or past it).
pub fn balance_metrics(
    metrics: &mut Map<String, Value>,
    table: &Table,
    support: [f64; 2],
    body_weight: f64,
) {
    if let Some((margin, edge)) = balance(table, support, 0.05 * body_weight) {
        metrics.insert("balance_margin_m".into(), json!(margin));
        metrics.insert("balance_at_edge_s".into(), json!(edge));
    }
}

/// The check of a stated balance margin `least` (m) against the margin a run
/// kept (`margin`, m; NaN when it has none: never a pass).
pub(crate) fn balance_check(margin: f64, least: f64) -> Check {
    Check::at_least(
        "balance_margin",
        &format!(
            "the ZMP keeps at least {:.0} mm inside the foot wherever the floor carries the person (the stated task.balance_margin, less {:.0} mm for the cost's hinge)",
            least * 1e3,
            MARGIN_TOLERANCE * 1e3
        ),
        margin,
        least - MARGIN_TOLERANCE,
        "m",
    )
}
