//! The DDP pipeline with two legs (`[ddp.legs]`): the lumped problem solved with
//! its leg torques split into a left and a right leg (`problems::two_legs`),
//! reported as the lumped run plus each leg's torques.

use super::Setup;
use crate::io::csv::Table;
use crate::io::scenario::LegsSpec;
use crate::problems::sts::StsProblem;
use crate::problems::two_legs::TwoLegs;
use crate::solvers::ddp::{Ddp, DdpSettings, DdpSolution, IterationLog};
use serde_json::{Map, json};

const SIDES: [&str; 2] = ["left", "right"];

/// Solve with two legs; the solution in the lumped problem's controls, and the
/// per-leg torques (`N × [left legs, right legs]`).
pub(crate) fn solve(
    setup: &Setup,
    legs: &LegsSpec,
    settings: DdpSettings,
    observer: &(dyn Fn(&IterationLog) + Sync),
) -> Result<(DdpSolution, Vec<f64>), String> {
    let neg = |v: &[f64]| v.iter().map(|t| -t).collect::<Vec<f64>>();
    let (l, r) = (&legs.left_torque_limits, &legs.right_torque_limits);
    let problem = TwoLegs::new(&setup.problem, [neg(l), neg(r)], [l.clone(), r.clone()])?;
    let mut ddp = Ddp::new(&problem, settings);
    ddp.observer = Some(observer);
    let sol = ddp.solve(&setup.x0, &problem.split(&setup.u0));
    Ok(problem.to_lumped(&sol))
}

/// Each leg's torque columns (`tau_<joint>_left`, `..._right`; the last knot
/// repeats the last control, as the lumped columns do) and peaks.
pub(crate) fn add_to_report(
    table: &mut Table,
    metrics: &mut Map<String, serde_json::Value>,
    p: &StsProblem,
    legs: &LegsSpec,
    split: &[f64],
) {
    let l = legs.left_torque_limits.len();
    let names = p.model.joint_names();
    for side in SIDES {
        for name in &names[..l] {
            table.columns.push(format!("tau_{name}_{side}"));
        }
    }
    let knots = split.len() / (2 * l);
    for (k, row) in table.rows.iter_mut().enumerate() {
        let k = k.min(knots.saturating_sub(1));
        row.extend_from_slice(&split[k * 2 * l..(k + 1) * 2 * l]);
    }
    let mut peaks = Map::new();
    for (side, limits) in SIDES
        .iter()
        .zip([&legs.left_torque_limits, &legs.right_torque_limits])
    {
        let s = if *side == "left" { 0 } else { 1 };
        for (j, name) in names[..l].iter().enumerate() {
            let peak = (0..knots)
                .map(|k| split[k * 2 * l + s * l + j].abs())
                .fold(0.0, f64::max);
            peaks.insert(
                format!("{name}_{side}"),
                json!({"peak_nm": peak, "limit_nm": limits[j]}),
            );
        }
    }
    metrics.insert("leg_torques".into(), json!(peaks));
}
