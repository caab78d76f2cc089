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

pub(super) fn check(cx: &Ctx, o: &OutputSpec) -> Result<()> {
    if !(o.sample_dt.is_finite() && o.sample_dt > 0.0) {
        return Err(cx.err(
            "output",
            "sample_dt",
            "must be a positive number of seconds",
        ));
    }
    Ok(())
}
