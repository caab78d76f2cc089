//! The small QP against clarabel and against its own KKT conditions; the CARE
//! solver against closed forms.

mod common;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use common::*;
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use sitstand_core::solvers::qp::{DenseQp, QpStatus};
use sitstand_core::solvers::riccati::{care, double_integrator_lqr};

const N: usize = 4;

struct Instance {
    h: [[f64; N]; N],
    c: [f64; N],
    a: Vec<[f64; N]>,
    b: Vec<f64>,
    lb: [f64; N],
    ub: [f64; N],
}

/// A random instance: SPD H (diagonal or dense), 0-3 equality rows, bounds some of
/// them infinite, some instances infeasible by construction.
fn instance(r: &mut ChaCha8Rng, k: usize) -> Instance {
    let mut h = [[0.0; N]; N];
    if k.is_multiple_of(2) {
        for i in 0..N {
            h[i][i] = uniform(r, 0.01, 100.0);
        }
    } else {
        let g: Vec<f64> = vec(r, N * N, -1.0, 1.0);
        for i in 0..N {
            for j in 0..N {
                h[i][j] = (0..N).map(|p| g[i * N + p] * g[j * N + p]).sum::<f64>();
            }
            h[i][i] += 0.1;
        }
    }
    let c: Vec<f64> = vec(r, N, -10.0, 10.0);
    let m = k % 4;
    // equality rows with singular values within a factor 1000 of each other, as in a
    // control allocation (near-dependent random rows make clarabel, not the method, the limit)
    let a: Vec<[f64; N]> = loop {
        let a: Vec<[f64; N]> = (0..m)
            .map(|_| {
                let v = vec(r, N, -2.0, 2.0);
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        if m == 0 {
            break a;
        }
        let flat: Vec<f64> = a.iter().flatten().copied().collect();
        let sv = DMatrix::from_row_slice(m, N, &flat).singular_values();
        if sv.min() > 1e-3 * sv.max() {
            break a;
        }
    };
    // b = A x* for a point x* near the box, so that optima have moderate size
    let xs = vec(r, N, -3.0, 3.0);
    let b: Vec<f64> = a
        .iter()
        .map(|row| (0..N).map(|j| row[j] * xs[j]).sum::<f64>())
        .collect();
    let mut lb = [f64::NEG_INFINITY; N];
    let mut ub = [f64::INFINITY; N];
    for j in 0..N {
        let centre = uniform(r, -2.0, 2.0);
        let width = uniform(r, 0.05, 4.0);
        match (k / 4 + j) % 4 {
            0 => lb[j] = centre,
            1 => ub[j] = centre,
            2 => {
                lb[j] = centre - width;
                ub[j] = centre + width;
            }
            _ => {}
        }
    }
    Instance {
        h,
        c: [c[0], c[1], c[2], c[3]],
        a,
        b,
        lb,
        ub,
    }
}

/// clarabel on the same problem, with tight tolerances.
fn clarabel_solve(p: &Instance) -> (SolverStatus, Vec<f64>, f64) {
    clarabel_with(p, true)
}

fn clarabel_with(p: &Instance, tight: bool) -> (SolverStatus, Vec<f64>, f64) {
    let mut upper = [[0.0; N]; N];
    for i in 0..N {
        for j in i..N {
            upper[i][j] = p.h[i][j];
        }
    }
    let pm = CscMatrix::from(&upper);
    let mut rows: Vec<[f64; N]> = p.a.clone();
    let mut rhs: Vec<f64> = p.b.clone();
    let mut ineq = 0;
    for j in 0..N {
        let mut e = [0.0; N];
        if p.ub[j].is_finite() {
            e[j] = 1.0;
            rows.push(e);
            rhs.push(p.ub[j]);
            ineq += 1;
        }
        if p.lb[j].is_finite() {
            e[j] = -1.0;
            rows.push(e);
            rhs.push(-p.lb[j]);
            ineq += 1;
        }
    }
    let am = CscMatrix::from(&rows);
    let mut cones: Vec<SupportedConeT<f64>> = vec![];
    if !p.a.is_empty() {
        cones.push(ZeroConeT(p.a.len()));
    }
    if ineq > 0 {
        cones.push(NonnegativeConeT(ineq));
    }
    let settings = if tight {
        DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-13,
            tol_gap_rel: 1e-13,
            tol_feas: 1e-13,
            tol_ktratio: 1e-10,
            max_iter: 200,
            ..DefaultSettings::default()
        }
    } else {
        DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        }
    };
    let mut s = DefaultSolver::new(&pm, &p.c, &am, &rhs, &cones, settings).unwrap();
    s.solve();
    (s.solution.status, s.solution.x.clone(), s.solution.obj_val)
}

