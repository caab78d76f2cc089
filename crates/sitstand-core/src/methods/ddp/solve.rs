//! The solve of a `[ddp]` scenario: the fitted preset's continuation start, the
//! free-time search or the fixed-horizon DDP (two legs, or one lumped body with
//! its optional Newton refinement), and how the solver's status reads.

use super::setup::free_time;
use crate::error::{Error, Result};
use crate::io::scenario::{DdpSpec, Refine, Scenario, TaskSpec};
use crate::outcome::Progress;
use crate::solvers::al_newton::{self, AlNewtonSettings};
use crate::solvers::ddp::{Ddp, DdpSettings, DdpSolution, DdpStatus, IterationLog};
use crate::strategies::Setup;
use crate::strategies::free_time::solve_free_time;
use serde_json::{Map, Value, json};

/// What the solve gave: the solution, with what the free-time search, the
/// two-leg split and the refinement add to the report.
pub(super) struct Solved {
    pub(super) solution: DdpSolution,
    /// `metrics.free_time` of a free-horizon solve.
    pub(super) free: Option<Value>,
    /// The two-leg split of the lumped torques, when the scenario has `[ddp.legs]`.
    pub(super) per_leg: Option<Vec<f64>>,
    /// `metrics.refinement`, and the refinement's time (s).
    pub(super) refinement: Option<(Value, f64)>,
}

/// Solves the scenario's problem from `setup.u0`: the free-time search when the
/// horizon is free, else one DDP at the fixed horizon (two legs solved as in
/// [`crate::strategies::legs`]; one body refined by Newton when asked).
pub(super) fn solve(
    scenario: &Scenario,
    spec: &DdpSpec,
    setup: &mut Setup,
    settings: DdpSettings,
    progress: &dyn Progress,
) -> Result<Solved> {
    let only = |solution| Solved {
        solution,
        free: None,
        per_leg: None,
        refinement: None,
    };
    if let Some(ft) = free_time(&scenario.task, setup) {
        let line = |m: &str| progress.message(m);
        let r = solve_free_time(
            &mut setup.problem,
            &settings,
            &setup.x0,
            &setup.u0,
            &ft,
            &line,
        );
        return match r {
            Ok(r) => {
                let meta = json!({
                    "bounds_s": ft.bounds,
                    "time_weight_per_s": ft.weight,
                    "status": format!("{:?}", r.status),
                    "evaluations": r.samples,
                    "ddp_iterations": r.iterations,
                });
                let mut sol = r.best.solution;
                sol.iterations = r.iterations;
                sol.seconds = r.seconds;
                Ok(Solved {
                    free: Some(meta),
                    ..only(sol)
                })
            }
            Err(failed) => Ok(only(*failed)),
        };
    }
    let report_line = |it: &IterationLog| {
        progress.message(&format!(
            "DDP iteration {} (outer {}): cost {:.6e}, step {:.3}, regularisation {:.1e}, constraint violation {:.1e}",
            it.iteration, it.outer, it.cost, it.step, it.regularization, it.violation
        ))
    };
    Ok(match &spec.legs {
        Some(legs) => {
            let (sol, split) = crate::strategies::legs::solve(setup, legs, settings, &report_line)
                .map_err(|e| Error::input(scenario.path.display().to_string(), e))?;
            Solved {
                per_leg: Some(split),
                ..only(sol)
            }
        }
        None => {
            let mut ddp = Ddp::new(&setup.problem, settings);
            ddp.observer = Some(&report_line);
            let sol = ddp.solve(&setup.x0, &setup.u0);
            let (sol, meta) = refine_solution(setup, spec.refine, sol, progress);
            Solved {
                refinement: meta,
                ..only(sol)
            }
        }
    })
}

/// The run's status and message from the DDP's status: the one map
/// ([`crate::outcome::ddp_outcome`]).
pub(super) use crate::outcome::ddp_outcome as status_of;

