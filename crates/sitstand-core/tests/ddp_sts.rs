//! Seed 003 end to end: the six shipped cases converge and achieve the task; the
//! assistance is what makes the weak cases possible; moderate assist needs less
//! force than maximal assist; failures say so; and the DDP optimum of the healthy
//! case is the optimum an independent direct multiple-shooting SQP (QPs by clarabel)
//! finds for the identical discretised objective.

use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT, ZeroConeT,
};
use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{setup, table2};
use sitstand_core::outcome::{RunResult, Status};
use sitstand_core::pipelines;
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, OptimalControlProblem};
use sitstand_core::solvers::sqp::csc;
use std::path::{Path, PathBuf};

const CASES: [&str; 6] = [
    "ddp_healthy",
    "ddp_elderly",
    "ddp_maximal_assist_a",
    "ddp_maximal_assist_b",
    "ddp_moderate_assist_a",
    "ddp_moderate_assist_b",
];

fn example(name: &str) -> (String, PathBuf) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    (std::fs::read_to_string(&p).unwrap(), p)
}

fn run_src(src: &str, path: &Path) -> RunResult {
    pipelines::run(&Scenario::parse(src, path).unwrap()).unwrap()
}

fn m(r: &RunResult, key: &str) -> f64 {
    r.summary.metrics[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key}"))
}

fn col(t: &Table, name: &str) -> Vec<f64> {
    let j = t.columns.iter().position(|c| c == name).unwrap();
    t.rows.iter().map(|r| r[j]).collect()
}

#[test]
fn every_case_converges_and_the_person_stands_up() {
    let mut results = vec![];
    for name in CASES {
        let (src, path) = example(name);
        let r = run_src(&src, &path);
        // the solver converges on every case; the assisted ones put the ZMP
        // beyond the foot (the seed's W1 is a soft window) and the moderate
        // assist asks the robot's handle to go where the arm cannot: the
        // physics checks say so (issue 19), and nothing else fails
        assert!(
            matches!(
                r.summary.status,
                Status::Converged | Status::ConvergedWithWarnings
            ),
            "{name}: {:?}",
            r.summary.message
        );
        let failed: Vec<&str> = r
            .summary
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        assert!(
            failed
                .iter()
                .all(|c| ["zmp_inside_support", "handle_reachable"].contains(c)),
            "{name}: {failed:?}"
        );
        if ["ddp_healthy", "ddp_elderly"].contains(&name) {
            assert!(failed.is_empty(), "{name}: {failed:?}");
        }
        assert_eq!(r.summary.metrics["task_achieved"], true, "{name}");
        assert!(m(&r, "final_com_error_m") < 0.01, "{name}");
        assert!(m(&r, "max_final_joint_speed_rad_s") < 0.05, "{name}");
        assert!(m(&r, "joint_limit_excess_deg") <= 1.0, "{name}");
        let t = r.trajectory.as_ref().unwrap();
        let spec = Scenario::parse(&src, &path).unwrap().ddp().unwrap().clone();
        // box limits hold exactly at every knot
        if let Some(lim) = &spec.torque_limits {
            for (j, joint) in ["ankle", "knee", "hip"].iter().enumerate() {
                let tau = col(t, &format!("tau_{joint}"));
                assert!(
                    tau.iter().all(|v| v.abs() <= lim[j]),
                    "{name}: tau_{joint} beyond {}",
                    lim[j]
                );
            }
        }
        // a rise a clinician recognises: knee and hip extend together from the chair,
        // the trunk ends near upright
        let (qk, qh, qa) = (col(t, "q_knee"), col(t, "q_hip"), col(t, "q_ankle"));
        let last = qk.len() - 1;
        assert!(
            qk[last] > -0.35 && qh[last] < 0.6,
            "{name}: ends at knee {}, hip {}",
            qk[last],
            qh[last]
        );
        assert!(
            qk[last] - qk[0] > 1.5 && qh[0] - qh[last] > 1.4,
            "{name}: extension"
        );
        let mid = last / 2;
        let (vk, vh) = (col(t, "qd_knee"), col(t, "qd_hip"));
        // (both extending, faster than a creep: maximal assist b's optimum,
        // IPOPT's too, has the knee at 0.296 rad/s there, the robot lifting)
        assert!(
            vk[mid] > 0.25 && vh[mid] < -0.3,
            "{name}: at mid-rise knee {} hip {} rad/s",
            vk[mid],
            vh[mid]
        );
        let trunk = qa[last] + qk[last] + qh[last];
        assert!(
            (trunk - std::f64::consts::FRAC_PI_2).abs() < 0.35,
            "{name}: trunk at {trunk} rad"
        );
        results.push((name, r));
    }
    // the paper's claim: moderate assist needs less assistive force than maximal
    let get = |n: &str, k: &str| m(&results.iter().find(|(name, _)| *name == n).unwrap().1, k);
    for case in ["a", "b"] {
        let (mx, md) = (
            format!("ddp_maximal_assist_{case}"),
            format!("ddp_moderate_assist_{case}"),
        );
        for key in ["peak_assist_force_N", "assist_impulse_Ns"] {
            assert!(
                get(&md, key) < get(&mx, key),
                "case {case}: {key} moderate {} vs maximal {}",
                get(&md, key),
                get(&mx, key)
            );
        }
    }
}

