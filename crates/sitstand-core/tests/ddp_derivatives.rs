//! The DDP knot derivatives a problem computes itself (`knot_derivatives`: the
//! forward dynamics from their exact Jacobians, `∂q̈/∂y = −M⁻¹ ∂ID/∂y`) equal the
//! dual-number pass through the whole forward dynamics (CRBA, Cholesky, RNEA in
//! dual numbers), for every shipped DDP example's problem, at states and
//! controls off the first guess's trajectory; and the dynamics Jacobian equals
//! central finite differences of the `f64` dynamics (an independent check of
//! both).

mod common;

use proptest::prelude::*;
use sitstand_core::devices::JointSpring;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::pipelines::ddp::{Setup, setup};
use sitstand_core::problems::two_legs::TwoLegs;
use sitstand_core::solvers::autodiff::{self, D};
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, OptimalControlProblem};
use std::path::Path;

fn example(name: &str) -> Setup {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    setup(&Scenario::load(&p).unwrap()).unwrap()
}

/// Values and Jacobian of `[x_{k+1}, r, (g)]` at `z = [x, u]` by the solver's
/// dual pass, as `Ddp::differentiate` runs it without the hook.
fn by_duals<P: OptimalControlProblem>(p: &P, k: usize, z: &[f64], with_g: bool) -> (Vec<f64>, Vec<f64>) {
    let (nx, nr) = (p.state_dim(), p.running_dim());
    let m = nx + nr + if with_g { p.constraint_dim() } else { 0 };
    let mut s = p.scratch::<D>();
    let mut zd = vec![D::from_re(0.0); z.len()];
    let mut out = vec![D::from_re(0.0); m];
    let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * z.len()]);
    autodiff::jacobian(z, &mut zd, &mut out, &mut val, &mut jac, |zd, o| {
        let (xd, ud) = zd.split_at(nx);
        let (next, rest) = o.split_at_mut(nx);
        let (r, g) = rest.split_at_mut(nr);
        p.dynamics_and_running(&mut s, k, xd, ud, next, r);
        if with_g {
            p.constraints(&mut s, k, xd, g);
        }
    });
    (val, jac)
}

/// The same by the problem's hook; None when it declines.
fn by_hook<P: OptimalControlProblem>(
    p: &P,
    k: usize,
    z: &[f64],
    with_g: bool,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (nx, nr) = (p.state_dim(), p.running_dim());
    let m = nx + nr + if with_g { p.constraint_dim() } else { 0 };
    let mut s = p.scratch::<D>();
    let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * z.len()]);
    // twice on one scratch: the second call must not see the first's stages
    for _ in 0..2 {
        if !p.knot_derivatives(&mut s, k, z, &mut val, &mut jac) {
            return None;
        }
    }
    Some((val, jac))
}

/// Each Jacobian entry within `tol` of the dual one, relative to the largest
/// entry of its row (an entry that cancels to near zero is judged at the
/// row's scale, where its round-off lives). The values to 1e-10 too: the
/// hook's forward dynamics run in `f64`, as the rollouts do, while the dual
/// numbers' real parts take a few operations in another order (a quotient as
/// a product with the reciprocal), a difference of round-off.
fn assert_same(what: &str, n: usize, a: &(Vec<f64>, Vec<f64>), b: &(Vec<f64>, Vec<f64>), tol: f64) {
    for (i, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{what}: value {i}: {x} vs {y}"
        );
    }
    for (i, (ra, rb)) in a.1.chunks(n).zip(b.1.chunks(n)).enumerate() {
        let scale = rb.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        for (j, (x, y)) in ra.iter().zip(rb).enumerate() {
            assert!(
                (x - y).abs() <= tol * scale,
                "{what}: ∂out[{i}]/∂z[{j}]: {x:e} vs dual {y:e} (row scale {scale:e})"
            );
        }
    }
}

/// States along the first guess's rollout, perturbed, with perturbed controls.
/// `nq`: the joints, whose angles and rates lead the state.
fn knots<P: OptimalControlProblem>(
    p: &P,
    nq: usize,
    x0: &[f64],
    u0: &[f64],
    seed: u64,
) -> Vec<(usize, Vec<f64>)> {
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.knots());
    let ddp = Ddp::new(p, DdpSettings::default());
    let x = ddp.rollout(x0, u0).unwrap();
    let mut r = common::rng(seed);
    let mut out = vec![];
    for k in [0, 1, n / 3, n / 2, n - 1] {
        let mut z: Vec<f64> = x[k * nx..(k + 1) * nx].to_vec();
        z.extend_from_slice(&u0[k * nu..(k + 1) * nu]);
        for (i, v) in z.iter_mut().enumerate() {
            // angles and rates by up to 0.2 rad (rad/s); torques and forces by 10 %
            *v += if i < 2 * nq {
                common::uniform(&mut r, -0.2, 0.2)
            } else {
                common::uniform(&mut r, -0.1, 0.1) * (v.abs() + 1.0)
            };
        }
        out.push((k, z));
    }
    out
}

