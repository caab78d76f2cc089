//! Issue 19, "no input that breaks the tool": each defect reproduced from a
//! shipped example or sample file with one change, through the command line.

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

/// A one-line error, exit code 2, no panic, reading `file:line: field: what`
/// with `needle` in it.
fn assert_located_error(o: &Output, file: &str, needle: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit code for: {e}");
    assert!(!e.contains("panicked"), "panic: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    let rest = e
        .trim()
        .strip_prefix("error: ")
        .and_then(|r| r.split_once(file))
        .map(|(_, r)| r)
        .unwrap_or_else(|| panic!("`{file}` not in: {e}"));
    let mut parts = rest.trim_start_matches(':').splitn(3, ": ");
    let line = parts.next().unwrap_or("");
    assert!(line.parse::<usize>().is_ok(), "no line after the file: {e}");
    assert!(
        parts.next().is_some_and(|f| !f.is_empty()) && parts.next().is_some(),
        "no field: {e}"
    );
    assert!(e.contains(needle), "`{needle}` not in: {e}");
}

/// A shipped example with each `(from, to)` replaced once (each must occur),
/// written to `dir/edited.toml`.
fn edited(dir: &Path, example: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("examples").join(example)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` not in {example}");
        text = text.replacen(from, to, 1);
    }
    let file = dir.join("edited.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn run(file: &Path, out: &Path) -> Output {
    bin()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .output()
        .unwrap()
}

/// `sitstand run` on an edited example: the located error it must give.
fn refused(example: &str, edits: &[(&str, &str)], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let file = edited(dir.path(), example, edits);
    let o = run(&file, &dir.path().join("out"));
    assert_located_error(&o, "edited.toml", needle);
    assert!(!dir.path().join("out/summary.json").exists());
}

/// `run` wrote `nan` for undefined values (a robot angle where the handle is
/// out of reach; the lift's rotary actuator, which it has not, until issue 28
/// left such columns out) and `report` refused to read them back: 3 of the
/// shipped examples could not be re-reported or overlaid.
#[test]
fn every_run_that_writes_nan_can_be_reported_again_and_overlaid() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut with_nan = Vec::new();
    for ex in ["ddp_moderate_assist_a", "ddp_moderate_assist_b"] {
        let o = run(&root().join(format!("examples/{ex}.toml")), &d.join(ex));
        // an answer: 0, or 3 where a physics check fails (docs/checks.md)
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{ex}: {}",
            stderr(&o)
        );
        let csv = std::fs::read_to_string(d.join(ex).join("trajectory.csv")).unwrap();
        assert!(
            csv.contains("nan"),
            "{ex} no longer writes nan: pick another"
        );
        with_nan.push(d.join(ex));
        std::fs::remove_file(d.join(ex).join("report.html")).unwrap();
        let o = bin().arg("report").arg(d.join(ex)).output().unwrap();
        assert!(o.status.success(), "{ex}: {}", stderr(&o));
        assert!(d.join(ex).join("report.html").exists());
    }
    let o = bin()
        .arg("report")
        .args(&with_nan)
        .arg("--out")
        .arg(d.join("overlay"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(d.join("overlay/report.html")).unwrap();
    assert!(html.contains("data-runs=\"2\""));
    // compare takes a run's trajectory as the simulated side: its defined columns
    // compare, a column with nan is refused by name
    let vl = d.join("ddp_moderate_assist_a/trajectory.csv");
    let o = bin()
        .args(["compare", "--recorded"])
        .arg(&vl)
        .arg("--simulated")
        .arg(&vl)
        .args(["--columns", "com_x,com_y"])
        .output()
        .unwrap();
    // the recorded side is recorded input: nan is refused there
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let rec = d.join("rec.csv");
    std::fs::write(
        &rec,
        "time,com_x,robot_theta1\n0,0.3,1\n0.75,0.35,1.2\n1.5,0.4,1.1\n",
    )
    .unwrap();
    let cmp = |cols: &str| {
        bin()
            .args(["compare", "--recorded"])
            .arg(&rec)
            .arg("--simulated")
            .arg(&vl)
            .args(["--columns", cols])
            .output()
            .unwrap()
    };
    let o = cmp("com_x");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cmp("robot_theta1");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("column `robot_theta1` has undefined (nan) values"),
        "{}",
        stderr(&o)
    );
    // a recorded motion is still refused with a NaN in it
    let rec = d.join("rec.csv");
    std::fs::write(&rec, "time,com_x\n0,1\n0.1,nan\n").unwrap();
    let o = bin()
        .args(["compare", "--recorded"])
        .arg(&rec)
        .arg("--simulated")
        .arg(root().join("examples/data/ddp_healthy.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("rec.csv:3: column `com_x`: `nan` is not a finite number"));
}

/// `sitstand id` on the sample motion with one value changed.
fn id_with(edit: impl Fn(&mut Vec<Vec<String>>)) -> (Output, PathBuf, tempfile::TempDir) {
    let text = std::fs::read_to_string(root().join("examples/data/ddp_healthy.csv")).unwrap();
    let mut rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    edit(&mut rows);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("motion.csv");
    let body: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    std::fs::write(&file, body.join("\n") + "\n").unwrap();
    let out = dir.path().join("tau.csv");
    let o = bin()
        .args(["id", "--model", "geravand2016_s1", "--motion"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    (o, out, dir)
}

/// `id` exited 0 with NaN and infinite torques for q = 1e300 or time steps of
/// 1e-300 s; both are now refused at their line and column, and nothing is written.
#[test]
fn id_refuses_huge_angles_and_vanishing_time_steps_at_their_line() {
    let (o, out, _d) = id_with(|_| {});
    assert!(o.status.success(), "{}", stderr(&o));
    let tau = std::fs::read_to_string(&out).unwrap();
    assert!(!tau.contains("inf") && tau.lines().count() == 152);

    let (o, out, _d) = id_with(|r| {
        let k = r[0].iter().position(|c| c == "q_knee").unwrap();
        r[40][k] = "1e300".into();
    });
    assert_located_error(&o, "motion.csv", "q_knee: 1e300 is not between");
    assert!(
        stderr(&o).contains("motion.csv:41: q_knee"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());

    let (o, out, _d) = id_with(|r| {
        // time 0, 1e-300, 2e-300, …: strictly rising, uniform, and meaningless
        for (i, row) in r.iter_mut().enumerate().skip(1) {
            row[0] = format!("{:e}", (i - 1) as f64 * 1e-300);
        }
    });
    assert_located_error(&o, "motion.csv", "time: a step of 1e-300 s");
    assert!(stderr(&o).contains("motion.csv:3: time"), "{}", stderr(&o));
    assert!(!out.exists());

    // a given acceleration of 1e300 rad/s^2 (the torques would overflow)
    let (o, _, _d) = id_with(|r| {
        let k = r[0].iter().position(|c| c == "qdd_hip").unwrap();
        r[7][k] = "-1e300".into();
    });
    assert_located_error(&o, "motion.csv", "qdd_hip: -1e300 is not between");
}

/// Serde type errors named no field (`invalid type: floating point 4.0,
/// expected usize` against the whole controller table), and a negative `kd`
/// was reported as `kp`.
#[test]
fn type_errors_and_gains_name_their_own_field() {
    refused(
        "pd_rise.toml",
        &[("kp = [1500.0, 600.0, 400.0]", "kp = [1500.0, 600.0, \"x\"]")],
        "simulate.controller.kp: invalid type: string \"x\", expected f64",
    );
    refused(
        "pd_rise.toml",
        &[("kd = [500.0, 120.0, 80.0]", "kd = [-1.0, 120.0, 80.0]")],
        "edited.toml:23: simulate.controller.kd: element 0 is -1",
    );
    refused(
        "pd_rise.toml",
        &[("kd = [500.0, 120.0, 80.0]\n", "")],
        "simulate.controller.kd: missing field `kd`",
    );
    refused(
        "device_d.toml",
        &[("control_points = 8", "control_points = 4.0")],
        "direct.control_points: invalid type: floating point `4.0`, expected usize",
    );
    // a syntax error: the key on the line stands for the field
    refused(
        "pd_rise.toml",
        &[("dt = 0.001", "dt = 0.0.01")],
        "edited.toml:12: simulate.dt",
    );
}

/// Positive allocation weights of 1e-300 failed after the plan with
/// `allocation weights must be positive` (no file, no field); LQR weights the
/// Riccati solver cannot take failed after the plan as "bad input".
#[test]
fn orthosis_weights_the_controller_cannot_use_are_refused_at_load() {
    refused(
        "orthosis_sts1.toml",
        &[(
            "weights = [1.0, 1.0, 10.0, 1.0]",
            "weights = [1e-300, 1.0, 10.0, 1.0]",
        )],
        "controller.allocation.weights[0]: 1e-300 is not between 1e-6 and 1e6",
    );
    // the Riccati equation is solved at load now: every corner of the range the
    // load accepts is one the solver takes
    for (q, r) in [
        ("1e12", "1e-12"),
        ("1e-12", "1e12"),
        ("1e12", "1e12"),
        ("1e-12", "1e-12"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let q_line = format!("q = {q}\n");
        let r_line = format!("r = {r}\n");
        let file = edited(
            dir.path(),
            "orthosis_sts1.toml",
            &[("q = 1.0\n", &q_line), ("r = 0.01\n", &r_line)],
        );
        let o = bin().arg("model").arg(&file).output().unwrap();
        assert!(o.status.success(), "q = {q}, r = {r}: {}", stderr(&o));
    }
    refused(
        "orthosis_sts1.toml",
        &[("q = 1.0\n", "q = 1e13\n")],
        "controller.lqr.q: 1e13 is not between 1e-12 and 1e12",
    );
}

/// Accepted nonsense: negative effort weights, `runs = 0`, half-widths larger
/// than the nominal value, a mass of 1e-300 kg.
#[test]
fn nonsense_values_are_refused_at_load() {
    refused(
        "ddp_elderly.toml",
        &[(
            "[task]\n",
            "[task]\nweight = { effort = [-1.0, 1.0, 1.0] }\n",
        )],
        "task.weight.effort[0]: -1 is not between 0 and 1e12",
    );
    refused(
        "orthosis_sts1.toml",
        &[("runs = 200", "runs = 0")],
        "controller.monte_carlo.runs: between 1 and 100000 runs",
    );
    refused(
        "orthosis_sts1.toml",
        &[(
            "lc_center = \"sampled_half_length\"\n",
            "lc_center = \"sampled_half_length\"\nhalf_widths = { m = [1.0, 1.0, 1.0], i = [0.1, 5.0, 0.1], l = [0.01, 0.01, 0.01], lc = [0.01, 0.01, 0.01] }\n",
        )],
        "controller.monte_carlo.half_widths.i[1]: 5 is not below the smallest centre value",
    );
    refused(
        "pd_rise_female.toml",
        &[("mass = ", "mass = 1e-300 # ")],
        "subject.mass: must be between 15 and 300 kg, got 1e-300",
    );
    refused(
        "pd_rise.toml",
        &[("dt = 0.001", "dt = 1e-7")],
        "simulate.dt: more than 1e7 steps",
    );
    refused(
        "pd_rise.toml",
        &[("q0 = [1.5707963267948966", "q0 = [157.07963267948966")],
        "simulate.q0[0]: 157.07963267948966 is not between",
    );
}

/// `[[cost]]` terms were read when `run` built the problem: a term's missing
/// key or a name used twice came after the start of the run, without a line.
#[test]
fn cost_terms_are_checked_at_load() {
    let text = std::fs::read_to_string(root().join("examples/ddp_custom_cost.toml")).unwrap();
    assert!(text.contains("[[cost]]"));
    let dir = tempfile::tempdir().unwrap();
    let twice = format!(
        "{text}\n[[cost]]\nterm = \"effort\"\nname = \"a\"\n\n[[cost]]\nterm = \"effort\"\nname = \"a\"\n"
    );
    let file = dir.path().join("edited.toml");
    std::fs::write(&file, &twice).unwrap();
    let o = bin().arg("model").arg(&file).output().unwrap();
    assert_located_error(&o, "edited.toml", "cost");
    assert!(stderr(&o).contains("`a`"), "{}", stderr(&o));
}

/// The shipped sample motion is a DDP run's own trajectory: its inverse dynamics
/// give back the torques the run wrote (an independent check of `id` through the
/// sample files the README points at). The last row repeats the last control, so
/// it is left out.
#[test]
fn id_of_the_sample_motion_gives_back_the_runs_torques() {
    let (o, out, _d) = id_with(|_| {});
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |p: &Path| {
        let t = std::fs::read_to_string(p).unwrap();
        let mut lines = t.lines();
        let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        (head, rows)
    };
    let (h_in, r_in) = read(&root().join("examples/data/ddp_healthy.csv"));
    let (h_out, r_out) = read(&out);
    assert_eq!(r_in.len(), r_out.len());
    for j in ["tau_ankle", "tau_knee", "tau_hip"] {
        let a = h_in.iter().position(|c| c == j).unwrap();
        let b = h_out.iter().position(|c| c == j).unwrap();
        for k in 0..r_in.len() - 1 {
            let (x, y) = (r_in[k][a], r_out[k][b]);
            assert!(
                (x - y).abs() < 1e-9 * (1.0 + x.abs()),
                "{j} row {k}: {x} vs {y}"
            );
        }
    }
}
