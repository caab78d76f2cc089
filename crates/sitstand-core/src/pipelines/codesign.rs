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

use super::checks::{self, Check};
use super::ddp::{self, Setup};
use super::ddp_outcome::{DdpCheckInputs, ddp_checks, seat_phase};
use super::free_time::closed_loop_controls;
use super::{Progress, RunResult, Status, Summary};
use crate::devices::handle_robot::{HandleReport, handle_report};
use crate::devices::{HandleRobot, JointSpring, Parametric};
use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::io::scenario::{
    CodesignSpec, CohortObjective, DdpSpec, DesignPart, Formulation, HandleSpec, Scenario,
};
use crate::problems::sts::{FreeDesign, RobotWorkspace};
use crate::solvers::ddp::{Ddp, DdpSolution, DdpStatus, OptimalControlProblem};
use num_dual::Dual64;
use rayon::prelude::*;
use serde_json::{Map, Value, json};

/// One subject's lower level: its problem with the part installed, its DDP
/// settings, and where the next solve starts: the feedback policy of the last
/// optimum (`prev`) rolled out at the new design, else the controls `warm`.
pub struct Lower {
    pub id: String,
    pub setup: Setup,
    pub spec: DdpSpec,
    pub warm: Vec<f64>,
    pub prev: Option<DdpSolution>,
}

/// A lower-level solve at one design.
#[derive(Clone, Debug)]
pub struct Solved {
    pub solution: DdpSolution,
    /// `dJ*/dp` by the envelope theorem (springs; zero for held parameters).
    pub gradient: Vec<f64>,
}