#[test]
fn without_the_robot_the_weak_person_cannot_rise() {
    for case in ["a", "b"] {
        let (src, path) = example(&format!("ddp_maximal_assist_{case}"));
        let cut = src.find("[ddp.assist]").unwrap();
        let end = src[cut..].find("[output]").unwrap() + cut;
        let alone = format!("{}{}", &src[..cut], &src[end..]);
        let r = run_src(&alone, &path);
        let e = m(&r, "final_com_error_m");
        assert_ne!(r.summary.status, Status::Converged, "case {case}");
        if case == "b" {
            // 40 N·m everywhere with hard joint limits: IPOPT on the same problem
            // (../shared/peers/geravand_exact.py weak_b_unassisted) ends
            // Infeasible_Problem_Detected; the penalty's stiffness ends DDP's, and
            // the status says so rather than naming the regularisation
            assert_eq!(
                r.summary.status,
                Status::Infeasible,
                "{:?}",
                r.summary.message
            );
            let why = r.summary.message.as_deref().unwrap();
            assert!(why.starts_with("infeasible: no motion"), "{why}");
        }
        assert_eq!(r.summary.metrics["task_achieved"], false);
        assert!(r.extra.is_empty(), "no gains for a failed run");
        // with the robot the CoM ends within millimetres; alone, far off
        let with = run_src(&src, &path);
        assert!(
            e > 10.0 * m(&with, "final_com_error_m") && e > 0.02,
            "case {case}: alone {e} m"
        );
    }
}

#[test]
fn impossible_problems_end_with_a_clear_status() {
    let (src, path) = example("ddp_healthy");
    // a CoM target 1.3 m up: the solver converges, the person does not stand there
    let high = src.replace(
        "weights = \"healthy\"",
        "weights = \"healthy\"\ncom_target = [0.0, 1.3]",
    );
    let r = run_src(&high, &path);
    assert!(!r.summary.status.is_success(), "{:?}", r.summary.status);
    assert!(r.summary.message.is_some() && r.trajectory.is_some());
    assert_eq!(r.summary.metrics["task_achieved"], false);
    // a knee range that excludes the seated start, as hard limits: said before
    // any solve, in the clinic's words (issue 28)
    let tight = src.replace(
        "joint_limits = \"anatomical\"",
        "joint_limits = \"anatomical\"\nq_min = [1.2, -0.5, -0.3]\nq_max = [2.1, 0.0, 2.1]\nhard_limits = true",
    );
    let r = run_src(&tight, &path);
    assert_eq!(
        r.summary.status,
        Status::Infeasible,
        "{:?}",
        r.summary.message
    );
    assert!(
        r.summary
            .message
            .as_deref()
            .unwrap()
            .contains("already needs 115.0° of knee flexion, past its limit of 28.6°"),
        "{:?}",
        r.summary.message
    );
}

