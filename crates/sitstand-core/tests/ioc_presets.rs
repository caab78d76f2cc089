//! The weight presets fitted by `sitstand fit` on STS_SB (data/ioc_presets.toml):
//! `weights = "<preset>"` in a scenario gives the preset's weights, and a solve
//! of the preset on one subject reproduces the in-sample CoM path RMS the fit
//! reported (the numbers of docs/validation.md, kept beside the weights in the
//! data file). Needs the measured data (../shared/data/sts_sb, or
//! `SITSTAND_STS_SB`); without them only the loading is checked.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::problems::sts::StsProblem;
use sitstand_core::solvers::ddp::OptimalControlProblem;
use sitstand_core::strategies::continuation::{get_weight, lower_settings, solve_by_continuation};
use sitstand_core::studies::ioc_data::subject_trial;
use sitstand_core::studies::validate::{read_path, read_subjects};
use std::path::{Path, PathBuf};

const PRESETS: &str = include_str!("../data/ioc_presets.toml");

/// The STS_SB folder: `SITSTAND_STS_SB`, or `shared/data/sts_sb` beside the
/// repository or any folder above it (a worktree sits deeper than the main
/// checkout).
fn data() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("SITSTAND_STS_SB") {
        return Some(PathBuf::from(d));
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .map(|a| a.join("shared/data/sts_sb"))
        .find(|d| d.join("subjects.csv").exists())
}

fn table(preset: &str) -> toml::Table {
    let doc: toml::Table = PRESETS.parse().unwrap();
    doc[preset].as_table().unwrap().clone()
}

/// The template of `example` with `weights = "<preset>"`.
fn scenario(example: &str, preset: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(example);
    let src = std::fs::read_to_string(&path).unwrap();
    let named = ["healthy", "sts_sb_natural"]
        .iter()
        .map(|w| format!("weights = \"{w}\""))
        .find(|line| src.contains(line.as_str()))
        .unwrap_or_else(|| panic!("{example} names no healthy or natural weights"));
    let with = src.replace(&named, &format!("weights = \"{preset}\""));
    Scenario::parse(&with, &path).unwrap()
}

/// RMS distance of the knots' CoM, interpolated on normalised time, from the
/// target's samples: written here again rather than taken from the pipeline.
fn com_rms(p: &StsProblem, x: &[f64], s: &[f64], com: &[[f64; 2]]) -> f64 {
    let (nx, nq, n) = (p.state_dim(), p.nq(), p.knots());
    let mut sc = p.scratch::<f64>();
    let c: Vec<[f64; 2]> = (0..=n)
        .map(|k| p.com(&mut sc, &x[k * nx..k * nx + nq]))
        .collect();
    let se: f64 = s
        .iter()
        .zip(com)
        .map(|(&si, m)| {
            let t = si * n as f64;
            let k = (t.floor() as usize).min(n - 1);
            let w = t - k as f64;
            let px = (1.0 - w) * c[k][0] + w * c[k + 1][0];
            let py = (1.0 - w) * c[k][1] + w * c[k + 1][1];
            (px - m[0]).powi(2) + (py - m[1]).powi(2)
        })
        .sum();
    (se / s.len() as f64).sqrt()
}

/// The preset's weights reach the problem; with the data, one subject's solve
/// (cold, the fit's lower-level settings and polish) gives the documented RMS.
fn check(preset: &str, example: &str, subject: &str) {
    let t = table(preset);
    let sc = scenario(example, preset);
    let spec = sc.fit.clone().unwrap();
    let Some(dir) = data() else {
        eprintln!("skipped the solve: shared/data/sts_sb is not here");
        return;
    };
    let sub = read_subjects(&dir)
        .unwrap()
        .into_iter()
        .find(|s| s.id == subject)
        .unwrap();
    let path = read_path(&dir, subject, &spec.strategy).unwrap().unwrap();
    let trial = subject_trial(&sc, &sub, &path, &spec).unwrap();
    let p = &trial.setup.problem;
    for name in &spec.identify {
        let want = t[name.as_str()].as_float().unwrap();
        let got = get_weight(p, name, trial.w_body).unwrap();
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "{preset} {name}: {got} against {want}"
        );
    }
    let settings = lower_settings(&sitstand_core::methods::ddp::settings(sc.ddp().unwrap()));
    // reached as the fit reaches its weights: from the template's (Table 2's
    // healthy column) by short steps; a cold solve at a box corner can fail
    // (docs/ioc.md)
    let template = Scenario::load(&sc.path).unwrap();
    let mut trial = subject_trial(&template, &sub, &path, &spec).unwrap();
    let target: Vec<(String, f64)> = spec
        .identify
        .iter()
        .map(|n| (n.clone(), t[n.as_str()].as_float().unwrap()))
        .collect();
    let (x0, u0) = (trial.setup.x0.clone(), trial.setup.u0.clone());
    let (sol, pol, steps) = solve_by_continuation(
        &mut trial.setup.problem,
        (&x0, &u0),
        trial.w_body,
        &target,
        &settings,
    )
    .unwrap();
    println!(
        "{preset} on {subject}: {steps} continuation steps, decrement {:.1e}",
        pol.decrement
    );
    let p = &trial.setup.problem;
    let target = trial.target.com.as_ref().unwrap();
    let rms = com_rms(p, &sol.x, &trial.target.s, target);
    let documented = t["com_rms_m"][subject].as_float().unwrap();
    // the documented values have four digits; a different local optimum or
    // other weights move the RMS by centimetres
    assert!(
        (rms - documented).abs() < 1e-3,
        "{preset} on {subject}: RMS {rms:.5} m against {documented} m documented"
    );
}

#[test]
fn the_natural_preset_reproduces_its_fit() {
    // subject4: a cold solve at these weights fails (the DDP at its cap)
    check("sts_sb_natural", "ioc_sts_sb.toml", "subject5");
    check("sts_sb_natural", "ioc_sts_sb.toml", "subject4");
}

#[test]
fn the_momentum_transfer_preset_reproduces_its_fit() {
    check("sts_sb_momentum_transfer", "ioc_sts_sb_mt.toml", "subject5");
}

/// A run with a fitted preset starts from the optimum reached by continuation
/// from the Table 2 column it was fitted from (no measured data needed): ten
/// steps of 0.5 in ln w from Table 2's smoothness to 10⁻² of it, then the
/// run's own free-time solve, which converges.
#[test]
fn a_run_with_a_fitted_preset_starts_from_its_continuation() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/chair_rise_natural.toml");
    let sc = Scenario::load(&path).unwrap();
    let res = sitstand_core::pipelines::run(&sc).unwrap();
    let s = &res.summary;
    assert_eq!(
        s.metrics["preset_continuation"]["steps"].as_u64(),
        Some(10),
        "{:?}",
        s.metrics.get("preset_continuation")
    );
    assert!(s.status.is_success(), "{:?}: {:?}", s.status, s.message);
}

#[test]
fn the_four_weight_natural_preset_reproduces_its_fit() {
    // reached from its template's weights (sts_sb_natural) by continuation
    check("sts_sb_natural_four", "ioc_sts_sb_four.toml", "subject4");
}
