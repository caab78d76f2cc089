//! Pipelines: one per method, thin, each turning a [`Scenario`] into a [`RunResult`].

pub mod codesign;
pub mod codesign_device_d;
pub mod ddp;
pub mod ddp_legs;
pub mod device;
pub mod free_time;
pub mod inverse_dynamics;
pub mod ioc;
pub mod ioc_data;
pub mod ioc_fit;
pub mod ioc_loso;
pub mod ioc_presets;
pub mod ioc_run;
pub mod orthosis;
pub mod simulate;
pub mod standing3d;
pub mod sweep;
pub mod validate;

use crate::error::Result;
use crate::io::scenario::{Method, Scenario};

// the outcome types moved to `crate::outcome` and the file writers to
// `crate::output` (issue 27); these paths keep the methods compiling
pub use crate::outcome::ddp as ddp_outcome;
pub use crate::outcome::{Progress, RunResult, Silent, Status, Summary, checks, sqp_outcome};

/// Builds what the scenario's method needs before it solves (its problem, the
/// co-design's subjects, the controller's gains) and solves nothing: what only a
/// built problem can refuse, a `[[cost]]` term's keys, two terms of one name, LQR
/// weights whose Riccati equation has no solution, is then bad input at its line
/// (`file:line: field: what`), reported before a long run starts. The scenario's
/// parser does not do this: `io` reads and validates, it builds no problem.
pub fn check(scenario: &Scenario) -> Result<()> {
    match &scenario.method {
        Method::Ddp(_) => {
            if let Some(cs) = &scenario.codesign {
                codesign::subjects(scenario, cs)
                    .map_err(|e| scenario.error_at("codesign", "subject", e.to_string()))?;
            }
            // the build is the check: its errors are located
            ddp::setup(scenario).map(|_| ())
        }
        Method::Orthosis(s) => {
            // a pair whose Riccati equation cannot be solved is bad input at its
            // line, not a failure after the plan (issue 19)
            crate::solvers::riccati::double_integrator_lqr(3, s.lqr.q, s.lqr.r)
                .map(|_| ())
                .map_err(|e| {
                    scenario.error_at(
                        "orthosis.lqr",
                        "q",
                        format!(
                            "the LQR gains of q = {}, r = {} cannot be computed ({e}): bring q / r nearer 1",
                            s.lqr.q, s.lqr.r
                        ),
                    )
                })
        }
        _ => Ok(()),
    }
}

/// Run a scenario with the pipeline its `method` names, after [`check`] (a
/// plain DDP's check is its own first step, the problem's build, so it is not
/// built twice).
pub fn run(scenario: &Scenario) -> Result<RunResult> {
    run_with_progress(scenario, &Silent)
}

/// [`run`], reporting progress.
pub fn run_with_progress(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    if scenario.ddp().is_none() || scenario.codesign.is_some() {
        check(scenario)?;
    }
    match scenario.method {
        Method::Simulate(_) => simulate::run(scenario),
        Method::Orthosis(_) => orthosis::run(scenario, progress),
        Method::Ddp(_) if scenario.codesign.is_some() => codesign::run(scenario, progress),
        Method::Ddp(_) => ddp::run(scenario, progress),
        Method::Device(_) => device::run(scenario),
        Method::Standing3d(_) => standing3d::run(scenario),
    }
}