#[test]
fn table2_presets_are_the_papers() {
    let h = table2("healthy").unwrap();
    assert_eq!(
        (h.zmp, h.smoothness, h.effort),
        (188.9, 18.2, [0.015, 0.002, 0.0005])
    );
    let e = table2("unassisted_elderly").unwrap();
    assert_eq!(
        (e.zmp, e.smoothness, e.effort),
        (57.2, 1.012, [0.06, 0.006, 0.003])
    );
    let a = table2("assisted_elderly").unwrap();
    assert_eq!(
        (a.zmp, a.smoothness, a.effort),
        (236.6, 26.21, [0.063, 0.062, 0.067])
    );
    for t in [h, e, a] {
        assert_eq!(
            (
                t.torque_change,
                t.limits,
                t.final_com_per_newton,
                t.final_velocity_per_newton
            ),
            (1e-3, 1e5, 1e5, 1e2)
        );
    }
    assert!(table2("athlete").is_none());
}

/// Direct multiple shooting of the identical discretised problem (explicit Euler,
/// same residuals and weights), Gauss-Newton SQP with an ℓ₁ merit line search, every
/// QP solved by clarabel. Returns the optimal cost.
fn multiple_shooting_cost<P: OptimalControlProblem>(p: &P, x0: &[f64], u0: &[f64]) -> f64 {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let ddp = Ddp::new(p, DdpSettings::default());
    let mut x = ddp.rollout(x0, u0).unwrap();
    let mut u = u0.to_vec();
    let nz = (n + 1) * nx + n * nu;
    let ix = |k: usize, i: usize| k * nx + i;
    let iu = |k: usize, i: usize| (n + 1) * nx + k * nu + i;
    let mut s = p.scratch::<f64>();
    let cost = |x: &[f64], u: &[f64], s: &mut P::Scratch<f64>| {
        let mut r = vec![0.0; p.running_dim()];
        let mut w = vec![0.0; p.running_dim()];
        let mut c = 0.0;
        for k in 0..n {
            p.running(
                s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                &mut r,
            );
            p.running_weights(k, &mut w);
            c += (0..r.len()).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        }
        let mut r = vec![0.0; p.terminal_dim()];
        let mut w = vec![0.0; p.terminal_dim()];
        p.terminal(s, &x[n * nx..], &mut r);
        p.terminal_weights(&mut w);
        c + (0..r.len()).map(|i| w[i] * r[i] * r[i]).sum::<f64>()
    };
    let defects = |x: &[f64], u: &[f64], s: &mut P::Scratch<f64>| {
        let mut d = vec![0.0; n * nx];
        let mut next = vec![0.0; nx];
        for k in 0..n {
            p.dynamics(
                s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                &mut next,
            );
            for i in 0..nx {
                d[k * nx + i] = next[i] - x[(k + 1) * nx + i];
            }
        }
        d
    };
    let mut j = cost(&x, &u, &mut s);
    let mut nu_pen = 1.0f64;
    for _ in 0..300 {
        let mut ph = vec![];
        let mut q = vec![0.0; nz];
        let mut a = vec![];
        let mut b = vec![];
        let def = defects(&x, &u, &mut s);
        // x₀ fixed
        for i in 0..nx {
            a.push((i, ix(0, i), 1.0));
            b.push(0.0);
        }
        for k in 0..=n {
            let e = if k < n {
                ddp.expansion(k, &x[k * nx..(k + 1) * nx], &u[k * nu..(k + 1) * nu])
            } else {
                ddp.expansion(k, &x[k * nx..], &[])
            };
            for r in 0..nx {
                q[ix(k, r)] += e.lx[r];
                for c in r..nx {
                    ph.push((
                        ix(k, r),
                        ix(k, c),
                        e.lxx[r * nx + c] + if r == c { 1e-9 } else { 0.0 },
                    ));
                }
            }
            if k == n {
                break;
            }
            for r in 0..nu {
                q[iu(k, r)] += e.lu[r];
                for c in r..nu {
                    ph.push((
                        iu(k, r),
                        iu(k, c),
                        e.luu[r * nu + c] + if r == c { 1e-9 } else { 0.0 },
                    ));
                }
                for c in 0..nx {
                    // upper triangle: x indices precede u indices
                    ph.push((ix(k, c), iu(k, r), e.lux[r * nx + c]));
                }
            }
            // δx_{k+1} − fx δx_k − fu δu_k = defect
            for r in 0..nx {
                let row = nx + k * nx + r;
                a.push((row, ix(k + 1, r), 1.0));
                for c in 0..nx {
                    a.push((row, ix(k, c), -e.fx[r * nx + c]));
                }
                for c in 0..nu {
                    a.push((row, iu(k, c), -e.fu[r * nu + c]));
                }
                b.push(def[k * nx + r]);
            }
        }
        let rows = b.len();
        let pm = csc(nz, nz, ph);
        let am = csc(rows, nz, a);
        let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(rows)];
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings).unwrap();
        solver.solve();
        assert!(matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ));
        let dz = solver.solution.x.clone();
        // ℓ₁ merit line search, the penalty above the largest multiplier
        let lam = solver.solution.z.iter().fold(0.0f64, |a, z| a.max(z.abs()));
        nu_pen = nu_pen.max(2.0 * lam);
        let merit = |x: &[f64], u: &[f64], s: &mut P::Scratch<f64>| {
            cost(x, u, s) + nu_pen * defects(x, u, s).iter().map(|d| d.abs()).sum::<f64>()
        };
        let m0 = merit(&x, &u, &mut s);
        let mut alpha = 1.0;
        let mut accepted = false;
        while alpha > 1e-6 {
            let xt: Vec<f64> = (0..x.len()).map(|i| x[i] + alpha * dz[i]).collect();
            let ut: Vec<f64> = (0..u.len())
                .map(|i| u[i] + alpha * dz[(n + 1) * nx + i])
                .collect();
            if merit(&xt, &ut, &mut s) < m0 {
                x = xt;
                u = ut;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        let jn = cost(&x, &u, &mut s);
        let change = (j - jn).abs();
        j = jn;
        let worst = defects(&x, &u, &mut s)
            .iter()
            .fold(0.0f64, |a, d| a.max(d.abs()));
        if !accepted || (change < 1e-7 * j.abs().max(1.0) && worst < 1e-7) {
            break;
        }
    }
    let worst = defects(&x, &u, &mut s)
        .iter()
        .fold(0.0f64, |a, d| a.max(d.abs()));
    assert!(
        worst < 1e-6,
        "multiple shooting ended with dynamics defects {worst}"
    );
    j
}

