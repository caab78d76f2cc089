//! A co-design's report: the designed subject's run, the design, the fixed and
//! designed objectives per subject, the robot's handle path, and the checks.

use super::{Lower, Setup, Solved, cohort_value, ddp, parameter_names};
use crate::devices::HandleRobot;
use crate::devices::handle_robot::{HandleReport, handle_report};
use crate::dynamics::{self, Data};
use crate::error::Result;
use crate::io::scenario::{CodesignSpec, DdpSpec, DesignPart, HandleSpec, Scenario};
use crate::outcome::balance::balance_metrics;
use crate::outcome::checks::{self, Check};
use crate::outcome::ddp::{DdpCheckInputs, ddp_checks, seat_phase};
use crate::outcome::{RunResult, Status, Summary};
use crate::solvers::ddp::{DdpSolution, OptimalControlProblem};
use serde_json::{Map, Value, json};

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

/// A handle report's violation counts, as `metrics.codesign.subjects[i].handle_*`.
fn handle_json(h: &HandleReport) -> Value {
    json!({"knots": h.rows.len(), "unreachable_knots": h.unreachable, "robot_joint_limit_knots": h.joint_limit, "outside_box_knots": h.outside_box})
}

/// The run's status from the DDP's, by the one map every method uses.
fn status(sol: &DdpSolution) -> (Status, Option<String>) {
    crate::outcome::ddp_outcome(&sol.status)
}

