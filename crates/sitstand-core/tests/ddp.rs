//! The DDP solver on problems with known answers: linear-quadratic problems against
//! the Riccati recursion and against clarabel (with control bounds and with state
//! constraints), the box QP against clarabel, and its derivatives against finite
//! differences on a nonlinear pendulum.

mod common;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
};
use common::*;
use nalgebra::{DMatrix, DVector};
use sitstand_core::Scalar;
use sitstand_core::solvers::box_qp::BoxQp;
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DdpStatus, OptimalControlProblem};

/// x⁺ = A x + B u; running cost ‖C x‖² + r‖u‖², terminal ‖C_f x‖²; |u| ≤ umax;
/// optional state constraint x[i] ≥ floor.
struct Lq {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    cf: DMatrix<f64>,
    r: f64,
    n: usize,
    umax: f64,
    floor: Option<(usize, f64)>,
}

impl OptimalControlProblem for Lq {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn state_dim(&self) -> usize {
        self.a.nrows()
    }
    fn control_dim(&self) -> usize {
        self.b.ncols()
    }
    fn knots(&self) -> usize {
        self.n
    }
    fn running_dim(&self) -> usize {
        self.c.nrows() + self.b.ncols()
    }
    fn terminal_dim(&self) -> usize {
        self.cf.nrows()
    }
    fn constraint_dim(&self) -> usize {
        usize::from(self.floor.is_some())
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        for i in 0..x.len() {
            let mut s = T::c(0.0);
            for j in 0..x.len() {
                s += x[j] * self.a[(i, j)];
            }
            for j in 0..u.len() {
                s += u[j] * self.b[(i, j)];
            }
            next[i] = s;
        }
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        let m = self.c.nrows();
        for i in 0..m {
            let mut s = T::c(0.0);
            for j in 0..x.len() {
                s += x[j] * self.c[(i, j)];
            }
            r[i] = s;
        }
        r[m..m + u.len()].copy_from_slice(u);
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        let m = self.c.nrows();
        for (i, v) in w.iter_mut().enumerate() {
            *v = if i < m { 1.0 } else { self.r };
        }
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        for i in 0..self.cf.nrows() {
            let mut s = T::c(0.0);
            for j in 0..x.len() {
                s += x[j] * self.cf[(i, j)];
            }
            r[i] = s;
        }
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w.iter_mut().for_each(|v| *v = 1.0);
    }
    fn constraints<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], g: &mut [T]) {
        if let Some((i, floor)) = self.floor {
            g[0] = T::c(floor) - x[i];
        }
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo.iter_mut().for_each(|v| *v = -self.umax);
        hi.iter_mut().for_each(|v| *v = self.umax);
    }
}

/// A random controllable 4-state, 2-input system: a chain of damped double integrators.
fn lq(seed: u64, umax: f64, floor: Option<(usize, f64)>) -> Lq {
    let mut g = rng(seed);
    let h = 0.05;
    let mut a = DMatrix::identity(4, 4);
    a[(0, 1)] = h;
    a[(2, 3)] = h;
    a[(1, 2)] = uniform(&mut g, -0.2, 0.2) * h;
    a[(3, 0)] = uniform(&mut g, -0.2, 0.2) * h;
    let mut b = DMatrix::zeros(4, 2);
    b[(1, 0)] = h;
    b[(3, 1)] = h;
    b[(1, 1)] = uniform(&mut g, -0.5, 0.5) * h;
    let c = DMatrix::from_fn(4, 4, |i, j| {
        if i == j {
            1.0
        } else {
            0.1 * ((i + 2 * j) % 3) as f64
        }
    });
    Lq {
        a,
        b,
        c: c.clone(),
        cf: c * 5.0,
        r: 0.1,
        n: 60,
        umax,
        floor,
    }
}

const X0: [f64; 4] = [1.0, 0.0, -0.5, 0.3];