#[test]
fn ddp_cost_equals_an_independent_multiple_shooting_solve() {
    let (src, path) = example("ddp_healthy");
    let sc = Scenario::parse(&src, &path).unwrap();
    let st = setup(&sc).unwrap();
    let sol = Ddp::new(&st.problem, DdpSettings::default()).solve(&st.x0, &st.u0);
    let ms = multiple_shooting_cost(&st.problem, &st.x0, &st.u0);
    let rel = (sol.cost - ms).abs() / ms;
    println!("DDP {} vs multiple shooting {ms}: {rel:.2e}", sol.cost);
    assert!(
        rel < 0.01,
        "DDP {} vs multiple shooting {ms} ({rel:.3e})",
        sol.cost
    );
}

#[test]
fn validation_error_against_closed_forms() {
    use sitstand_core::analysis::validation_error;
    // a ramp and the same ramp 0.1 higher, the simulation on a coarser grid: 0.1 / 1
    let te: Vec<f64> = (0..=1000).map(|i| i as f64 / 1000.0).collect();
    let ts: Vec<f64> = (0..=37).map(|i| i as f64 / 37.0).collect();
    let e = validation_error(
        &te,
        &te,
        &ts,
        &ts.iter().map(|t| t + 0.1).collect::<Vec<_>>(),
    )
    .unwrap();
    assert!((e - 0.1).abs() < 1e-12, "{e}");
    // sin 2πt against zero: ∫|sin| = 2/π over a range of 2
    let ve: Vec<f64> = te
        .iter()
        .map(|t| (2.0 * std::f64::consts::PI * t).sin())
        .collect();
    let e = validation_error(&te, &ve, &te, &vec![0.0; te.len()]).unwrap();
    assert!((e - 1.0 / std::f64::consts::PI).abs() < 1e-5, "{e}");
    // a simulation that stops early, and a flat recording, are errors
    assert!(validation_error(&te, &ve, &ts[..10], &ts[..10]).is_err());
    assert!(validation_error(&te, &vec![1.0; te.len()], &te, &te).is_err());
}

