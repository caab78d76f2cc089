//! The patient of docs/patients.md (issue 28), checked from the files a run
//! writes and nothing else: his precautions (hip flexion ≤ 90°, the hips'
//! torque bounds), the seat letting go for good at seat-off, Newton's law for
//! the seat and the floor, and the ZMP inside the foot by the reported margin.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sitstand"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A written CSV file as columns by name (every cell a number).
fn columns(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: HashMap<String, Vec<f64>> = head.iter().map(|h| (h.clone(), vec![])).collect();
    for line in lines {
        for (h, cell) in head.iter().zip(line.split(',')) {
            let v: f64 = cell.parse().unwrap_or_else(|_| panic!("{h}: `{cell}`"));
            // the ZMP is undefined where the floor does not push (checked below)
            assert!(
                v.is_finite() || h == "zmp_x",
                "{}: {h} is {v}",
                path.display()
            );
            cols.get_mut(h).unwrap().push(v);
        }
    }
    cols
}

/// The centre of mass's acceleration (m/s²) of model.json's planar chain at
/// one sample (`cell("q_knee")` …): each body turns by its joint's angle from
/// its parent's frame, its origin at the parent's `placement`, its mass at
/// `com_m`; for a point `Σ R(θ_j) d_j`, `r̈ = Σ θ̈_j R(θ_j) J d_j − θ̇_j² R(θ_j) d_j`.
fn com_acceleration(model: &serde_json::Value, cell: impl Fn(&str) -> f64) -> [f64; 2] {
    let bodies = model["bodies"].as_array().unwrap();
    let v2 = |v: &serde_json::Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    // per body: absolute angle, rate, acceleration, and the chain of offsets to it
    let mut frames: Vec<(f64, f64, f64)> = vec![];
    let mut chains: Vec<Vec<(usize, [f64; 2])>> = vec![];
    let (mut total, mut acc) = (0.0, [0.0; 2]);
    for b in bodies {
        let parent = b["parent"]
            .as_str()
            .map(|p| bodies.iter().position(|x| x["name"] == p).unwrap());
        let (th0, w0, a0) = parent.map_or((0.0, 0.0, 0.0), |p| frames[p]);
        let joint = b["joint"].as_str().unwrap();
        let (q, qd, qdd) = if b["joint_type"] == "revolute" {
            let c = |pre: &str| cell(&format!("{pre}_{joint}"));
            (c("q"), c("qd"), c("qdd"))
        } else {
            (0.0, 0.0, 0.0)
        };
        frames.push((th0 + q, w0 + qd, a0 + qdd));
        let me = frames.len() - 1;
        let mut chain = parent.map_or(vec![], |p| chains[p].clone());
        if let Some(p) = parent {
            chain.push((p, v2(&b["placement"])));
        }
        let mut to_com = chain.clone();
        to_com.push((me, v2(&b["com_m"])));
        let mut a = [0.0; 2];
        for (j, d) in &to_com {
            let (th, w, al) = frames[*j];
            let (c, s) = (th.cos(), th.sin());
            let r = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
            a[0] += -al * r[1] - w * w * r[0];
            a[1] += al * r[0] - w * w * r[1];
        }
        let m = b["mass_kg"].as_f64().unwrap();
        total += m;
        acc = [acc[0] + m * a[0], acc[1] + m * a[1]];
        chains.push(chain);
    }
    [acc[0] / total, acc[1] / total]
}

