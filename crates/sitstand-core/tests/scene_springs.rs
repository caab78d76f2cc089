//! A joint spring as the scene's `[device]` (issue 27: `kind = "knee_spring"`
//! / `"hip_spring"`, each with its own table): the ddp method adds it to the
//! torque balance with no edit of its own, and the rise it finds obeys
//! `M q̈ + h = τ_person + τ_spring` at every knot, checked by an independent
//! inverse dynamics of the written trajectory.

use sitstand_core::dynamics::{self, Data};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

fn with(name: &str, extra: &str) -> Scenario {
    let src = std::fs::read_to_string(example(name)).unwrap();
    Scenario::parse(&format!("{src}\n{extra}"), &example(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn error(name: &str, extra: &str) -> String {
    let src = std::fs::read_to_string(example(name)).unwrap();
    Scenario::parse(&format!("{src}\n{extra}"), &example(name))
        .and_then(|sc| pipelines::check(&sc).map(|_| sc))
        .unwrap_err()
        .to_string()
}

#[test]
fn a_knee_spring_joins_the_torque_balance_under_ddp() {
    let (k, rest) = (60.0, -0.3);
    let sc = with(
        "ddp_healthy",
        &format!("[device]\nkind = \"knee_spring\"\nstiffness = {k}\nrest = {rest}\n"),
    );
    let r = pipelines::run(&sc).unwrap();
    assert!(
        matches!(
            r.summary.status,
            Status::Converged | Status::ConvergedWithWarnings
        ),
        "{:?}: {:?}",
        r.summary.status,
        r.summary.message
    );
    let t = r.trajectory.as_ref().unwrap();
    let col = |c: &str| t.column(c).unwrap().to_vec();
    let joints = ["ankle", "knee", "hip"];
    let q: Vec<Vec<f64>> = joints.iter().map(|j| col(&format!("q_{j}"))).collect();
    let v: Vec<Vec<f64>> = joints.iter().map(|j| col(&format!("qd_{j}"))).collect();
    let a: Vec<Vec<f64>> = joints.iter().map(|j| col(&format!("qdd_{j}"))).collect();
    let tau: Vec<Vec<f64>> = joints.iter().map(|j| col(&format!("tau_{j}"))).collect();
    let model = &sc.human.model;
    let mut data = Data::new(model);
    let mut peak = 0.0f64;
    for i in 0..t.rows.len() {
        let at = |m: &[Vec<f64>]| [m[0][i], m[1][i], m[2][i]];
        let id = dynamics::rnea(model, &mut data, &at(&q), &at(&v), &at(&a)).to_vec();
        let spring = -k * (q[1][i] - rest);
        peak = peak.max(spring.abs());
        // what the joints needed, less what the person gave: the spring's, at
        // the knee only
        for j in 0..3 {
            let want = if j == 1 { spring } else { 0.0 };
            let got = id[j] - tau[j][i];
            assert!(
                (got - want).abs() < 1e-6 * (1.0 + id[j].abs()),
                "row {i}, {}: {got} against {want}",
                joints[j]
            );
        }
    }
    let s = &r.summary.metrics["springs"][0];
    assert_eq!(s["joint"], "knee");
    assert_eq!(s["stiffness_Nm_per_rad"].as_f64(), Some(k));
    // the report's peak is over the controlled knots (the last row repeats)
    let reported = s["peak_torque_Nm"].as_f64().unwrap();
    assert!(
        reported <= peak + 1e-9 && reported > 0.9 * peak,
        "{reported} against {peak}"
    );
}

#[test]
fn a_spring_is_not_held_and_its_keys_are_its_own() {
    // the direct method holds devices: a spring is refused at its kind
    let src = std::fs::read_to_string(example("device_d"))
        .unwrap()
        .replace("kind = \"d\"", "kind = \"knee_spring\"\nstiffness = 50.0");
    let e = Scenario::parse(&src, &example("device_d"))
        .and_then(|sc| pipelines::check(&sc).map(|_| sc))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("device.kind") && e.contains("acts across the knee and is not held"),
        "{e}"
    );
    // a misspelt key, on its own line
    let e = error(
        "ddp_healthy",
        "[device]\nkind = \"hip_spring\"\nstiffness = 50.0\nrset = 0.1\n",
    );
    assert!(
        e.contains("device.rset: unknown key for device `hip_spring`"),
        "{e}"
    );
    let e = error(
        "ddp_healthy",
        "[device]\nkind = \"hip_spring\"\nstiffness = -5.0\n",
    );
    assert!(
        e.contains("device.stiffness: -5 is not between 0 and 10000"),
        "{e}"
    );
    // co-design of the knee's spring beside the scene's knee spring: one of them
    let e = error(
        "codesign_knee_spring",
        "[device]\nkind = \"knee_spring\"\nstiffness = 50.0\n",
    );
    assert!(
        e.contains("codesign.part") && e.contains("already a knee_spring"),
        "{e}"
    );
}