#[test]
fn dual_active_set_qp_matches_clarabel_on_random_instances() {
    let mut r = rng(14);
    let (mut solved, mut infeasible, mut with_active_bounds, mut loose, mut undecided) =
        (0, 0, 0, 0, 0);
    for k in 0..4000 {
        let p = instance(&mut r, k);
        let qp = DenseQp::new(p.h).expect("SPD");
        let s = qp.solve(&p.c, &p.a, &p.b, &p.lb, &p.ub);
        let (mut cs, mut cx, mut cobj) = clarabel_solve(&p);
        let mut tol = 1e-9;
        if matches!(
            cs,
            SolverStatus::InsufficientProgress | SolverStatus::MaxIterations
        ) {
            // clarabel cannot reach 1e-13 on this one: compare at its default accuracy
            (cs, cx, cobj) = clarabel_with(&p, false);
            tol = 1e-7;
            loose += 1;
        }
        match cs {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                assert_eq!(
                    s.status,
                    QpStatus::Optimal,
                    "instance {k}: clarabel solved it"
                );
                let scale = 1.0 + cobj.abs();
                assert!(
                    (s.objective - cobj).abs() <= tol * scale,
                    "instance {k}: objective {} vs clarabel {cobj}",
                    s.objective
                );
                for j in 0..N {
                    assert!(
                        (s.x[j] - cx[j]).abs() <= tol.sqrt() * 30.0 * (1.0 + cx[j].abs()),
                        "instance {k}: x {:?} vs clarabel {cx:?}",
                        s.x
                    );
                }
                solved += 1;
                if s.bound_multipliers.iter().any(|m| *m != 0.0) {
                    with_active_bounds += 1;
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                assert_eq!(s.status, QpStatus::Infeasible, "instance {k}");
                infeasible += 1;
            }
            other => {
                // clarabel reaches no verdict (near-degenerate or barely infeasible):
                // such instances are left to the KKT test below
                println!(
                    "instance {k}: clarabel ended {other:?}; sitstand says {:?}",
                    s.status
                );
                undecided += 1;
            }
        }
    }
    // the sample exercises all three cases
    println!(
        "solved {solved}, infeasible {infeasible}, with active bounds {with_active_bounds}, compared at clarabel's default accuracy {loose}, undecided by clarabel {undecided}"
    );
    assert!(
        solved > 1500
            && infeasible > 100
            && with_active_bounds > 1000
            && loose < 40
            && undecided < 10,
        "solved {solved}, infeasible {infeasible}, with active bounds {with_active_bounds}, loose {loose}"
    );
}

#[test]
fn qp_solutions_satisfy_the_kkt_conditions() {
    let mut r = rng(15);
    for k in 0..2000 {
        let p = instance(&mut r, k);
        let s = DenseQp::new(p.h)
            .unwrap()
            .solve(&p.c, &p.a, &p.b, &p.lb, &p.ub);
        if s.status != QpStatus::Optimal {
            continue;
        }
        let tol = 1e-9;
        assert!(s.residual <= tol, "instance {k}: residual {}", s.residual);
        // stationarity: H x + c = Aᵀλ + μ
        for i in 0..N {
            let hx: f64 = (0..N).map(|j| p.h[i][j] * s.x[j]).sum();
            let at_l: f64 = (0..p.a.len())
                .map(|e| p.a[e][i] * s.equality_multipliers[e])
                .sum();
            let g = hx + p.c[i] - at_l - s.bound_multipliers[i];
            assert!(
                g.abs() <= tol * (1.0 + p.c[i].abs() + hx.abs()),
                "instance {k}: gradient {g}"
            );
        }
        // sign and complementarity of the bound multipliers
        for j in 0..N {
            let mu = s.bound_multipliers[j];
            if mu > 0.0 {
                assert!(
                    s.x[j] == p.lb[j],
                    "instance {k}: μ{j} = {mu} > 0 off the lower bound"
                );
            } else if mu < 0.0 {
                assert!(
                    s.x[j] == p.ub[j],
                    "instance {k}: μ{j} = {mu} < 0 off the upper bound"
                );
            }
        }
    }
}

