//! The augmented-Lagrangian Newton refinement (`solvers::al_newton`) against
//! independent answers: on a state- and control-constrained linear-quadratic
//! problem, the optimum of the condensed QP by the dual active-set method
//! (Goldfarb & Idnani, `solvers::dense_qp`); on maximal assist b, IPOPT's
//! optimum of the identical problem (../shared/peers/geravand_exact.py,
//! docs/reproduction.md).

use sitstand_core::Scalar;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::pipelines;
use sitstand_core::solvers::al_newton::{AlNewtonSettings, refine};
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DdpStatus, OptimalControlProblem};
use sitstand_core::solvers::dense_qp::DenseQp;
use std::path::PathBuf;

/// A double integrator pushed toward a target beyond a wall: x = (p, v),
/// p⁺ = p + h v, v⁺ = v + h u; running cost q (p − p_ref)² + r u², terminal
/// q_f (p − p_ref)²; the wall p_k ≤ P_MAX (k = 1..N) and |u| ≤ U_MAX. The
/// optimum presses against the wall for a stretch of knots, so the state
/// constraint is active there and its multipliers are not zero.
struct Wall;

const N: usize = 40;
const H: f64 = 0.05;
const P_REF: f64 = 1.0;
const P_MAX: f64 = 0.6;
const U_MAX: f64 = 3.0;
const Q: f64 = 2.0;
const R: f64 = 0.05;
const Q_F: f64 = 20.0;

impl OptimalControlProblem for Wall {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn knots(&self) -> usize {
        N
    }
    fn running_dim(&self) -> usize {
        2
    }
    fn terminal_dim(&self) -> usize {
        1
    }
    fn constraint_dim(&self) -> usize {
        1
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        next[0] = x[0] + x[1] * H;
        next[1] = x[1] + u[0] * H;
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        r[0] = x[0] - P_REF;
        r[1] = u[0];
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        w.copy_from_slice(&[Q, R]);
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        r[0] = x[0] - P_REF;
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w[0] = Q_F;
    }
    fn constraints<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], g: &mut [T]) {
        g[0] = x[0] - P_MAX;
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo.fill(-U_MAX);
        hi.fill(U_MAX);
    }
}

/// The problem condensed onto the controls and solved as a QP: `p_k = p_0 +
/// k h v_0 + Σ_{j<k} c_kj u_j` with `c_kj = h² (k − j − 1)` (the Euler
/// integrator above, written out), cost `Σ_k w_k (p_k − p_ref)² + R Σ u²`,
/// rows `p_k ≤ P_MAX` and `±u ≤ U_MAX`. Returns the controls and the cost.
fn qp_optimum(x0: [f64; 2]) -> (Vec<f64>, f64) {
    // p_k = a_k + Σ_j c[k][j] u_j, k = 0..=N
    let a: Vec<f64> = (0..=N).map(|k| x0[0] + k as f64 * H * x0[1]).collect();
    let c = |k: usize, j: usize| {
        if j < k {
            H * H * (k - j - 1) as f64
        } else {
            0.0
        }
    };
    let weight = |k: usize| if k == N { Q_F } else { Q };
    // the running cost of knot k weighs p_k (k < N), the terminal p_N
    let mut b = vec![0.0; N * N];
    let mut g = vec![0.0; N];
    for k in 0..=N {
        let w = weight(k);
        for i in 0..N {
            g[i] += 2.0 * w * (a[k] - P_REF) * c(k, i);
            for j in 0..N {
                b[i * N + j] += 2.0 * w * c(k, i) * c(k, j);
            }
        }
    }
    for i in 0..N {
        b[i * N + i] += 2.0 * R;
    }
    let mut ai = vec![];
    let mut bi = vec![];
    for k in 1..=N {
        ai.extend((0..N).map(|j| c(k, j)));
        bi.push(P_MAX - a[k]);
    }
    for i in 0..N {
        for sign in [1.0, -1.0] {
            ai.extend((0..N).map(|j| if j == i { sign } else { 0.0 }));
            bi.push(U_MAX);
        }
    }
    let qp = DenseQp {
        n: N,
        b: &b,
        g: &g,
        je: &[],
        e: &[],
        ai: &ai,
        bi: &bi,
    };
    let sol = qp.solve(10_000).expect("the condensed QP solves");
    let u = sol.d;
    let mut cost = 0.0;
    for k in 0..=N {
        let p = a[k] + (0..N).map(|j| c(k, j) * u[j]).sum::<f64>();
        cost += weight(k) * (p - P_REF).powi(2);
    }
    cost += R * u.iter().map(|v| v * v).sum::<f64>();
    (u, cost)
}

