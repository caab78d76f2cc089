//! The command line end to end: every shipped example, and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sitstand"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A run that gave an answer: exit 0, or 3 when the answer fails a physics check.
fn answered(o: &Output) -> bool {
    matches!(o.status.code(), Some(0 | 3))
}

/// A one-line error, exit code 2, no panic.
fn assert_clean_error(o: &Output, needle: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit code for: {e}");
    assert!(!e.contains("panicked"), "panic: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(e.contains(needle), "`{needle}` not in: {e}");
}

#[test]
fn every_shipped_example_runs_and_writes_its_files() {
    let mut n = 0;
    for entry in std::fs::read_dir(root().join("examples")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        n += 1;
        let dir = tempfile::tempdir().unwrap();
        let o = bin()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(dir.path())
            .arg("--quiet")
            .output()
            .unwrap();
        assert!(answered(&o), "{}: {}", path.display(), stderr(&o));
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("summary.json")).unwrap(),
        )
        .unwrap();
        // exit 3 exactly when a physics check failed, and the failed ones printed
        let warned = s["status"].as_str().unwrap().ends_with("_with_warnings");
        let failed: Vec<&serde_json::Value> = s["checks"].as_array().map_or(vec![], |c| {
            c.iter().filter(|c| c["passed"] != true).collect()
        });
        assert_eq!(
            o.status.code(),
            Some(if warned { 3 } else { 0 }),
            "{}",
            path.display()
        );
        assert_eq!(warned, !failed.is_empty(), "{}: {s}", path.display());
        for c in failed {
            let name = c["name"].as_str().unwrap();
            assert!(
                stderr(&o).contains(&format!("{name}: ")),
                "{}: {name} not printed",
                path.display()
            );
        }
        for key in [
            "scenario",
            "method",
            "status",
            "objective",
            "iterations",
            "metrics",
        ] {
            assert!(
                s.get(key).is_some(),
                "{}: summary.json lacks `{key}`",
                path.display()
            );
        }
        let traj = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
        let header = traj.lines().next().unwrap();
        assert!(
            header.starts_with("time,q_") && header.contains("tau_") && header.contains("com_x"),
            "{header}"
        );
        assert!(traj.lines().count() > 10);
        assert!(dir.path().join("model.json").exists());
        // wall-clock times live apart, so that summary.json is deterministic
        let timing: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("timing.json")).unwrap())
                .unwrap();
        assert!(timing["solve_seconds"].as_f64().unwrap() > 0.0);
        assert!(s.get("solve_seconds").is_none());
        if s["metrics"].get("ensemble").is_some() {
            let runs = s["metrics"]["ensemble"]["runs"].as_u64().unwrap();
            let e = std::fs::read_to_string(dir.path().join("ensemble.csv")).unwrap();
            assert!(e.starts_with("time,runs,q_ankle_min,q_ankle_median,q_ankle_max"));
            assert!(runs > 0 && e.lines().count() > 10);
        }
    }
    assert!(n >= 2, "examples found: {n}");
}

#[test]
fn runs_are_deterministic() {
    let ex = root().join("examples/pd_rise.toml");
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    for d in [&a, &b] {
        assert!(
            bin()
                .arg("run")
                .arg(&ex)
                .arg("--out")
                .arg(d.path())
                .arg("-q")
                .status()
                .unwrap()
                .code()
                .is_some_and(|c| c == 0 || c == 3)
        );
    }
    let ta = std::fs::read(a.path().join("trajectory.csv")).unwrap();
    let tb = std::fs::read(b.path().join("trajectory.csv")).unwrap();
    assert_eq!(ta, tb);
}

#[test]
fn model_prints_json_and_a_table() {
    let o = bin()
        .args(["model", "narvaez2017", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["nq"], 3);
    assert_eq!(v["bodies"][1]["parent"], "shank");
    assert_eq!(v["bodies"][2]["mass_kg"], 44.57);
    assert_eq!(v["bodies"][0]["joint_type"], "revolute");
    let o = bin()
        .arg("model")
        .arg(root().join("examples/pd_rise_female.toml"))
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && t.contains("foot") && t.contains("fixed") && t.contains("de leva"),
        "{t}"
    );
}

#[test]
fn id_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let motion = dir.path().join("m.csv");
    let mut s = String::from("time,q_ankle,q_knee,q_hip\n");
    for i in 0..=100 {
        let t = i as f64 * 0.01;
        s += &format!(
            "{t},{},{},{}\n",
            1.57 + 0.1 * t,
            -1.57 + 1.5 * t * t / 2.0,
            1.57 - 1.0 * t
        );
    }
    std::fs::write(&motion, s).unwrap();
    let out = dir.path().join("tau.csv");
    let o = bin()
        .args(["id", "--model", "narvaez2017", "--motion"])
        .arg(&motion)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));
    let t = std::fs::read_to_string(&out).unwrap();
    assert!(
        t.starts_with("time,tau_ankle,tau_knee,tau_hip,rx_ankle,ry_ankle"),
        "{}",
        &t[..80]
    );
    assert_eq!(t.lines().count(), 102);
}