#[test]
fn one_iteration_on_a_linear_quadratic_problem_is_the_riccati_solution() {
    let p = lq(1, f64::INFINITY, None);
    let settings = DdpSettings {
        max_iterations: 1,
        parallel: false,
        ..DdpSettings::default()
    };
    let sol = Ddp::new(&p, settings).solve(&X0, &vec![0.0; p.n * 2]);
    // Riccati: P_N = C_fᵀC_f; K = (R + BᵀPB)⁻¹BᵀPA; P = Q + AᵀPA − AᵀPB K
    let q = p.c.transpose() * &p.c;
    let r = DMatrix::identity(2, 2) * p.r;
    let mut pm = p.cf.transpose() * &p.cf;
    let mut ks = vec![DMatrix::zeros(2, 4); p.n];
    for k in (0..p.n).rev() {
        let bt_p = p.b.transpose() * &pm;
        let kk = (&r + &bt_p * &p.b).lu().solve(&(&bt_p * &p.a)).unwrap();
        pm = &q + p.a.transpose() * &pm * &p.a - p.a.transpose() * &pm * &p.b * &kk;
        ks[k] = kk;
    }
    let mut x = DVector::from_row_slice(&X0);
    for k in 0..p.n {
        let u = -&ks[k] * &x;
        for i in 0..2 {
            assert!(
                (sol.control(k, 2)[i] - u[i]).abs() < 1e-9,
                "u_{k}: {:?} vs {u}",
                sol.control(k, 2)
            );
            for j in 0..4 {
                // DDP's gains are those of u = ū + K δx: K = −K_riccati
                assert!((sol.gains[(k * 2 + i) * 4 + j] + ks[k][(i, j)]).abs() < 1e-9);
            }
        }
        x = &p.a * &x + &p.b * &u;
        for i in 0..4 {
            assert!((sol.state(k + 1, 4)[i] - x[i]).abs() < 1e-9);
        }
    }
    // and the next iteration finds nothing left to improve
    let sol = Ddp::new(&p, DdpSettings::default()).solve(&X0, &vec![0.0; p.n * 2]);
    assert_eq!(sol.status, DdpStatus::Converged);
    assert!(sol.iterations <= 3, "{} iterations", sol.iterations);
}

/// The LQ problem condensed to one QP over U (X = Φ x₀ + Γ U), with box bounds
/// and the optional state constraint, solved by clarabel.
fn clarabel_lq(p: &Lq) -> (Vec<f64>, f64) {
    let (nx, nu, n) = (4, 2, p.n);
    let nuu = n * nu;
    // X_{k} = A^k x0 + Σ A^{k-1-j} B u_j
    let mut phi = vec![DMatrix::identity(nx, nx)];
    for k in 1..=n {
        phi.push(&p.a * &phi[k - 1]);
    }
    let x0 = DVector::from_row_slice(&X0);
    let gamma = |k: usize| {
        let mut g = DMatrix::zeros(nx, nuu);
        for j in 0..k {
            let blk = &phi[k - 1 - j] * &p.b;
            g.view_mut((0, j * nu), (nx, nu)).copy_from(&blk);
        }
        g
    };
    let q = p.c.transpose() * &p.c;
    let qf = p.cf.transpose() * &p.cf;
    let mut h = DMatrix::identity(nuu, nuu) * (2.0 * p.r);
    let mut f = DVector::zeros(nuu);
    let mut cons: Vec<(DVector<f64>, f64)> = vec![];
    let mut konst = 0.0;
    for k in 0..=n {
        let gk = gamma(k);
        let free = &phi[k] * &x0;
        let w = if k < n { &q } else { &qf };
        // cost xᵀ W x with x = free + G U
        h += gk.transpose() * w * &gk * 2.0;
        f += gk.transpose() * w * &free * 2.0;
        konst += (free.transpose() * w * &free)[(0, 0)];
        if let (Some((i, floor)), true) = (p.floor, k > 0) {
            // x_i ≥ floor ⇔ −G_i U ≤ free_i − floor
            cons.push((-gk.row(i).transpose(), free[i] - floor));
        }
    }
    let mut rows: Vec<Vec<f64>> = vec![];
    let mut rhs = vec![];
    for i in 0..nuu {
        let mut e = vec![0.0; nuu];
        e[i] = 1.0;
        rows.push(e.clone());
        rhs.push(p.umax);
        e[i] = -1.0;
        rows.push(e);
        rhs.push(p.umax);
    }
    for (a, b) in &cons {
        rows.push(a.iter().copied().collect());
        rhs.push(*b);
    }
    let dense_upper: Vec<Vec<f64>> = (0..nuu)
        .map(|i| {
            (0..nuu)
                .map(|j| if j >= i { h[(i, j)] } else { 0.0 })
                .collect()
        })
        .collect();
    let pm = CscMatrix::from(&dense_upper);
    let am = CscMatrix::from(&rows);
    let cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(rows.len())];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        ..DefaultSettings::default()
    };
    let mut s = DefaultSolver::new(&pm, f.as_slice(), &am, &rhs, &cones, settings).unwrap();
    s.solve();
    assert!(matches!(
        s.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ));
    (s.solution.x.clone(), s.solution.obj_val + konst)
}

