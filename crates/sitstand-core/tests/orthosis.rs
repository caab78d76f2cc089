//! Seed 002 end to end: exact tracking on the nominal plant, the zero-order-hold
//! penalty, the steady-state error that parameter errors leave, seeded Monte Carlo,
//! and the report's qualitative claims on the two shipped 200-run ensembles.

mod common;
use sitstand_core::control::feedback_linearization::{TrackingController, TrackingSettings};
use sitstand_core::dynamics::three_link::{ThreeLink, solve_spd3};
use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::controller::{self, LoopConfig, Outcome};
use sitstand_core::model::presets::NARVAEZ_2017_PRECISE;
use sitstand_core::outcome::{RunResult, Status};
use sitstand_core::pipelines;
use sitstand_core::sampling::latin_hypercube;
use std::path::{Path, PathBuf};

fn example(name: &str) -> (String, PathBuf) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    (std::fs::read_to_string(&p).unwrap(), p)
}

/// An example without its Monte Carlo table, with `extra` added to `[controller]`.
fn nominal_only(name: &str, extra: &str) -> Scenario {
    let (src, path) = example(name);
    let cut = src.find("[controller.monte_carlo]").unwrap();
    let rest = &src[cut..];
    let next = rest[1..].find("\n[").map(|i| i + 2).unwrap_or(rest.len());
    let src = format!("{}{}", &src[..cut], &rest[next..]);
    let src = src.replace(
        "final_tolerance = 0.05",
        &format!("final_tolerance = 0.05\n{extra}"),
    );
    Scenario::parse(&src, &path).unwrap()
}

fn metric(r: &RunResult, path: &[&str]) -> f64 {
    let mut v = &r.summary.metrics[path[0]];
    for k in &path[1..] {
        v = &v[*k];
    }
    v.as_f64().unwrap_or_else(|| panic!("{path:?}: {v}"))
}

fn column<'a>(t: &'a Table, name: &str) -> impl Iterator<Item = f64> + 'a {
    let j = t.columns.iter().position(|c| c == name).unwrap();
    t.rows.iter().map(move |r| r[j])
}

#[test]
fn nominal_plant_is_tracked_exactly_with_the_controller_at_every_stage() {
    for name in ["orthosis_sts1.toml", "orthosis_sts2.toml"] {
        let r = pipelines::run(&nominal_only(name, "")).unwrap();
        assert_eq!(r.summary.status, Status::Completed, "{name}");
        let err = metric(&r, &["nominal", "peak_tracking_error"]);
        assert!(err < 1e-6, "{name}: peak tracking error {err:.3e} rad");
        assert!(metric(&r, &["nominal", "min_fy"]) >= 0.0);
        let t = r.trajectory.as_ref().unwrap();
        assert!(
            column(t, "f_y").all(|f| f >= 0.0),
            "{name}: F_y < 0 somewhere"
        );
        // the trajectory's own columns agree with the metric
        for j in ["ankle", "knee", "hip"] {
            let q: Vec<f64> = column(t, &format!("q_{j}")).collect();
            let qr: Vec<f64> = column(t, &format!("qref_{j}")).collect();
            assert!(q.iter().zip(&qr).all(|(a, b)| (a - b).abs() < 1e-6));
        }
        // the CoM follows the planned cubic from the start point to (0, 0.974)
        let last = t.rows.last().unwrap();
        let cx = t.columns.iter().position(|c| c == "com_x").unwrap();
        assert!((last[cx] - 0.0).abs() < 1e-6 && (last[cx + 1] - 0.974).abs() < 1e-6);
    }
}

#[test]
fn zero_order_hold_error_grows_with_the_sample_period() {
    for name in ["orthosis_sts1.toml", "orthosis_sts2.toml"] {
        let e = |dt: f64| {
            let r = pipelines::run(&nominal_only(name, &format!("control_dt = {dt}"))).unwrap();
            assert_eq!(r.summary.status, Status::Completed);
            metric(&r, &["nominal", "peak_tracking_error"])
        };
        let (e1k, e100) = (e(0.001), e(0.01));
        // holding the input over a sample is a half-sample delay: the error is first
        // order in the period, far above the continuous controller's 1e-11
        assert!(e1k > 1e-4 && e1k < 1e-2, "{name}: 1 kHz {e1k:.3e}");
        let ratio = e100 / e1k;
        assert!(
            (8.0..12.5).contains(&ratio),
            "{name}: 100 Hz / 1 kHz = {ratio:.2}"
        );
    }
}