/// The Newton refinement of a DDP solution (`solvers::al_newton`), when the
/// scenario's `refine` asks for it: the refined solution replaces the DDP's
/// only when it converged (the KKT tests held) and is no costlier, or when the
/// DDP's point violated the limits beyond the refinement's tolerance (then the
/// higher cost is the price of feasibility); otherwise the DDP's stands and the
/// metrics say why. Returns the solution, and the `refinement` metrics with
/// the refinement's time.
fn refine_solution(
    setup: &Setup,
    when: Refine,
    sol: DdpSolution,
    progress: &dyn Progress,
) -> (DdpSolution, Option<(serde_json::Value, f64)>) {
    // the augmented Lagrangian raised its penalty: the limits were active
    let active = sol.outer_iterations > 1;
    let wanted = match when {
        Refine::Never => false,
        Refine::Always => true,
        Refine::Auto => active,
    };
    if !wanted || sol.x.is_empty() || !matches!(sol.status, DdpStatus::Converged) {
        return (sol, None);
    }
    progress.message("Newton refinement of the DDP solution to its KKT conditions");
    let set = AlNewtonSettings::default();
    let p = &setup.problem;
    match al_newton::refine(p, &setup.x0, &sol, &set) {
        Ok((r, rep)) => {
            // a costlier refined point is better only when it buys feasibility
            // the DDP's point lacked (its hard limits hold to 1e-3 rad, the
            // refinement's to 1e-7)
            let cheaper = r.cost <= sol.cost * (1.0 + 1e-9);
            let feasible = sol.constraint_violation > set.constraint_tolerance;
            let accepted = r.status == DdpStatus::Converged && (cheaper || feasible);
            let meta = json!({
                "status": format!("{:?}", r.status),
                "accepted": accepted,
                "ddp_objective": sol.cost,
                "ddp_constraint_violation": sol.constraint_violation,
                "objective": r.cost,
                "constraint_violation": rep.violation,
                "newton_decrement": rep.stationarity,
                "complementarity": rep.complementarity,
                "outer_iterations": rep.outer_iterations,
                "newton_steps": rep.newton_steps,
            });
            (if accepted { r } else { sol }, Some((meta, rep.seconds)))
        }
        Err(why) => {
            let meta = json!({"status": "failed", "accepted": false, "message": why});
            (sol, Some((meta, 0.0)))
        }
    }
}

/// timing.json of a solve: its time, per iteration and per phase.
pub(super) fn timing_of(sol: &DdpSolution) -> Map<String, Value> {
    let mut timing = Map::new();
    timing.insert("solve_seconds".into(), json!(sol.seconds));
    timing.insert(
        "seconds_per_iteration".into(),
        json!(sol.seconds / sol.iterations.max(1) as f64),
    );
    timing.insert(
        "phase_seconds".into(),
        json!({"expansions": sol.phase_seconds[0], "backward_passes": sol.phase_seconds[1], "line_searches": sol.phase_seconds[2]}),
    );
    timing
}

/// For a weight preset fitted by `sitstand fit`, the controls of its optimum
/// reached by continuation from the Table 2 column it was fitted from
/// ([`crate::strategies::continuation::solve_by_continuation`], the fit's lower level), at the
/// horizon of the first solve (the free time's guess): the start of the run's
/// own solve. Why: the fitted presets lie far from Table 2 (the natural one at
/// 10⁻² × two of its weights), where a cold solve from the seated controls
/// reached the DDP's iteration limit for two of the six STS_SB subjects
/// (docs/validation.md), while the fit had reached the same weights by short
/// steps. None for a Table 2 column; the continuation's steps, or why it failed.
pub fn fitted_preset_start(
    task: &TaskSpec,
    setup: &Setup,
    settings: &DdpSettings,
) -> Option<std::result::Result<(Vec<f64>, usize), String>> {
    use crate::papers::geravand2016::WEIGHT_NAMES;
    use crate::strategies::continuation::{get_weight, set_weight};
    let base = crate::strategies::presets::base(task.weights.name())?;
    let mut p = setup.problem.clone();
    if let Some(ft) = free_time(task, setup) {
        p.dt = ft.guess / p.knots as f64;
    }
    let wb = setup.body_weight;
    let mut target = vec![];
    for name in WEIGHT_NAMES {
        let (Some(now), Some(from)) = (
            get_weight(&p, name, wb),
            crate::strategies::presets::table2_weight(&base, name),
        ) else {
            continue;
        };
        if (now - from).abs() > 1e-12 * from.abs() && now > 0.0 && from > 0.0 {
            target.push((name.to_string(), now));
            set_weight(&mut p, name, from, wb);
        }
    }
    if target.is_empty() {
        return None;
    }
    Some((|| {
        let lower = crate::strategies::continuation::lower_settings(settings);
        let (x0, u0) = (&setup.x0, &setup.u0);
        let (sol, _, steps) = crate::strategies::continuation::solve_by_continuation(
            &mut p,
            (x0, u0),
            wb,
            &target,
            &lower,
        )?;
        Ok((sol.u, steps))
    })())
}

/// [`fitted_preset_start`] as the run's start: `setup.u0` replaced, and what
/// `metrics.preset_continuation` says.
pub(super) fn start_fitted_preset(
    task: &TaskSpec,
    setup: &mut Setup,
    settings: &DdpSettings,
) -> Option<serde_json::Value> {
    match fitted_preset_start(task, setup, settings)? {
        Ok((u, steps)) => {
            setup.u0 = u;
            Some(json!({ "from": "table2", "steps": steps }))
        }
        Err(why) => Some(json!({ "failed": why })),
    }
}
