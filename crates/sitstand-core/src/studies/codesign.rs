//! Co-design: a device's parameters chosen with the motion (docs/codesign.md).
//!
//! The lower level is seed 003's DDP ([`super::ddp`]) with a device part in it:
//! a passive spring in the torque balance, or the handle robot's joint ranges
//! and reach as hard constraints on the hands. Two formulations:
//!
//! - **one problem**: the parameters are states of the same DDP, set by a control
//!   at knot 0 within their bounds ([`crate::problems::sts::FreeDesign`]): DDP
//!   then optimises the design and the motion together;
//! - **bilevel** (springs, and always for several subjects, whose motions are
//!   separate DDPs): an outer projected-gradient search on the parameters, each
//!   step re-solving every subject's motion (rayon), the gradient from the
//!   envelope theorem: at the lower level's optimum `dJ*/dp = ∂L/∂p`, the
//!   derivative of the cost with the optimal controls held, which is the
//!   derivative of a rollout (two rollouts per parameter, no re-solve).

mod gradient;
mod report;
mod search;
mod subjects;

pub use gradient::envelope_gradient;
use search::{bilevel, one_problem};
pub use subjects::subjects;

use crate::devices::{HandleRobot, JointSpring, Parametric};
use crate::error::{Error, Result};
use crate::io::scenario::{
    CodesignSpec, CohortObjective, DdpSpec, DesignPart, Formulation, Scenario,
};
use crate::methods::ddp;
use crate::outcome::{Progress, RunResult};
use crate::problems::sts::RobotWorkspace;
use crate::solvers::ddp::{Ddp, DdpSolution, DdpStatus, OptimalControlProblem};
use crate::strategies::Setup;
use crate::strategies::free_time::closed_loop_controls;
use rayon::prelude::*;
use report::Designs;
use serde_json::{Map, json};

/// One subject's lower level: its problem with the part installed, its DDP
/// settings, and where the next solve starts: the feedback policy of the last
/// optimum (`prev`) rolled out at the new design, else the controls `warm`.
pub struct Lower {
    /// The subject's id (`[[codesign.subject]] id`, or the scenario's name).
    pub id: String,
    /// The subject's DDP problem with the part installed at the current design.
    pub setup: Setup,
    /// The subject's `[ddp]`, for its solver settings and start state.
    pub spec: DdpSpec,
    /// The controls the next solve starts from when there is no `prev`.
    pub warm: Vec<f64>,
    /// The last converged optimum, whose feedback policy gives the next start.
    pub prev: Option<DdpSolution>,
}

/// A lower-level solve at one design.
#[derive(Clone, Debug)]
pub struct Solved {
    /// The lower level's DDP solution at that design.
    pub solution: DdpSolution,
    /// `dJ*/dp` by the envelope theorem (springs; zero for held parameters).
    pub gradient: Vec<f64>,
}

/// The part's parameter names and units, in its order.
pub(crate) fn parameter_names(part: DesignPart) -> Vec<(&'static str, &'static str)> {
    let p = match part {
        DesignPart::KneeSpring | DesignPart::HipSpring => JointSpring {
            joint: 0,
            stiffness: 0.0,
            rest: 0.0,
        }
        .parameters(),
        DesignPart::HandleRobot => HandleRobot::from_base([0.0; 2], [1.0; 2]).parameters(),
        DesignPart::DeviceD => crate::devices::DeviceD::new([0.0; 2], 1.0, 1.0, 1.0, 1.0)
            .map(|d| d.parameters())
            .unwrap_or_default(),
    };
    p.iter().map(|q| (q.name, q.unit)).collect()
}

/// The fixed design (and the search's start): `[codesign] start`, else no
/// spring (zero stiffness, rest 0), else the robot of `[ddp.handles]`.
pub fn start_design(cs: &CodesignSpec, spec: &DdpSpec) -> Vec<f64> {
    if let Some(s) = &cs.start {
        return s.clone();
    }
    match cs.part {
        DesignPart::KneeSpring | DesignPart::HipSpring => vec![0.0, 0.0],
        // device D is designed in its own SQP (`codesign_device_d`), from [device]
        DesignPart::DeviceD => cs.lower.clone(),
        DesignPart::HandleRobot => {
            let h = spec.handles.as_ref();
            let origin = h.map_or([-0.75, 1.05], |h| [h.origin[0], h.origin[1]]);
            let l = h
                .and_then(|h| h.link_lengths.as_ref())
                .map_or(crate::devices::handle_robot::ROBOT_LINKS, |l| [l[0], l[1]]);
            HandleRobot { origin, links: l }
                .parameters()
                .iter()
                .map(|p| p.value)
                .collect()
        }
    }
}

