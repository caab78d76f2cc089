//! Verdicts a clinician can trust (issue 28): a soft range the cost prefers is
//! never judged as a hard one, and a hard limit the start pose already passes
//! is named in the clinic's words with what to change, before any solve.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

/// Seed 003's S1 (examples/ddp_healthy.toml, seated at 120° of hip flexion)
/// with the hip's range narrowed to 110° of flexion, soft or hard.
fn narrowed_hip(hard: bool) -> Scenario {
    let d = std::f64::consts::PI / 180.0;
    let src = std::fs::read_to_string(example("ddp_healthy"))
        .unwrap()
        .replace(
            "joint_limits = \"anatomical\"",
            &format!(
                "q_min = [{:?}, {:?}, {:?}]\nq_max = [{:?}, 0.0, {:?}]\nhard_limits = {hard}",
                70.0 * d,
                -140.0 * d,
                -20.0 * d,
                120.0 * d,
                110.0 * d
            ),
        );
    Scenario::parse(&src, &example("ddp_healthy")).unwrap()
}

#[test]
fn a_soft_range_overshot_is_a_warning_that_names_the_joint() {
    let r = pipelines::run(&narrowed_hip(false)).unwrap();
    // the seated start is 10° past the soft range: the rise is found, and the
    // range check, not the verdict on the rise, says so
    assert_eq!(
        r.summary.status,
        Status::ConvergedWithWarnings,
        "{:?}",
        r.summary.message
    );
    let c = r
        .summary
        .checks
        .iter()
        .find(|c| c.name == "joint_ranges")
        .unwrap();
    assert!(!c.passed);
    assert!((c.value - 10.0).abs() < 1e-6, "{}", c.value);
    assert!(
        c.what
            .contains("hip flexion reached 120.0° against 110.0° at t = 0.00 s")
            && c.what.contains("soft"),
        "{}",
        c.what
    );
    let w = &r.summary.metrics["joint_limit_worst"];
    assert_eq!(
        (w["joint"].as_str(), w["hard"].as_bool()),
        (Some("hip"), Some(false))
    );
}

#[test]
fn a_hard_limit_the_start_already_passes_is_said_before_solving() {
    let r = pipelines::run(&narrowed_hip(true)).unwrap();
    assert_eq!(r.summary.status, Status::Infeasible);
    assert_eq!(r.summary.iterations, 0, "no solve");
    assert!(r.trajectory.is_none());
    let m = r.summary.message.unwrap();
    assert!(
        m.contains("the start pose (ddp.q0) already needs 120.0° of hip flexion, past its limit of 110.0° by 10.0°"),
        "{m}"
    );
}

/// Issue 28's patient: hip flexion at most 90° after a hip replacement, on a
/// 0.40 m chair that seats him past it; the verdict says so, with the chair's
/// keys to change.
#[test]
fn a_hip_precaution_the_chair_breaks_names_the_chair() {
    // his 0.40 m chair (the example's is 0.45 m, from which he rises within 90°)
    let src = std::fs::read_to_string(example("chair_rise_natural"))
        .unwrap()
        .replace("\nheight = 0.45", "\nheight = 0.40");
    assert!(src.contains("\nheight = 0.40"));
    let sc = Scenario::parse(
        &format!("{src}\n[subject.limits]\nhip = {{ flexion = [-20.0, 90.0] }}\n"),
        &example("chair_rise_natural"),
    )
    .unwrap();
    let r = pipelines::run(&sc).unwrap();
    assert_eq!(r.summary.status, Status::Infeasible);
    let m = r.summary.message.unwrap();
    eprintln!("{m}");
    assert!(
        m.contains("the seated pose on this chair")
            && m.contains("of hip flexion, past its limit of 90.0°")
            && m.contains("chair.height"),
        "{m}"
    );
}