fn scenario(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// `sitstand run` on the good scenario with `from` replaced by `to`.
fn run_variant(dir: &Path, from: &str, to: &str) -> Output {
    bin()
        .arg("run")
        .arg(scenario(dir, &GOOD.replace(from, to)))
        .output()
        .unwrap()
}

const GOOD: &str = "method = \"simulate\"\n[subject]\nmass = 70.0\nheight = 1.75\nsex = \"male\"\n[simulate]\nduration = 0.1\ndt = 0.001\nq0 = [1.6, -1.5, 1.4]\n[simulate.controller]\nkind = \"passive\"\n";

#[test]
fn bad_input_gives_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the good scenario runs
    let o = bin()
        .arg("run")
        .arg(scenario(d, GOOD))
        .arg("--out")
        .arg(d.join("ok"))
        .arg("-q")
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));

    let o = bin().args(["model", "nobody"]).output().unwrap();
    assert_clean_error(&o, "unknown preset `nobody`");

    let o = run_variant(d, "mass = 70.0", "mass = -70.0");
    assert_clean_error(
        &o,
        "bad.toml:3: subject.mass: must be a positive number of kg, got -70",
    );

    let o = run_variant(d, "height = 1.75", "height = \"tall\"");
    assert_clean_error(&o, "bad.toml:4");
    assert_clean_error(&o, "invalid type");

    let o = run_variant(d, "height = 1.75\n", "");
    assert_clean_error(&o, "subject.height: missing");

    let o = run_variant(d, "q0 = [1.6, -1.5, 1.4]", "q0 = [1.6, -1.5]");
    assert_clean_error(
        &o,
        "bad.toml:9: simulate.q0: has 2 values, the model has 3 joints",
    );

    let o = run_variant(d, "sex = \"male\"", "sex = \"male\"\nweight = 3");
    assert_clean_error(&o, "unknown field `weight`");

    let o = run_variant(d, "\"simulate\"", "\"dance\"");
    assert_clean_error(&o, "bad.toml:1: method: unknown method `dance`");

    let o = bin()
        .arg("run")
        .arg(d.join("missing.toml"))
        .output()
        .unwrap();
    assert_clean_error(&o, "missing.toml");

    let motion = d.join("nan.csv");
    std::fs::write(
        &motion,
        "time,q_ankle,q_knee,q_hip\n0,1,1,1\n0.01,1,NaN,1\n",
    )
    .unwrap();
    let o = bin()
        .args(["id", "--model", "narvaez2017", "--motion"])
        .arg(&motion)
        .arg("--out")
        .arg(d.join("o.csv"))
        .output()
        .unwrap();
    assert_clean_error(
        &o,
        "nan.csv:3: column `q_knee`: `NaN` is not a finite number",
    );

    std::fs::write(&motion, "time,q_ankle,q_hip\n0,1,1\n").unwrap();
    let o = bin()
        .args(["id", "--model", "narvaez2017", "--motion"])
        .arg(&motion)
        .arg("--out")
        .arg(d.join("o.csv"))
        .output()
        .unwrap();
    assert_clean_error(&o, "missing column `q_knee`");
    assert!(!d.join("o.csv").exists(), "no output file after an error");
}

const ORTHOSIS: &str = "method = \"controller\"\n[subject]\npreset = \"narvaez2017_precise\"\n[task]\nhorizon = 3.5\n[controller]\ndt = 0.001\nq0 = [1.5707963267948966, -1.5707963267948966, 1.5707963267948966]\nz_final = [-0.08726646259971647, 0.0, 0.974]\n";

/// The orthosis scenario with `from` replaced by `to` (`from` empty: `to` appended).
fn run_orthosis(dir: &Path, from: &str, to: &str) -> Output {
    let p = dir.join("orthosis.toml");
    let text = if from.is_empty() {
        format!("{ORTHOSIS}{to}")
    } else {
        ORTHOSIS.replace(from, to)
    };
    std::fs::write(&p, text).unwrap();
    bin()
        .arg("run")
        .arg(&p)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("-q")
        .output()
        .unwrap()
}

#[test]
fn orthosis_bad_input_and_failed_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run_orthosis(d, "", "");
    assert!(answered(&o), "{}", stderr(&o));

    let o = run_orthosis(d, "narvaez2017_precise", "rakshit2017");
    assert_clean_error(
        &o,
        "orthosis.toml:3: subject.preset: `rakshit2017` is not seed 002's three-link chain",
    );
    let o = run_orthosis(d, "dt = 0.001", "dt = 0.001\ncontrol_dt = 0.0015");
    assert_clean_error(
        &o,
        "orthosis.toml:8: controller.control_dt: must be a whole multiple of dt",
    );
    let o = run_orthosis(
        d,
        "z_final = [-0.08726646259971647, 0.0, 0.974]",
        "z_final = [0.0, nan, 0.9]",
    );
    assert_clean_error(&o, "controller.z_final: element 1 is not a finite number");
    let o = run_orthosis(
        d,
        "",
        "[controller.allocation]\nweights = [1.0, 1.0, 10.0, 1.0]\nlower = [5.0, -inf, -inf, 0.0]\nupper = [1.0, inf, inf, inf]\n",
    );
    assert_clean_error(
        &o,
        "controller.allocation.lower: element 0: lower bound 5 exceeds upper bound 1",
    );
    let o = run_orthosis(
        d,
        "",
        "[controller.allocation]\nweights = [1.0, 1.0, 10.0, 1.0]\nlower = [nan, -inf, -inf, 0.0]\nupper = [inf, inf, inf, inf]\n",
    );
    assert_clean_error(&o, "element 0 is NaN");
    let o = run_orthosis(d, "dt = 0.001", "dt = -0.001");
    assert_clean_error(&o, "controller.dt: must be a positive step");

    // a reference that ends on the straightened pose: a status, not a crash
    let o = run_orthosis(d, "0.974]", "0.99]");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["status"], "infeasible");
    let msg = s["message"].as_str().unwrap();
    assert!(
        msg.contains("reference cannot be mapped") && msg.contains("t = "),
        "{msg}"
    );
    assert!(!d.join("out/trajectory.csv").exists());

    // a hip motor and crutches too weak for the movement: the allocation QP fails, and says when
    let o = run_orthosis(
        d,
        "",
        "[controller.allocation]\nweights = [1.0, 1.0, 10.0, 1.0]\nlower = [-60.0, -inf, -inf, 0.0]\nupper = [60.0, inf, inf, 50.0]\n",
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["status"], "infeasible");
    assert!(
        s["message"]
            .as_str()
            .unwrap()
            .contains("QP is infeasible at t = "),
        "{s}"
    );
    assert!(!d.join("out/trajectory.csv").exists());
    assert!(d.join("out/trajectory.failed.csv").exists());
}