#[test]
fn box_ddp_matches_the_condensed_qp_with_control_limits() {
    for seed in [2, 3, 4] {
        let p = lq(seed, 0.6, None);
        let sol = Ddp::new(&p, DdpSettings::default()).solve(&X0, &vec![0.0; p.n * 2]);
        assert_eq!(sol.status, DdpStatus::Converged, "seed {seed}");
        let (u, cost) = clarabel_lq(&p);
        assert!(
            sol.u.iter().any(|v| (v.abs() - 0.6).abs() < 1e-12),
            "seed {seed}: no bound active"
        );
        assert!(sol.u.iter().all(|v| v.abs() <= 0.6), "bounds hold exactly");
        assert!(
            (sol.cost - cost).abs() < 1e-8 * cost,
            "seed {seed}: cost {} vs {cost}",
            sol.cost
        );
        for i in 0..u.len() {
            assert!(
                (sol.u[i] - u[i]).abs() < 1e-5,
                "seed {seed}: u[{i}] {} vs {}",
                sol.u[i],
                u[i]
            );
        }
    }
}

#[test]
fn augmented_lagrangian_meets_a_state_constraint() {
    // the unconstrained optimum swings velocity x₁ down to v_min; ask for 0.7 v_min
    let free = lq(5, f64::INFINITY, None);
    let sol = Ddp::new(&free, DdpSettings::default()).solve(&X0, &vec![0.0; free.n * 2]);
    let vmin = (0..=free.n)
        .map(|k| sol.state(k, 4)[1])
        .fold(f64::INFINITY, f64::min);
    assert!(vmin < -0.1, "{vmin}");
    let p = lq(5, f64::INFINITY, Some((1, 0.7 * vmin)));
    let sol = Ddp::new(&p, DdpSettings::default()).solve(&X0, &vec![0.0; p.n * 2]);
    assert_eq!(sol.status, DdpStatus::Converged);
    assert!(
        sol.constraint_violation <= 1e-4,
        "violation {}",
        sol.constraint_violation
    );
    assert!(
        sol.outer_iterations > 1,
        "the constraint must have been active"
    );
    let (_, cost) = clarabel_lq(&p);
    assert!(
        (sol.cost - cost).abs() < 1e-3 * cost,
        "cost {} vs {cost}",
        sol.cost
    );
    // an impossible constraint (position x₀ ≥ 5 within 10 steps of tiny controls) is
    // reported as unmet, with the best trajectory
    let mut q = lq(5, 0.01, Some((0, 5.0)));
    q.n = 10;
    let sol = Ddp::new(&q, DdpSettings::default()).solve(&X0, &vec![0.0; q.n * 2]);
    assert!(
        matches!(sol.status, DdpStatus::ConstraintsUnmet { .. }),
        "{:?}",
        sol.status
    );
    assert!(sol.constraint_violation > 1.0 && sol.x.len() == 11 * 4);
}

