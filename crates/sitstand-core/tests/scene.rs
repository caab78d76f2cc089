//! One scene, any method (issue 27): the same `[device]` table, a device added by
//! one file and one registration line (the wall bar of docs/extending.md), run
//! under the `ddp` method (seed 003's shooting problem, the device held through
//! the interaction wrench) and the `direct` method (seed 000's B-spline
//! transcription, the device closing the arm's loop), through the scenario
//! format and `pipelines::run`, with no method, parser or pipeline knowing it.
//! And the scene's old per-method form is refused with what to write instead.

use sitstand_core::devices::wall_bar::REACH_MARGIN;
use sitstand_core::dynamics::{self, Data};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

fn parse(src: &str) -> Scenario {
    Scenario::parse(src, Path::new("scene.toml")).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

fn error(src: &str) -> String {
    Scenario::parse(src, Path::new("scene.toml"))
        .and_then(|sc| pipelines::check(&sc).map(|_| sc))
        .unwrap_err()
        .to_string()
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", s.join(", "))
}

/// The rail the person holds in both methods, 1 m long, running forward (−x)
/// from 0.3 m behind the sitting grip: every key the wall bar has, none of
/// them placed (the height and the ends default to the sitting grip).
const RAIL: &str = "[device]\nkind = \"wall_bar\"\n";

/// Seed 003's person with arms (examples/ddp_moderate_assist_a.toml's seated
/// pose), the arm reaching 0.3 m forward at shoulder height, where a grab rail
/// is: the start pose by the two-link inverse kinematics of the arm.
fn ddp_scene() -> String {
    let template = "method = \"ddp\"\n[subject]\nmass = 74.0\nheight = 1.72\nsex = \"male\"\nsegments = \"six_body\"\n[task]\nhorizon = 1.5\nweights = \"assisted_elderly\"\n[ddp]\ndt = 0.01\nq0 = [2.0071286397934789, -2.0071286397934789, 2.0943951023931953, 2.0071286397934789, -0.6108652381980153]\ntorque_limits = [100.0, 100.0, 50.0, 1e9, 1e9]\n[ddp.assist]\nat = \"hands\"\n";
    let st = ddp::setup(&parse(template)).unwrap();
    let m = &st.problem.model;
    let (ua, fa) = (m.body("upper_arm").unwrap(), m.body("forearm").unwrap());
    let (l4, l5) = (m.bodies[ua].length, m.bodies[fa].length);
    let mut q = st.q0.clone();
    let mut data = Data::new(m);
    dynamics::forward_kinematics(m, &mut data, &q);
    let reach = [-0.3, 0.0];
    let d2 = reach[0] * reach[0] + reach[1] * reach[1];
    let elbow = -((d2 - l4 * l4 - l5 * l5) / (2.0 * l4 * l5)).acos();
    let arm = reach[1].atan2(reach[0]) - (l5 * elbow.sin()).atan2(l4 + l5 * elbow.cos());
    let trunk: f64 = q[..3].iter().sum();
    q[3] = (arm - trunk).rem_euclid(2.0 * PI);
    q[4] = elbow;
    format!(
        "method = \"ddp\"\n[subject]\nmass = 74.0\nheight = 1.72\nsex = \"male\"\nsegments = \"six_body\"\n[task]\nhorizon = 1.5\nweights = \"assisted_elderly\"\n[ddp]\ndt = 0.01\nq0 = {}\ntorque_limits = [100.0, 100.0, 50.0, 1e9, 1e9]\n{RAIL}",
        list(&q)
    )
}

/// Seed 000's person (examples/device_d.toml) on a rail at the sitting grip's
/// height: the forearm is held horizontal, so the upright standing arm cannot
/// reach down to it; the person stands with the trunk leant forward by the least
/// angle the arm allows, and a quarter degree more.
fn direct_scene(rail: &str) -> String {
    let sc = parse(&std::fs::read_to_string(example("device_d")).unwrap());
    let m = &sc.human.model;
    let l: Vec<f64> = m.bodies.iter().map(|b| b.length).collect();
    let sit = sc.direct().unwrap().sit.as_ref().unwrap();
    // the sitting hand: absolute angles θ₁…θ₄, the forearm horizontal (θ₅ = π)
    let abs = [sit[0], sit[1], sit[2], sit[3], PI];
    let q: Vec<f64> = (0..5)
        .map(|j| abs[j] - if j > 0 { abs[j - 1] } else { 0.0 })
        .collect();
    let mut data = Data::new(m);
    dynamics::forward_kinematics(m, &mut data, &q);
    let grip = dynamics::point_position(&data, 4, [l[4], 0.0]);
    let shoulder = grip[1] + (1.0 - REACH_MARGIN) * l[3];
    let lean = ((shoulder - l[0] - l[1]) / l[2]).acos() + 0.25f64.to_radians();
    let stand = [FRAC_PI_2, FRAC_PI_2, FRAC_PI_2 + lean, 4.537856055185257];
    format!(
        "method = \"direct\"\n[subject]\npreset = \"rakshit2017\"\n[task]\nhorizon = 4.0\n{rail}\n[direct]\nsit = {}\nstand = {}\nwrench_regularisation = 2e-6\nstarts = 1\nglobal_starts = 0\n",
        list(sit),
        list(&stand)
    )
}

fn example(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

#[test]
fn one_device_table_runs_under_ddp_and_direct() {
    // the same [device] table; the rail runs 1 m forward of the grip in both
    let rail = format!("{RAIL}x_min = -1.5\nx_max = 0.5\n");
    let ddp_src = ddp_scene().replace(RAIL, &rail);
    // seed 003's person: the rail at the reaching hand, its ends about it
    let r = pipelines::run(&parse(&ddp_src)).unwrap();
    let dev = &r.summary.metrics["device"];
    println!(
        "ddp: {:?}, {:?} iterations, objective {:?}, device {dev}",
        r.summary.status, r.summary.iterations, r.summary.objective
    );
    // the DDP converges; the ground's ZMP is a cost (seed 003's W1), not a
    // constraint, and with the rail bearing a moment at the hand it leaves the
    // feet: the physics checks say so, and the run is no better than a warning
    assert!(
        matches!(
            r.summary.status,
            Status::Converged | Status::ConvergedWithWarnings
        ),
        "{:?}: {:?}",
        r.summary.status,
        r.summary.message
    );
    if r.summary.status == Status::ConvergedWithWarnings {
        let m = r.summary.message.clone().unwrap_or_default();
        assert!(m.contains("zmp_inside_support"), "{m}");
    }
    assert_eq!(dev["kind"], "wall_bar");
    // the hand within the rail's 1 mm band (and the AL's tolerance) at every knot
    assert!(dev["hold_residual_m"].as_f64().unwrap() < 1e-3 + 1e-4);
    // the rail bears a real share of the weight: more than a tenth of m g
    let load = dev["peak_actuator"]["rail"].as_f64().unwrap();
    assert!(load > 0.1 * 74.0 * 9.81, "rail load {load} N");

    let r = pipelines::run(&parse(&direct_scene(&rail))).unwrap();
    println!(
        "direct: {:?}, {:?} iterations, objective {:?}",
        r.summary.status, r.summary.iterations, r.summary.objective
    );
    assert!(
        matches!(
            r.summary.status,
            Status::Converged | Status::ConvergedWithWarnings
        ),
        "{:?}: {:?}",
        r.summary.status,
        r.summary.message
    );
    assert_eq!(r.summary.metrics["device"], "wall_bar");
}

#[test]
fn a_device_key_no_device_reads_is_an_error_on_its_table() {
    let src = direct_scene("[device]\nkind = \"wall_bar\"\nx_mni = 0.0\n");
    let e = error(&src);
    assert!(
        e.contains("scene.toml:") && e.contains("device") && e.contains("x_mni"),
        "{e}"
    );
    let src = direct_scene("[device]\nkind = \"wallbar\"\n");
    let e = error(&src);
    assert!(
        e.contains("unknown device `wallbar`") && e.contains("wall_bar"),
        "{e}"
    );
}

#[test]
fn the_old_per_method_form_says_what_to_write_instead() {
    let cases = [
        (
            "method = \"device\"\n[subject]\npreset = \"rakshit2017\"\n",
            "scene.toml:1: method: method `device` is now `direct`",
        ),
        (
            "method = \"orthosis\"\n[subject]\npreset = \"narvaez2017\"\n",
            "method `orthosis` is now `controller`",
        ),
        (
            "method = \"standing3d\"\n[subject]\npreset = \"narvaez2017\"\n",
            "method `standing3d` is now `3d`",
        ),
        (
            "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n[ddp]\nweights = \"healthy\"\n",
            "scene.toml:5: ddp.weights: is now `weights` in [task]",
        ),
        (
            "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n[ddp]\nhorizon = 1.5\n",
            "ddp.horizon: is now `horizon` in [task]",
        ),
        (
            "method = \"direct\"\n[subject]\npreset = \"rakshit2017\"\n[device]\nkind = \"d\"\nduration = 4.0\n",
            "scene.toml:6: device.duration: is now `horizon` in [task]",
        ),
        (
            "method = \"direct\"\n[subject]\npreset = \"rakshit2017\"\n[device]\nkind = \"d\"\nstarts = 4\n",
            "device.starts: is a setting of the direct method: write it in [direct]",
        ),
        (
            "method = \"controller\"\n[subject]\npreset = \"narvaez2017\"\n[orthosis]\ndt = 0.01\n",
            "[orthosis] is now [controller]",
        ),
    ];
    for (src, want) in cases {
        let e = error(src);
        assert!(e.contains(want), "{e}\nwanted: {want}");
    }
}

#[test]
fn a_method_refuses_task_keys_it_does_not_read() {
    let src = direct_scene("[device]\nkind = \"d\"\n").replace(
        "[task]\nhorizon = 4.0\n",
        "[task]\nhorizon = 4.0\nweights = \"healthy\"\n",
    );
    let e = error(&src);
    assert!(
        e.contains(
            "task.weights: the direct method does not read it (it reads horizon, balance_margin from [task])"
        ),
        "{e}"
    );
    let src =
        direct_scene("[device]\nkind = \"d\"\n").replace("horizon = 4.0", "horizon = \"free\"");
    let e = error(&src);
    assert!(e.contains("task.horizon"), "{e}");
}

/// A scene table the method does not read is an error at load, not a silent
/// no-op: the answer would look like one for the scene as written.
#[test]
fn a_scene_table_no_method_reads_is_an_error() {
    let read = |name: &str| std::fs::read_to_string(example(name)).unwrap();
    let cases = [
        (
            format!("{}\n[device]\nkind = \"wall_bar\"\n", read("orthosis_sts1")),
            "device: the controller method holds no device",
        ),
        (
            format!(
                "{}\n[device]\nkind = \"knee_spring\"\nstiffness = 10.0\n",
                read("standing3d_intact")
            ),
            "device: the 3d method holds no device",
        ),
        (
            format!(
                "{}\n[subject.limits]\nknee = {{ torque = 50.0 }}\n",
                read("pd_rise")
            ),
            "subject.limits: the simulate method reads no limits",
        ),
        (
            format!(
                "{}\n[task.weight]\nassist = [1.0, 1.0, 1.0]\n",
                read("ddp_healthy")
            ),
            "task.weight.assist: weighs the wrench of a held [device]",
        ),
    ];
    for (src, want) in cases {
        let e = error(&src);
        assert!(e.contains(want), "{e}\nwanted: {want}");
    }
}
