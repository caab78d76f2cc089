//! Seed 000's device problem as the SQP sees it: the problem's own sparse
//! derivatives against dual numbers over every variable, the dense QP against
//! clarabel's elastic one, the seeded multi-start (the same bytes on one thread and
//! two), the knee bound verified between the grid points, and the human's torque
//! limits.

mod common;
use common::*;
use sitstand_core::devices::{AnyDevice, DeviceD, VerticalLift};
use sitstand_core::io::scenario::{LiftGuide, Scenario};
use sitstand_core::model::presets;
use sitstand_core::outcome::{RunResult, Status};
use sitstand_core::pipelines;
use sitstand_core::problems::device_sts::DeviceStsProblem;
use sitstand_core::solvers::autodiff::{self, D};
use sitstand_core::solvers::dense_qp::DenseQp;
use sitstand_core::solvers::sqp::NlpProblem;
use sitstand_core::splines::BSpline;
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

fn problem(device: AnyDevice) -> DeviceStsProblem {
    let model = presets::by_name("rakshit2017").unwrap().model;
    let d = std::f64::consts::PI / 180.0;
    let nq = model.nq;
    DeviceStsProblem {
        model,
        spline: BSpline::new(3, 9, 0.0, 4.0).unwrap(),
        grid: (0..13).map(|i| 4.0 * i as f64 / 12.0).collect(),
        sit: [FRAC_PI_2, 0.0, FRAC_PI_2, 3.7350045992678623],
        stand: [FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, 4.537856055185257],
        device,
        seat_y: 0.4,
        seat: None,
        support: None,
        q_min: [70.0 * d, -140.0 * d, -20.0 * d, 0.0, -150.0 * d],
        q_max: [120.0 * d, 0.0, 120.0 * d, 230.0 * d, 0.0],
        wrench_regularisation: 1e-3,
        knee_bound: Some(200.0),
        tau_max: [f64::INFINITY, 40.0, 90.0, f64::INFINITY, f64::INFINITY],
        max_angle_step: 0.2,
        cost: DeviceStsProblem::default_cost(nq).unwrap(),
    }
}

/// `[residuals, c_E, c_I]` of the problem at `x`, any scalar.
fn outputs<T: sitstand_core::Scalar>(p: &DeviceStsProblem, x: &[T]) -> Vec<T> {
    let mut r = vec![T::c(0.0); p.n_residuals()];
    let mut ce = vec![T::c(0.0); p.n_eq()];
    let mut ci = vec![T::c(0.0); p.n_ineq()];
    let mut data = p.scratch::<T>();
    p.residuals(&mut data, x, &mut r);
    p.constraints(&mut data, x, &mut ce, &mut ci);
    r.extend(ce);
    r.extend(ci);
    r
}

#[test]
fn sparse_derivatives_equal_the_dense_dual_ones() {
    let d = DeviceD::new([-1.2, 0.0], 12.0, 0.85, 6.0, 0.8).unwrap();
    let grip = {
        let p = problem(d.clone().into());
        let mut data = p.scratch::<f64>();
        p.dynamics_at(&mut data, &p.initial_guess(), 0.0).2[0]
    };
    let devices: Vec<AnyDevice> = vec![
        d.into(),
        VerticalLift {
            x: grip,
            guide: LiftGuide::Exact,
        }
        .into(),
        VerticalLift {
            x: grip,
            guide: LiftGuide::Knots,
        }
        .into(),
    ];
    let mut rng = rng(7);
    for device in devices {
        let p = problem(device);
        let n = p.n();
        let mut x = p.initial_guess();
        for (i, v) in x.iter_mut().enumerate() {
            *v += if i < p.wrench_offset() {
                uniform(&mut rng, -0.05, 0.05)
            } else {
                uniform(&mut rng, -40.0, 40.0)
            };
        }
        let m = p.n_residuals() + p.n_eq() + p.n_ineq();
        let mut zd = vec![D::from(0.0); n];
        let mut out = vec![D::from(0.0); m];
        let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * n]);
        autodiff::jacobian(&x, &mut zd, &mut out, &mut val, &mut jac, |z, o| {
            o.copy_from_slice(&outputs(&p, z))
        });
        let s = p
            .derivatives(&x)
            .expect("the device problem gives its derivatives");
        let (nr, me) = (p.n_residuals(), p.n_eq());
        let mut sv = s.r.clone();
        sv.extend(&s.ce);
        sv.extend(&s.ci);
        let mut sj = s.jr.clone();
        sj.extend(&s.je);
        sj.extend(&s.ji);
        assert_close(&sv, &val, 1e-12, "values");
        for i in 0..m {
            for j in 0..n {
                let (a, b) = (sj[i * n + j], jac[i * n + j]);
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "row {i} ({}), x[{j}]: sparse {a}, dense {b}",
                    if i < nr {
                        "residual"
                    } else if i < nr + me {
                        "equality"
                    } else {
                        "inequality"
                    }
                );
            }
        }
        // f = Σ r², ∇f = 2 J_rᵀ r
        let f: f64 = val[..nr].iter().map(|v| v * v).sum();
        assert!((s.f - f).abs() <= 1e-12 * f);
        for j in 0..n {
            let g: f64 = (0..nr).map(|i| 2.0 * val[i] * jac[i * n + j]).sum();
            assert!((s.g[j] - g).abs() <= 1e-9 * (1.0 + g.abs()), "g[{j}]");
        }
    }
}

