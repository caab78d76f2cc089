//! A scenario run: its method chosen by `method`, or the co-design study its
//! `[codesign]` table asks for, after the checks only a built problem can make.
//! The studies over many runs (sweeps, validation, fits) call [`run`] for each.

use crate::error::Result;
use crate::io::scenario::{Method, Scenario};

use crate::methods::{controller, ddp, direct, simulate, standing3d};
use crate::outcome::{Progress, RunResult, Silent};
use crate::studies::{codesign, codesign_device_d};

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
        Method::Controller(s) => {
            // a pair whose Riccati equation cannot be solved is bad input at its
            // line, not a failure after the plan (issue 19)
            crate::solvers::riccati::double_integrator_lqr(3, s.lqr.q, s.lqr.r)
                .map(|_| ())
                .map_err(|e| {
                    scenario.error_at(
                        "controller.lqr",
                        "q",
                        format!(
                            "the LQR gains of q = {}, r = {} cannot be computed ({e}): bring q / r nearer 1",
                            s.lqr.q, s.lqr.r
                        ),
                    )
                })
        }
        Method::Direct(_) if scenario.codesign.is_some() => codesign_device_d::check(scenario),
        // the device is built from its own keys: a misspelt key, an unknown
        // kind, is refused before the solve, on the table's line
        Method::Direct(_) => direct::scene_device(scenario, [0.0, 0.0]).map(|_| ()),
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
        Method::Controller(_) => controller::run(scenario, progress),
        Method::Ddp(_) if scenario.codesign.is_some() => codesign::run(scenario, progress),
        Method::Ddp(_) => ddp::run(scenario, progress),
        Method::Direct(_) if scenario.codesign.is_some() => codesign_device_d::run(scenario),
        Method::Direct(_) => direct::run(scenario),
        Method::Standing3d(_) => standing3d::run(scenario),
    }
}