fn check<P: OptimalControlProblem>(name: &str, p: &P, nq: usize, x0: &[f64], u0: &[f64]) {
    let nz = p.state_dim() + p.control_dim();
    for (k, z) in knots(p, nq, x0, u0, 15) {
        let with_g = k > 0 && p.constraint_dim() > 0;
        let hook = by_hook(p, k, &z, with_g).unwrap_or_else(|| panic!("{name}: the hook declined"));
        let dual = by_duals(p, k, &z, with_g);
        assert_same(&format!("{name} knot {k}"), nz, &hook, &dual, 1e-10);
    }
}

#[test]
fn the_analytic_knot_derivatives_equal_the_dual_ones_in_every_shipped_ddp_example() {
    for name in [
        "ddp_healthy",
        "ddp_healthy_paper_start",
        "ddp_elderly",
        "ddp_custom_cost",
        "ddp_maximal_assist_a",
        "ddp_maximal_assist_b",
        "ddp_moderate_assist_a",
        "ddp_moderate_assist_b",
        "ddp_crocoddyl_three_link",
        "chair_rise",
        "elderly_weak_knee_ddp",
    ] {
        let st = example(name);
        check(name, &st.problem, st.problem.nq(), &st.x0, &st.u0);
    }
}

#[test]
fn the_two_legs_knot_derivatives_equal_the_dual_ones() {
    let st = example("elderly_weak_knee_two_legs");
    let p = &st.problem;
    let n = p.nq();
    let lim = |s: f64| -> Vec<f64> { (0..n).map(|j| s * (100.0 + 20.0 * j as f64)).collect() };
    let legs = TwoLegs::new(p, [lim(-1.0), lim(-0.8)], [lim(1.0), lim(0.8)]).unwrap();
    check("two legs", &legs, n, &st.x0, &legs.split(&st.u0));
}

#[test]
fn a_design_with_springs_keeps_the_dual_path() {
    let mut st = example("ddp_healthy");
    st.problem.design.springs.push(JointSpring {
        joint: 1,
        stiffness: 50.0,
        rest: -1.0,
    });
    let p = &st.problem;
    let mut z = st.x0.clone();
    z.extend_from_slice(&st.u0[..p.control_dim()]);
    assert!(by_hook(p, 0, &z, false).is_none());
}

/// The hook's dynamics Jacobian against central differences of the `f64`
/// dynamics, on the peer's problem (semi-implicit Euler) and an assisted one
/// (Euler, the wrench through its point Jacobian): independent of dual numbers.
#[test]
fn the_dynamics_jacobian_matches_central_differences() {
    for name in ["ddp_crocoddyl_three_link", "ddp_maximal_assist_b", "chair_rise"] {
        let st = example(name);
        let p = &st.problem;
        let (nx, nu) = (p.state_dim(), p.control_dim());
        let nz = nx + nu;
        let (k, z) = knots(p, p.nq(), &st.x0, &st.u0, 7).swap_remove(2);
        let (_, jac) = by_hook(p, k, &z, false).unwrap();
        let mut s = p.scratch::<f64>();
        let mut f = |z: &[f64]| {
            let mut next = vec![0.0; nx];
            p.dynamics(&mut s, k, &z[..nx], &z[nx..], &mut next);
            next
        };
        for j in 0..nz {
            let h = 1e-6 * (1.0 + z[j].abs());
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (f(&zp), f(&zm));
            for i in 0..nx {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let a = jac[i * nz + j];
                assert!(
                    (a - fd).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "{name}: ∂x⁺[{i}]/∂z[{j}] = {a:e}, central differences {fd:e}"
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Random states and controls (not near any trajectory) on the assisted
    /// problem: the hook and the dual pass agree, constraints included.
    #[test]
    fn the_hook_equals_the_dual_pass_at_random_states(
        q in proptest::collection::vec(-2.5f64..2.5, 8),
        v in proptest::collection::vec(-4.0f64..4.0, 8),
        tau in proptest::collection::vec(-150.0f64..150.0, 8),
        f in proptest::collection::vec(-300.0f64..300.0, 3),
        k in 1usize..100,
    ) {
        thread_local! {
            static ST: Setup = example("ddp_maximal_assist_b");
        }
        ST.with(|st| {
            let p = &st.problem;
            let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.nq());
            let mut z = st.x0.clone();
            z[..n].copy_from_slice(&q[..n]);
            z[n..2 * n].copy_from_slice(&v[..n]);
            z.extend_from_slice(&st.u0[..nu]);
            z[nx..nx + n].copy_from_slice(&tau[..n]);
            z[nx + n..nx + n + 3].copy_from_slice(&f);
            let with_g = p.constraint_dim() > 0;
            let hook = by_hook(p, k, &z, with_g).unwrap();
            let dual = by_duals(p, k, &z, with_g);
            assert_same("random state", nx + nu, &hook, &dual, 1e-10);
        });
    }
}
