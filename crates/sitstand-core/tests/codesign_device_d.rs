//! Co-design of seed 000's device D (issue 17, item b): its link lengths and
//! base position as variables of the same SQP as the motion. Checked against
//! the fixed design from the same starts, a local scan of whole solves with the
//! design held, central differences of the parameter Jacobian columns, and the
//! located errors of bad bounds.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use sitstand_core::solvers::sqp::NlpProblem;
use sitstand_core::studies::codesign_device_d as cd;
use std::path::{Path, PathBuf};

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

fn example() -> Scenario {
    Scenario::load(&path("codesign_device_d.toml")).unwrap()
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// The designed device is no worse for the person than the fixed one from the
/// same starts (the one problem's objective, its regularisation included, too),
/// inside its bounds, and its run passes every check (the loop closes on the
/// designed device, the hand within its reach); the fixed design's solve is the
/// `device` method's on examples/device_d.toml to the last bit.
#[test]
fn designed_objective_is_no_worse_than_the_fixed_design() {
    let sc = example();
    let r = pipelines::run(&sc).unwrap();
    // seed 000's problem has no balance term: its optimum (fixed or designed)
    // rests the ZMP behind the heel, the one check it may fail
    assert!(
        matches!(
            r.summary.status,
            Status::Converged | Status::ConvergedWithWarnings
        ),
        "{:?}",
        r.summary.checks
    );
    for k in r.summary.checks.iter().filter(|k| !k.passed) {
        assert_eq!(k.name, "zmp_inside_support", "{k:?}");
    }
    let c = &r.summary.metrics["codesign"];
    let (jf, jd) = (num(&c["objective_fixed"]), num(&c["objective_designed"]));
    let j1 = num(&c["one_problem_objective"]);
    assert!(jd <= jf, "designed {jd} > fixed {jf}");
    assert!(j1 <= jf, "one problem {j1} > fixed {jf}");
    // the held re-solve starts at the one problem's motion: the same optimum
    let pen = num(&c["one_problem_regularisation"]);
    assert!((j1 - pen - jd).abs() <= 1e-6 * jd, "{j1} - {pen} vs {jd}");
    for (i, v) in c["design"].as_array().unwrap().iter().enumerate() {
        let (lo, hi) = (num(&c["lower"][i]), num(&c["upper"][i]));
        assert!(num(v) >= lo && num(v) <= hi, "parameter {i} = {v}");
    }
    for name in ["closure_residual", "device_reach", "design_within_bounds"] {
        let k = r.summary.checks.iter().find(|k| k.name == name).unwrap();
        assert!(k.passed, "{k:?}");
    }
    let plain = Scenario::load(&path("device_d.toml")).unwrap();
    let rp = pipelines::run(&plain).unwrap();
    assert_eq!(rp.summary.objective.unwrap().to_bits(), jf.to_bits());
}

/// Whole SQP solves with the design held at the optimum ± 1 cm in each
/// coordinate (the device method's starts and the co-designed motion) never
/// beat the co-designed optimum by more than the solve's tolerance, and the
/// design is not arbitrary: some step away costs the person measurably more.
#[test]
fn a_local_scan_of_whole_solves_never_beats_the_codesigned_optimum() {
    let sc = example();
    let cs = sc.codesign.clone().unwrap();
    let c = cd::codesign(&sc, &cs).unwrap();
    let nm = c.one_problem.x.len() - c.design.len();
    let warm = vec![c.one_problem.x[..nm].to_vec()];
    let (_, _, at, _) = cd::held_solve(&sc, &c.design, &warm).unwrap();
    assert!(at.status.is_solution());
    let j_star = at.objective;
    let h = 0.01;
    let mut worst_rise = 0.0f64;
    for i in 0..4 {
        for s in [-1.0, 1.0] {
            let mut p = c.design.clone();
            p[i] = (p[i] + s * h).clamp(cs.lower[i], cs.upper[i]);
            let (_, _, sol, _) = cd::held_solve(&sc, &p, &warm).unwrap();
            assert!(sol.status.is_solution(), "p = {p:?}: {:?}", sol.status);
            assert!(
                sol.objective >= j_star * (1.0 - 1e-6),
                "p = {p:?}: {} beats the co-designed {j_star}",
                sol.objective
            );
            worst_rise = worst_rise.max(sol.objective / j_star - 1.0);
            eprintln!(
                "p[{i}] {s:+} h: J = {} ({:+.3e})",
                sol.objective,
                sol.objective / j_star - 1.0
            );
        }
    }
    assert!(worst_rise > 1e-4, "every step within {worst_rise}: flat");
}

/// The parameter columns of the one problem's Jacobians (its own derivative
/// path: the motion's local dual passes and a dual pass over the design) equal
/// central differences of its constraints and objective; its motion columns are
/// the fixed design's problem's, exactly.
#[test]
fn parameter_jacobian_columns_equal_central_differences() {
    let sc = example();
    let cs = sc.codesign.clone().unwrap();
    let cd::Problems {
        motion,
        designed: dp,
        designed_starts: guesses,
        ..
    } = cd::problems(&sc, &cs).unwrap();
    let nm = dp.n_motion();
    // a point with the design moved off the fixed one (the reach rows then
    // depend on it in every entry)
    let mut x = guesses[0].clone();
    let shift = [0.03, -0.02, 0.05, 0.04];
    for i in 0..4 {
        x[nm + i] += shift[i];
    }
    let d = dp.derivatives(&x).unwrap();
    let (n, mi) = (dp.n(), dp.n_ineq());
    let mut data = dp.scratch::<f64>();
    let eval = |x: &[f64], data: &mut _| {
        let mut ci = vec![0.0; mi];
        let f = dp.evaluate(data, x, &mut [], &mut ci);
        (f, ci)
    };
    let h = 1e-6;
    let mut nonzero = 0;
    for j in nm..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        let (_, cp) = eval(&xp, &mut data);
        let (_, cm) = eval(&xm, &mut data);
        for i in 0..mi {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            let an = d.ji[i * n + j];
            assert!((fd - an).abs() <= 1e-7, "row {i}, column {j}: {an} vs {fd}");
            nonzero += usize::from(an != 0.0);
        }
        // the objective (10⁵ N²·m²) is quadratic in the design: a wide step,
        // exact for it, keeps the rounding small
        let hf = 1e-3;
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += hf;
        xm[j] -= hf;
        let fd = (eval(&xp, &mut data).0 - eval(&xm, &mut data).0) / (2.0 * hf);
        assert!(
            (fd - d.g[j]).abs() <= 1e-6 * (1.0 + fd.abs()),
            "gradient {j}: {} vs {fd}",
            d.g[j]
        );
    }
    // two reach rows on each of 41 grid points, each in l_ii and the base, the
    // upper one in l_i too
    assert_eq!(nonzero, 41 * 2 * 3 + 41);
    // the motion's columns: the fixed design's derivatives at the moved design
    // differ only where the reach rows read the design
    let dm = motion.derivatives(&x[..nm]).unwrap();
    let per = motion.per_point();
    for i in 0..mi {
        if (11..13).contains(&(i % per)) {
            continue;
        }
        for j in 0..nm {
            assert_eq!(d.ji[i * n + j], dm.ji[i * nm + j], "row {i}, column {j}");
        }
    }
}

