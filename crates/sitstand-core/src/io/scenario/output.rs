//! `[output]`: what a run writes besides its summary.

use super::Ctx;
use crate::error::Result;
use serde::Deserialize;

/// Output settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between rows of `trajectory.csv` (s).
    #[serde(default = "default_sample_dt")]
    pub sample_dt: f64,
}

fn default_sample_dt() -> f64 {
    0.01
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            sample_dt: default_sample_dt(),
        }
    }
}

/// Most rows a sampled trajectory may have (about 100 MB of CSV for the widest).
pub const MAX_ROWS: f64 = 1e6;

/// `duration`: of the methods that sample their trajectory at `sample_dt` itself
/// (the others sample at a multiple of their step).
pub(super) fn check(cx: &Ctx, o: &OutputSpec, duration: Option<f64>) -> Result<()> {
    if !(o.sample_dt.is_finite() && o.sample_dt > 0.0 && o.sample_dt <= 600.0) {
        return Err(cx.err(
            "output",
            "sample_dt",
            "must be a positive number of seconds, at most 600",
        ));
    }
    if let Some(d) = duration {
        let rows = d / o.sample_dt + 1.0;
        if !(2.0 - 1e-9..=MAX_ROWS).contains(&rows) {
            return Err(cx.err(
                "output",
                "sample_dt",
                format!(
                    "gives {rows:.3e} rows over the {d} s movement: needs between 2 and {MAX_ROWS:.0e} (sample_dt between {:.3e} s and {d} s)",
                    d / (MAX_ROWS - 1.0)
                ),
            ));
        }
    }
    Ok(())
}