#[test]
fn compare_prints_the_validation_error() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("rec.csv"), dir.path().join("sim.csv"));
    let rows = |off: f64| {
        let mut s = String::from("time,com_x,com_y\n");
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            s += &format!("{t},{},{}\n", t + off, 2.0 * t);
        }
        s
    };
    std::fs::write(&a, rows(0.0)).unwrap();
    std::fs::write(&b, rows(0.05)).unwrap();
    let o = bin()
        .args(["compare", "--json", "--recorded"])
        .arg(&a)
        .arg("--simulated")
        .arg(&b)
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["com_x"].as_f64().unwrap() - 0.05).abs() < 1e-12);
    assert!(v["com_y"].as_f64().unwrap().abs() < 1e-12);
    let o = bin()
        .args(["compare", "--columns", "tau_knee", "--recorded"])
        .arg(&a)
        .arg("--simulated")
        .arg(&b)
        .output()
        .unwrap();
    assert_clean_error(&o, "rec.csv: no column `tau_knee`");
}

#[test]
fn report_rebuilds_and_overlays_from_results_folders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for ex in ["pd_rise", "pd_rise_female"] {
        let o = bin()
            .arg("run")
            .arg(root().join(format!("examples/{ex}.toml")))
            .arg("--out")
            .arg(d.join(ex))
            .arg("-q")
            .output()
            .unwrap();
        assert!(answered(&o), "{}", stderr(&o));
        assert!(d.join(ex).join("report.html").exists() && d.join(ex).join("motion.mot").exists());
    }
    let o = bin()
        .arg("report")
        .arg(d.join("pd_rise"))
        .arg(d.join("pd_rise_female"))
        .arg("--out")
        .arg(d.join("both"))
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));
    let html = std::fs::read_to_string(d.join("both/report.html")).unwrap();
    assert!(html.contains("pd_rise vs pd_rise_female") && html.contains("data-runs=\"2\""));
    assert!(d.join("both/plots/angles.svg").exists());
    let o = bin().arg("report").arg(d.join("nothing")).output().unwrap();
    assert_clean_error(&o, "nothing/summary.json");
}

#[test]
fn ddp_and_device_bad_input_gives_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let variant = |name: &str, from: &str, to: &str| {
        let src = std::fs::read_to_string(root().join(format!("examples/{name}.toml"))).unwrap();
        assert!(src.contains(from), "{from}");
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, src.replace(from, to)).unwrap();
        bin()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(d.join("o"))
            .arg("-q")
            .output()
            .unwrap()
    };
    let o = variant(
        "ddp_healthy",
        "weights = \"healthy\"",
        "weights = \"athlete\"",
    );
    assert_clean_error(&o, "task.weights: unknown preset `athlete`");
    let o = variant(
        "ddp_healthy",
        "preset = \"geravand2016_s1\"",
        "preset = \"narvaez2017\"",
    );
    assert_clean_error(&o, "needs a foot welded to the floor");
    let o = variant("ddp_healthy", "dt = 0.01", "dt = 0.007");
    assert_clean_error(&o, "ddp.dt: must divide the horizon");
    let o = variant(
        "ddp_maximal_assist_a",
        "torque_limits = [75.0, 75.0, 25.0]",
        "torque_limits = [75.0, -75.0, 25.0]",
    );
    assert_clean_error(&o, "ddp.torque_limits: limits must be >= 0");
    let o = variant(
        "ddp_maximal_assist_a",
        "at = \"upper_trunk\"",
        "at = \"hands\"",
    );
    assert_clean_error(&o, "`hands` needs a model with arms");
    let o = variant("device_d", "kind = \"d\"", "kind = \"crane\"");
    assert_clean_error(&o, "device.kind: unknown device `crane`");
    let o = variant(
        "device_d",
        "preset = \"rakshit2017\"",
        "preset = \"narvaez2017\"",
    );
    assert_clean_error(&o, "needs the five-link chain");
    let o = variant("device_d", "control_points = 8", "control_points = 5");
    assert_clean_error(&o, "direct.control_points: between 7 and 60");
    let o = variant(
        "standing3d_intact",
        "mass = 77.0\nheight = 1.72",
        "mass = -77.0\nheight = 1.72",
    );
    assert_clean_error(&o, "subject.mass: must be a positive number of kg");
    let o = variant(
        "standing3d_intact",
        "grid_points = 21",
        "grid_points = 21\nq0 = [0.1, 0.2]",
    );
    assert_clean_error(&o, "3d.q0: has 2 values, needs 11");
    let o = variant(
        "standing3d_amputee",
        "weights = \"amputee_a5\"",
        "weights = \"amputee_a9\"",
    );
    assert_clean_error(&o, "3d.weights: unknown preset `amputee_a9`");
    let o = variant(
        "standing3d_intact",
        "grid_points = 21",
        "grid_points = 21\nprosthesis_share = 0.3",
    );
    assert_clean_error(&o, "3d.prosthesis_share: only for amputee weights");
    let o = variant(
        "standing3d_amputee",
        "prosthesis_share = 0.4",
        "prosthesis_share = 1.4",
    );
    assert_clean_error(&o, "3d.prosthesis_share: must be between 0 and 1");
    let o = variant(
        "standing3d_amputee",
        "prosthesis_share = 0.4",
        "prosthesis_axial_force = [300.0, -10.0]",
    );
    assert_clean_error(&o, "3d.prosthesis_axial_force: must not be negative");
    let o = variant(
        "standing3d_amputee",
        "closure = \"exact\"",
        "closure = \"approximate\"",
    );
    assert_clean_error(
        &o,
        "3d.closure: unknown closure `approximate` (known: collocation, exact)",
    );
    assert!(
        !d.join("o").join("summary.json").exists(),
        "no output after bad input"
    );
}

