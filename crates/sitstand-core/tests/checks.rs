//! Physics checks (issue 19): the checks themselves, their values against
//! independent computations from the written trajectories, torque saturation,
//! the female 3D model, and the Monte Carlo half-widths relative to the subject.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human3d::{feet, five_segment};
use sitstand_core::model::presets::{NARVAEZ_2017, NARVAEZ_2017_UNCERTAINTY, ThreeLinkParams};
use sitstand_core::outcome::checks::{self, Check};
use sitstand_core::outcome::{Status, Summary};
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn example(name: &str) -> String {
    std::fs::read_to_string(root().join("examples").join(format!("{name}.toml"))).unwrap()
}

fn parse(src: &str) -> Scenario {
    Scenario::parse(src, Path::new("t.toml")).unwrap()
}

fn column(t: &sitstand_core::io::csv::Table, name: &str) -> Vec<f64> {
    let j = t.columns.iter().position(|c| c == name).unwrap();
    t.rows.iter().map(|r| r[j]).collect()
}

fn check<'a>(s: &'a Summary, name: &str) -> &'a Check {
    s.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check `{name}` in {:?}", s.checks))
}

fn summary(status: Status) -> Summary {
    Summary {
        scenario: "x".into(),
        method: "simulate".into(),
        status,
        objective: None,
        iterations: 0,
        solve_seconds: 0.0,
        message: None,
        metrics: Default::default(),
        checks: vec![],
        timing: Default::default(),
    }
}

#[test]
fn a_check_passes_fails_and_never_passes_on_a_non_finite_value() {
    assert!(Check::at_most("a", "", 1.0, 1.0, "m").passed);
    assert!(!Check::at_most("a", "", 1.0 + 1e-12, 1.0, "m").passed);
    assert!(Check::at_least("a", "", 0.0, 0.0, "N").passed);
    assert!(!Check::at_least("a", "", -1e-12, 0.0, "N").passed);
    assert!(!Check::at_most("a", "", f64::NAN, 1.0, "m").passed);
    assert!(!Check::at_least("a", "", f64::INFINITY, 0.0, "N").passed);
    // the excursion of a swept interval past the support
    assert_eq!(checks::excursion(-0.1, 0.05, -0.2, 0.06), 0.0);
    assert!((checks::excursion(-0.3, 0.05, -0.2, 0.06) - 0.1).abs() < 1e-15);
    assert!((checks::excursion(-0.1, 0.5, -0.2, 0.06) - 0.44).abs() < 1e-15);
    assert_eq!(
        checks::excursion(f64::INFINITY, f64::NEG_INFINITY, -0.2, 0.06),
        f64::INFINITY
    );
}

#[test]
fn a_failed_check_turns_an_answer_into_one_with_warnings_and_nothing_else() {
    let bad = || {
        vec![
            Check::at_most("zmp", "", 2.0, 0.01, "m"),
            Check::at_most("ok", "", 0.0, 1.0, "m"),
        ]
    };
    for (before, after) in [
        (Status::Converged, Status::ConvergedWithWarnings),
        (Status::Completed, Status::CompletedWithWarnings),
        (Status::Infeasible, Status::Infeasible),
        (Status::NumericalFailure, Status::NumericalFailure),
    ] {
        let mut s = summary(before);
        checks::apply(&mut s, bad());
        assert_eq!(s.status, after);
        assert_eq!(s.checks.len(), 2);
        assert_eq!(s.status.has_warnings(), before.is_success());
        if before.is_success() {
            let m = s.message.unwrap();
            assert!(
                m.contains("zmp: 2 m against a limit of 0.0100 m") && !m.contains("ok:"),
                "{m}"
            );
        }
    }
    let mut s = summary(Status::Completed);
    checks::apply(&mut s, vec![Check::at_most("ok", "", 0.0, 1.0, "m")]);
    assert_eq!((s.status, s.message), (Status::Completed, None));
}

