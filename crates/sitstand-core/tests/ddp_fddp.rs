//! Feasibility-driven multiple shooting (FDDP) and the KKT stopping rule of the
//! DDP solver: a linear-quadratic problem against the Riccati recursion (one full
//! step from any state guess closes the gaps and lands on the optimum), a
//! torque-limited pendulum from a state guess that is no rollout (the same optimum
//! as single shooting), and Crocoddyl's three-link problem in Crocoddyl's number
//! of iterations.

use sitstand_core::Scalar;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp;
use sitstand_core::pipelines;
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DdpStatus, OptimalControlProblem, Shooting};
use std::path::PathBuf;

/// A damped double integrator, x = (p, v), x⁺ = A x + B u with
/// A = [[1, h], [0, 1 − c h]], B = [0, h]; running cost q_p p² + q_v v² + r u²,
/// terminal q_f (p² + v²); no bounds.
struct Integrator {
    n: usize,
}

const H: f64 = 0.05;
const DAMP: f64 = 0.4;
const W_RUN: [f64; 3] = [1.0, 0.1, 0.02];
const W_FIN: f64 = 50.0;

impl OptimalControlProblem for Integrator {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn knots(&self) -> usize {
        self.n
    }
    fn running_dim(&self) -> usize {
        3
    }
    fn terminal_dim(&self) -> usize {
        2
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        next[0] = x[0] + x[1] * H;
        next[1] = x[1] * (1.0 - DAMP * H) + u[0] * H;
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        r[0] = x[0];
        r[1] = x[1];
        r[2] = u[0];
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        w.copy_from_slice(&W_RUN);
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        r[0] = x[0];
        r[1] = x[1];
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w.fill(W_FIN);
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo.fill(f64::NEG_INFINITY);
        hi.fill(f64::INFINITY);
    }
}

type M2 = [[f64; 2]; 2];

/// The finite-horizon LQR of the integrator by the Riccati recursion, written
/// out for 2 states and 1 input: the optimal controls from `x0` and their cost.
fn riccati(n: usize, x0: [f64; 2]) -> (Vec<f64>, f64) {
    let a: M2 = [[1.0, H], [0.0, 1.0 - DAMP * H]];
    let b = [0.0, H];
    let q: M2 = [[W_RUN[0], 0.0], [0.0, W_RUN[1]]];
    let r = W_RUN[2];
    let mut p: M2 = [[W_FIN, 0.0], [0.0, W_FIN]];
    let mut gains = vec![[0.0; 2]; n];
    for k in (0..n).rev() {
        // P B, Bᵀ P B, Bᵀ P A
        let pb = [
            p[0][0] * b[0] + p[0][1] * b[1],
            p[1][0] * b[0] + p[1][1] * b[1],
        ];
        let bpb = b[0] * pb[0] + b[1] * pb[1];
        let bpa = [
            pb[0] * a[0][0] + pb[1] * a[1][0],
            pb[0] * a[0][1] + pb[1] * a[1][1],
        ];
        let kk = [bpa[0] / (r + bpb), bpa[1] / (r + bpb)];
        gains[k] = kk;
        // P ← Q + Aᵀ P A − Aᵀ P B K  (the Riccati difference equation)
        let mut pa: M2 = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                pa[i][j] = p[i][0] * a[0][j] + p[i][1] * a[1][j];
            }
        }
        let mut next: M2 = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let apa = a[0][i] * pa[0][j] + a[1][i] * pa[1][j];
                next[i][j] = q[i][j] + apa - bpa[i] * kk[j];
            }
        }
        p = next;
    }
    let mut x = x0;
    let mut u = vec![0.0; n];
    let mut cost = 0.0;
    for k in 0..n {
        u[k] = -(gains[k][0] * x[0] + gains[k][1] * x[1]);
        cost += W_RUN[0] * x[0] * x[0] + W_RUN[1] * x[1] * x[1] + r * u[k] * u[k];
        x = [x[0] + x[1] * H, x[1] * (1.0 - DAMP * H) + u[k] * H];
    }
    cost += W_FIN * (x[0] * x[0] + x[1] * x[1]);
    // the optimal cost of LQR is x0ᵀ P_0 x0: a check of the recursion itself
    let v0 =
        x0[0] * (p[0][0] * x0[0] + p[0][1] * x0[1]) + x0[1] * (p[1][0] * x0[0] + p[1][1] * x0[1]);
    assert!(
        (v0 - cost).abs() < 1e-9 * cost,
        "x0ᵀP₀x0 {v0} against the rollout {cost}"
    );
    (u, cost)
}

/// The largest `|x_{k+1} − f(x_k, u_k)|` of a trajectory: zero when the gaps are closed.
fn largest_gap(x: &[f64], u: &[f64]) -> f64 {
    let n = u.len();
    (0..n)
        .map(|k| {
            let (p, v) = (x[2 * k], x[2 * k + 1]);
            let next = [p + v * H, v * (1.0 - DAMP * H) + u[k] * H];
            (next[0] - x[2 * k + 2])
                .abs()
                .max((next[1] - x[2 * k + 3]).abs())
        })
        .fold(0.0, f64::max)
}