/// Puts the part into the problem at design `p`, held (not a decision variable),
/// and rebuilds the start state and the first guess.
pub fn install(setup: &mut Setup, cs: &CodesignSpec, spec: &DdpSpec, p: &[f64]) -> Result<()> {
    let pr = &mut setup.problem;
    match cs.part {
        DesignPart::KneeSpring | DesignPart::HipSpring => {
            let name = if cs.part == DesignPart::KneeSpring {
                "knee"
            } else {
                "hip"
            };
            let joint = pr
                .model
                .joint_names()
                .iter()
                .position(|j| *j == name)
                .ok_or_else(|| Error::Model(format!("no `{name}` joint for the spring")))?;
            // the designed spring beside any scene spring on another joint (the
            // same joint is refused at load: one spring there, the designed one)
            pr.design.springs.retain(|s| s.joint != joint);
            pr.design.springs.push(JointSpring {
                joint,
                stiffness: p[0],
                rest: p[1],
            });
        }
        DesignPart::HandleRobot => {
            let a = pr.assist.as_ref().ok_or_else(|| {
                Error::Model("the handle robot's co-design needs [ddp.assist] at the hands".into())
            })?;
            // the robot's own ranges and reach replace the paper's box
            pr.workspace = None;
            pr.design.robot = Some(RobotWorkspace {
                body: a.body,
                point: a.point,
                robot: HandleRobot::from_base([p[2], p[3]], [p[0], p[1]]),
                margin: cs.margin,
            });
            pr.build_cost()
                .map_err(|e| Error::Model(format!("cost: {e}")))?;
        }
        DesignPart::DeviceD => {
            return Err(Error::Model(
                "device D is designed in the device method's SQP, not in a DDP".into(),
            ));
        }
    }
    pr.design.free = None;
    restart(setup, spec);
    Ok(())
}

/// The start state and first guess for the problem's current dimensions.
fn restart(setup: &mut Setup, spec: &DdpSpec) {
    let pr = &setup.problem;
    setup.x0 = match &spec.v0 {
        Some(v0) => pr.initial_state_moving(&setup.q0, v0),
        None => pr.initial_state(&setup.q0),
    };
    setup.u0 = pr.initial_controls(&setup.q0);
}

/// The lower level solved at design `p` from `warm`, with its envelope gradient.
pub fn solve_at(lower: &Lower, cs: &CodesignSpec, p: &[f64]) -> Solved {
    let mut pr = lower.setup.problem.clone();
    pr.design.set_values(p);
    let settings = ddp::settings(&lower.spec);
    // the open-loop controls of another design drift off (the rising person is
    // an inverted pendulum); the old optimum's policy stays near its motion
    let start = match &lower.prev {
        Some(prev) => closed_loop_controls(&pr, &lower.setup.x0, prev),
        None => lower.warm.clone(),
    };
    let solution = Ddp::new(&pr, settings.clone()).solve(&lower.setup.x0, &start);
    let gradient = if solution.x.is_empty() || cs.part == DesignPart::HandleRobot {
        vec![0.0; p.len()]
    } else {
        envelope_gradient(&lower.setup, cs, p, &solution)
    };
    Solved { solution, gradient }
}

/// One lower level per subject, the part installed at design `p`, not solved.
pub fn lowers(scenario: &Scenario, cs: &CodesignSpec, p: &[f64]) -> Result<Vec<Lower>> {
    subjects(scenario, cs)?
        .into_iter()
        .map(|(id, sc)| {
            let spec = sc
                .ddp()
                .cloned()
                .ok_or_else(|| Error::input(sc.path.display().to_string(), "no [ddp] table"))?;
            let mut setup = ddp::setup(&sc)?;
            install(&mut setup, cs, &spec, p)?;
            let warm = setup.u0.clone();
            Ok(Lower {
                id,
                setup,
                spec,
                warm,
                prev: None,
            })
        })
        .collect()
}

/// Every subject solved at design `p` (in parallel), each from its warm start;
/// the warm starts move to the new optima when `keep` is set.
pub fn solve_all(lowers: &mut [Lower], cs: &CodesignSpec, p: &[f64], keep: bool) -> Vec<Solved> {
    let out: Vec<Solved> = lowers.par_iter().map(|l| solve_at(l, cs, p)).collect();
    if keep {
        for (l, s) in lowers.iter_mut().zip(&out) {
            keep_start(l, &s.solution);
        }
    }
    out
}

