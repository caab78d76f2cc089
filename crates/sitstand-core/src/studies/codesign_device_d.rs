//! Co-design of seed 000's device D (issue 17, item b; docs/codesign.md): its
//! link lengths and base position are decision variables of the same SQP as
//! the motion ([`DesignedDeviceSts`]: the parameters appended to the spline's
//! control points, bounded), so one solve chooses both.
//!
//! The run: the fixed design (`[device]`) solved as the `device` method solves
//! it, from its starts; the one problem from the same starts, each with the
//! fixed design; then the motion re-solved with the chosen design held, from the
//! one problem's motion. That last solve is the reported run (its trajectory,
//! the device's actuators by inverse dynamics with the designed geometry, its
//! physics checks), with the comparison in `metrics.codesign`.

use crate::devices::{AnyDevice, Parametric};
use crate::error::{Error, Result};
use crate::io::scenario::{CodesignSpec, DirectSpec, Scenario};
use crate::methods::direct::{self, Extra, Solved};
use crate::outcome::RunResult;
use crate::outcome::checks::Check;
use crate::problems::device_sts::{DesignedDeviceSts, DeviceDesign, DeviceStsProblem};
use crate::solvers::sqp::SqpSolution;
use serde_json::{Map, Value, json};

/// The fixed design: `[device]`'s `[l_i, l_ii, base_x, base_y]` (m), as
/// device D reads them from its table (its place does not depend on the grip).
pub(crate) fn fixed_design(scenario: &Scenario) -> Result<Vec<f64>> {
    let d = direct::scene_device(scenario, [0.0, 0.0])?;
    Ok(d.parameters().iter().map(|p| p.value).collect())
}

/// What only the built device can refuse: its fixed design inside the
/// `[codesign]` bounds and the loop closable at both end poses.
pub fn check(scenario: &Scenario) -> Result<()> {
    let p = fixed_design(scenario)?;
    scenario.check_device_d_design([p[0], p[1], p[2], p[3]])
}

/// The one problem built on the fixed design's motion problem `motion`.
pub(crate) fn designed_problem(
    motion: &DeviceStsProblem,
    cs: &CodesignSpec,
    fixed: &[f64],
) -> DesignedDeviceSts {
    DesignedDeviceSts {
        motion: motion.clone(),
        design: DeviceDesign {
            lower: cs.lower.clone(),
            upper: cs.upper.clone(),
            reference: fixed.to_vec(),
            weight: cs.regularisation,
            max_step: cs.max_step,
        },
    }
}

/// The motion with the device's parameters held at `design`, solved from the
/// device method's starts and `extra` ones: the lower level at one design (the
/// tests' local scan, and the reported run).
pub fn held_solve(
    scenario: &Scenario,
    design: &[f64],
    extra: &[Vec<f64>],
) -> Result<(DeviceStsProblem, AnyDevice, SqpSolution, Vec<SqpSolution>)> {
    let spec = device_spec(scenario)?;
    let mut prep = direct::prepare(scenario, spec, Some(design))?;
    prep.guesses.extend(extra.iter().cloned());
    let (sol, starts) = direct::solve(&prep.problem, &prep.guesses, spec.max_iterations);
    Ok((prep.problem, prep.device, sol, starts))
}

fn device_spec(scenario: &Scenario) -> Result<&DirectSpec> {
    scenario
        .direct()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [direct] table"))
}

/// The co-design's outcome: the fixed design's solve, the one problem's
/// (its best start and every start) and the chosen design.
pub struct Codesigned {
    /// The motion's SQP solve with the device at its fixed design.
    pub fixed: SqpSolution,
    /// The one problem's best solve: the motion's variables, then the design's.
    pub one_problem: SqpSolution,
    /// Every start's solve of the one problem.
    pub one_problem_starts: Vec<SqpSolution>,
    /// The chosen design, in the part's parameter order and units.
    pub design: Vec<f64>,
    /// The one problem's regularisation at its optimum (N²·m²).
    pub penalty: f64,
}

/// The fixed design's problem and its starts, and the one problem built on
/// it with the same starts (each with the fixed design appended).
pub struct Problems {
    /// The motion's problem with the device at its fixed design.
    pub motion: DeviceStsProblem,
    /// Its starts (the motion's variables).
    pub starts: Vec<Vec<f64>>,
    /// The one problem: the motion with the design as variables.
    pub designed: DesignedDeviceSts,
    /// Its starts: each of `starts` with the fixed design appended.
    pub designed_starts: Vec<Vec<f64>>,
}

/// [`Problems`] of a scenario (no solve but the vertical lift's, a start).
pub fn problems(scenario: &Scenario, cs: &CodesignSpec) -> Result<Problems> {
    let spec = device_spec(scenario)?;
    let p0 = fixed_design(scenario)?;
    let prep = direct::prepare(scenario, spec, None)?;
    let designed = designed_problem(&prep.problem, cs, &p0);
    let designed_starts = prep.guesses.iter().map(|g| designed.join(g, &p0)).collect();
    Ok(Problems {
        motion: prep.problem,
        starts: prep.guesses,
        designed,
        designed_starts,
    })
}

