//! Crocoddyl's three-link STS benchmark (../shared/peers/croc_three_link.py) as a
//! shipped scenario: a model without a foot, a cost of the user's own. Crocoddyl
//! 3.2.1's Box-FDDP reports 68.914 (issue 15: 68.9142) on the identical problem.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::path::PathBuf;

#[test]
fn the_crocoddyl_problem_reaches_crocoddyls_optimum() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/ddp_crocoddyl_three_link.toml");
    let r = pipelines::run(&Scenario::load(&path).unwrap()).unwrap();
    // converged; the problem has no joint limits and its optimum passes the
    // anatomical ranges, which the checks say
    assert_eq!(
        r.summary.status,
        Status::ConvergedWithWarnings,
        "{:?}",
        r.summary.message
    );
    let failed: Vec<&str> = r
        .summary
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(failed, ["joint_ranges"]);
    let j = r.summary.objective.unwrap();
    assert!(
        (j - 68.9142).abs() < 5e-4,
        "objective {j}, Crocoddyl 68.9142"
    );
    // the box on the torques holds at every knot, and is active
    let t = r.trajectory.unwrap();
    let peak = ["tau_ankle", "tau_knee", "tau_hip"]
        .iter()
        .flat_map(|c| t.column(c).unwrap())
        .fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(peak <= 250.0 + 1e-9 && peak > 249.0, "peak |tau| {peak}");
}

#[test]
fn a_footless_model_needs_a_cost_of_its_own() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/ddp_crocoddyl_three_link.toml");
    let src = std::fs::read_to_string(&path)
        .unwrap()
        .replace("replace_default_cost = true", "");
    let e = Scenario::parse(&src, &path).unwrap_err().to_string();
    assert!(e.contains("subject.preset") && e.contains("welded"), "{e}");
}