/// pd_rise recorded at every step: the checks' values equal what the trajectory
/// gives, computed here from its columns and the foot.
#[test]
fn simulate_checks_equal_an_independent_computation_from_the_trajectory() {
    let src = example("pd_rise").replace("sample_dt = 0.01", "sample_dt = 0.001");
    let sc = parse(&src);
    let r = pipelines::run(&sc).unwrap();
    let s = &r.summary;
    let t = r.trajectory.as_ref().unwrap();
    assert_eq!(t.rows.len(), 3001);
    // the ZMP: its farthest point past heel or toe
    let zmp = column(t, "zmp_x");
    let (heel, toe) = (sc.human.foot.heel_x, sc.human.foot.toe_x);
    let out = zmp
        .iter()
        .map(|z| (z - heel).max(toe - z).max(0.0))
        .fold(0.0, f64::max);
    let c = check(s, "zmp_inside_support");
    assert!((c.value - out).abs() <= 1e-12 * out, "{} vs {out}", c.value);
    assert!(out > 1.0 && !c.passed && c.limit == 0.01);
    // the ZMP from the ground reaction and the ankle moment, not from the column:
    // x_zmp = (τ_ankle − h F_x) / F_y with the floor h below the ankle, the
    // ankle torque being the moment the floor applies through the foot
    let (tau, fx, fy) = (
        column(t, "tau_ankle"),
        column(t, "grf_x"),
        column(t, "grf_y"),
    );
    let h = sc.human.foot.ankle_height;
    for k in (0..t.rows.len()).step_by(97) {
        let x = (tau[k] - h * fx[k]) / fy[k];
        assert!(
            (x - zmp[k]).abs() <= 1e-9 * (1.0 + x.abs()),
            "row {k}: {x} vs {}",
            zmp[k]
        );
    }
    // the knee's range: the largest angle above 0 (hyperextension)
    let knee = column(t, "q_knee")
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    let c = check(s, "range_knee");
    assert!(
        (c.value - knee.max(0.0)).abs() < 1e-15,
        "{} vs {knee}",
        c.value
    );
    // the target: the largest joint error at the end
    let target = [1.6580627893946132, -0.08726646259971647, 0.0];
    let last = t.rows.last().unwrap();
    let err = (0..3)
        .map(|j| (last[1 + j] - target[j]).abs())
        .fold(0.0, f64::max);
    let c = check(s, "target_pose_reached");
    assert!((c.value - err).abs() < 1e-15 && c.passed);
    assert_eq!(s.status, Status::CompletedWithWarnings);
}

/// Her simulate example: the knee's torque never passes its limit in the
/// trajectory, the limit is reached (the law asks for more), and the check of
/// the target fails: she does not stand up.
#[test]
fn torque_saturation_holds_in_the_trajectory_and_she_does_not_rise() {
    let src =
        example("elderly_weak_knee_simulate").replace("sample_dt = 0.01", "sample_dt = 0.001");
    let sc = parse(&src);
    let r = pipelines::run(&sc).unwrap();
    let t = r.trajectory.as_ref().unwrap();
    let knee = column(t, "tau_knee");
    let peak = knee.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert_eq!(peak, 80.0, "the knee saturates exactly at its limit");
    let at_limit = knee.iter().filter(|x| x.abs() == 80.0).count();
    let s = &r.summary;
    assert_eq!(
        s.metrics["saturated_steps"]["knee"].as_u64().unwrap() as usize,
        at_limit
    );
    assert!(at_limit > 100, "{at_limit}");
    assert!(check(s, "torque_knee").passed);
    let c = check(s, "target_pose_reached");
    assert!(!c.passed && c.value > 0.5, "{c:?}");
    assert_eq!(s.status, Status::CompletedWithWarnings);
    // the same law without the limit asks for more than 80 N·m
    let free = parse(&src.replace("torque_limits = [inf, 80.0, inf]", ""));
    let r = pipelines::run(&free).unwrap();
    let peak = column(r.trajectory.as_ref().unwrap(), "tau_knee")
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(peak > 200.0, "{peak}");
}