#[test]
fn the_dense_qp_meets_its_kkt_conditions_on_random_instances() {
    let mut r = rng(5);
    let mut solved = 0;
    for _ in 0..300 {
        let n = 2 + (uniform(&mut r, 0.0, 8.0) as usize);
        let (me, mi) = (
            (uniform(&mut r, 0.0, 2.0)) as usize,
            1 + uniform(&mut r, 0.0, 20.0) as usize,
        );
        // B = MᵀM + I
        let mm: Vec<f64> = (0..n * n).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
        let mut b = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                b[i * n + j] = (0..n).map(|k| mm[k * n + i] * mm[k * n + j]).sum::<f64>()
                    + if i == j { 1.0 } else { 0.0 };
            }
        }
        let g: Vec<f64> = (0..n).map(|_| uniform(&mut r, -5.0, 5.0)).collect();
        let je: Vec<f64> = (0..me * n).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
        let e: Vec<f64> = (0..me).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
        let ai: Vec<f64> = (0..mi * n).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
        let bi: Vec<f64> = (0..mi).map(|_| uniform(&mut r, -0.5, 1.0)).collect();
        let qp = DenseQp {
            n,
            b: &b,
            g: &g,
            je: &je,
            e: &e,
            ai: &ai,
            bi: &bi,
        };
        let Ok(s) = qp.solve(10_000) else { continue };
        solved += 1;
        let dot = |row: &[f64]| row.iter().zip(&s.d).map(|(a, b)| a * b).sum::<f64>();
        for k in 0..me {
            assert!((dot(&je[k * n..(k + 1) * n]) - e[k]).abs() < 1e-9);
        }
        for k in 0..mi {
            let c = dot(&ai[k * n..(k + 1) * n]) - bi[k];
            assert!(
                c < 1e-9,
                "inequality {k} violated by {c}; n {n} me {me} mi {mi} lam {:?} it {}",
                s.lam_i,
                s.iterations
            );
            assert!(s.lam_i[k] >= 0.0);
            // complementarity
            assert!((s.lam_i[k] * c).abs() < 1e-8, "λ c = {}", s.lam_i[k] * c);
        }
        // stationarity: B d + g + Eᵀλ_E + Aᵀλ_I = 0
        for j in 0..n {
            let mut v = g[j] + (0..n).map(|k| b[j * n + k] * s.d[k]).sum::<f64>();
            v += (0..me).map(|k| je[k * n + j] * s.lam_e[k]).sum::<f64>();
            v += (0..mi).map(|k| ai[k * n + j] * s.lam_i[k]).sum::<f64>();
            assert!(v.abs() < 1e-8, "stationarity {j}: {v}");
        }
    }
    assert!(solved > 150, "{solved} of 300 solved");
}

fn scenario(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    Scenario::parse(&edit(std::fs::read_to_string(&p).unwrap()), &p).unwrap()
}

fn on_threads(k: usize, sc: &Scenario) -> RunResult {
    rayon::ThreadPoolBuilder::new()
        .num_threads(k)
        .build()
        .unwrap()
        .install(|| pipelines::run(sc).unwrap())
}