#[test]
fn qp_edge_cases() {
    let qp = DenseQp::weighted_least_squares([1.0, 1.0, 10.0, 1.0]).unwrap();
    let inf = f64::INFINITY;
    // no constraints: the unconstrained minimum, x = 0 for c = 0
    let s = qp.solve(&[0.0; 4], &[], &[], &[-inf; 4], &[inf; 4]);
    assert_eq!((s.status, s.x), (QpStatus::Optimal, [0.0; 4]));
    // a duplicated equality row is redundant, a contradictory one infeasible
    let row = [1.0, 2.0, 3.0, 4.0];
    let s = qp.solve(&[0.0; 4], &[row, row], &[1.0, 1.0], &[-inf; 4], &[inf; 4]);
    assert_eq!(s.status, QpStatus::Optimal);
    assert!(s.residual < 1e-14);
    let s = qp.solve(&[0.0; 4], &[row, row], &[1.0, 2.0], &[-inf; 4], &[inf; 4]);
    assert_eq!(s.status, QpStatus::Infeasible);
    // a closed form: min ½Σw²x² s.t. Σx = 1 gives x_i ∝ 1/w_i²
    let s = qp.solve(&[0.0; 4], &[[1.0; 4]], &[1.0], &[-inf; 4], &[inf; 4]);
    let inv: Vec<f64> = [1.0, 1.0, 100.0, 1.0].iter().map(|w| 1.0 / w).collect();
    let total: f64 = inv.iter().sum();
    for j in 0..4 {
        assert!((s.x[j] - inv[j] / total).abs() < 1e-15);
    }
    // with x0 ≤ 0.1 the rest share the remainder
    let s = qp.solve(
        &[0.0; 4],
        &[[1.0; 4]],
        &[1.0],
        &[-inf; 4],
        &[0.1, inf, inf, inf],
    );
    assert_eq!(s.x[0], 0.1);
    let rest = inv[1] + inv[2] + inv[3];
    for j in 1..4 {
        assert!((s.x[j] - 0.9 * inv[j] / rest).abs() < 1e-15);
    }
    assert!(s.bound_multipliers[0] < 0.0);
    // not positive definite
    assert!(DenseQp::new([[1.0, 0.0], [0.0, -1.0]]).is_none());
    assert!(DenseQp::new([[1.0, 2.0], [0.0, 1.0]]).is_none());
}