/// The error of loading and checking `t` (as `sitstand check` does: the
/// fixed design is built by the device, after the file is read).
fn checked(t: &str, p: &Path) -> String {
    Scenario::parse(t, p)
        .and_then(|sc| pipelines::check(&sc))
        .unwrap_err()
        .to_string()
}

/// Bad bounds are one-line errors naming the file, the line and the field.
#[test]
fn bad_bounds_are_located_one_line_errors() {
    let p = path("codesign_device_d.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let good = "lower = [0.6, 0.6, -1.5, -0.2]";
    assert!(text.contains(good));
    let line = text.lines().position(|l| l == good).unwrap() + 1;
    for (lower, field, what) in [
        // lower above upper
        ("[1.2, 0.6, -1.5, -0.2]", "codesign.lower[0]", "above upper"),
        // a negative length
        (
            "[0.6, -0.1, -1.5, -0.2]",
            "codesign.lower[1]",
            "link length",
        ),
        // the fixed design outside the bounds
        (
            "[0.9, 0.6, -1.5, -0.2]",
            "codesign.lower[0]",
            "fixed design",
        ),
    ] {
        let t = text.replace(good, &format!("lower = {lower}"));
        let e = checked(&t, &p);
        eprintln!("{e}");
        assert!(!e.contains('\n'), "{e}");
        let at = format!("codesign_device_d.toml:{line}: {field}");
        assert!(e.contains(&at) && e.contains(what), "{e}");
    }
    // bases so far from the standing hand that no design reaches it
    let t = text
        .replace(good, "lower = [0.6, 0.6, -6.0, -0.2]")
        .replace(
            "upper = [1.1, 1.0, -0.9, 0.3]",
            "upper = [1.1, 1.0, -5.0, 0.3]",
        )
        .replace("base = [-1.2, 0.0]", "base = [-5.5, 0.0]");
    let e = checked(&t, &p);
    eprintln!("{e}");
    assert!(!e.contains('\n'), "{e}");
    assert!(
        e.contains("codesign.upper") && e.contains("no design in the bounds closes the loop"),
        "{e}"
    );
    // a fixed design that cannot close the loop, in bounds that can
    // (the shaft longer than the sitting hand's distance from the base: 0.91 m)
    let t = text
        .replace("l_ii = 0.8", "l_ii = 0.95")
        .replace("base = [-1.2, 0.0]", "base = [-0.9, 0.3]");
    let e = checked(&t, &p);
    eprintln!("{e}");
    assert!(
        e.contains("device.l_i") && e.contains("cannot close the loop at the sitting pose"),
        "{e}"
    );
}