/// Every choice among names is read once at load: an unknown one names the file,
/// the line, the field and the known names; `[[cost]]` is for the ddp method only.
#[test]
fn unknown_choices_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let variant = |name: &str, from: &str, to: &str| {
        let src = std::fs::read_to_string(root().join(format!("examples/{name}.toml"))).unwrap();
        assert!(src.contains(from), "{from}");
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, src.replace(from, to)).unwrap();
        bin()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(d.join("o"))
            .arg("-q")
            .output()
            .unwrap()
    };
    let o = variant(
        "ddp_healthy",
        "first_torque = \"free\"",
        "first_torque = \"sometimes\"",
    );
    assert_clean_error(
        &o,
        "ddp_healthy.toml:22: ddp.first_torque: unknown rule `sometimes` (known: free, gravity_compensation)",
    );
    let o = variant(
        "ddp_healthy",
        "joint_limits = \"anatomical\"",
        "joint_limits = \"loose\"",
    );
    assert_clean_error(
        &o,
        "ddp_healthy.toml:23: ddp.joint_limits: unknown limits `loose`",
    );
    // the enums that were serde's own gain the field and the known names too
    let o = variant(
        "ddp_healthy",
        "integrator = \"euler\"",
        "integrator = \"leapfrog\"",
    );
    assert_clean_error(
        &o,
        "ddp_healthy.toml:17: ddp.integrator: unknown integrator `leapfrog` (known: euler, semi_implicit_euler, rk4)",
    );
    let o = variant(
        "orthosis_sts1",
        "profile = \"cubic\"",
        "profile = \"linear\"",
    );
    assert_clean_error(
        &o,
        "orthosis_sts1.toml:22: controller.profile: unknown profile `linear` (known: cubic, quintic)",
    );
    let o = variant("ddp_moderate_assist_a", "at = \"hands\"", "at = \"feet\"");
    assert_clean_error(
        &o,
        "ddp_moderate_assist_a.toml:32: ddp.assist.at: unknown point `feet` (known: upper_trunk, hands)",
    );
    let o = variant(
        "vertical_lift",
        "kind = \"vertical_lift\"",
        "kind = \"vertical_lift\"\nguide = \"rails\"",
    );
    assert_clean_error(
        &o,
        "vertical_lift.toml:18: device.guide: unknown guide `rails` (known: exact, knots)",
    );
    let o = variant(
        "vertical_lift",
        "[device]",
        "[[cost]]\nterm = \"effort\"\n\n[device]",
    );
    assert_clean_error(&o, "cost: [[cost]] terms are for the ddp method only");
    assert!(
        !d.join("o").join("summary.json").exists(),
        "no output after bad input"
    );
}

/// The 3D method ends with a status, and writes no trajectory, when the poses or
/// the bounds cannot be met.
#[test]
fn an_unreachable_3d_pose_ends_with_a_clear_status() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = std::fs::read_to_string(root().join("examples/standing3d_intact.toml")).unwrap();
    let run = |extra: &str| {
        let p = d.join("s.toml");
        std::fs::write(
            &p,
            src.replace("grid_points = 21", &format!("grid_points = 21\n{extra}")),
        )
        .unwrap();
        let o = bin()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(d.join("out"))
            .arg("-q")
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("out/summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["status"], "infeasible", "{s}");
        assert!(!d.join("out/trajectory.csv").exists());
        s["message"].as_str().unwrap().to_string()
    };
    // standing with the right knee bent 60° and the left straight: the left ankle
    // would have to be 0.13 m from where it is held
    let msg = run("qf = [0.0, 0.0, 0.0, -1.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]");
    assert!(
        msg.contains("3d.qf") && msg.contains("not a pose of this subject"),
        "{msg}"
    );
    // the whole body turned 172° about the line through both ankles: the pose
    // closes, but the ±170° bounds of the right ankle exclude it
    let msg = run("qf = [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]");
    assert!(msg.contains("joint bounds exclude an end pose"), "{msg}");
}

