//! Balance a clinician can read (issue 28): every method with a floor reports
//! how far inside the foot the zero-moment point stayed (`balance_margin_m`)
//! and how long it stood at the edge; a stated `task.balance_margin` is kept
//! by the ddp cost and checked; the direct method, which had no balance check,
//! now has one, and its floor reaction obeys Newton's law with the device's.

use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::{RunResult, Status};
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

/// An example with `extra` lines added to its `[task]` table.
fn with_task(name: &str, extra: &str) -> std::result::Result<Scenario, String> {
    let src = std::fs::read_to_string(example(name)).unwrap();
    let src = if src.contains("\n[task]\n") {
        src.replacen("\n[task]\n", &format!("\n[task]\n{extra}\n"), 1)
    } else {
        format!("{src}\n[task]\n{extra}\n")
    };
    Scenario::parse(&src, &example(name)).map_err(|e| e.to_string())
}

fn metric(r: &RunResult, k: &str) -> f64 {
    r.summary.metrics[k]
        .as_f64()
        .unwrap_or_else(|| panic!("no metric {k}"))
}

fn check<'a>(r: &'a RunResult, name: &str) -> Option<&'a sitstand_core::outcome::checks::Check> {
    r.summary.checks.iter().find(|c| c.name == name)
}

/// The least distance inside `[front, back]` of `zmp_x` where `grf_y` carries
/// at least `min_load`, from the written table alone.
fn margin_of(t: &Table, window: [f64; 2], min_load: f64) -> f64 {
    let (z, f) = (t.column("zmp_x").unwrap(), t.column("grf_y").unwrap());
    z.iter()
        .zip(&f)
        .filter(|(_, f)| **f >= min_load)
        .map(|(z, _)| (z - window[0]).min(window[1] - z))
        .fold(f64::INFINITY, f64::min)
}

fn window(r: &RunResult) -> [f64; 2] {
    let w = r.summary.metrics["zmp_window_m"].as_array().unwrap();
    [w[0].as_f64().unwrap(), w[1].as_f64().unwrap()]
}

#[test]
fn the_chair_rise_reports_its_heel_edge_and_keeps_a_stated_margin() {
    let sc = with_task("chair_rise", "").unwrap();
    let w_body = sc.human.model.total_mass() * sc.human.model.gravity;
    let plain = pipelines::run(&sc).unwrap();
    assert_eq!(plain.summary.status, Status::Converged);
    // the seed's support window is a hinge at the heel: the optimum rests there
    let (m0, edge0) = (
        metric(&plain, "balance_margin_m"),
        metric(&plain, "balance_at_edge_s"),
    );
    assert!(m0.abs() < 0.005, "{m0}");
    assert!(edge0 > 0.2, "{edge0}");
    assert!(check(&plain, "balance_margin").is_none());
    let t = plain.trajectory.as_ref().unwrap();
    let indep = margin_of(t, window(&plain), 0.05 * w_body);
    assert!((indep - m0).abs() < 1e-9, "{indep} vs {m0}");

    let kept = pipelines::run(&with_task("chair_rise", "balance_margin = 0.02").unwrap()).unwrap();
    assert_eq!(
        kept.summary.status,
        Status::Converged,
        "{:?}",
        kept.summary.message
    );
    let m2 = metric(&kept, "balance_margin_m");
    assert!(m2 > 0.015 && m2 < 0.025, "{m2}");
    let c = check(&kept, "balance_margin").expect("a stated margin is checked");
    assert!(c.passed && (c.limit - 0.015).abs() < 1e-12, "{c:?}");
    // from the trajectory alone, against the foot (not the shrunk window)
    let t = kept.trajectory.as_ref().unwrap();
    let indep = margin_of(t, window(&kept), 0.05 * w_body);
    assert!((indep - m2).abs() < 1e-9, "{indep} vs {m2}");
    assert!(metric(&kept, "balance_at_edge_s") == 0.0);
    // the margin costs effort: the objective is higher, the rise the same task
    assert!(kept.summary.objective.unwrap() > plain.summary.objective.unwrap());
}

/// Seed 000's lift from the written trajectory alone: floor and device carry
/// the weight and the centre of mass's acceleration, `grf + assist = m (a − g)`
/// (second differences of `com_x`, `com_y`), within 1 % of the weight; and the
/// ZMP check is the margin the table shows.
#[test]
fn the_direct_floor_reaction_obeys_newton_with_the_device() {
    let sc = with_task("vertical_lift", "").unwrap();
    let r = pipelines::run(&sc).unwrap();
    let t = r.trajectory.as_ref().unwrap();
    let col = |k: &str| t.column(k).unwrap();
    let (time, cx, cy) = (col("time"), col("com_x"), col("com_y"));
    let (gx, gy, ax, ay) = (
        col("grf_x"),
        col("grf_y"),
        col("assist_fx"),
        col("assist_fy"),
    );
    let mass = sc.human.model.total_mass();
    let w_body = mass * 9.81;
    let h = time[1] - time[0];
    let mut worst: f64 = 0.0;
    for k in 1..time.len() - 1 {
        let acc = |c: &[f64]| (c[k + 1] - 2.0 * c[k] + c[k - 1]) / (h * h);
        let ex = gx[k] + ax[k] - mass * acc(&cx);
        let ey = gy[k] + ay[k] - mass * (acc(&cy) + 9.81);
        worst = worst.max(ex.abs()).max(ey.abs());
    }
    assert!(worst < 0.01 * w_body, "{worst} N against {w_body} N");
    let m = metric(&r, "balance_margin_m");
    assert!((margin_of(t, window(&r), 0.05 * w_body) - m).abs() < 1e-9);
    let c = check(&r, "zmp_inside_support").unwrap();
    assert_eq!(c.passed, -m <= 0.01, "{c:?}");
    assert!((c.value - (-m).max(0.0)).abs() < 1e-12);
}

#[test]
fn a_stated_margin_is_checked_under_direct_and_refused_where_unread() {
    let r =
        pipelines::run(&with_task("elderly_weak_knee_device", "balance_margin = 0.03").unwrap())
            .unwrap();
    let c = check(&r, "balance_margin").expect("direct checks a stated margin");
    let m = metric(&r, "balance_margin_m");
    assert_eq!(c.passed, m >= 0.025, "{c:?}");
    let e = with_task("elderly_weak_knee_standing3d", "balance_margin = 0.02").unwrap_err();
    assert!(
        e.contains("task.balance_margin") && e.contains("does not read"),
        "{e}"
    );
    // ddp_crocoddyl_three_link has no foot: the ankle is pinned to the world
    let sc = with_task("ddp_crocoddyl_three_link", "balance_margin = 0.02").unwrap();
    let e = pipelines::run(&sc).unwrap_err().to_string();
    assert!(
        e.contains("task.balance_margin: needs a foot on the floor"),
        "{e}"
    );
    let e = with_task("chair_rise", "balance_margin = 0.5").unwrap_err();
    assert!(
        e.contains("task.balance_margin: must be between 0 and 0.1 m"),
        "{e}"
    );
}