/// The seed's W4 effort term `Σ W4 τ² Δt` of a report's cost terms.
fn effort_term(m: &Map<String, Value>) -> f64 {
    m.get("cost_terms")
        .and_then(|t| t.get("effort"))
        .and_then(|e| e.get("value"))
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

/// Each joint's peak |τ| of the person (N·m) in a report's metrics.
fn peak_torques(m: &Map<String, Value>) -> Map<String, Value> {
    let Some(Value::Object(t)) = m.get("human_torques") else {
        return Map::new();
    };
    t.iter()
        .filter_map(|(j, v)| Some((j.clone(), json!(v.get("peak_abs_Nm")?.as_f64()?))))
        .collect()
}

/// What the design does to the person, beside its objective: every joint's
/// peak torque and the effort term with the fixed and with the designed
/// device (into `c`), and the checks that the design raises neither (a
/// device that lowers the objective by making the person fight it, e.g. a
/// spring held against while seated, is not a help; issue 28).
fn person_checks(
    fixed: &Map<String, Value>,
    designed: &Map<String, Value>,
    c: &mut Map<String, Value>,
) -> Vec<Check> {
    let (p0, p1) = (peak_torques(fixed), peak_torques(designed));
    let mut worst = (f64::NEG_INFINITY, String::new(), 0.0, 0.0);
    for (j, v1) in &p1 {
        let (t1, t0) = (v1.as_f64().unwrap_or(f64::NAN), num(p0.get(j)));
        let r = if t0 > 0.0 { t1 / t0 } else { f64::NAN };
        if r > worst.0 || r.is_nan() {
            worst = (r, j.clone(), t1, t0);
        }
    }
    c.insert("peak_torques_fixed_Nm".into(), Value::Object(p0));
    c.insert("peak_torques_designed_Nm".into(), Value::Object(p1));
    let (e0, e1) = (effort_term(fixed), effort_term(designed));
    let (r, joint, t1, t0) = worst;
    vec![
        Check::at_most(
            "person_peak_torque_not_raised",
            &format!(
                "no joint of the person needs a higher peak torque with the designed device than with the fixed one (largest ratio designed / fixed: the {joint}, {t1:.1} against {t0:.1} N·m)"
            ),
            r,
            1.0 + PERSON_TOLERANCE,
            "ratio",
        ),
        Check::at_most(
            "person_effort_not_raised",
            &format!(
                "the person's effort term (Σ W4 τ² Δt) is no higher with the designed device (designed / fixed: {e1:.1} against {e0:.1})"
            ),
            e1 / e0,
            1.0 + PERSON_TOLERANCE,
            "ratio",
        ),
    ]
}

/// How much (a share) a designed device may raise a peak torque or the effort
/// of the person before the check fails: the solver's tolerance, not a margin.
const PERSON_TOLERANCE: f64 = 1e-3;

fn num(v: Option<&Value>) -> f64 {
    v.and_then(Value::as_f64).unwrap_or(f64::NAN)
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
pub(super) struct Designs<'a> {
    /// The fixed design and every subject's solve at it.
    pub(super) fixed: (&'a [f64], &'a [Solved]),
    /// The chosen design and every subject's solve at it.
    pub(super) designed: (&'a [f64], &'a [Solved]),
}

/// The summary: the designed subject's run (the first subject's), the design,
/// the comparison with the fixed design per subject, and the checks.
pub(super) fn report(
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
    let mut c = design_record(cs, p0, design, &designed[0].gradient, meta);
    let rows = subject_rows(cs, lowers, (p0, fixed), (design, designed));
    // the comparison takes every solve's cost, converged or not: the fixed
    // arm's unmet constraints are what its (penalised) cost says
    let (jf, jd) = (cohort_value(cs, fixed), cohort_value(cs, designed));
    c.insert("cohort_objective_fixed".into(), json!(jf));
    c.insert("cohort_objective_designed".into(), json!(jd));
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
        let fixed_sol = &fixed[0].solution;
        let (rep, found) = designed_run(
            cs,
            (spec, scenario.task.balance_margin),
            l,
            (p0, fixed_sol),
            (design, sol),
            &mut c,
        );
        checks_list.extend(found);
        metrics = rep.metrics;
        table = Some(rep.table);
        if st == Status::Converged && !rep.task_achieved {
            st = Status::Infeasible;
        }
        extra.push(("gains.csv".to_string(), rep.gains));
    }
    // a reduction is a comparison of two answers: none when either solve failed
    let fixed_ok = fixed.iter().all(|f| status(&f.solution).0.is_success());
    if st.is_success() && fixed_ok {
        c.insert("reduction".into(), json!(1.0 - jd / jf));
    } else {
        c.insert("reduction".into(), Value::Null);
        c.insert(
            "reduction_withheld".into(),
            json!(if fixed_ok {
                "the designed solve gave no answer"
            } else {
                "the fixed design's solve gave no answer"
            }),
        );
    }
    c.insert("subjects".into(), json!(rows));
    metrics.insert("codesign".into(), Value::Object(c));
    let mut timing = Map::new();
    let secs = start.elapsed().as_secs_f64();
    timing.insert("codesign_seconds".into(), json!(secs));
    let mut summary = Summary::new(&scenario.name, "codesign", st)
        .with_objective(Some(jd))
        .with_iterations(designed.iter().map(|s| s.solution.iterations).sum())
        .with_seconds(secs)
        .with_message(message)
        .with_metrics(metrics)
        .with_timing(timing);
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

/// `metrics.codesign`'s description of the design: the part, formulation and
/// objective, the parameters with their units and box, the fixed and chosen
/// designs, the envelope gradient at the chosen one, and the search's `meta`.
fn design_record(
    cs: &CodesignSpec,
    p0: &[f64],
    design: &[f64],
    gradient: &[f64],
    meta: Map<String, Value>,
) -> Map<String, Value> {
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
    c.insert("envelope_gradient".into(), json!(gradient));
    for (k, v) in meta {
        c.insert(k, v);
    }
    c
}

/// One row per subject: its optimal cost at the fixed and at the chosen design,
/// the gain, both statuses, and (for the handle robot) both handle reports.
fn subject_rows(
    cs: &CodesignSpec,
    lowers: &[Lower],
    (p0, fixed): (&[f64], &[Solved]),
    (design, designed): (&[f64], &[Solved]),
) -> Vec<Value> {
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
    rows
}

/// The designed subject's DDP report at the chosen design, with the effort
/// terms of both designs put into `c`, and its checks: the handle's reach and
/// ranges for the robot, then the DDP's physics checks.
fn designed_run(
    cs: &CodesignSpec,
    (spec, balance_margin): (&DdpSpec, Option<f64>),
    l: &Lower,
    (p0, fixed_sol): (&[f64], &DdpSolution),
    (design, sol): (&[f64], &DdpSolution),
    c: &mut Map<String, Value>,
) -> (ddp::Report, Vec<Check>) {
    let setup_star = report_setup(l, design);
    let spec_star = spec_with_robot(spec, cs, design);
    let mut rep = ddp::report(&setup_star, &spec_star, sol);
    if setup_star.problem.model.welded_root() {
        balance_metrics(
            &mut rep.metrics,
            &rep.table,
            setup_star.problem.support,
            setup_star.body_weight,
        );
    }
    let fixed_rep = (!fixed_sol.x.is_empty()).then(|| {
        let s0 = report_setup(l, p0);
        ddp::report(&s0, &spec_with_robot(spec, cs, p0), fixed_sol)
    });
    let e1 = effort_term(&rep.metrics);
    let e0 = fixed_rep
        .as_ref()
        .map_or(f64::NAN, |r| effort_term(&r.metrics));
    c.insert("effort_term_fixed".into(), json!(e0));
    c.insert("effort_term_designed".into(), json!(e1));
    let mut found = vec![];
    if let Some(f) = &fixed_rep {
        found.extend(person_checks(&f.metrics, &rep.metrics, c));
    }
    if cs.part == DesignPart::HandleRobot {
        let h = robot_report(&l.setup, sol, design);
        found.push(Check::at_most(
            "handle_in_reach",
            "the designed robot reaches the handle at every knot (knots beyond reach)",
            h.unreachable as f64,
            0.0,
            "knots",
        ));
        found.push(Check::at_most("handle_in_ranges", "the designed robot holds the handle within its joint ranges at every knot (knots outside)", h.joint_limit as f64, 0.0, "knots"));
    }
    let seat = setup_star.problem.seat.and_then(|_| seat_phase(&rep.table));
    found.extend(ddp_checks(&DdpCheckInputs {
        table: &rep.table,
        metrics: &rep.metrics,
        zmp_window: setup_star.problem.support,
        body_weight: setup_star.body_weight,
        seat,
        welded_foot: setup_star.problem.model.welded_root(),
        balance_margin,
    }));
    (rep, found)
}