#[test]
fn the_multi_start_is_seeded_and_the_same_on_one_thread_and_two() {
    let sc = scenario("vertical_lift", |s| s);
    let (a, b) = (on_threads(1, &sc), on_threads(2, &sc));
    let ja = serde_json::to_string(&a.summary.metrics).unwrap();
    assert_eq!(ja, serde_json::to_string(&b.summary.metrics).unwrap());
    assert_eq!(
        a.summary.objective.unwrap().to_bits(),
        b.summary.objective.unwrap().to_bits()
    );
    let (ta, tb) = (a.trajectory.unwrap(), b.trajectory.unwrap());
    for (ra, rb) in ta.rows.iter().zip(&tb.rows) {
        assert!(ra.iter().zip(rb).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    // distinct optima are reported, the best first, with the starts that reached them
    let lo = a.summary.metrics["local_optima"].as_array().unwrap();
    assert!(lo.len() >= 2, "{lo:?}");
    assert_eq!(lo[0]["objective"].as_f64(), a.summary.objective);
    let counted: u64 = lo.iter().map(|o| o["starts"].as_u64().unwrap()).sum();
    assert!(
        counted as usize
            <= a.summary.metrics["starts_objectives"]
                .as_array()
                .unwrap()
                .len()
    );
    // another seed draws other starts
    let c = on_threads(
        2,
        &scenario("vertical_lift", |s| {
            s.replace("starts = 4", "starts = 4\nseed = 1")
        }),
    );
    assert_ne!(
        serde_json::to_string(&c.summary.metrics["starts_iterations"]).unwrap(),
        serde_json::to_string(&a.summary.metrics["starts_iterations"]).unwrap()
    );
}

#[test]
fn the_knee_bound_is_verified_between_the_grid_points() {
    // on a coarse grid (9 points, every 0.5 s) the bound holds where it is
    // imposed but not between: the dense check must see it and warn
    let coarse = on_threads(
        2,
        &scenario("device_d_injured_knee", |s| {
            s.replace("grid_points = 41", "grid_points = 9")
                .replace("starts = 4", "starts = 2\nglobal_starts = 0")
        }),
    );
    let kb = &coarse.summary.metrics["knee_bound"];
    let (grid, dense) = (
        kb["max_on_grid_N"].as_f64().unwrap(),
        kb["max_on_dense_grid_N"].as_f64().unwrap(),
    );
    assert!(grid <= 200.0 + 1e-6, "{grid}");
    assert!(dense > 202.0, "dense {dense}");
    assert_eq!(coarse.summary.status, Status::ConvergedWithWarnings);
    let c = coarse
        .summary
        .checks
        .iter()
        .find(|c| c.name == "knee_reaction_within_bound")
        .unwrap();
    assert!(!c.passed && c.value == dense);
    // on the shipped 41-point grid it holds to 1 % everywhere, from every start
    // converged to tolerance
    let fine = on_threads(2, &scenario("device_d_injured_knee", |s| s));
    let mt = &fine.summary.metrics;
    assert_eq!(
        mt["starts_converged_to_tolerance"].as_u64().unwrap() as usize,
        mt["starts_status"].as_array().unwrap().len(),
        "{:?}",
        mt["starts_iterations"]
    );
    let kb = &fine.summary.metrics["knee_bound"];
    assert!(kb["max_on_dense_grid_N"].as_f64().unwrap() <= 202.0);
    // every check but seed 000's balance (its problem has no balance term)
    assert!(
        fine.summary
            .checks
            .iter()
            .all(|c| c.passed || c.name == "zmp_inside_support"),
        "{:?}",
        fine.summary.checks
    );
}

#[test]
fn torque_limits_bound_the_torques() {
    let free = on_threads(
        2,
        &scenario("device_d", |s| {
            s.replace("starts = 4", "starts = 1\nglobal_starts = 0")
        }),
    );
    let peak = free.summary.metrics["peak_abs_tau_Nm"]["hip"]
        .as_f64()
        .unwrap();
    let limit = 0.8 * peak;
    let held = on_threads(
        2,
        &scenario("device_d", |s| {
            s.replace(
                "starts = 4",
                &format!(
                    "starts = 1\nglobal_starts = 0\ntorque_limits = [inf, inf, {limit}, inf, inf]"
                ),
            )
        }),
    );
    assert!(
        held.summary.status.is_success(),
        "{:?}",
        held.summary.message
    );
    let t = &held.summary.metrics["torque_limits"]["hip"];
    assert_eq!(t["limit_Nm"].as_f64(), Some(limit));
    // held where it is imposed (the grid), active, and nearly held between
    let grid = t["peak_on_grid_Nm"].as_f64().unwrap();
    assert!(
        grid <= limit * (1.0 + 1e-9) && grid >= limit * (1.0 - 1e-6),
        "{grid} vs {limit}"
    );
    let dense = t["peak_on_dense_grid_Nm"].as_f64().unwrap();
    assert!(dense >= grid && dense <= 1.05 * limit, "{dense} vs {limit}");
    // the check says whether the 1 % between grid points holds, and nothing else fails
    let c = held
        .summary
        .checks
        .iter()
        .find(|c| c.name == "torque_within_limit_hip")
        .unwrap();
    assert_eq!(c.passed, dense <= 1.01 * limit);
    assert!(held.summary.checks.iter().all(|c| c.passed
        || ["torque_within_limit_hip", "zmp_inside_support"].contains(&c.name.as_str())));
    // a limit costs effort
    assert!(held.summary.objective.unwrap() > free.summary.objective.unwrap());
}