fn mat(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

#[test]
fn care_gives_the_closed_form_double_integrator_gains() {
    // ë = v, Q = q I, R = r: K = [√(q/r), √((2√(qr) + q)/r)] per axis
    for (n, q, r) in [(3, 1.0, 0.01), (1, 1.0, 1.0), (2, 4.0, 0.25), (3, 0.3, 7.0)] {
        let (kp, kd, s) = double_integrator_lqr(n, q, r).unwrap();
        let want_kp = (q / r).sqrt();
        let want_kd = ((2.0 * (q * r).sqrt() + q) / r).sqrt();
        for i in 0..n {
            for j in 0..n {
                let (ep, ed) = if i == j {
                    (want_kp, want_kd)
                } else {
                    (0.0, 0.0)
                };
                assert!((kp[(i, j)] - ep).abs() < 1e-10 * want_kp, "Kp {kp}");
                assert!((kd[(i, j)] - ed).abs() < 1e-10 * want_kd, "Kd {kd}");
            }
        }
        assert!(s.residual < 1e-9, "residual {}", s.residual);
        assert!(s.closed_loop_abscissa < 0.0);
    }
    // the report's design: Kp = 10, Kd = √120
    let (kp, kd, _) = double_integrator_lqr(3, 1.0, 0.01).unwrap();
    assert!((kp[(0, 0)] - 10.0).abs() < 1e-10 && (kd[(1, 1)] - 120f64.sqrt()).abs() < 1e-10);
}

#[test]
fn care_on_unstable_and_coupled_systems() {
    // scalar unstable plant ẋ = a x + b u: X = (a r + √(a²r² + b² q r)) / b²
    let (a, b, q, r) = (2.0, 0.5, 3.0, 0.7);
    let s = care(
        &mat(1, 1, &[a]),
        &mat(1, 1, &[b]),
        &mat(1, 1, &[q]),
        &mat(1, 1, &[r]),
    )
    .unwrap();
    let want = (a * r + (a * a * r * r + b * b * q * r).sqrt()) / (b * b);
    assert!((s.x[(0, 0)] - want).abs() < 1e-10 * want);
    // random coupled systems: residual and stability
    let mut g = rng(3);
    for _ in 0..20 {
        let n = 4;
        let a = mat(n, n, &vec(&mut g, n * n, -2.0, 2.0));
        let b = mat(n, 2, &vec(&mut g, n * 2, -1.0, 1.0));
        let s = care(
            &a,
            &b,
            &DMatrix::identity(n, n),
            &(DMatrix::identity(2, 2) * 0.5),
        )
        .unwrap();
        let scale = s.x.abs().max().max(1.0);
        assert!(s.residual < 1e-9 * scale, "residual {}", s.residual);
        assert!(s.closed_loop_abscissa < 0.0);
        assert!((&s.x - s.x.transpose()).abs().max() < 1e-12 * scale);
    }
    // an unstabilisable system has no stabilising solution
    let e = care(
        &mat(1, 1, &[1.0]),
        &mat(1, 1, &[0.0]),
        &mat(1, 1, &[1.0]),
        &mat(1, 1, &[1.0]),
    );
    assert!(
        e.unwrap_err()
            .to_string()
            .contains("no stabilising solution")
    );
    // bad sizes and a singular R are errors, not panics
    assert!(
        care(
            &mat(1, 1, &[1.0]),
            &mat(2, 1, &[0.0, 1.0]),
            &mat(1, 1, &[1.0]),
            &mat(1, 1, &[1.0])
        )
        .is_err()
    );
    assert!(
        care(
            &mat(1, 1, &[1.0]),
            &mat(1, 1, &[1.0]),
            &mat(1, 1, &[1.0]),
            &mat(1, 1, &[0.0])
        )
        .is_err()
    );
}

/// A pendulum `q̈ = −(g/l) sin q − c q̇` (SI units) for the integrator tests.
fn pendulum<T: sitstand_core::Scalar>(q: &[T], v: &[T], a: &mut [T]) -> Result<(), ()> {
    a[0] = -(q[0].sin() * 9.81) - v[0] * 0.1;
    Ok(())
}

#[test]
fn second_order_rk4_is_the_first_order_one_and_is_generic() {
    use sitstand_core::integrators::{Rk4, Rk4Stages, rk4_second_order};
    let h = 0.01;
    // in f64: bit-identical to the first-order step on x = [q, v]
    let mut x: [f64; 2] = [1.2, -0.3];
    let mut rk = Rk4::new(2);
    let mut stages = Rk4Stages::new(1);
    let (mut q, mut v): ([f64; 1], [f64; 1]) = ([1.2], [-0.3]);
    for _ in 0..200 {
        rk.step(0.0, h, &mut x, |_, s, ds| {
            ds[0] = s[1];
            pendulum(&s[..1], &s[1..], &mut ds[1..])
        })
        .unwrap();
        let (mut qn, mut vn) = ([0.0], [0.0]);
        rk4_second_order(h, &q, &v, &mut stages, pendulum, &mut qn, &mut vn).unwrap();
        (q, v) = (qn, vn);
        assert_eq!(
            (x[0].to_bits(), x[1].to_bits()),
            (q[0].to_bits(), v[0].to_bits())
        );
    }
    // the acceleration at the start of the last step is kept
    let mut a0 = [0.0];
    let (mut qn, mut vn) = ([0.0], [0.0]);
    rk4_second_order(h, &q, &v, &mut stages, pendulum, &mut qn, &mut vn).unwrap();
    pendulum(&q, &v, &mut a0).unwrap();
    assert_eq!(stages.acceleration(0), &a0);
    // in dual numbers: the value unchanged, the derivative that of finite differences
    use num_dual::Dual64;
    let step = |q0: Dual64| {
        let mut st = Rk4Stages::new(1);
        let (mut qn, mut vn) = ([Dual64::from(0.0)], [Dual64::from(0.0)]);
        rk4_second_order(
            h,
            &[q0],
            &[Dual64::from(-0.3)],
            &mut st,
            pendulum,
            &mut qn,
            &mut vn,
        )
        .unwrap();
        vn[0]
    };
    let d = step(Dual64::from(1.2).derivative());
    let f = |q0: f64| step(Dual64::from(q0)).re;
    let fd = (f(1.2 + 1e-6) - f(1.2 - 1e-6)) / 2e-6;
    assert_eq!(d.re.to_bits(), f(1.2).to_bits());
    assert!((d.eps - fd).abs() < 1e-7, "{} vs {fd}", d.eps);
}

/// Issue 19: `[orthosis.lqr] q = 1e300` looped for minutes inside the CARE solver
/// (nalgebra's uncapped Schur iteration); it must return an error, and quickly.
#[test]
fn care_errs_instead_of_looping_on_huge_weights() {
    let start = std::time::Instant::now();
    for (q, r) in [
        (1e300, 0.01),
        (1.0, 1e-300),
        (1e300, 1e-300),
        (1e200, 1e-200),
    ] {
        match double_integrator_lqr(3, q, r) {
            Err(e) => assert!(e.to_string().contains("CARE"), "q {q}, r {r}: {e}"),
            Ok((kp, kd, s)) => assert!(
                kp.iter().chain(kd.iter()).all(|v| v.is_finite()) && s.closed_loop_abscissa < 0.0,
                "q {q}, r {r}: a non-finite or unstable success"
            ),
        }
    }
    assert!(start.elapsed().as_secs() < 10, "took {:?}", start.elapsed());
}