#[test]
fn on_a_wall_constrained_lq_problem_the_refinement_lands_on_the_qp_optimum() {
    let x0 = [0.0, 0.0];
    let (u_qp, cost_qp) = qp_optimum(x0);
    let p = Wall;
    let set = DdpSettings {
        parallel: false,
        ..DdpSettings::default()
    };
    let sol = Ddp::new(&p, set).solve(&x0, &vec![0.0; N]);
    assert_eq!(sol.status, DdpStatus::Converged, "{:?}", sol.status);
    // held to 1e-10 m here, so that the controls can be compared tightly
    let set = AlNewtonSettings {
        constraint_tolerance: 1e-10,
        ..AlNewtonSettings::default()
    };
    let (r, rep) = refine(&p, &x0, &sol, &set).unwrap();
    assert_eq!(r.status, DdpStatus::Converged, "{rep:?}");
    // the wall is active: a problem whose constraint never bites tests nothing
    let pressed = (1..=N).filter(|k| r.x[k * 2] > P_MAX - 1e-6).count();
    assert!(pressed >= 3, "only {pressed} knots at the wall");
    assert!(rep.violation <= 1e-10, "{rep:?}");
    let rel = (r.cost - cost_qp) / cost_qp;
    assert!(
        rel.abs() < 1e-9,
        "refined {} against the QP's {cost_qp} ({rel:e})",
        r.cost
    );
    let du =
        r.u.iter()
            .zip(&u_qp)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(du < 1e-5, "controls differ from the QP's by {du:e}");
    // the DDP alone stops short of it (its cost-change rule), which is why the
    // refinement exists; the refinement must never be worse
    assert!(r.cost <= sol.cost * (1.0 + 1e-12) || sol.constraint_violation > 1e-7);
}

#[test]
fn the_refinement_reports_the_kkt_measures_it_stopped_on() {
    let x0 = [0.0, 0.0];
    let p = Wall;
    let sol = Ddp::new(&p, DdpSettings::default()).solve(&x0, &vec![0.0; N]);
    let set = AlNewtonSettings::default();
    let (r, rep) = refine(&p, &x0, &sol, &set).unwrap();
    assert_eq!(r.status, DdpStatus::Converged);
    let scale = r.cost.abs().max(1.0);
    assert!(rep.stationarity <= set.stationarity_tolerance * scale);
    assert!(rep.complementarity <= set.complementarity_tolerance * scale);
    assert_eq!(r.gains.len(), N * 2);
    assert_eq!(r.feedforward.len(), N);
    // one outer loop cannot meet a bound with a multiplier that starts at zero
    assert!(rep.outer_iterations > 1, "{rep:?}");
}

fn example(name: &str) -> Scenario {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    Scenario::load(&root.join(name)).unwrap()
}

/// IPOPT (CasADi 3.8.2, tol 1e-8) on the identical problem, from sitstand's
/// shipped DDP solution and from its own gravity start (docs/reproduction.md).
const IPOPT_MAXIMAL_ASSIST_B: f64 = 698_888.04;

#[test]
fn maximal_assist_b_reaches_ipopts_optimum_with_its_limits_held() {
    let sc = example("ddp_maximal_assist_b.toml");
    let out = pipelines::run(&sc).unwrap();
    let s = &out.summary;
    let refinement = &s.metrics["refinement"];
    assert_eq!(refinement["status"], "Converged", "{refinement}");
    assert_eq!(refinement["accepted"], true);
    let objective = s.objective.unwrap();
    assert!(
        objective <= IPOPT_MAXIMAL_ASSIST_B * (1.0 + 1e-5),
        "objective {objective} against IPOPT's {IPOPT_MAXIMAL_ASSIST_B}"
    );
    // not below it either, beyond IPOPT's own tolerance: a lower value would
    // mean a different problem
    assert!(objective >= IPOPT_MAXIMAL_ASSIST_B * (1.0 - 1e-6));
    let violation = refinement["constraint_violation"].as_f64().unwrap();
    assert!(violation <= 1e-6, "violation {violation:e}");
    // the DDP's own point was 0.19 % above
    let ddp = refinement["ddp_objective"].as_f64().unwrap();
    assert!(ddp > objective * 1.001, "DDP {ddp} vs refined {objective}");
}

#[test]
fn refine_never_keeps_the_ddps_end_and_a_bad_value_is_a_located_error() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/ddp_maximal_assist_a.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let never = src.replace("[ddp]\n", "[ddp]\nrefine = \"never\"\n");
    let sc = Scenario::parse(&never, &path).unwrap();
    let out = pipelines::run(&sc).unwrap();
    assert!(out.summary.metrics.get("refinement").is_none());
    let auto = pipelines::run(&example("ddp_maximal_assist_a.toml")).unwrap();
    let refined = auto.summary.objective.unwrap();
    let ddp = out.summary.objective.unwrap();
    assert_eq!(auto.summary.metrics["refinement"]["ddp_objective"], ddp);
    assert!(refined < ddp, "refined {refined} against the DDP's {ddp}");
    let bad = src.replace("[ddp]\n", "[ddp]\nrefine = \"sometimes\"\n");
    let e = Scenario::parse(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("ddp_maximal_assist_a.toml:") && e.contains("refine"),
        "{e}"
    );
}