/// A converged solution becomes the lower level's next start.
fn keep_start(l: &mut Lower, sol: &DdpSolution) {
    if sol.u.is_empty() || !sol.cost.is_finite() {
        return;
    }
    l.warm = sol.u.clone();
    // only an optimum's policy is worth following
    if sol.status == DdpStatus::Converged {
        l.prev = Some(sol.clone());
    }
}

/// The cohort's objective (mean or worst of the subjects' optimal costs) and
/// its gradient (the mean of the gradients, or the worst subject's).
pub fn cohort_objective(cs: &CodesignSpec, solved: &[Solved]) -> (f64, Vec<f64>) {
    let m = solved.len() as f64;
    let np = cs.dim();
    // a design where some subject's motion did not converge has no objective
    if solved
        .iter()
        .any(|s| s.solution.status != DdpStatus::Converged)
    {
        return (f64::NAN, vec![0.0; np]);
    }
    match cs.objective {
        CohortObjective::Mean => {
            let f = solved.iter().map(|s| s.solution.cost).sum::<f64>() / m;
            let g = (0..np)
                .map(|j| solved.iter().map(|s| s.gradient[j]).sum::<f64>() / m)
                .collect();
            (f, g)
        }
        CohortObjective::Worst => {
            let w = (0..solved.len())
                .max_by(|&a, &b| solved[a].solution.cost.total_cmp(&solved[b].solution.cost))
                .unwrap_or(0);
            (solved[w].solution.cost, solved[w].gradient.clone())
        }
    }
}

/// The cohort's objective from the costs alone, whatever the solves' statuses.
fn cohort_value(cs: &CodesignSpec, solved: &[Solved]) -> f64 {
    let costs = solved.iter().map(|s| s.solution.cost);
    match cs.objective {
        CohortObjective::Mean => costs.sum::<f64>() / solved.len() as f64,
        CohortObjective::Worst => costs.fold(f64::NEG_INFINITY, f64::max),
    }
}

/// Runs a `[codesign]` scenario: every subject's motion optimised at the fixed
/// design, the design chosen (one problem, or the bilevel search), every
/// subject re-solved at it, and the comparison reported.
pub fn run(scenario: &Scenario, progress: &dyn Progress) -> Result<RunResult> {
    let file = scenario.path.display().to_string();
    let cs = scenario
        .codesign
        .as_ref()
        .ok_or_else(|| Error::input(file.clone(), "no [codesign] table"))?;
    let spec = scenario
        .ddp()
        .ok_or_else(|| Error::input(file.clone(), "no [ddp] table"))?;
    let start_time = std::time::Instant::now();
    let p0 = start_design(cs, spec);
    let mut lowers = lowers(scenario, cs, &p0)?;
    // the fixed design, each subject's motion optimised for it
    let fixed = solve_all(&mut lowers, cs, &p0, true);
    let mut meta = Map::new();
    let (design, designed) = match cs.formulation() {
        Formulation::OneProblem => {
            let (design, sol) = one_problem(&lowers[0], cs, &p0, &lowers[0].warm);
            meta.insert("one_problem_objective".into(), json!(sol.cost));
            meta.insert("one_problem_iterations".into(), json!(sol.iterations));
            meta.insert(
                "one_problem_status".into(),
                json!(format!("{:?}", sol.status)),
            );
            // the motion at the chosen design, as the lower level (design held),
            // from the one problem's motion
            if !sol.x.is_empty() {
                let knots = lowers[0].setup.problem.knots;
                let (nu, nf) = (sol.u.len() / knots, lowers[0].setup.problem.control_dim());
                let warm: Vec<f64> = (0..knots)
                    .flat_map(|k| sol.u[k * nu..k * nu + nf].iter().copied())
                    .collect();
                lowers[0].warm = warm;
                lowers[0].prev = None;
            }
            let solved = solve_all(&mut lowers, cs, &design, true);
            (design, solved)
        }
        Formulation::Bilevel => {
            let out = bilevel(&mut lowers, cs, &p0, progress);
            meta.insert("outer_iterations".into(), json!(out.iterations));
            meta.insert("outer_evaluations".into(), json!(out.evaluations));
            meta.insert("outer_history".into(), json!(out.history));
            let solved = solve_all(&mut lowers, cs, &out.design, true);
            (out.design, solved)
        }
    };
    progress.finish();
    let designs = Designs {
        fixed: (&p0, &fixed),
        designed: (&design, &designed),
    };
    report::report(scenario, cs, spec, &lowers, designs, meta, start_time)
}