#[test]
fn sts_expansions_match_finite_differences() {
    use sitstand_core::solvers::ddp::Ddp;
    for name in ["ddp_maximal_assist_a", "ddp_moderate_assist_a"] {
        let (src, path) = example(name);
        let st = setup(&Scenario::parse(&src, &path).unwrap()).unwrap();
        // the expansion carries the constraint terms at λ = 0, μ = 1; compare the plain cost
        let mut plain = st.problem.clone();
        plain.hard_limits = false;
        plain.workspace = None;
        plain.build_cost().unwrap();
        let p = &plain;
        let (nx, nu) = (p.state_dim(), p.control_dim());
        let ddp = Ddp::new(p, DdpSettings::default());
        // a state off the rest pose, moving
        let mut x = st.x0.clone();
        for i in 0..nx {
            x[i] += 0.05 * ((i * 7 % 5) as f64 - 2.0);
        }
        let u: Vec<f64> = (0..nu)
            .map(|i| st.u0[i] + 3.0 * ((i % 3) as f64 - 1.0))
            .collect();
        let e = ddp.expansion(4, &x, &u);
        let mut s = p.scratch::<f64>();
        let mut step = |x: &[f64], u: &[f64]| {
            let mut n = vec![0.0; nx];
            p.dynamics(&mut s, 4, x, u, &mut n);
            n
        };
        let mut s2 = p.scratch::<f64>();
        let mut cost = |x: &[f64], u: &[f64]| {
            let mut r = vec![0.0; p.running_dim()];
            let mut w = vec![0.0; p.running_dim()];
            p.running(&mut s2, 4, x, u, &mut r);
            p.running_weights(4, &mut w);
            (0..r.len()).map(|i| w[i] * r[i] * r[i]).sum::<f64>()
        };
        let h = 1e-6;
        for j in 0..nx + nu {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - nx] += h;
                um[j - nx] -= h;
            }
            let (a, b) = (step(&xp, &up), step(&xm, &um));
            for i in 0..nx {
                let fd = (a[i] - b[i]) / (2.0 * h);
                let ad = if j < nx {
                    e.fx[i * nx + j]
                } else {
                    e.fu[i * nu + j - nx]
                };
                assert!(
                    (fd - ad).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{name}: ∂f{i}/∂z{j}: {ad} vs {fd}"
                );
            }
            let fd = (cost(&xp, &up) - cost(&xm, &um)) / (2.0 * h);
            let ad = if j < nx { e.lx[j] } else { e.lu[j - nx] };
            assert!(
                (fd - ad).abs() < 1e-5 * (1.0 + fd.abs()),
                "{name}: ∂ℓ/∂z{j}: {ad} vs {fd}"
            );
        }
    }
}