#[test]
fn box_qp_matches_clarabel() {
    let mut g = rng(9);
    for trial in 0..500 {
        let n = 1 + trial % 8;
        let m = DMatrix::from_fn(n, n, |_, _| uniform(&mut g, -1.0, 1.0));
        let h = &m * m.transpose() + DMatrix::identity(n, n) * 0.05;
        let q: Vec<f64> = vec(&mut g, n, -3.0, 3.0);
        let lo: Vec<f64> = (0..n)
            .map(|i| {
                if i % 3 == 2 {
                    f64::NEG_INFINITY
                } else {
                    uniform(&mut g, -1.0, 0.0)
                }
            })
            .collect();
        let hi: Vec<f64> = (0..n)
            .map(|i| {
                if i % 4 == 3 {
                    f64::INFINITY
                } else {
                    uniform(&mut g, 0.0, 1.0)
                }
            })
            .collect();
        let hv: Vec<f64> = (0..n * n).map(|k| h[(k / n, k % n)]).collect();
        let mut x = vec(&mut g, n, -2.0, 2.0);
        let mut qp = BoxQp::new(n);
        assert!(
            qp.solve(&hv, &q, &lo, &hi, &mut x).is_solution(),
            "trial {trial}"
        );
        // clarabel
        let upper: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| if j >= i { h[(i, j)] } else { 0.0 })
                    .collect()
            })
            .collect();
        let mut rows = vec![];
        let mut rhs = vec![];
        for i in 0..n {
            let mut e = vec![0.0; n];
            if hi[i].is_finite() {
                e[i] = 1.0;
                rows.push(e.clone());
                rhs.push(hi[i]);
            }
            if lo[i].is_finite() {
                e[i] = -1.0;
                rows.push(e);
                rhs.push(-lo[i]);
            }
        }
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-12,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-12,
            ..DefaultSettings::default()
        };
        let cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(rows.len())];
        let mut s = DefaultSolver::new(
            &CscMatrix::from(&upper),
            &q,
            &CscMatrix::from(&rows),
            &rhs,
            &cones,
            settings,
        )
        .unwrap();
        s.solve();
        let val = |x: &[f64]| {
            let mut v = 0.0;
            for i in 0..n {
                v += q[i] * x[i];
                for j in 0..n {
                    v += 0.5 * x[i] * h[(i, j)] * x[j];
                }
            }
            v
        };
        let (a, b) = (val(&x), val(&s.solution.x));
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "trial {trial}: {a} vs clarabel {b}"
        );
        for i in 0..n {
            assert!(x[i] >= lo[i] && x[i] <= hi[i]);
        }
    }
}

/// A torque-driven pendulum with a hinge cost, for derivative checks.
struct Pendulum(f64);

impl OptimalControlProblem for Pendulum {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn knots(&self) -> usize {
        200
    }
    fn running_dim(&self) -> usize {
        3
    }
    fn terminal_dim(&self) -> usize {
        2
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        let h = 0.02;
        let acc = u[0] - x[0].sin() * 9.81 - x[1] * 0.1;
        next[0] = x[0] + x[1] * h;
        next[1] = x[1] + acc * h;
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        r[0] = u[0];
        r[1] = x[1] * 0.3 + x[0].sin() * 0.1;
        // a hinge: speed above 6 rad/s
        let e = x[1] - 6.0;
        r[2] = if e.val() > 0.0 { e } else { T::c(0.0) };
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        w.copy_from_slice(&[0.01, 1.0, 100.0]);
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        r[0] = x[0] - std::f64::consts::PI;
        r[1] = x[1];
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w.copy_from_slice(&[1e3, 1e2]);
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = -self.0;
        hi[0] = self.0;
    }
}