/// The part's parameter names and units, in its order.
pub fn parameter_names(part: DesignPart) -> Vec<(&'static str, &'static str)> {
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
            pr.design.springs = vec![JointSpring {
                joint,
                stiffness: p[0],
                rest: p[1],
            }];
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

/// `dJ*/dp` at design `p` by the envelope theorem: the lower level's policy is
/// optimal, so the total derivative of `J*` is the partial one with the policy
/// held. The policy is DDP's, `u = ū + K (x − x̄)` (clamped to the bounds): the
/// optimum's controls with its feedback gains, whose per-knot stationarity
/// (`Q_u = 0`) is what the theorem needs. Holding the open-loop controls
/// instead is not usable here: the open-loop rollout of a rising person is an
/// unstable inverted pendulum and the joint-limit hinges (W5) are stiff, so the
/// small control gradient a converged DDP leaves times the controls' large
/// sensitivity to `p` swamps the answer (10⁴ against 2 in the knee-spring
/// test); the gains damp that growth. The derivative is exact, in forward mode
/// (dual numbers, one direction per parameter), through the problem with the
/// design as states (held: its step zero), seeded on the start state's design
/// entries. Held parameters get 0. The augmented-Lagrangian terms are not in
/// it: the springs' problems here have no hard constraints active.
pub fn envelope_gradient(
    setup: &Setup,
    cs: &CodesignSpec,
    p: &[f64],
    sol: &DdpSolution,
) -> Vec<f64> {
    let u = &sol.u;
    let nx_fixed = setup.problem.state_dim();
    let mut pr = setup.problem.clone();
    pr.design.set_values(p);
    let nu_fixed = pr.control_dim();
    pr.design.free = Some(FreeDesign {
        lower: cs.lower.clone(),
        upper: cs.upper.clone(),
        weight: 0.0,
    });
    // the start state, the design (scaled) appended
    let mut x0 = setup.x0.clone();
    x0.extend(pr.design.scaled(p));
    let (nu, n) = (pr.control_dim(), pr.knots());
    let (mut lo, mut hi) = (vec![0.0; nu], vec![0.0; nu]);
    let m = x0.len() - pr.design_dim();
    let (nr, nt) = (pr.running_dim(), pr.terminal_dim());
    let mut uf = vec![Dual64::from(0.0); n * nu];
    for k in 0..n {
        for i in 0..nu_fixed {
            uf[k * nu + i] = Dual64::from(u[k * nu_fixed + i]);
        }
    }
    let mut wr = vec![0.0; nr];
    let mut wt = vec![0.0; nt];
    pr.terminal_weights(&mut wt);
    (0..p.len())
        .map(|j| {
            let w = cs.upper[j] - cs.lower[j];
            if w <= 0.0 {
                return 0.0;
            }
            let mut s = pr.scratch::<Dual64>();
            let mut x: Vec<Dual64> = x0.iter().map(|v| Dual64::from(*v)).collect();
            x[m + j] = Dual64::new(x0[m + j], 1.0);
            let mut next = x.clone();
            let mut r = vec![Dual64::from(0.0); nr];
            let mut cost = Dual64::from(0.0);
            for k in 0..n {
                let uk = &mut uf[k * nu..(k + 1) * nu];
                // the policy: feedback on the motion's states
                pr.control_bounds(k, &mut lo, &mut hi);
                let xb = sol.state(k, nx_fixed);
                let gains = &sol.gains[k * nu_fixed * nx_fixed..(k + 1) * nu_fixed * nx_fixed];
                for i in 0..nu_fixed {
                    let mut v = Dual64::from(u[k * nu_fixed + i]);
                    for jx in 0..nx_fixed {
                        v += (x[jx] - xb[jx]) * gains[i * nx_fixed + jx];
                    }
                    uk[i] = if v.re < lo[i] || v.re > hi[i] {
                        Dual64::from(v.re.clamp(lo[i], hi[i]))
                    } else {
                        v
                    };
                }
                pr.dynamics_and_running(&mut s, k, &x, uk, &mut next, &mut r);
                pr.running_weights(k, &mut wr);
                for i in 0..nr {
                    cost += r[i] * r[i] * wr[i];
                }
                std::mem::swap(&mut x, &mut next);
            }
            let mut rt = vec![Dual64::from(0.0); nt];
            pr.terminal(&mut s, &x, &mut rt);
            for i in 0..nt {
                cost += rt[i] * rt[i] * wt[i];
            }
            // d/ds = w d/dp
            cost.eps / w
        })
        .collect()
}

/// The scenario's subjects: the scenario's own, or one scenario per
/// `[[codesign.subject]]` row (or CSV row), its `[subject]` replaced.
pub fn subjects(scenario: &Scenario, cs: &CodesignSpec) -> Result<Vec<(String, Scenario)>> {
    if !cs.several_subjects() {
        return Ok(vec![(scenario.name.clone(), scenario.clone())]);
    }
    let mut rows = cs.subject.clone();
    if let Some(csv) = &cs.subjects_csv {
        let dir = scenario.path.parent().unwrap_or(std::path::Path::new("."));
        rows.extend(read_subjects(&dir.join(csv), scenario)?);
    }
    let src = &cs.source;
    let file = scenario.path.display().to_string();
    let base: toml::Table =
        toml::from_str(src).map_err(|e| Error::input(file.clone(), e.message().to_string()))?;
    rows.iter()
        .map(|r| {
            let mut t = base.clone();
            t.remove("codesign");
            let mut sub = t
                .get("subject")
                .and_then(|s| s.as_table())
                .cloned()
                .unwrap_or_default();
            sub.remove("preset");
            sub.insert("mass".into(), r.mass.into());
            sub.insert("height".into(), r.height.into());
            sub.insert("sex".into(), r.sex.clone().into());
            t.insert("subject".into(), sub.into());
            if let (Some(lim), Some(d)) = (&r.torque_limits, t.get_mut("ddp")) {
                let v: Vec<toml::Value> = lim.iter().map(|x| (*x).into()).collect();
                d.as_table_mut()
                    .map(|d| d.insert("torque_limits".into(), v.into()));
            }
            t.insert("name".into(), format!("{}_{}", scenario.name, r.id).into());
            let text =
                toml::to_string(&t).map_err(|e| Error::input(file.clone(), e.to_string()))?;
            let sc = Scenario::parse(&text, &scenario.path).map_err(|e| {
                Error::input(
                    format!("{file}: codesign.subject `{}`", r.id),
                    e.to_string(),
                )
            })?;
            Ok((r.id.clone(), sc))
        })
        .collect()
}

/// The subjects of a cohort table (`io::cohort`'s format: `id,mass,height,sex`,
/// optional `<joint>_torque_limit` weakness columns, `age`, notes, `#` comments),
/// each weakness put into the template's `ddp.torque_limits` (the joints it does
/// not name keep the template's limit, or none). Errors name `file:line: column`.
fn read_subjects(
    path: &std::path::Path,
    scenario: &Scenario,
) -> Result<Vec<crate::io::scenario::CodesignSubject>> {
    let cohort = crate::io::cohort::read(path)?;
    let joints = scenario.human.model.joint_names();
    // the ddp ranges stop at 1e10: 1e9 stands for no limit, as in the examples
    let template = scenario
        .ddp()
        .and_then(|d| d.torque_limits.clone())
        .unwrap_or_else(|| vec![1e9; joints.len()]);
    cohort
        .subjects
        .iter()
        .map(|s| {
            let torque_limits = if s.torque_limits.is_empty() {
                None
            } else {
                let mut t = template.clone();
                for (joint, v) in &s.torque_limits {
                    let j = joints.iter().position(|n| n == joint).ok_or_else(|| {
                        Error::input(
                            format!("{}:{}: {joint}_torque_limit", cohort.file, s.line),
                            format!(
                                "the model has no joint `{joint}` (joints: {})",
                                joints.join(", ")
                            ),
                        )
                    })?;
                    t[j] = *v;
                }
                Some(t)
            };
            Ok(crate::io::scenario::CodesignSubject {
                id: s.id.clone(),
                mass: s.mass,
                height: s.height,
                sex: match s.sex {
                    crate::model::anthropometry::Sex::Male => "male",
                    crate::model::anthropometry::Sex::Female => "female",
                }
                .to_string(),
                torque_limits,
            })
        })
        .collect()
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

/// The outer search's record.
#[derive(Clone, Debug, Default)]
pub struct Outer {
    pub design: Vec<f64>,
    pub objective: f64,
    pub gradient: Vec<f64>,
    pub iterations: usize,
    pub evaluations: usize,
    pub history: Vec<f64>,
}

/// The bilevel search: projected gradient on the parameters scaled to their
/// box, Barzilai-Borwein steps with Armijo backtracking; it stops when the
/// projected step moves less than 10⁻⁴ of the box, or after
/// `cs.max_iterations` accepted steps.
pub fn bilevel(
    lowers: &mut [Lower],
    cs: &CodesignSpec,
    start: &[f64],
    progress: &dyn Progress,
) -> Outer {
    let np = cs.dim();
    let w: Vec<f64> = (0..np).map(|j| cs.upper[j] - cs.lower[j]).collect();
    let to_p = |s: &[f64]| -> Vec<f64> { (0..np).map(|j| cs.lower[j] + w[j] * s[j]).collect() };
    let mut s: Vec<f64> = (0..np)
        .map(|j| {
            if w[j] > 0.0 {
                (start[j] - cs.lower[j]) / w[j]
            } else {
                0.0
            }
        })
        .collect();
    let eval = |lowers: &mut [Lower], s: &[f64], keep: bool| {
        let solved = solve_all(lowers, cs, &to_p(s), keep);
        let (f, g) = cohort_objective(cs, &solved);
        // the gradient in the scaled variables
        (
            f,
            (0..np).map(|j| g[j] * w[j]).collect::<Vec<f64>>(),
            solved,
        )
    };
    let (mut f, mut g, _) = eval(lowers, &s, true);
    let mut out = Outer {
        evaluations: 1,
        history: vec![f],
        ..Default::default()
    };
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // the first step moves at most a twentieth of the box: a lower level
    // started from a policy far from its own optimum may settle in a worse one
    let mut step = if gmax > 0.0 { 0.05 / gmax } else { 0.0 };
    let project = |v: f64| v.clamp(0.0, 1.0);
    while out.iterations < cs.max_iterations && step > 0.0 {
        let trial: Vec<f64> = (0..np)
            .map(|j| {
                if w[j] > 0.0 {
                    project(s[j] - step * g[j])
                } else {
                    0.0
                }
            })
            .collect();
        let ds: Vec<f64> = (0..np).map(|j| trial[j] - s[j]).collect();
        if ds.iter().all(|d| d.abs() < 1e-4) {
            break;
        }
        let (ft, gt, solved) = eval(lowers, &trial, false);
        out.evaluations += 1;
        let decrease: f64 = (0..np).map(|j| -g[j] * ds[j]).sum();
        if ft.is_finite() && ft <= f - 1e-4 * decrease {
            let dg: Vec<f64> = (0..np).map(|j| gt[j] - g[j]).collect();
            let sy: f64 = (0..np).map(|j| ds[j] * dg[j]).sum();
            let ss: f64 = ds.iter().map(|d| d * d).sum();
            step = if sy > 0.0 { ss / sy } else { 2.0 * step };
            // the accepted point's optima are the next starts
            for (l, sv) in lowers.iter_mut().zip(&solved) {
                keep_start(l, &sv.solution);
            }
            s = trial;
            f = ft;
            g = gt;
            out.iterations += 1;
            out.history.push(f);
            progress.message(&format!(
                "co-design iteration {}: objective {f:.6e}, design {:?}",
                out.iterations,
                to_p(&s)
            ));
        } else {
            step *= 0.3;
            if step < 1e-8 {
                break;
            }
        }
    }
    out.design = to_p(&s);
    out.objective = f;
    out.gradient = (0..np)
        .map(|j| if w[j] > 0.0 { g[j] / w[j] } else { 0.0 })
        .collect();
    out
}

/// One problem: the design as states of the subject's DDP, from the fixed
/// design's optimum (its controls, the design's step zero). Returns the design
/// chosen and the solution.
pub fn one_problem(
    lower: &Lower,
    cs: &CodesignSpec,
    start: &[f64],
    warm: &[f64],
) -> (Vec<f64>, DdpSolution) {
    let mut setup = Setup {
        problem: lower.setup.problem.clone(),
        x0: vec![],
        u0: vec![],
        q0: lower.setup.q0.clone(),
        stand: lower.setup.stand.clone(),
        body_weight: lower.setup.body_weight,
    };
    let pr = &mut setup.problem;
    pr.design.set_values(start);
    let nu_fixed = pr.control_dim();
    // a weight far below the cost: it only keeps the design's Hessian definite
    let scale = Ddp::new(&*pr, ddp::settings(&lower.spec))
        .trajectory_cost(&lower.setup.x0, warm)
        .unwrap_or(1.0)
        .abs()
        .max(1.0);
    pr.design.free = Some(FreeDesign {
        lower: cs.lower.clone(),
        upper: cs.upper.clone(),
        weight: 1e-8 * scale,
    });
    restart(&mut setup, &lower.spec);
    let pr = &setup.problem;
    let nu = pr.control_dim();
    let mut u = vec![0.0; pr.knots() * nu];
    for k in 0..pr.knots() {
        u[k * nu..k * nu + nu_fixed].copy_from_slice(&warm[k * nu_fixed..(k + 1) * nu_fixed]);
    }
    let sol = Ddp::new(pr, ddp::settings(&lower.spec)).solve(&setup.x0, &u);
    let design = if sol.x.is_empty() {
        start.to_vec()
    } else {
        pr.design_at(sol.state(pr.knots(), pr.state_dim()))
    };
    (design, sol)
}

/// The hands' path (`[x, y, vx, vy]`, world) of a solution.
fn hand_path(setup: &Setup, sol: &DdpSolution) -> Vec<[f64; 4]> {
    let p = &setup.problem;
    let (n, nx) = (p.nq(), p.state_dim());
    let Some(a) = &p.assist else {
        return vec![];
    };
    let mut data = Data::new(&p.model);
    (0..=p.knots)
        .map(|k| {
            let x = sol.state(k, nx);
            dynamics::update_kinematics(&p.model, &mut data, &x[..n], &x[n..2 * n], &vec![0.0; n]);
            let pt = dynamics::point_position(&data, a.body, a.point);
            let pv = dynamics::point_velocity(&data, a.body, a.point);
            [pt[0], pt[1], pv[0], pv[1]]
        })
        .collect()
}

/// The handle path against the robot at design `p` (`[l₁, l₂, base_x, base_y]`).
fn robot_report(setup: &Setup, sol: &DdpSolution, p: &[f64]) -> HandleReport {
    let r = HandleRobot::from_base([p[2], p[3]], [p[0], p[1]]);
    handle_report(&hand_path(setup, sol), r.origin, r.links)
}

fn handle_json(h: &HandleReport) -> Value {
    json!({"knots": h.rows.len(), "unreachable_knots": h.unreachable, "robot_joint_limit_knots": h.joint_limit, "outside_box_knots": h.outside_box})
}

/// The run's status from the DDP's.
fn status(sol: &DdpSolution) -> (Status, Option<String>) {
    match &sol.status {
        DdpStatus::Converged => (Status::Converged, None),
        DdpStatus::IterationLimit => (
            Status::IterationLimit,
            Some("DDP reached its iteration limit".into()),
        ),
        DdpStatus::ConstraintsUnmet { violation } => (
            Status::Infeasible,
            Some(format!(
                "the constraints cannot be met: largest violation {violation:.3e}"
            )),
        ),
        DdpStatus::NumericalFailure(w) | DdpStatus::InvalidInput(w) => {
            (Status::NumericalFailure, Some(w.clone()))
        }
    }
}

/// The seed's W4 effort term `Σ W4 τ² Δt` of a report's cost terms.
fn effort_term(m: &Map<String, Value>) -> f64 {
    m.get("cost_terms")
        .and_then(|t| t.get("effort"))
        .and_then(|e| e.get("value"))
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

/// The DDP spec with the designed robot's handles, so that the report's handle
/// columns and violations are the designed arm's.
fn spec_with_robot(spec: &DdpSpec, cs: &CodesignSpec, p: &[f64]) -> DdpSpec {
    let mut s = spec.clone();
    if cs.part == DesignPart::HandleRobot {
        let r = HandleRobot::from_base([p[2], p[3]], [p[0], p[1]]);
        s.handles = Some(HandleSpec {
            origin: r.origin.to_vec(),
            link_lengths: Some(r.links.to_vec()),
            keep_in_workspace: Some(false),
        });
    }
    s
}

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
    report(scenario, cs, spec, &lowers, designs, meta, start_time)
}

/// The lower level's setup with `design` set, for reporting a solution made
/// with that design (no first guess: nothing is solved from it).
fn report_setup(l: &Lower, design: &[f64]) -> Setup {
    let mut s = Setup {
        problem: l.setup.problem.clone(),
        x0: l.setup.x0.clone(),
        u0: vec![],
        q0: l.setup.q0.clone(),
        stand: l.setup.stand.clone(),
        body_weight: l.setup.body_weight,
    };
    s.problem.design.set_values(design);
    s
}

/// The fixed design and the designed one, each with every subject's solve.
struct Designs<'a> {
    fixed: (&'a [f64], &'a [Solved]),
    designed: (&'a [f64], &'a [Solved]),
}

/// The summary: the designed subject's run (the first subject's), the design,
/// the comparison with the fixed design per subject, and the checks.
fn report(
    scenario: &Scenario,
    cs: &CodesignSpec,
    spec: &DdpSpec,
    lowers: &[Lower],
    designs: Designs<'_>,
    meta: Map<String, Value>,
    start: std::time::Instant,
) -> Result<RunResult> {
    let Designs {
        fixed: (p0, fixed),
        designed: (design, designed),
    } = designs;
    let l = &lowers[0];
    let sol = &designed[0].solution;
    let (mut st, message) = status(sol);
    let setup_star = report_setup(l, design);
    let mut c = Map::new();
    c.insert("part".into(), json!(cs.part.name()));
    c.insert("formulation".into(), json!(cs.formulation().name()));
    c.insert("objective".into(), json!(cs.objective.name()));
    let names = parameter_names(cs.part);
    c.insert(
        "parameters".into(),
        json!(names.iter().map(|n| n.0).collect::<Vec<_>>()),
    );
    c.insert(
        "units".into(),
        json!(names.iter().map(|n| n.1).collect::<Vec<_>>()),
    );
    c.insert("lower".into(), json!(cs.lower));
    c.insert("upper".into(), json!(cs.upper));
    c.insert("fixed_design".into(), json!(p0));
    c.insert("design".into(), json!(design));
    c.insert("envelope_gradient".into(), json!(designed[0].gradient));
    for (k, v) in meta {
        c.insert(k, v);
    }
    let mut rows = vec![];
    for ((lw, f), d) in lowers.iter().zip(fixed).zip(designed) {
        let (j0, j1) = (f.solution.cost, d.solution.cost);
        let mut row = json!({"id": lw.id, "objective_fixed": j0, "objective_designed": j1, "gain": 1.0 - j1 / j0, "status_fixed": format!("{:?}", f.solution.status), "status_designed": format!("{:?}", d.solution.status)});
        if cs.part == DesignPart::HandleRobot
            && !f.solution.x.is_empty()
            && !d.solution.x.is_empty()
        {
            row["handle_fixed"] = handle_json(&robot_report(&lw.setup, &f.solution, p0));
            row["handle_designed"] = handle_json(&robot_report(&lw.setup, &d.solution, design));
        }
        rows.push(row);
    }
    // the comparison takes every solve's cost, converged or not: the fixed
    // arm's unmet constraints are what its (penalised) cost says
    let (jf, jd) = (cohort_value(cs, fixed), cohort_value(cs, designed));
    c.insert("cohort_objective_fixed".into(), json!(jf));
    c.insert("cohort_objective_designed".into(), json!(jd));
    c.insert("reduction".into(), json!(1.0 - jd / jf));
    let mut checks_list = vec![Check::at_most(
        "design_no_worse",
        "the designed device's objective is no worse than the fixed design's (ratio)",
        jd / jf,
        1.0 + 1e-6,
        "ratio",
    )];
    let mut metrics = Map::new();
    let mut table = None;
    let mut extra = vec![];
    if !sol.x.is_empty() {
        let spec_star = spec_with_robot(spec, cs, design);
        let rep = ddp::report(&setup_star, &spec_star, sol);
        let fixed_rep = (!fixed[0].solution.x.is_empty()).then(|| {
            let s0 = report_setup(l, p0);
            ddp::report(&s0, &spec_with_robot(spec, cs, p0), &fixed[0].solution)
        });
        let e1 = effort_term(&rep.metrics);
        let e0 = fixed_rep
            .as_ref()
            .map_or(f64::NAN, |r| effort_term(&r.metrics));
        c.insert("effort_term_fixed".into(), json!(e0));
        c.insert("effort_term_designed".into(), json!(e1));
        if cs.part == DesignPart::HandleRobot {
            let h = robot_report(&l.setup, sol, design);
            checks_list.push(Check::at_most(
                "handle_in_reach",
                "the designed robot reaches the handle at every knot (knots beyond reach)",
                h.unreachable as f64,
                0.0,
                "knots",
            ));
            checks_list.push(Check::at_most("handle_in_ranges", "the designed robot holds the handle within its joint ranges at every knot (knots outside)", h.joint_limit as f64, 0.0, "knots"));
        }
        let seat = setup_star.problem.seat.and_then(|_| seat_phase(&rep.table));
        checks_list.extend(ddp_checks(&DdpCheckInputs {
            table: &rep.table,
            metrics: &rep.metrics,
            zmp_window: setup_star.problem.zmp_window,
            body_weight: setup_star.body_weight,
            seat,
            welded_foot: setup_star.problem.model.welded_root(),
        }));
        metrics = rep.metrics;
        table = Some(rep.table);
        if st == Status::Converged && !rep.task_achieved {
            st = Status::Infeasible;
        }
        extra.push(("gains.csv".to_string(), rep.gains));
    }
    c.insert("subjects".into(), json!(rows));
    metrics.insert("codesign".into(), Value::Object(c));
    let mut timing = Map::new();
    let secs = start.elapsed().as_secs_f64();
    timing.insert("codesign_seconds".into(), json!(secs));
    let mut summary = Summary {
        scenario: scenario.name.clone(),
        method: "codesign".into(),
        status: st,
        objective: Some(jd),
        iterations: designed.iter().map(|s| s.solution.iterations).sum(),
        solve_seconds: secs,
        message,
        metrics,
        timing,
        checks: vec![],
    };
    if st.is_success() {
        checks::apply(&mut summary, checks_list);
    } else {
        summary.checks = checks_list;
    }
    Ok(RunResult {
        summary,
        trajectory: table,
        extra,
    })
}

#[cfg(test)]
mod tests {
    use crate::io::scenario::Scenario;
    use std::path::{Path, PathBuf};

    /// The cohort template with its subjects from a table instead (`csv`,
    /// written to a temporary file, returned for removal: the subjects are read
    /// from it again).
    fn with_table(csv: &str, tag: &str) -> (crate::Result<Scenario>, PathBuf) {
        let ex = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/codesign_knee_spring_cohort.toml");
        let text = std::fs::read_to_string(&ex).unwrap();
        let head = &text[..text.find("[[codesign.subject]]").unwrap()];
        let file = std::env::temp_dir().join(format!(
            "sitstand_codesign_{tag}_{}.csv",
            std::process::id()
        ));
        std::fs::write(&file, csv).unwrap();
        let src = format!(
            "{head}subjects_csv = {:?}\n\n[output]\nsample_dt = 0.01\n",
            file.display().to_string()
        );
        (Scenario::parse(&src, &ex), file)
    }

    /// A cohort table (comments, `M`/`F`, a `<joint>_torque_limit` column) gives
    /// each subject its weakness as `ddp.torque_limits`, the other joints keeping
    /// the template's (none: 1e9); an empty cell leaves the template's limits.
    #[test]
    fn a_cohort_tables_weakness_becomes_the_subjects_torque_limits() {
        let csv = "# two people\nid,mass,height,sex,age,knee_torque_limit\nA,60,1.6,F,80,40\nB,80,1.8,male,,\n";
        let (sc, file) = with_table(csv, "ok");
        let sc = sc.unwrap();
        let cs = sc.codesign.clone().unwrap();
        let subs = super::subjects(&sc, &cs);
        let _ = std::fs::remove_file(&file);
        let subs = subs.unwrap();
        assert_eq!(subs.len(), 2);
        let names = subs[0].1.human.model.joint_names();
        let knee = names.iter().position(|n| *n == "knee").unwrap();
        let mut want = vec![1e9; names.len()];
        want[knee] = 40.0;
        assert_eq!(subs[0].1.ddp().unwrap().torque_limits, Some(want));
        assert_eq!(subs[1].1.ddp().unwrap().torque_limits, None);
        let bad = "id,mass,height,sex,wrist_torque_limit\nA,60,1.6,F,40\n";
        let (sc, file) = with_table(bad, "bad");
        let _ = std::fs::remove_file(&file);
        let e = sc.unwrap_err().to_string();
        assert!(
            !e.contains('\n')
                && e.contains(":2: wrist_torque_limit")
                && e.contains("no joint `wrist`"),
            "{e}"
        );
    }
}