fn multiple() -> DdpSettings {
    DdpSettings {
        shooting: Shooting::Multiple,
        parallel: false,
        ..DdpSettings::default()
    }
}

#[test]
fn on_a_linear_quadratic_problem_one_full_step_closes_the_gaps_at_the_lqr_optimum() {
    let n = 60;
    let problem = Integrator { n };
    let x0 = [1.0, -0.5];
    let (u_lqr, j_lqr) = riccati(n, x0);
    // a state guess that is no rollout of anything: a zig-zag, far from the optimum
    let x_guess: Vec<f64> = (0..=n)
        .flat_map(|k| {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            [0.3 * s + 0.01 * k as f64, -2.0 * s]
        })
        .collect();
    assert!(largest_gap(&x_guess, &vec![0.0; n]) > 1.0);
    let sol = Ddp::new(&problem, multiple()).solve_from(&x0, &x_guess, &vec![0.3; n]);
    assert_eq!(sol.status, DdpStatus::Converged);
    // linear dynamics, quadratic cost: the model is exact, the first step is full
    // and it is the optimum; the second backward pass only finds it stationary
    assert_eq!(sol.step_history, [1.0], "steps {:?}", sol.step_history);
    assert!(
        largest_gap(&sol.x, &sol.u) < 1e-12,
        "gap {}",
        largest_gap(&sol.x, &sol.u)
    );
    let du = sol
        .u
        .iter()
        .zip(&u_lqr)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(du < 1e-8, "controls off the Riccati ones by {du}");
    assert!(
        (sol.cost - j_lqr).abs() < 1e-10 * j_lqr,
        "cost {} against {j_lqr}",
        sol.cost
    );
    // single shooting: the same optimum
    let single = Ddp::new(
        &problem,
        DdpSettings {
            parallel: false,
            ..DdpSettings::default()
        },
    )
    .solve(&x0, &vec![0.3; n]);
    assert!((single.cost - j_lqr).abs() < 1e-10 * j_lqr);
}

/// A torque-limited pendulum swung up from hanging: `θ̈ = u − g sin θ − c θ̇`,
/// |u| ≤ 5 (below the 9.81 it needs to hold it sideways, so it must pump).
struct Pendulum;

const PH: f64 = 0.02;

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
        2
    }
    fn terminal_dim(&self) -> usize {
        2
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        let acc = u[0] - x[0].sin() * 9.81 - x[1] * 0.1;
        next[1] = x[1] + acc * PH;
        next[0] = x[0] + next[1] * PH;
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        r[0] = u[0];
        r[1] = x[0] - std::f64::consts::PI;
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        w.copy_from_slice(&[0.01 * PH, 0.5 * PH]);
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        r[0] = x[0] - std::f64::consts::PI;
        r[1] = x[1];
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w.fill(100.0);
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = -5.0;
        hi[0] = 5.0;
    }
}