#[test]
fn expansions_match_finite_differences() {
    let p = Pendulum(5.0);
    // iLQR's Gauss-Newton model converges linearly on this swing-up: give it room
    let settings = DdpSettings {
        max_iterations: 2000,
        ..DdpSettings::default()
    };
    let ddp = Ddp::new(&p, settings);
    let mut g = rng(11);
    for _ in 0..20 {
        let x = vec(&mut g, 2, -1.0, 3.0);
        let u = vec(&mut g, 1, -3.0, 3.0);
        let e = ddp.expansion(3, &x, &u);
        let step = |x: &[f64], u: &[f64]| {
            let mut n = [0.0; 2];
            p.dynamics(&mut (), 3, x, u, &mut n);
            n
        };
        let cost = |x: &[f64], u: &[f64]| {
            let mut r = [0.0; 3];
            let mut w = [0.0; 3];
            p.running(&mut (), 3, x, u, &mut r);
            p.running_weights(3, &mut w);
            (0..3).map(|i| w[i] * r[i] * r[i]).sum::<f64>()
        };
        let h = 1e-6;
        for j in 0..3 {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
            if j < 2 {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[0] += h;
                um[0] -= h;
            }
            let (a, b) = (step(&xp, &up), step(&xm, &um));
            for i in 0..2 {
                let fd = (a[i] - b[i]) / (2.0 * h);
                let ad = if j < 2 { e.fx[i * 2 + j] } else { e.fu[i] };
                assert!((fd - ad).abs() < 1e-7, "∂f{i}/∂z{j}: {ad} vs {fd}");
            }
            let fd = (cost(&xp, &up) - cost(&xm, &um)) / (2.0 * h);
            let ad = if j < 2 { e.lx[j] } else { e.lu[0] };
            assert!(
                (fd - ad).abs() < 1e-5 * (1.0 + fd.abs()),
                "∂ℓ/∂z{j}: {ad} vs {fd}"
            );
        }
    }
    // the pendulum swings up within its torque limit
    let sol = ddp.solve(&[0.0, 0.0], &vec![0.0; 200]);
    assert_eq!(sol.status, DdpStatus::Converged, "{:?}", sol.status);
    assert!(sol.u.iter().all(|v| v.abs() <= 5.0));
    assert!(sol.u.iter().any(|v| v.abs() == 5.0), "the limit binds");
    let last = sol.state(200, 2);
    assert!((last[0] - std::f64::consts::PI).abs() < 0.1, "{last:?}");
    assert!(
        sol.cost_history.windows(2).all(|w| w[1] <= w[0]),
        "monotone cost"
    );
}

#[test]
fn inputs_of_the_wrong_size_are_reported_not_solved() {
    let p = lq(1, f64::INFINITY, None);
    let ddp = Ddp::new(&p, DdpSettings::default());
    let u = vec![0.0; p.n * 2];
    let invalid = |x0: &[f64], u: &[f64], what: &str| {
        let sol = ddp.solve(x0, u);
        match &sol.status {
            DdpStatus::InvalidInput(why) => assert!(why.contains(what), "{why}"),
            s => panic!("{s:?}"),
        }
        assert_eq!(sol.iterations, 0);
        assert!(sol.cost.is_nan());
    };
    invalid(&X0[..3], &u, "x0 has 3 entries, the state dimension is 4");
    invalid(&[1.0, 0.0, -0.5, 0.3, 0.0], &u, "x0 has 5 entries");
    invalid(&X0, &u[1..], "u_init has 119 entries");
    invalid(&X0, &vec![0.0; p.n * 2 + 2], "u_init has 122 entries");
    invalid(&[1.0, f64::NAN, -0.5, 0.3], &u, "x0[1] = NaN is not finite");
    invalid(
        &[1.0, 0.0, f64::INFINITY, 0.3],
        &u,
        "x0[2] = inf is not finite",
    );
    let mut un = u.clone();
    un[7] = f64::NAN;
    invalid(&X0, &un, "u_init[7] is NaN");
    // and the right sizes still solve
    assert_eq!(ddp.solve(&X0, &u).status, DdpStatus::Converged);
}