#[test]
fn a_run_that_meets_every_check_keeps_its_status() {
    // the nominal orthosis run of STS 1 (no ensemble) meets its three checks
    let src = example("orthosis_sts1");
    let cut = src.find("[controller.monte_carlo]").unwrap();
    let end = src.find("[output]").unwrap();
    let sc = parse(&format!("{}{}", &src[..cut], &src[end..]));
    let r = pipelines::run(&sc).unwrap();
    assert_eq!(
        r.summary.status,
        Status::Completed,
        "{:?}",
        r.summary.checks
    );
    assert_eq!(r.summary.checks.len(), 3);
    assert!(r.summary.checks.iter().all(|c| c.passed));
}

#[test]
fn female_3d_model_has_de_levas_female_masses_and_lengths() {
    let (m, h) = (60.0, 1.60);
    let c = five_segment(m, h, Sex::Female).unwrap();
    // de Leva (1996) Table 4, females: mass %, lengths (mm) of the 1.735 m reference
    let (thigh, shank, foot) = (0.1478, 0.0481, 0.0129);
    let rest = 0.0668 + 0.4257 + 2.0 * (0.0255 + 0.0138 + 0.0056);
    let total: f64 = c.model.bodies.iter().map(|b| b.mass).sum();
    // the chain is the body without its feet
    assert!(
        (total - m * (rest + 2.0 * (thigh + shank))).abs() < 1e-12,
        "{total}"
    );
    assert!((total - m * (1.0 - 2.0 * foot)).abs() < 0.01 * m, "{total}");
    let body = |n: &str| c.model.bodies.iter().find(|b| b.name == n).unwrap();
    for side in ["r", "l"] {
        assert!((body(&format!("{side}_thigh")).mass - thigh * m).abs() < 1e-12);
        assert!((body(&format!("{side}_shank")).mass - shank * m).abs() < 1e-12);
    }
    let s = h / 1.735;
    // the right thigh sits on the shank's end; the left ankle at the left shank's end
    assert!((body("r_thigh").placement[1] - 0.4323 * s).abs() < 1e-12);
    assert!((body("l_shank").placement[1] - 0.3685 * s).abs() < 1e-12);
    assert!((c.left_ankle[1] - 0.4323 * s).abs() < 1e-12);
    // the shank's CoM 44.16 % from the knee (the right shank's frame is at the ankle)
    assert!((body("r_shank").com[1] - (1.0 - 0.4416) * 0.4323 * s).abs() < 1e-12);
    // and it is not the male body
    let male = five_segment(m, h, Sex::Male).unwrap();
    assert!((male.model.bodies[3].mass - 0.1416 * m).abs() < 1e-12);
    // the feet: de Leva's female foot (228.3 mm), heel a quarter of it behind
    let f = feet(m, h, Sex::Female);
    assert!((f.heel_x - f.toe_x - 0.2283 * s).abs() < 1e-12);
    assert!((f.heel_x - 0.25 * 0.2283 * s).abs() < 1e-12);
}

#[test]
fn standing3d_uses_the_subjects_sex_and_refuses_a_contradicting_subject() {
    let src = example("elderly_weak_knee_standing3d");
    let sc = parse(&src);
    let spec = sc.standing3d().unwrap();
    assert_eq!(spec.sex, Some(Sex::Female));
    assert_eq!((spec.mass, spec.height), (60.0, 1.60));
    let male = parse(&example("standing3d_intact"));
    assert_eq!(male.standing3d().unwrap().sex, Some(Sex::Male));
    let err = |s: &str| {
        Scenario::parse(s, Path::new("t.toml"))
            .unwrap_err()
            .to_string()
    };
    // the body is stated once, in [subject]: a second statement in [3d] is refused
    for key in ["mass = 61.0", "height = 1.65", "sex = \"male\""] {
        let e = err(&src.replace("[3d]\n", &format!("[3d]\n{key}\n")));
        let name = key.split(' ').next().unwrap();
        assert!(
            e.contains(&format!("t.toml:19: 3d.{name}")) && e.contains("read from [subject]"),
            "{e}"
        );
    }
    let e = err(&src.replace("mass = 60.0\n", ""));
    assert!(e.contains("subject.mass"), "{e}");
    let e = err(&src.replace("l_knee = 40.0", "l_knees = 40.0"));
    assert!(
        e.contains("3d.torque_limits.l_knees") && e.contains("unknown coordinate"),
        "{e}"
    );
    let e = err(&src.replace("l_knee = 40.0", "l_knee = -40.0"));
    assert!(e.contains("3d.torque_limits.l_knee"), "{e}");
}

