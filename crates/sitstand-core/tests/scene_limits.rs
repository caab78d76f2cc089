//! `[subject.limits]` read by the methods (issue 27): the scene states a
//! person's ranges (clinical degrees) and torques (N·m, per side) once, and
//! the ddp, direct and 3d methods bound their problems by them; a limit stated
//! both in the scene and in a method's own keys is an error, never a silent
//! choice.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp;
use sitstand_core::model::ranges::ClinicalAngle;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

/// The example `name` with `extra` appended (a table of its own).
fn with(name: &str, extra: &str) -> Scenario {
    let src = std::fs::read_to_string(example(name)).unwrap();
    let text = format!("{src}\n{extra}");
    Scenario::parse(&text, &example(name)).unwrap_or_else(|e| panic!("{e}\n{extra}"))
}

fn run_error(sc: &Scenario) -> String {
    match pipelines::run(sc) {
        Err(e) => e.to_string(),
        Ok(r) => panic!(
            "expected an error, got {:?}: {:?}",
            r.summary.status, r.summary.message
        ),
    }
}

#[test]
fn ddp_bounds_its_problem_by_the_stated_limits_lumped_over_both_legs() {
    let sc = with(
        "ddp_healthy",
        "[subject.limits]\nhip = { flexion = [-10.0, 100.0] }\nknee = { torque = [-200.0, 80.0] }\n",
    );
    let st = ddp::setup(&sc).unwrap();
    let p = &st.problem;
    let names = p.model.joint_names();
    let j = |n: &str| names.iter().position(|x| *x == n).unwrap();
    // hip flexion is the hip coordinate (docs/models.md): 100° is q = 100°
    let hip = ClinicalAngle::of("hip").unwrap();
    assert!((p.q_max[j("hip")] - hip.coordinate(100.0)).abs() < 1e-12);
    assert!((p.q_min[j("hip")] - hip.coordinate(-10.0)).abs() < 1e-12);
    // each side's torque, the lumped knee both legs' together
    assert_eq!(
        (p.tau_min[j("knee")], p.tau_max[j("knee")]),
        (-400.0, 160.0)
    );
    // the joints the subject says nothing of keep their defaults
    let base = ddp::setup(&Scenario::load(&example("ddp_healthy")).unwrap()).unwrap();
    assert_eq!(p.q_max[j("ankle")], base.problem.q_max[j("ankle")]);
    assert_eq!(p.tau_max[j("ankle")], f64::INFINITY);
    // a precaution is a hard limit, not a penalty the optimum may overshoot
    assert!(p.hard_limits && !base.problem.hard_limits);
}

/// The limit acts on the side of the torque it is stated for: the unlimited
/// rise's peak knee torque (of its sign) cut to 85 %, the other sign left
/// wide; the solve keeps every knot's torque within both bounds, and the run's
/// check reads the share of the bound on the side the joint pushes.
#[test]
fn ddp_keeps_a_one_sided_knee_torque_limit() {
    let free = pipelines::run(&Scenario::load(&example("ddp_healthy")).unwrap()).unwrap();
    assert_eq!(
        free.summary.status,
        Status::Converged,
        "{:?}",
        free.summary.message
    );
    let col = |r: &sitstand_core::outcome::RunResult| -> Vec<f64> {
        let t = r.trajectory.as_ref().unwrap();
        t.column("tau_knee").unwrap().to_vec()
    };
    let tau = col(&free);
    // the last row repeats the last control
    let tau = &tau[..tau.len() - 1];
    let (lo, hi) = tau
        .iter()
        .fold((0.0f64, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    // the larger side of the rise's knee torque is the one to limit
    let (bound, lumped) = if hi >= -lo {
        let b = 0.85 * hi;
        (format!("[-1000.0, {}]", b / 2.0), [-2000.0, b])
    } else {
        let b = 0.85 * lo;
        (format!("[{}, 1000.0]", b / 2.0), [b, 2000.0])
    };
    let sc = with(
        "ddp_healthy",
        &format!("[subject.limits]\nknee = {{ torque = {bound} }}\n"),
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
    let tau = col(&r);
    for t in &tau[..tau.len() - 1] {
        assert!(
            *t >= lumped[0] - 1e-6 && *t <= lumped[1] + 1e-6,
            "τ_knee {t} outside {lumped:?}"
        );
    }
    let knee = &r.summary.metrics["human_torques"]["knee"];
    assert_eq!(knee["limit_Nm"], serde_json::json!(lumped));
    let used = knee["limit_use"].as_f64().unwrap();
    // the bound is active: the optimum leans on it
    assert!(used > 0.98 && used <= 1.0 + 1e-6, "limit use {used}");
}

#[test]
fn a_limit_stated_in_the_scene_and_in_a_method_is_an_error() {
    let e = run_error(&with(
        "ddp_maximal_assist_a",
        "[subject.limits]\nknee = { torque = 30.0 }\n",
    ));
    assert!(
        e.contains("`knee` is stated twice") && e.contains("ddp.torque_limits"),
        "{e}"
    );
    let src = std::fs::read_to_string(example("ddp_healthy"))
        .unwrap()
        .replace(
            "joint_limits = \"anatomical\"",
            "q_min = [1.2, -2.4, -0.3]\nq_max = [2.1, 0.0, 2.1]",
        );
    let sc = Scenario::parse(
        &format!("{src}\n[subject.limits]\nhip = {{ flexion = [-20.0, 90.0] }}\n"),
        &example("ddp_healthy"),
    )
    .unwrap();
    let e = run_error(&sc);
    assert!(e.contains("range of `hip` is stated twice"), "{e}");
}

#[test]
fn direct_and_3d_bound_magnitudes_and_say_so_for_a_one_sided_torque() {
    for name in ["device_d", "standing3d_intact"] {
        let e = run_error(&with(
            name,
            "[subject.limits]\nknee = { torque = [-150.0, 120.0] }\n",
        ));
        assert!(
            e.contains("bounds |τ|") && e.contains("knee") && e.contains("ddp method"),
            "{name}: {e}"
        );
    }
}

/// Seed 000's injured person with a knee torque of the scene's: the direct
/// method's grid keeps |τ_knee| within it, and its own check reads it.
#[test]
fn direct_reads_a_stated_knee_torque() {
    let free = pipelines::run(&Scenario::load(&example("device_d")).unwrap()).unwrap();
    let peak = free.summary.metrics["peak_abs_tau_Nm"]["knee"].as_f64();
    let Some(peak) = peak else {
        panic!("metrics: {:?}", free.summary.metrics)
    };
    let limit = 0.9 * peak / 2.0;
    let r = pipelines::run(&with(
        "device_d",
        &format!("[subject.limits]\nknee = {{ torque = {limit} }}\n"),
    ))
    .unwrap();
    let lim = &r.summary.metrics["torque_limits"]["knee"];
    assert_eq!(
        lim["limit_Nm"].as_f64(),
        Some(2.0 * limit),
        "{:?}",
        r.summary.metrics
    );
    if matches!(
        r.summary.status,
        Status::Converged | Status::ConvergedWithWarnings
    ) {
        assert!(lim["peak_on_grid_Nm"].as_f64().unwrap() <= 2.0 * limit * (1.0 + 1e-6));
    }
}