#[test]
fn parameter_error_leaves_the_predicted_steady_state_error() {
    // A plant with other masses, inertias and CoM positions but the same lengths has the
    // same A_τ, so at rest A_τ u = G(θ) and A_τ u = Ĝ(θ) − M̂(θ) Kp e: the offset is
    // e = Kp⁻¹ M̂(θ)⁻¹ (Ĝ(θ) − G(θ)), the feedback law having no integral action.
    let nominal = NARVAEZ_2017_PRECISE;
    let mut p = nominal;
    p.m = [9.78, 12.49, 44.67];
    p.i = [1.2, 0.45, 2.6];
    p.lc = [0.27, 0.195, 0.27];
    let sc = nominal_only("orthosis_sts1.toml", "duration = 18.5");
    let spec = sc.controller().unwrap();
    let plan = controller::plan(&nominal, spec).unwrap();
    let model = ThreeLink::new(nominal).unwrap();
    let ctrl = TrackingController::new(model, TrackingSettings::default()).unwrap();
    let plant = ThreeLink::new(p).unwrap();
    let cfg = LoopConfig {
        hold_steps: None,
        record_every: Some(100),
        final_tolerance: 0.05,
        heel_x: 0.05,
        toe_x: -0.2,
    };
    let rec = controller::closed_loop(&plant, &ctrl, &plan, &cfg);
    assert_eq!(rec.outcome, Outcome::Completed);
    let last = rec.samples.last().unwrap();
    let q = [last[0], last[1], last[2]];
    let qbar = plan.half_steps.last().unwrap().q;
    let e: Vec<f64> = (0..3).map(|i| q[i] - qbar[i]).collect();
    let g_hat = model.terms(&q, &[0.0; 3]);
    let g = plant.terms(&q, &[0.0; 3]).f;
    let d = [g_hat.f[0] - g[0], g_hat.f[1] - g[1], g_hat.f[2] - g[2]];
    let m_inv_d = solve_spd3(&g_hat.m, &d).unwrap();
    for i in 0..3 {
        let want = m_inv_d[i] / ctrl.kp[i][i];
        assert!(
            (e[i] - want).abs() < 1e-7,
            "joint {i}: e = {} vs predicted {want}",
            e[i]
        );
    }
    // and it is not small: centimetres of CoM error for 1 cm of CoM position error
    assert!(
        e.iter().map(|x| x.abs()).fold(0.0, f64::max) > 0.02,
        "{e:?}"
    );
}

#[test]
fn latin_hypercube_fills_every_stratum_once_and_is_seeded() {
    let n = 200;
    let s = latin_hypercube(n, 12, 7);
    assert_eq!(s.len(), n);
    for j in 0..12 {
        let mut seen = vec![false; n];
        for row in &s {
            let k = (row[j] * n as f64).floor() as usize;
            assert!(!seen[k], "stratum {k} of dimension {j} twice");
            seen[k] = true;
        }
    }
    assert_eq!(s, latin_hypercube(n, 12, 7));
    assert_ne!(s, latin_hypercube(n, 12, 8));
}

fn small_ensemble(seed: u64, threads: usize) -> RunResult {
    let (src, path) = example("orthosis_sts2.toml");
    let src = src
        .replace("runs = 200", "runs = 24")
        .replace("seed = 2017", &format!("seed = {seed}"));
    let sc = Scenario::parse(&src, &path).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| pipelines::run(&sc).unwrap())
}

#[test]
fn monte_carlo_is_seeded_and_independent_of_the_thread_count() {
    let json = |r: &RunResult| serde_json::to_string(&r.summary).unwrap();
    let (a, b, c) = (
        small_ensemble(1, 2),
        small_ensemble(1, 1),
        small_ensemble(2, 2),
    );
    assert_eq!(json(&a), json(&b));
    assert_eq!(a.extra[0].1.to_csv(), b.extra[0].1.to_csv());
    assert_ne!(json(&a), json(&c));
    assert_eq!(metric(&a, &["ensemble", "runs"]), 24.0);
}