#[test]
fn integrators_have_their_order_and_every_variant_solves() {
    use sitstand_core::problems::sts::{Integrator, SmoothnessTerm};
    let (src, path) = example("ddp_healthy");
    let mut st = setup(&Scenario::parse(&src, &path).unwrap()).unwrap();
    let n = 3;
    // one step from a moving state under fixed torques, against a fine RK4 reference
    let mut x = st.x0.clone();
    x[n] = 0.8;
    x[n + 1] = -0.5;
    let u = st.u0[..n].to_vec();
    let one = |p: &sitstand_core::problems::sts::StsProblem, dt: f64, x: &[f64]| {
        let mut q = p.clone();
        q.dt = dt;
        let mut s = q.scratch::<f64>();
        let mut next = vec![0.0; q.state_dim()];
        q.dynamics(&mut s, 0, x, &u, &mut next);
        next
    };
    let mut fine = st.problem.clone();
    fine.integrator = Integrator::Rk4;
    let reference = |dt: f64| {
        let mut y = x.clone();
        for _ in 0..200 {
            y = one(&fine, dt / 200.0, &y);
        }
        y
    };
    for (integ, order) in [
        (Integrator::Euler, 2.0),
        (Integrator::SemiImplicitEuler, 2.0),
        (Integrator::Rk4, 5.0),
    ] {
        st.problem.integrator = integ;
        let err = |dt: f64| {
            let (a, b) = (one(&st.problem, dt, &x), reference(dt));
            (0..2 * n).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
        };
        let (e1, e2) = (err(0.02), err(0.01));
        let observed = (e1 / e2).log2();
        assert!(
            (observed - order).abs() < 0.35,
            "{integ:?}: local error order {observed:.2}, want {order}"
        );
    }
    // each integrator, and the true jerk, solves the healthy case
    for (integ, smooth) in [
        (Integrator::SemiImplicitEuler, SmoothnessTerm::Acceleration),
        (Integrator::Rk4, SmoothnessTerm::Acceleration),
        (Integrator::Euler, SmoothnessTerm::Jerk),
    ] {
        st.problem.integrator = integ;
        st.problem.smoothness = smooth;
        st.problem.build_cost().unwrap();
        let x0 = st.problem.initial_state(&st.q0);
        let sol = Ddp::new(
            &st.problem,
            DdpSettings {
                max_iterations: 500,
                ..DdpSettings::default()
            },
        )
        .solve(&x0, &st.u0);
        assert_eq!(
            sol.status,
            sitstand_core::solvers::ddp::DdpStatus::Converged,
            "{integ:?} {smooth:?}"
        );
        let nx = st.problem.state_dim();
        let last = sol.state(st.problem.knots, nx);
        let mut s = st.problem.scratch::<f64>();
        let c = st.problem.com(&mut s, &last[..n]);
        let err = ((c[0] - st.problem.com_target[0]).powi(2)
            + (c[1] - st.problem.com_target[1]).powi(2))
        .sqrt();
        assert!(err < 0.01, "{integ:?} {smooth:?}: CoM error {err}");
    }
}

#[test]
fn robot_arm_inverse_kinematics_round_trips() {
    use sitstand_core::methods::ddp::robot_arm_ik;
    let (l1, l2) = (0.285, 0.285);
    for t1 in [0.05, 0.3, 0.8] {
        for t2 in [0.1, 0.9, 1.5] {
            // forward: x toward the person, y down from the stretched-up handle
            let x = l1 * f64::sin(t1) + l2 * f64::sin(t1 + t2);
            let y = l1 + l2 - l1 * f64::cos(t1) - l2 * f64::cos(t1 + t2);
            let (a, b) = robot_arm_ik(x, y, l1, l2).unwrap();
            assert!((a - t1).abs() < 1e-12 && (b - t2).abs() < 1e-12);
        }
    }
    // the box corners the assumed arm was sized for: (0.5, 0) at θ = (49°, 41°) is within reach
    assert!(robot_arm_ik(2.0, 0.0, l1, l2).is_none());
}