/// Solves the fixed design and the one problem from the same starts.
pub fn codesign(scenario: &Scenario, cs: &CodesignSpec) -> Result<Codesigned> {
    let spec = device_spec(scenario)?;
    let pr = problems(scenario, cs)?;
    let (fixed, _) = direct::solve(&pr.motion, &pr.starts, spec.max_iterations);
    let dp = &pr.designed;
    let (one, starts) = direct::solve(dp, &pr.designed_starts, spec.max_iterations);
    let design = dp.design_of(&one.x).to_vec();
    let penalty = dp.design_penalty(&one.x);
    Ok(Codesigned {
        fixed,
        one_problem: one,
        one_problem_starts: starts,
        design,
        penalty,
    })
}

/// Runs a `direct` scenario with `[codesign] part = "device_d"`: the fixed
/// design solved, the design chosen in one SQP with the motion, and both reported.
pub fn run(scenario: &Scenario) -> Result<RunResult> {
    let spec = device_spec(scenario)?;
    let cs = scenario
        .codesign
        .as_ref()
        .ok_or_else(|| Error::input(scenario.path.display().to_string(), "no [codesign] table"))?;
    let clock = std::time::Instant::now();
    let c = codesign(scenario, cs)?;
    // the reported run: the motion with the design held, from the one problem's
    let nm = c.one_problem.x.len() - c.design.len();
    let warm = c.one_problem.x[..nm].to_vec();
    let held = direct::prepare(scenario, spec, Some(&c.design))?;
    let (sol, starts) = direct::solve(
        &held.problem,
        std::slice::from_ref(&warm),
        spec.max_iterations,
    );
    let seconds = clock.elapsed().as_secs_f64();
    let solved = Solved::new(held.problem, held.device, sol, starts, seconds);
    let extra = Extra {
        method: Some("codesign"),
        metrics: codesign_metrics(cs, &fixed_design(scenario)?, &c, &solved),
        checks: codesign_checks(cs, &c, &solved),
    };
    Ok(direct::result(scenario, spec, &solved, extra))
}

/// `metrics.codesign`: the design beside the fixed one, and the human's effort
/// (the SQP objective: Σ τ² on the grid plus the wrench's regularisation) of each.
fn codesign_metrics(
    cs: &CodesignSpec,
    fixed: &[f64],
    c: &Codesigned,
    solved: &Solved,
) -> Map<String, Value> {
    let names = solved.device.parameters();
    let (jf, jd) = (c.fixed.objective, solved.solution.objective);
    let mut m = Map::new();
    m.insert("part".into(), json!(cs.part.name()));
    m.insert("formulation".into(), json!("one_problem"));
    m.insert(
        "parameters".into(),
        json!(names.iter().map(|p| p.name).collect::<Vec<_>>()),
    );
    m.insert(
        "units".into(),
        json!(names.iter().map(|p| p.unit).collect::<Vec<_>>()),
    );
    m.insert("lower".into(), json!(cs.lower));
    m.insert("upper".into(), json!(cs.upper));
    m.insert("fixed_design".into(), json!(fixed));
    m.insert("design".into(), json!(c.design));
    m.insert("objective_fixed".into(), json!(jf));
    m.insert("objective_designed".into(), json!(jd));
    m.insert("reduction".into(), json!(1.0 - jd / jf));
    m.insert(
        "status_fixed".into(),
        json!(crate::outcome::sqp_outcome(&c.fixed.status).0),
    );
    m.insert(
        "one_problem_objective".into(),
        json!(c.one_problem.objective),
    );
    m.insert("one_problem_regularisation".into(), json!(c.penalty));
    m.insert(
        "one_problem_iterations".into(),
        json!(c.one_problem.iterations),
    );
    m.insert(
        "one_problem_status".into(),
        json!(crate::outcome::sqp_outcome(&c.one_problem.status).0),
    );
    m.insert(
        "one_problem_starts_objectives".into(),
        json!(
            c.one_problem_starts
                .iter()
                .map(|s| s.status.is_solution().then_some(s.objective))
                .collect::<Vec<_>>()
        ),
    );
    let mut out = Map::new();
    out.insert("codesign".into(), Value::Object(m));
    out
}

/// The design within its bounds, and no worse for the person than the fixed
/// one (the closure and the reach are the device run's own checks, on the
/// designed device).
fn codesign_checks(cs: &CodesignSpec, c: &Codesigned, solved: &Solved) -> Vec<Check> {
    let excess = c
        .design
        .iter()
        .enumerate()
        .map(|(i, v)| (cs.lower[i] - v).max(v - cs.upper[i]).max(0.0))
        .fold(0.0f64, f64::max);
    vec![
        Check::at_most(
            "design_within_bounds",
            "largest excess of a designed parameter over its [lower, upper]",
            excess,
            1e-9,
            "m",
        ),
        Check::at_most(
            "design_no_worse",
            "the designed device's objective against the fixed design's (ratio)",
            solved.solution.objective / c.fixed.objective,
            1.0 + 1e-6,
            "ratio",
        ),
    ]
}