#[test]
fn centre_of_pressure_recovers_the_point_a_force_acts_at() {
    use sitstand_core::methods::standing3d::centre_of_pressure;
    // a force at (x, −h, z) with a free moment about the vertical: m = p × f + (0, m_y, 0)
    let (h, p) = (0.067, [-0.07, -0.067, 0.013]);
    let f = [12.0, 350.0, -4.0];
    let my = 1.5;
    let m = [
        p[1] * f[2] - p[2] * f[1],
        p[2] * f[0] - p[0] * f[2] + my,
        p[0] * f[1] - p[1] * f[0],
    ];
    let c = centre_of_pressure(f, m, h).unwrap();
    assert!(
        (c[0] - p[0]).abs() < 1e-15 && (c[1] - p[2]).abs() < 1e-15,
        "{c:?}"
    );
    assert!(centre_of_pressure([0.0, -1.0, 0.0], m, h).is_none());
}

/// The 3D checks from the written columns: each foot's centre of pressure
/// against its foot, computed here from the ankle wrenches.
#[test]
fn standing3d_checks_equal_an_independent_computation_from_the_trajectory() {
    let sc = parse(&example("standing3d_intact"));
    let r = pipelines::run(&sc).unwrap();
    let t = r.trajectory.as_ref().unwrap();
    let f = feet(77.0, 1.72, Sex::Male);
    for side in ["right", "left"] {
        let c = |k: &str| column(t, &format!("{side}_{k}"));
        let (fx, fy, fz, mx, mz) = (c("fx"), c("fy"), c("fz"), c("mx"), c("mz"));
        let mut worst = 0.0f64;
        for k in 0..fx.len() {
            // sole h below the ankle: moment balance about the ankle
            let x = (mz[k] - f.ankle_height * fx[k]) / fy[k];
            let z = -(mx[k] + f.ankle_height * fz[k]) / fy[k];
            let out_x = (x - f.heel_x).max(f.toe_x - x).max(0.0);
            let out_z = (z.abs() - f.half_width).max(0.0);
            worst = worst.max(out_x.max(out_z));
        }
        let ch = check(&r.summary, &format!("cop_{side}_inside_foot"));
        assert!(
            (ch.value - worst).abs() < 1e-12,
            "{side}: {} vs {worst}",
            ch.value
        );
        // sitting, the centre of mass is far behind the heels: seat-off is not balanced
        assert!(worst > 0.1 && !ch.passed);
        let least = fy.iter().fold(f64::INFINITY, |a, x| a.min(*x));
        assert_eq!(
            check(&r.summary, &format!("{side}_foot_pushes")).value,
            least
        );
    }
    assert_eq!(r.summary.status, Status::ConvergedWithWarnings);
}

fn subject_params(src: &str) -> (Scenario, ThreeLinkParams) {
    let sc = parse(src);
    let p = ThreeLinkParams::from_model(&sc.human.model).unwrap();
    (sc, p)
}