fn run(example: &str, edit: impl Fn(String) -> String, out: &Path) -> serde_json::Value {
    let src = std::fs::read_to_string(root().join(format!("examples/{example}.toml"))).unwrap();
    let file = out.join(format!("{example}.toml"));
    std::fs::write(&file, edit(src)).unwrap();
    let o = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(out.join("run"))
        .arg("-q")
        .output()
        .unwrap();
    let s = std::fs::read_to_string(out.join("run/summary.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&s).unwrap();
    let code = o.status.code();
    assert!(
        matches!(code, Some(0 | 1 | 3)),
        "{code:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    s
}

#[test]
fn upright_on_his_chair_he_is_told_why_not_and_what_to_change() {
    let dir = tempfile::tempdir().unwrap();
    let s = run(
        "patient_hip_unassisted",
        |t| t.replace("trunk_lean = -0.2", "trunk_lean = 0.0"),
        dir.path(),
    );
    assert_eq!(s["status"], "infeasible");
    let m = s["message"].as_str().unwrap();
    assert!(
        m.contains("the seated pose on this chair (0.40 m seat) already needs 96.5° of hip flexion, past its limit of 90.0° by 6.5°")
            && m.contains("chair.trunk_lean")
            && m.contains("chair.height"),
        "{m}"
    );
    assert_eq!(s["iterations"], 0);
}

/// Reclined on his 0.40 m seat he rises; the trajectory alone shows that it
/// keeps his limits and obeys the physics.
#[test]
fn reclined_he_rises_within_his_limits_by_the_written_files_alone() {
    let dir = tempfile::tempdir().unwrap();
    let s = run("patient_hip_unassisted", |t| t, dir.path());
    assert_eq!(s["status"], "converged", "{s}");
    let t = columns(&dir.path().join("run/trajectory.csv"));
    let col = |k: &str| t.get(k).unwrap_or_else(|| panic!("no column {k}"));
    let deg = 180.0 / std::f64::consts::PI;
    // hip flexion is the planar hip coordinate (docs/models.md)
    let flex = col("q_hip").iter().cloned().fold(f64::MIN, f64::max) * deg;
    assert!(flex <= 90.0 + 0.5, "hip flexion {flex}°");
    assert!(flex > 85.0, "the precaution binds: {flex}°");
    // the lumped hips: each sign the sum of both sides' bounds, +1 %
    for tau in col("tau_hip") {
        assert!(*tau >= -1.01 * 210.0 && *tau <= 1.01 * 250.0, "{tau}");
    }
    // seat + floor carry m (g + a_CoM) at every sample, a_CoM by hand from the
    // written q, q̇, q̈ and model.json's planar chain (not the library's kinematics)
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run/model.json")).unwrap())
            .unwrap();
    let (time, gx, gy, sx, sy) = (
        col("time"),
        col("grf_x"),
        col("grf_y"),
        col("seat_fx"),
        col("seat_fy"),
    );
    let mass = model["total_mass_kg"].as_f64().unwrap();
    let g = model["gravity_mps2"].as_f64().unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..time.len() {
        let a = com_acceleration(&model, |c: &str| col(c)[k]);
        worst = worst
            .max((gx[k] + sx[k] - mass * a[0]).abs())
            .max((gy[k] + sy[k] - mass * (g + a[1])).abs());
    }
    assert!(worst < 0.01 * mass * g, "Newton off by {worst} N");
    // the seat lets go for good at seat-off
    let off = s["metrics"]["seat_off_s"].as_f64().unwrap();
    let mass_g = mass * g;
    assert!(off > 0.3 && off < 2.0, "{off}");
    for (t, f) in time.iter().zip(sy) {
        if *t >= off - 1e-9 {
            assert!(
                *f == 0.0,
                "seat force {f} N at {t} s after seat-off {off} s"
            );
        }
    }
    // the ZMP is a number wherever the floor pushes
    for (z, f) in col("zmp_x").iter().zip(gy) {
        assert!(
            z.is_finite() || *f <= 0.0,
            "zmp_x {z} with the floor pushing {f} N"
        );
    }
    // the ZMP inside the foot by the reported margin, where the floor carries
    let w = s["metrics"]["zmp_window_m"].as_array().unwrap();
    let (front, back) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
    let margin = col("zmp_x")
        .iter()
        .zip(gy)
        .filter(|(_, f)| **f >= 0.05 * mass_g)
        .map(|(z, _)| (z - front).min(back - z))
        .fold(f64::INFINITY, f64::min);
    let reported = s["metrics"]["balance_margin_m"].as_f64().unwrap();
    assert!((margin - reported).abs() < 1e-9, "{margin} vs {reported}");
    assert!(margin > -0.01, "the ZMP {margin} m outside the foot");
}

/// The seat-height question as one sweep: infeasible where the seated pose
/// alone passes 90° of hip flexion, a rise within it from the first height
/// that seats him within it, and every higher seat too.
#[test]
fn the_seat_height_sweep_finds_the_lowest_seat_he_can_rise_from() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = bin()
        .arg("sweep")
        .arg(root().join("examples/patient_hip_chair_height.toml"))
        .arg("--cohort")
        .arg(root().join("examples/cohorts/patient_hip.csv"))
        .arg("--variants")
        .arg(root().join("examples/cohorts/patient_hip_seat_heights.toml"))
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(out.join("cohort.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |k: &str| head.iter().position(|h| *h == k).unwrap();
    let (st, flex, design) = (at("status"), at("peak_hip_flexion_deg"), at("design"));
    let mut feasible_from = None;
    for (i, line) in lines.enumerate() {
        let c: Vec<&str> = line.split(',').collect();
        let height: f64 = c[design]
            .trim_start_matches("chair.height=")
            .parse()
            .unwrap();
        match c[st] {
            "infeasible" => assert!(feasible_from.is_none(), "{height} m after a feasible seat"),
            "converged" | "converged_with_warnings" => {
                feasible_from.get_or_insert((i, height));
                let f: f64 = c[flex].parse().unwrap();
                assert!(f <= 90.5, "{height} m: hip flexion {f}°");
            }
            other => panic!("{height} m: {other}"),
        }
    }
    let (i, h) = feasible_from.expect("a seat he can rise from");
    // 0.40 and 0.45 m seat him beyond 90° (96.5° at 0.40 m)
    assert!(i >= 2 && h > 0.45 && h <= 0.50, "from {h} m");
}