#[test]
fn from_a_state_guess_that_is_no_rollout_multiple_shooting_finds_single_shootings_optimum() {
    let p = Pendulum;
    let n = p.knots();
    let x0 = [0.0, 0.0];
    let u0 = vec![0.0; n];
    // the guess goes straight up to the target: far from dynamically consistent
    let x_guess: Vec<f64> = (0..=n)
        .flat_map(|k| [std::f64::consts::PI * k as f64 / n as f64, 0.0])
        .collect();
    let single = Ddp::new(
        &p,
        DdpSettings {
            parallel: false,
            ..DdpSettings::default()
        },
    )
    .solve(&x0, &u0);
    let multi = Ddp::new(&p, multiple()).solve_from(&x0, &x_guess, &u0);
    assert_eq!(single.status, DdpStatus::Converged);
    assert_eq!(
        multi.status,
        DdpStatus::Converged,
        "{:?}",
        multi.step_history
    );
    // the gaps closed: the states are the rollout of the controls
    let rolled = Ddp::new(&p, multiple()).rollout(&x0, &multi.u).unwrap();
    let gap = rolled
        .iter()
        .zip(&multi.x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(gap < 1e-9, "states off the rollout by {gap}");
    // the box is active: it is the control-limited problem that was solved
    assert!(multi.u.iter().any(|u| u.abs() > 5.0 - 1e-9));
    assert!(multi.u.iter().all(|u| u.abs() <= 5.0));
    let rel = (multi.cost - single.cost).abs() / single.cost;
    assert!(
        rel < 1e-7,
        "multiple {} single {} (rel {rel:.1e})",
        multi.cost,
        single.cost
    );
    let du = multi
        .u
        .iter()
        .zip(&single.u)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // the cost is flat in u (weight 2e-4 a knot): a model decrease of 1e-10 J left
    // over allows control differences of about 1e-2 N·m
    assert!(du < 3e-2, "controls differ by {du}");
}

fn example(name: &str) -> Scenario {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    Scenario::load(&path).unwrap()
}

#[test]
fn the_crocoddyl_problem_takes_crocoddyls_iterations_with_multiple_shooting() {
    let sc = example("ddp_crocoddyl_three_link");
    assert_eq!(
        sc.ddp().unwrap().shooting,
        sitstand_core::io::scenario::ShootingName::Multiple
    );
    let r = pipelines::run(&sc).unwrap();
    let j = r.summary.objective.unwrap();
    let it = r.summary.iterations;
    // Crocoddyl 3.2.1's Box-FDDP: 14 iterations to 68.91419
    assert!(it <= 14, "{it} iterations");
    assert!((j - 68.9142).abs() < 1e-4, "objective {j}");
    // single shooting on the same problem needs more than twice as many
    let setup = ddp::setup(&sc).unwrap();
    let mut set = ddp::settings(sc.ddp().unwrap());
    set.shooting = Shooting::Single;
    let single = Ddp::new(&setup.problem, set).solve(&setup.x0, &setup.u0);
    assert!(
        single.iterations > 2 * it,
        "single {} multiple {it}",
        single.iterations
    );
    assert!(
        j <= single.cost * (1.0 + 1e-9),
        "multiple {j} single {}",
        single.cost
    );
}

fn kkt_settings(sc: &Scenario) -> DdpSettings {
    DdpSettings {
        kkt_tolerance: 1e-10,
        ..ddp::settings(sc.ddp().unwrap())
    }
}

#[test]
fn the_kkt_rule_ends_closer_to_the_optimum_than_the_cost_change_rule() {
    // the healthy example: the relative cost change 1e-7 used to stop at
    // 632.65098; the KKT rule goes on to where the model predicts nothing more
    let sc = example("ddp_healthy");
    let setup = ddp::setup(&sc).unwrap();
    let old = ddp::settings(sc.ddp().unwrap());
    assert_eq!(
        old.kkt_tolerance, 0.0,
        "the shipped default is the cost-change rule"
    );
    let kkt = DdpSettings {
        kkt_tolerance: 1e-10,
        ..old.clone()
    };
    let a = Ddp::new(&setup.problem, kkt.clone()).solve(&setup.x0, &setup.u0);
    let b = Ddp::new(&setup.problem, old).solve(&setup.x0, &setup.u0);
    assert_eq!(a.status, DdpStatus::Converged);
    assert_eq!(b.status, DdpStatus::Converged);
    assert!(
        a.cost < b.cost * (1.0 - 1e-6),
        "kkt {} cost-change {}",
        a.cost,
        b.cost
    );
    // stationary: a further solve from there moves the cost by less than 1e-8
    let again = Ddp::new(&setup.problem, kkt_settings(&sc)).solve(&setup.x0, &a.u);
    assert!(
        (again.cost - a.cost).abs() < 1e-8 * a.cost,
        "{} then {}",
        a.cost,
        again.cost
    );
}

#[test]
fn the_new_keys_are_checked() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/ddp_crocoddyl_three_link.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let bad = src.replace("shooting = \"multiple\"", "shooting = \"triple\"");
    let e = Scenario::parse(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("ddp_crocoddyl_three_link.toml:") && e.contains("shooting"),
        "{e}"
    );
    let bad = src.replace("kkt_tolerance = 1e-10", "kkt_tolerance = -1.0");
    let e = Scenario::parse(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("ddp_crocoddyl_three_link.toml:") && e.contains("kkt_tolerance"),
        "{e}"
    );
}

#[test]
fn a_multiple_shooting_solve_stopped_with_gaps_open_returns_its_controls_rollout() {
    let n = 60;
    let problem = Integrator { n };
    let x0 = [1.0, -0.5];
    let x_guess: Vec<f64> = (0..=n)
        .flat_map(|k| {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            [0.3 * s, -2.0 * s]
        })
        .collect();
    let u = vec![0.3; n];
    assert!(largest_gap(&x_guess, &u) > 1.0);
    // no iteration allowed: the solve ends at its guess, gaps and all
    let set = DdpSettings {
        max_iterations: 0,
        ..multiple()
    };
    let ddp = Ddp::new(&problem, set);
    let sol = ddp.solve_from(&x0, &x_guess, &u);
    assert_eq!(sol.status, DdpStatus::IterationLimit);
    // the states reported are what the controls do from x0, and the cost is theirs
    assert!(
        largest_gap(&sol.x, &sol.u) < 1e-12,
        "gap {}",
        largest_gap(&sol.x, &sol.u)
    );
    assert_eq!(&sol.x[..2], &x0);
    let rollout_cost = ddp.trajectory_cost(&x0, &sol.u).unwrap();
    assert!((sol.cost - rollout_cost).abs() <= 1e-12 * rollout_cost.abs());
}