#[test]
fn monte_carlo_half_widths_are_relative_for_her_and_absolute_for_the_preset() {
    use sitstand_core::methods::controller::{is_seed002_preset, sample_parameters, sampling_rule};
    let (her, p) = subject_params(&example("elderly_weak_knee_orthosis"));
    assert!(!is_seed002_preset(&her.human));
    let mc = her.controller().unwrap().monte_carlo.clone().unwrap();
    let (w, centre) = sampling_rule(&p, &mc, false);
    assert_eq!(centre, sitstand_core::io::scenario::LcCenter::Nominal);
    let (u, s) = (NARVAEZ_2017_UNCERTAINTY, NARVAEZ_2017);
    for k in 0..3 {
        assert!((w.m[k] - u.m[k] / s.m[k] * p.m[k]).abs() < 1e-15);
        assert!((w.i[k] - u.i[k] / s.i[k] * p.i[k]).abs() < 1e-15);
        assert!((w.l[k] - u.l[k] / s.l[k] * p.l[k]).abs() < 1e-15);
        assert!((w.lc[k] - u.lc[k] / s.lc[k] * p.lc[k]).abs() < 1e-15);
    }
    let runs = sample_parameters(&p, &mc, false);
    assert_eq!(runs.len(), 200);
    for q in &runs {
        for k in 0..3 {
            // within the relative range, about her own centre of mass, never negative
            assert!(q.i[k] > 0.0 && (q.i[k] - p.i[k]).abs() <= w.i[k] * (1.0 + 1e-12));
            assert!((q.m[k] - p.m[k]).abs() <= w.m[k] * (1.0 + 1e-12));
            assert!((q.lc[k] - p.lc[k]).abs() <= w.lc[k] * (1.0 + 1e-12));
        }
    }
    // the spread fills the range: the Latin hypercube's extremes near ±w
    let spread = runs
        .iter()
        .map(|q| (q.i[0] - p.i[0]) / w.i[0])
        .fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(spread > 0.99, "{spread}");
    // Table 1's absolute ±0.1 kg m² on her shank would give negative inertias
    assert!(p.i[0] < 0.1, "{}", p.i[0]);
    let absolute = sample_parameters(&p, &mc, true);
    assert!(absolute.iter().any(|q| q.i[0] < 0.0));

    // seed 002's preset keeps Table 1 as printed, about l_i/2
    let (sts1, p) = subject_params(&example("orthosis_sts1"));
    assert!(is_seed002_preset(&sts1.human));
    let mc = sts1.controller().unwrap().monte_carlo.clone().unwrap();
    let (w, _) = sampling_rule(&p, &mc, true);
    assert_eq!(w, NARVAEZ_2017_UNCERTAINTY);
    for q in sample_parameters(&p, &mc, true) {
        for k in 0..3 {
            assert!((q.lc[k] - q.l[k] / 2.0).abs() <= 0.01 + 1e-12);
        }
    }
    // a given half-width that reaches the subject's inertia is refused
    let bad = example("elderly_weak_knee_orthosis").replace(
        "seed = 2017",
        "seed = 2017\n[controller.monte_carlo.half_widths]\nm = [0.1, 0.1, 0.1]\ni = [0.1, 0.1, 0.1]\nl = [0.01, 0.01, 0.01]\nlc = [0.01, 0.01, 0.01]",
    );
    let e = Scenario::parse(&bad, Path::new("t.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controller.monte_carlo.half_widths.i") && e.contains("would not be positive"),
        "{e}"
    );
}

#[test]
fn her_orthosis_ensemble_reports_its_failures_as_counts() {
    let sc = parse(&example("elderly_weak_knee_orthosis").replace("runs = 200", "runs = 40"));
    let r = pipelines::run(&sc).unwrap();
    let s = &r.summary;
    let f = &s.metrics["ensemble"]["failures"];
    for (check_name, key) in [
        ("ensemble_missing_final_pose", "not_near_final"),
        ("ensemble_knee_hyperextension", "hyperextension"),
        ("ensemble_numerical_failures", "numerical_failure"),
    ] {
        let c = check(s, check_name);
        assert_eq!(c.value, f[key].as_u64().unwrap() as f64);
        assert_eq!((c.limit, c.passed), (0.0, c.value == 0.0));
    }
    // recount from the ensemble's runs: those that end far from the final pose
    assert!(check(s, "ensemble_missing_final_pose").value > 0.0);
    assert_eq!(s.status, Status::CompletedWithWarnings);
    assert_eq!(
        s.metrics["ensemble"]["half_widths"]["rule"],
        "relative_to_subject"
    );
}