/// The report's claims about Figures 7-20, on the shipped 200-run ensembles.
#[test]
fn shipped_ensembles_against_the_reports_claims() {
    let run = |name: &str| {
        let (src, path) = example(name);
        pipelines::run(&Scenario::parse(&src, &path).unwrap()).unwrap()
    };
    let (s1, s2) = (run("orthosis_sts1.toml"), run("orthosis_sts2.toml"));
    for (name, r) in [("STS 1", &s1), ("STS 2", &s2)] {
        // about a third of the runs miss the final pose by more than 0.05 rad:
        // an answer with warnings, that one physics check failed (issue 19)
        assert_eq!(r.summary.status, Status::CompletedWithWarnings);
        let failed: Vec<&str> = r
            .summary
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        assert_eq!(failed, ["ensemble_missing_final_pose"], "{name}");
        assert_eq!(metric(r, &["ensemble", "runs"]), 200.0);
        assert_eq!(metric(r, &["ensemble", "completed"]), 200.0, "{name}");
        // no sit-back or step failure, no hyperextension: θ₂ ≤ 0 in every run
        for f in ["sit_back", "step", "hyperextension", "qp_infeasible"] {
            assert_eq!(metric(r, &["ensemble", "failures", f]), 0.0, "{name}: {f}");
        }
        assert!(metric(r, &["ensemble", "max_theta2", "max"]) < 0.0);
        // every run ends within 0.15 rad of the final pose (the report's "small
        // neighbourhood"; about a third miss 0.05 rad, see docs/reproduction.md)
        assert!(
            metric(r, &["ensemble", "final_angle_error", "max"]) < 0.15,
            "{name}"
        );
        // F_x an order of magnitude below F_y
        let fx = metric(r, &["ensemble", "peak_abs_fx", "median"]);
        let fy = metric(r, &["ensemble", "peak_fy", "median"]);
        assert!(fx < 0.2 * fy, "{name}: F_x {fx} vs F_y {fy}");
        // ensemble.csv: min ≤ median ≤ max at every time, 200 runs alive throughout
        let (file, e) = &r.extra[0];
        assert_eq!(file, "ensemble.csv");
        assert!(column(e, "runs").all(|n| n == 200.0));
        for s in controller::SIGNALS {
            let lo: Vec<f64> = column(e, &format!("{s}_min")).collect();
            let md: Vec<f64> = column(e, &format!("{s}_median")).collect();
            let hi: Vec<f64> = column(e, &format!("{s}_max")).collect();
            for k in 0..lo.len() {
                assert!(lo[k] <= md[k] && md[k] <= hi[k], "{name} {s} row {k}");
            }
        }
    }
    // STS 1 needs far less crutch force than STS 2, and more hip torque
    let fy1 = metric(&s1, &["ensemble", "peak_fy", "median"]);
    let fy2 = metric(&s2, &["ensemble", "peak_fy", "median"]);
    assert!(fy1 < 0.5 * fy2, "F_y: STS 1 {fy1}, STS 2 {fy2}");
    let t1 = metric(&s1, &["ensemble", "peak_abs_tau_hip", "median"]);
    let t2 = metric(&s2, &["ensemble", "peak_abs_tau_hip", "median"]);
    assert!(t1 > t2, "tau_hip: STS 1 {t1}, STS 2 {t2}");
    // F_y of STS 2 is largest at lift-off; that of STS 1 peaks inside [0.75, 2.25] s
    let argmax = |r: &RunResult, col: &str| {
        let t = &r.extra[0].1;
        let v: Vec<f64> = column(t, col).collect();
        let k = (0..v.len()).max_by(|a, b| v[*a].total_cmp(&v[*b])).unwrap();
        t.rows[k][0]
    };
    assert!(argmax(&s2, "f_y_median") <= 0.05);
    assert!(argmax(&s2, "f_y_max") <= 0.3);
    let p1 = argmax(&s1, "f_y_median");
    assert!((0.75..=2.25).contains(&p1), "STS 1 F_y peaks at {p1} s");
}

#[test]
fn a_reference_into_the_upright_singularity_ends_with_a_status() {
    // straight knee and the CoM as high as it goes: ψ = 0 at the end of the movement
    let p = NARVAEZ_2017_PRECISE;
    let k0 = 1.0 / p.m.iter().sum::<f64>();
    let top = k0
        * (p.lc[0] * p.m[0]
            + p.l[0] * (p.m[1] + p.m[2])
            + (p.lc[1] * p.m[1] + p.l[1] * p.m[2])
            + p.lc[2] * p.m[2]);
    let (src, path) = example("orthosis_sts1.toml");
    let src = src.replace(
        "z_final = [-0.08726646259971647, 0.0, 0.974]",
        &format!("z_final = [0.0, 0.0, {top}]"),
    );
    let r = pipelines::run(&Scenario::parse(&src, &path).unwrap()).unwrap();
    assert_eq!(r.summary.status, Status::Infeasible);
    let m = r.summary.message.as_deref().unwrap();
    assert!(m.contains("singular") && m.contains("ψ"), "{m}");
    assert!(r.trajectory.is_none() && r.extra.is_empty());
}