/// `sitstand id` on a run's own `motion.mot` (OpenSim names, degrees) gives the
/// torques of `sitstand id` on its `trajectory.csv`; a CSV with a byte-order mark and
/// quoted names reads as a plain one; a `.mot` with a bad number names its line.
#[test]
fn id_reads_opensim_motion_files_and_awkward_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ex = root().join("examples/pd_rise.toml");
    let o = bin()
        .arg("run")
        .arg(&ex)
        .arg("--out")
        .arg(d.join("run"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));
    assert!(d.join("run/model.osim").exists());
    let id = |motion: &Path, out: &str| {
        let o = bin()
            .args(["id", "--model", "narvaez2017", "--motion"])
            .arg(motion)
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(answered(&o), "{}", stderr(&o));
        let text = std::fs::read_to_string(d.join(out)).unwrap();
        sitstand_core::io::csv::Table::parse(&text, out).unwrap()
    };
    // the angles alone, as the .mot has them (the trajectory's qd_ columns would be used as given)
    let traj = sitstand_core::io::csv::read_motion(&d.join("run/trajectory.csv")).unwrap();
    let keep: Vec<usize> = (0..traj.columns.len())
        .filter(|&k| k == 0 || traj.columns[k].starts_with("q_"))
        .collect();
    let angles = sitstand_core::io::csv::Table {
        columns: keep.iter().map(|&k| traj.columns[k].clone()).collect(),
        rows: traj
            .rows
            .iter()
            .map(|r| keep.iter().map(|&k| r[k]).collect())
            .collect(),
    };
    std::fs::write(d.join("angles.csv"), angles.to_csv()).unwrap();
    let from_mot = id(&d.join("run/motion.mot"), "mot.csv");
    let from_csv = id(&d.join("angles.csv"), "csv.csv");
    assert_eq!(from_mot.columns, from_csv.columns);
    for (a, b) in from_mot.rows.iter().zip(&from_csv.rows) {
        for (x, y) in a.iter().zip(b) {
            // the .mot holds 11 significant digits of degrees, differentiated twice
            assert!((x - y).abs() < 1e-4 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
    // a byte-order mark and quoted column names
    let plain = std::fs::read_to_string(d.join("angles.csv")).unwrap();
    let (header, rest) = plain.split_once('\n').unwrap();
    let quoted: Vec<String> = header.split(',').map(|c| format!("\"{c}\"")).collect();
    let awkward = d.join("awkward.csv");
    std::fs::write(&awkward, format!("\u{feff}{}\n{rest}", quoted.join(","))).unwrap();
    assert_eq!(id(&awkward, "awkward_out.csv"), from_csv);
    // a bad number in a .mot: its line
    let mot = std::fs::read_to_string(d.join("run/motion.mot")).unwrap();
    let lines: Vec<&str> = mot.lines().collect();
    let at = lines.iter().position(|l| *l == "endheader").unwrap() + 3;
    let mut bad = lines.clone();
    let broken = lines[at].replacen('\t', "\tx", 1);
    bad[at] = &broken;
    std::fs::write(d.join("bad.mot"), bad.join("\n")).unwrap();
    let o = bin()
        .args(["id", "--model", "narvaez2017", "--motion"])
        .arg(d.join("bad.mot"))
        .arg("--out")
        .arg(d.join("o.csv"))
        .output()
        .unwrap();
    assert_clean_error(&o, &format!("bad.mot:{}: column `ankle_angle_r`", at + 1));
}

/// `sitstand run` on a shipped example with each `(from, to)` replaced (each
/// `from` must occur), killed after `secs` seconds: the output, or `None` if it
/// was still running.
fn run_example_edited(example: &str, edits: &[(&str, &str)], secs: u64) -> Option<Output> {
    let mut text = std::fs::read_to_string(root().join("examples").join(example)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` not in {example}");
        text = text.replacen(from, to, 1);
    }
    let tag = format!("{}-{}", example.trim_end_matches(".toml"), to_tag(edits));
    let dir = std::env::temp_dir().join(format!("sitstand-issue19-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("edited.toml");
    std::fs::write(&file, text).unwrap();
    let mut child = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            child.wait().unwrap();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    std::fs::remove_dir_all(&dir).ok();
    Some(out)
}

fn to_tag(edits: &[(&str, &str)]) -> String {
    edits
        .iter()
        .map(|(_, to)| {
            to.chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("-")
}

/// Issue 19: crossed `[ddp.assist]` bounds panicked in `f64::clamp` (exit 101).
#[test]
fn crossed_ddp_assist_bounds_are_an_input_error() {
    let o = run_example_edited(
        "ddp_maximal_assist_a.toml",
        &[(
            "weights = [8.0, 8.0, 8.0]\n",
            "weights = [8.0, 8.0, 8.0]\nlower = [1.0, -inf, -inf]\nupper = [0.0, inf, inf]\n",
        )],
        60,
    )
    .expect("still running after 60 s");
    assert_clean_error(
        &o,
        "ddp.assist.lower[0]: 1 is above ddp.assist.upper[0] = 0",
    );
    assert!(stderr(&o).contains("edited.toml:27:"), "{}", stderr(&o));
}

/// Issue 19: `[orthosis.lqr] q = 1e300` hung for minutes in the CARE solver.
#[test]
fn huge_lqr_weights_are_an_input_error_not_a_hang() {
    for (from, to, field) in [
        ("q = 1.0\n", "q = 1e300\n", "controller.lqr.q"),
        ("r = 0.01\n", "r = 1e-300\n", "controller.lqr.r"),
    ] {
        let o = run_example_edited("orthosis_sts1.toml", &[(from, to)], 20)
            .unwrap_or_else(|| panic!("{to}: still running after 20 s"));
        assert_clean_error(&o, field);
        assert!(
            stderr(&o).contains("between 1e-12 and 1e12"),
            "{}",
            stderr(&o)
        );
    }
}

/// Issue 19: standing3d with 3 grid points (fewer than its 10 control points)
/// ended `converged` with NaN rows.
#[test]
fn standing3d_grid_below_the_control_points_is_an_input_error() {
    let o = run_example_edited(
        "standing3d_amputee.toml",
        &[("grid_points = 31", "grid_points = 3")],
        60,
    )
    .expect("still running after 60 s");
    assert_clean_error(&o, "3d.grid_points: 3 is below control_points = 10");
}

/// Issue 19: `sample_dt = 1e-300` gave `converged` with an empty trajectory
/// (device, standing3d); `1e-8` in standing3d grew to gigabytes.
#[test]
fn absurd_sample_dt_is_an_input_error() {
    for (example, from) in [
        ("device_d.toml", "sample_dt = 0.02"),
        ("standing3d_amputee.toml", "sample_dt = 0.02"),
        ("standing3d_intact.toml", "sample_dt = 0.02"),
    ] {
        for to in [
            "sample_dt = 1e-300",
            "sample_dt = 1e-8",
            "sample_dt = 100.0",
        ] {
            let o = run_example_edited(example, &[(from, to)], 30)
                .unwrap_or_else(|| panic!("{example}, {to}: still running after 30 s"));
            assert_clean_error(&o, "output.sample_dt: gives");
        }
    }
}

#[test]
fn a_name_is_a_name_not_a_path() {
    let dir = tempfile::tempdir().unwrap();
    for (name, why) in [
        ("../../x", "path separator"),
        ("/tmp/x", "path separator"),
        ("..", "starts with a dot"),
        ("", "is empty"),
    ] {
        let o = run_variant(
            dir.path(),
            "method =",
            &format!("name = {name:?}\nmethod ="),
        );
        assert_clean_error(&o, "bad.toml:1: name:");
        assert!(stderr(&o).contains(why), "{name:?}: {}", stderr(&o));
    }
}

#[test]
fn an_unwritable_output_folder_is_found_before_the_solve() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "not a folder").unwrap();
    // device D solves for about a second: the error must come first
    let t = std::time::Instant::now();
    let o = bin()
        .args(["run", "--quiet"])
        .arg(root().join("examples/device_d.toml"))
        .arg("--out")
        .arg(file.join("out"))
        .output()
        .unwrap();
    assert_clean_error(&o, "a_file");
    assert!(t.elapsed().as_secs_f64() < 0.5, "{:?}", t.elapsed());
}

#[test]
fn a_run_clears_what_an_interrupted_or_earlier_run_left() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("plots")).unwrap();
    let stale = [
        out.join(".summary.json.partial-99999"),
        out.join("plots/.angles.svg.partial-99999"),
        out.join("plots/an_earlier_plot.svg"),
        out.join("plots/an_earlier_plot.png"),
    ];
    for f in &stale {
        std::fs::write(f, "stale").unwrap();
    }
    let o = bin()
        .args(["run", "--quiet"])
        .arg(root().join("examples/pd_rise.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(answered(&o), "{}", stderr(&o));
    for f in &stale {
        assert!(!f.exists(), "{} is still there", f.display());
    }
    assert!(out.join("summary.json").exists() && out.join("plots").read_dir().unwrap().count() > 0);
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::process::Stdio;
    // the reader goes away before the command writes (`sitstand model X | head -0`)
    let mut child = bin()
        .args(["model", "narvaez2017", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(o.status.code(), Some(0), "{e}");
}

/// A run's output folder and its exit code, with or without `--strict`.
fn run_example(name: &str, out: &Path, strict: bool) -> Output {
    let mut c = bin();
    c.arg("run")
        .arg(root().join(format!("examples/{name}.toml")))
        .arg("--out")
        .arg(out)
        .arg("-q");
    if strict {
        c.arg("--strict");
    }
    c.output().unwrap()
}

#[test]
fn a_failed_physics_check_exits_3_and_1_under_strict() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_example("pd_rise", &dir.path().join("a"), false);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    // printed even with --quiet: the failed check with its value and limit
    assert!(
        e.contains("physics checks failed")
            && e.contains("zmp_inside_support: 4.6569 m against a limit of 0.0100 m"),
        "{e}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("a/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["status"], "completed_with_warnings");
    // an answer all the same: trajectory.csv, not trajectory.failed.csv
    assert!(dir.path().join("a/trajectory.csv").exists());
    let o = run_example("pd_rise", &dir.path().join("b"), true);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(dir.path().join("b/trajectory.csv").exists());
    // a run that meets its checks exits 0 under --strict too
    let src = std::fs::read_to_string(root().join("examples/orthosis_sts1.toml")).unwrap();
    let (cut, end) = (
        src.find("[controller.monte_carlo]").unwrap(),
        src.find("[output]").unwrap(),
    );
    let p = dir.path().join("nominal.toml");
    std::fs::write(&p, format!("{}{}", &src[..cut], &src[end..])).unwrap();
    let o = bin()
        .arg("run")
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("c"))
        .args(["-q", "--strict"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn report_html_is_byte_identical_across_runs_and_has_the_verdict_on_top() {
    let dir = tempfile::tempdir().unwrap();
    for d in ["a", "b"] {
        run_example("pd_rise", &dir.path().join(d), false);
    }
    let a = std::fs::read(dir.path().join("a/report.html")).unwrap();
    let b = std::fs::read(dir.path().join("b/report.html")).unwrap();
    assert!(
        a == b,
        "report.html differs between two runs of the same scenario"
    );
    // the wall time is in timing.json only
    let html = String::from_utf8(a).unwrap();
    assert!(!html.contains("solve time") && !html.contains("solve_seconds"));
    let card = html
        .find("<div class=\"card amber\"")
        .expect("an amber verdict card");
    assert!(
        card < html.find("<div class=\"runs\">").unwrap(),
        "the card comes first"
    );
    assert!(html.contains("data-check=\"zmp_inside_support\"><td>✗ warn</td>"));
    assert!(html.contains("data-check=\"target_pose_reached\"><td>✓ pass</td>"));
    assert!(html.contains(" data-checks=\"warn\""));
    // and re-reported from its folder, the same card
    let o = bin()
        .arg("report")
        .arg(dir.path().join("a"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let again = std::fs::read_to_string(dir.path().join("a/report.html")).unwrap();
    assert_eq!(again, html);
}

#[test]
fn her_examples_say_what_fails() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_example("elderly_weak_knee_simulate", &dir.path().join("s"), false);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("target_pose_reached:") && !e.contains("torque_knee:"),
        "{e}"
    );
    let o = run_example("elderly_weak_knee_orthosis", &dir.path().join("o"), false);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("ensemble_missing_final_pose:") && !e.contains("ensemble_numerical_failures:"),
        "{e}"
    );
}

/// Bad `[codesign]` input is one line naming file:line: field (issue 17).
#[test]
fn codesign_input_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let variant = |name: &str, from: &str, to: &str| {
        let src = std::fs::read_to_string(root().join(format!("examples/{name}.toml"))).unwrap();
        assert!(src.contains(from), "{from}");
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, src.replace(from, to)).unwrap();
        bin()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(d.join("o"))
            .arg("-q")
            .output()
            .unwrap()
    };
    let o = variant(
        "codesign_knee_spring",
        "lower = [0.0, 0.0]",
        "lower = [0.0]",
    );
    assert_clean_error(
        &o,
        "codesign_knee_spring.toml:27: codesign.lower: has 1 values, needs 2",
    );
    let o = variant(
        "codesign_knee_spring",
        "upper = [400.0, 0.0]",
        "upper = [-1.0, 0.0]",
    );
    assert_clean_error(
        &o,
        "codesign_knee_spring.toml:27: codesign.lower[0]: is above upper",
    );
    let o = variant(
        "codesign_knee_spring",
        "part = \"knee_spring\"",
        "part = \"ankle_spring\"",
    );
    assert_clean_error(
        &o,
        "codesign_knee_spring.toml:25: codesign.part: unknown part `ankle_spring`",
    );
    let o = variant(
        "codesign_handle_robot",
        "part = \"handle_robot\"",
        "part = \"handle_robot\"\nformulation = \"bilevel\"",
    );
    assert_clean_error(
        &o,
        "codesign.formulation: the robot's parameters enter only its constraints",
    );
}

#[test]
fn fit_refuses_bad_input_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(root().join("examples/ioc_synthetic.toml")).unwrap();
    let bad = scenario(
        dir.path(),
        &src.replace("identify = [\"smoothness\",", "identify = [\"smoothnes\","),
    );
    let o = bin()
        .arg("fit")
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_clean_error(&o, "fit.identify[0]");
    // a recording with a NaN: its line and column
    let rec = dir.path().join("rec.csv");
    let mut text = String::from("time,com_x,com_y\n");
    for i in 0..20 {
        let x = if i == 3 {
            "nan".to_string()
        } else {
            "0.1".into()
        };
        text += &format!("{},{x},0.6\n", i as f64 * 0.1);
    }
    std::fs::write(&rec, text).unwrap();
    let o = bin()
        .arg("fit")
        .arg(root().join("examples/ioc_synthetic.toml"))
        .arg("--recorded")
        .arg(&rec)
        .arg("--out")
        .arg(dir.path().join("out2"))
        .output()
        .unwrap();
    assert_clean_error(&o, "rec.csv:5");
}

/// `sitstand sweep` (docs/sweep.md): a cheap template (seed 003's unassisted
/// rise, three joints), eight subjects, two variants.
fn sweep_inputs(dir: &Path) -> [PathBuf; 3] {
    let t = dir.join("t.toml");
    std::fs::write(
        &t,
        "method = \"ddp\"\n[subject]\nmass = 74.0\nheight = 1.72\nsex = \"male\"\nsegments = \"three_link_foot\"\n[task]\nhorizon = 1.5\nweights = \"unassisted_elderly\"\n[ddp]\ndt = 0.01\nq0 = [2.0071286397934789, -2.0071286397934789, 2.0943951023931953]\n",
    )
    .unwrap();
    let c = dir.join("c.csv");
    std::fs::write(
        &c,
        "id,mass,height,sex\nA,60,1.60,female\nB,75,1.75,male\nC,90,1.80,male\nD,65,1.65,female\nE,70,1.70,male\nF,80,1.78,male\nG,58,1.58,female\nH,85,1.82,male\n",
    )
    .unwrap();
    let v = dir.join("v.toml");
    std::fs::write(
        &v,
        "[[variant]]\nid = \"elderly\"\n[[variant]]\nid = \"healthy\"\n[variant.set.task]\nweights = \"healthy\"\n",
    )
    .unwrap();
    [t, c, v]
}

fn sweep_cmd(inputs: &[PathBuf; 3], out: &Path, threads: &str) -> Command {
    let mut cmd = bin();
    cmd.arg("sweep")
        .arg(&inputs[0])
        .arg("--cohort")
        .arg(&inputs[1])
        .arg("--variants")
        .arg(&inputs[2])
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .env("RAYON_NUM_THREADS", threads);
    cmd
}

fn finished_cases(out: &Path) -> Vec<(String, std::time::SystemTime)> {
    let Ok(rd) = std::fs::read_dir(out.join("cases")) else {
        return vec![];
    };
    let mut v: Vec<_> = rd
        .flatten()
        .filter_map(|e| {
            let m = std::fs::metadata(e.path().join("case.json")).ok()?;
            Some((
                e.file_name().to_string_lossy().into_owned(),
                m.modified().ok()?,
            ))
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_killed_sweep_resumes_without_redoing_finished_cases() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = sweep_inputs(dir.path());
    // the reference: uninterrupted, on two threads
    let whole = dir.path().join("whole");
    let o = sweep_cmd(&inputs, &whole, "2").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = std::fs::read_to_string(whole.join("cohort.csv")).unwrap();
    assert_eq!(reference.lines().count(), 17);
    // killed (SIGKILL, no chance to tidy up) once three cases are finished
    let out = dir.path().join("killed");
    let mut child = sweep_cmd(&inputs, &out, "1").spawn().unwrap();
    let start = std::time::Instant::now();
    while finished_cases(&out).len() < 3 {
        assert!(start.elapsed().as_secs() < 300, "no case finished");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before the kill"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = finished_cases(&out);
    assert!(
        done.len() >= 3 && done.len() < 16,
        "{} finished",
        done.len()
    );
    assert!(!out.join("cohort.csv").exists());
    // resumed: the finished cases are not run again (their markers untouched)
    let o = sweep_cmd(&inputs, &out, "2").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let after = finished_cases(&out);
    assert_eq!(after.len(), 16);
    for (id, t) in &done {
        let (_, t2) = after.iter().find(|(i, _)| i == id).unwrap();
        assert_eq!(t, t2, "{id} was run again");
    }
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timing.json")).unwrap()).unwrap();
    assert_eq!(timing["cases_skipped"].as_u64(), Some(done.len() as u64));
    assert_eq!(timing["cases_run"].as_u64(), Some(16 - done.len() as u64));
    // nothing of the killed run is left, and the table is the uninterrupted one's
    let names: Vec<String> = std::fs::read_dir(out.join("cases"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".partial-")), "{names:?}");
    assert_eq!(
        std::fs::read_to_string(out.join("cohort.csv")).unwrap(),
        reference
    );
    for f in ["cohort.json", "report.html"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(whole.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn sweep_bad_input_gives_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = sweep_inputs(dir.path());
    std::fs::write(
        &inputs[1],
        "id,mass,height,sex\nA,60,1.60,female\nB,75,17.5,male\n",
    )
    .unwrap();
    let o = sweep_cmd(&inputs, &dir.path().join("o"), "1")
        .output()
        .unwrap();
    assert_clean_error(&o, "c.csv:3: height: 17.5 is not between 0.5 and 2.6 m");
    let inputs = sweep_inputs(dir.path());
    std::fs::write(
        &inputs[2],
        "[[variant]]\nid = \"x\"\n[variant.set.task]\nhorizon = -1.0\n",
    )
    .unwrap();
    let o = sweep_cmd(&inputs, &dir.path().join("o"), "1")
        .output()
        .unwrap();
    assert_clean_error(&o, "o/cases/A.none.x/scenario.toml:");
}

/// Device D's co-design (issue 17, item b): bounds in which no design reaches
/// the hand are one line naming file:line: field, exit 2.
#[test]
fn device_d_codesign_bounds_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(root().join("examples/codesign_device_d.toml")).unwrap();
    let p = dir.path().join("codesign_device_d.toml");
    let bad = src
        .replace(
            "lower = [0.6, 0.6, -1.5, -0.2]",
            "lower = [0.6, 0.6, -6.0, -0.2]",
        )
        .replace(
            "upper = [1.1, 1.0, -0.9, 0.3]",
            "upper = [1.1, 1.0, -5.0, 0.3]",
        )
        .replace("base = [-1.2, 0.0]", "base = [-5.5, 0.0]");
    std::fs::write(&p, bad).unwrap();
    let o = bin()
        .arg("run")
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("o"))
        .arg("-q")
        .output()
        .unwrap();
    assert_clean_error(
        &o,
        "codesign_device_d.toml:35: codesign.upper: no design in the bounds closes the loop at the sitting pose",
    );
}
