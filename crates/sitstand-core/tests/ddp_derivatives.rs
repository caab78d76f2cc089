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
use sitstand_core::methods::ddp::{Setup, setup};
use sitstand_core::problems::sts::StsProblem;
use sitstand_core::problems::two_legs::TwoLegs;
use sitstand_core::solvers::autodiff::{self, D};
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DualPath, OptimalControlProblem};
use std::path::Path;

fn example(name: &str) -> Setup {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    setup(&Scenario::load(&p).unwrap()).unwrap()
}

/// Values and Jacobian of `[x_{k+1}, r, (g)]` at `z = [x, u]` by the solver's
/// dual pass, as `Ddp::differentiate` runs it without the hook.
fn by_duals<P: OptimalControlProblem>(
    p: &P,
    k: usize,
    z: &[f64],
    with_g: bool,
) -> (Vec<f64>, Vec<f64>) {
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

/// The same by the problem's own path (`hook`: `knot_derivatives` or the
/// problem's `knot_derivatives_exact_dynamics`); None when it declines.
fn by_hook<P: OptimalControlProblem>(
    p: &P,
    k: usize,
    z: &[f64],
    with_g: bool,
    mut hook: impl FnMut(&mut P::Scratch<D>, usize, &[f64], &mut [f64], &mut [f64]) -> bool,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (nx, nr) = (p.state_dim(), p.running_dim());
    let m = nx + nr + if with_g { p.constraint_dim() } else { 0 };
    let mut s = p.scratch::<D>();
    let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * z.len()]);
    // twice on one scratch: the second call must not see the first's stages
    for _ in 0..2 {
        if !hook(&mut s, k, z, &mut val, &mut jac) {
            return None;
        }
    }
    Some((val, jac))
}

/// The problem's analytic path, also where its trait hook keeps the dual one.
fn sts_exact_dynamics(
    p: &StsProblem,
    k: usize,
    z: &[f64],
    with_g: bool,
) -> Option<(Vec<f64>, Vec<f64>)> {
    by_hook(p, k, z, with_g, |s, k, z, v, j| {
        p.knot_derivatives_exact_dynamics(s, k, z, v, j)
    })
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

fn check<P: OptimalControlProblem>(
    name: &str,
    p: &P,
    nq: usize,
    x0: &[f64],
    u0: &[f64],
    hook: impl Fn(&P, usize, &[f64], bool) -> Option<(Vec<f64>, Vec<f64>)>,
) {
    let nz = p.state_dim() + p.control_dim();
    for (k, z) in knots(p, nq, x0, u0, 15) {
        let with_g = k > 0 && p.constraint_dim() > 0;
        let own = hook(p, k, &z, with_g).unwrap_or_else(|| panic!("{name}: the hook declined"));
        let dual = by_duals(p, k, &z, with_g);
        assert_same(&format!("{name} knot {k}"), nz, &own, &dual, 1e-10);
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
        let p = &st.problem;
        check(name, p, p.nq(), &st.x0, &st.u0, sts_exact_dynamics);
        // the solver's hook takes this path, except on a seat or for a free
        // design (the dual path)
        let mut z = st.x0.clone();
        z.extend_from_slice(&st.u0[..p.control_dim()]);
        let hooked = by_hook(p, 0, &z, false, |s, k, z, v, j| {
            p.knot_derivatives(s, k, z, v, j)
        });
        assert_eq!(
            hooked.is_some(),
            p.uses_exact_dynamics_jacobians(),
            "{name}"
        );
        assert_eq!(hooked.is_some(), p.seat.is_none(), "{name}");
    }
}

#[test]
fn the_two_legs_knot_derivatives_equal_the_dual_ones() {
    let st = example("elderly_weak_knee_two_legs");
    let p = &st.problem;
    let n = p.nq();
    let lim = |s: f64| -> Vec<f64> { (0..n).map(|j| s * (100.0 + 20.0 * j as f64)).collect() };
    let legs = TwoLegs::new(p, [lim(-1.0), lim(-0.8)], [lim(1.0), lim(0.8)]).unwrap();
    let exact_dynamics = |p: &TwoLegs, k, z: &[f64], g| {
        by_hook(p, k, z, g, |s, k, z, v, j| {
            p.knot_derivatives_exact_dynamics(s, k, z, v, j)
        })
    };
    check(
        "two legs",
        &legs,
        n,
        &st.x0,
        &legs.split(&st.u0),
        exact_dynamics,
    );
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
    assert!(sts_exact_dynamics(p, 0, &z, false).is_none());
    let hooked = by_hook(p, 0, &z, false, |s, k, z, v, j| {
        p.knot_derivatives(s, k, z, v, j)
    });
    assert!(hooked.is_none());
}

/// The hook's dynamics Jacobian against central differences of the `f64`
/// dynamics, on the peer's problem (semi-implicit Euler) and an assisted one
/// (Euler, the wrench through its point Jacobian): independent of dual numbers.
#[test]
fn the_dynamics_jacobian_matches_central_differences() {
    for name in [
        "ddp_crocoddyl_three_link",
        "ddp_maximal_assist_b",
        "chair_rise",
    ] {
        let st = example(name);
        let p = &st.problem;
        let (nx, nu) = (p.state_dim(), p.control_dim());
        let nz = nx + nu;
        let (k, z) = knots(p, p.nq(), &st.x0, &st.u0, 7).swap_remove(2);
        let (_, jac) = sts_exact_dynamics(p, k, &z, false).unwrap();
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
            let hook = sts_exact_dynamics(p, k, &z, with_g).unwrap();
            let dual = by_duals(p, k, &z, with_g);
            assert_same("random state", nx + nu, &hook, &dual, 1e-10);
        });
    }
}

/// This thread's CPU time (s), from /proc (Linux): the machine is shared, and
/// wall time counts the other processes' turns.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

#[test]
#[ignore = "timing, run by hand: --ignored --nocapture"]
fn timing_hook_against_dual_pass() {
    for name in [
        "ddp_crocoddyl_three_link",
        "ddp_healthy",
        "ddp_elderly",
        "ddp_maximal_assist_b",
        "ddp_moderate_assist_a",
    ] {
        let st = example(name);
        let set = DdpSettings {
            parallel: false,
            max_iterations: 20,
            ..DdpSettings::default()
        };
        let (mut th, mut td) = (vec![], vec![]);
        let (mut eh, mut ed) = (vec![], vec![]);
        for _ in 0..11 {
            let t = cpu_seconds();
            let a = Ddp::new(&st.problem, set.clone()).solve(&st.x0, &st.u0);
            th.push((cpu_seconds() - t) / a.iterations as f64);
            eh.push(a.phase_seconds[0] / a.iterations as f64);
            let t = cpu_seconds();
            let b = Ddp::new(&DualPath(&st.problem), set.clone()).solve(&st.x0, &st.u0);
            td.push((cpu_seconds() - t) / b.iterations as f64);
            assert_eq!(a.iterations, b.iterations, "{name}");
            ed.push(b.phase_seconds[0] / b.iterations as f64);
        }
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min) * 1e3;
        println!(
            "{name}: per iteration (CPU) hook {:.3} ms (expansion, wall {:.3}) dual {:.3} ms (expansion, wall {:.3}); ratio {:.2} (expansion {:.2})",
            min(&th),
            min(&eh),
            min(&td),
            min(&ed),
            min(&td) / min(&th),
            min(&ed) / min(&eh)
        );
    }
}

#[test]
#[ignore = "timing, run by hand: --ignored --nocapture"]
fn timing_pieces_of_one_knot() {
    use sitstand_core::dynamics::{self, Data};
    for name in ["ddp_crocoddyl_three_link", "ddp_healthy"] {
        let st = example(name);
        let p = &st.problem;
        let (nx, nu) = (p.state_dim(), p.control_dim());
        let (k, z) = knots(p, p.nq(), &st.x0, &st.u0, 3).swap_remove(2);
        let reps = 20000;
        let time = |f: &mut dyn FnMut()| {
            let t = cpu_seconds();
            for _ in 0..reps {
                f();
            }
            (cpu_seconds() - t) / reps as f64 * 1e6
        };
        let m = nx + p.running_dim();
        let mut s = p.scratch::<D>();
        let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * (nx + nu)]);
        let hook = time(&mut || {
            p.knot_derivatives(&mut s, k, &z, &mut val, &mut jac);
        });
        let dual = time(&mut || {
            std::hint::black_box(by_duals(p, k, &z, false));
        });
        let mut s64 = p.scratch::<f64>();
        let (mut next, mut r) = (vec![0.0; nx], vec![0.0; p.running_dim()]);
        let f64_knot = time(&mut || {
            p.dynamics_and_running(&mut s64, k, &z[..nx], &z[nx..], &mut next, &mut r);
        });
        let n = p.nq();
        let mut dd = Data::<D>::new(&p.model);
        let qd: Vec<D> = (0..n).map(|j| autodiff::seeded(z[j], Some(j))).collect();
        let vd: Vec<D> = (0..n)
            .map(|j| autodiff::seeded(z[n + j], Some(n + j)))
            .collect();
        let ad: Vec<D> = (0..n).map(|j| D::from_re(0.1 * j as f64)).collect();
        let rnea_dual = time(&mut || {
            std::hint::black_box(dynamics::rnea(&p.model, &mut dd, &qd, &vd, &ad));
        });
        let mut d64 = Data::<f64>::new(&p.model);
        let rnea64 = time(&mut || {
            std::hint::black_box(dynamics::rnea(
                &p.model,
                &mut d64,
                &z[..n],
                &z[n..2 * n],
                &z[..n],
            ));
        });
        println!(
            "{name}: µs per knot: hook {hook:.2}, dual pass {dual:.2}, f64 dynamics+running {f64_knot:.2}, RNEA in Dual8 {rnea_dual:.2}, RNEA f64 {rnea64:.3}"
        );
    }
}

/// The closed-form RNEA derivatives against dual-number RNEA, one direction at
/// a time, on the human models (chains and the five-link's arm branch, a
/// welded foot) with an external force on a body far down the tree, at random
/// states.
#[test]
fn the_closed_form_rnea_derivatives_equal_dual_rnea() {
    use num_dual::Dual64;
    use sitstand_core::dynamics::{self, Data, ExternalForce};
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human::{self, SegmentSet};
    use sitstand_core::spatial::Force;
    let mut r = common::rng(31);
    for set in [
        SegmentSet::ThreeLink,
        SegmentSet::ThreeLinkFoot,
        SegmentSet::FiveLink,
        SegmentSet::SixBody,
    ] {
        let model = human::build(70.0, 1.75, Sex::Female, set).unwrap().model;
        let (n, nb) = (model.nq, model.nbodies());
        for _ in 0..20 {
            let q = common::vec(&mut r, n, -2.0, 2.0);
            let v = common::vec(&mut r, n, -3.0, 3.0);
            let a = common::vec(&mut r, n, -10.0, 10.0);
            let fe = ExternalForce {
                body: nb - 1,
                point: [0.1, -0.05],
                force: [
                    common::uniform(&mut r, -200.0, 200.0),
                    common::uniform(&mut r, -200.0, 200.0),
                ],
                moment: common::uniform(&mut r, -20.0, 20.0),
            };
            let mut data = Data::<f64>::new(&model);
            dynamics::rnea_with_fext(&model, &mut data, &q, &v, &a, &[fe]);
            let (mut dq, mut dv) = (vec![0.0; n * n], vec![0.0; n * n]);
            let mut df = vec![Force::zero(); nb];
            assert!(dynamics::rnea_derivatives(
                &model,
                &data,
                &[fe],
                &mut dq,
                &mut dv,
                &mut df
            ));
            let mut dd = Data::<Dual64>::new(&model);
            let fd = ExternalForce {
                body: fe.body,
                point: fe.point,
                force: fe.force.map(Dual64::from),
                moment: Dual64::from(fe.moment),
            };
            for dir in 0..2 * n {
                let seed = |x: &[f64], o: usize| -> Vec<Dual64> {
                    (0..n)
                        .map(|j| Dual64::new(x[j], if dir == o + j { 1.0 } else { 0.0 }))
                        .collect()
                };
                let (qd, vd) = (seed(&q, 0), seed(&v, n));
                let ad: Vec<Dual64> = a.iter().map(|x| Dual64::from(*x)).collect();
                let tau = dynamics::rnea_with_fext(&model, &mut dd, &qd, &vd, &ad, &[fd]);
                for i in 0..n {
                    let (got, want) = if dir < n {
                        (dq[i * n + dir], tau[i].eps)
                    } else {
                        (dv[i * n + dir - n], tau[i].eps)
                    };
                    assert!(
                        (got - want).abs() <= 1e-10 * (1.0 + want.abs()),
                        "{set:?}: ∂τ[{i}]/∂{}[{}] = {got:e}, dual {want:e}",
                        if dir < n { "q" } else { "v" },
                        dir % n
                    );
                }
            }
        }
    }
}

/// The handle robot's co-design (a free design: the robot's links and base as
/// states set at knot 0, its reach as constraints): the hook keeps the dual
/// path there, and the analytic path still equals it.
#[test]
fn a_free_design_keeps_the_dual_path_and_the_analytic_one_equals_it() {
    use sitstand_core::problems::sts::FreeDesign;
    use sitstand_core::studies::codesign;
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/codesign_handle_robot.toml");
    let sc = Scenario::load(&path).unwrap();
    let (cs, spec) = (sc.codesign.clone().unwrap(), sc.ddp().unwrap().clone());
    let mut st = setup(&sc).unwrap();
    let p0 = codesign::start_design(&cs, &spec);
    codesign::install(&mut st, &cs, &spec, &p0).unwrap();
    let nu_fixed = st.problem.control_dim();
    let mut pr = st.problem.clone();
    pr.design.free = Some(FreeDesign {
        lower: cs.lower.clone(),
        upper: cs.upper.clone(),
        weight: 1e-3,
    });
    let mut x0 = st.x0.clone();
    x0.extend(pr.design.scaled(&p0));
    let m = pr.design_dim();
    let mut u0 = vec![];
    for k in 0..pr.knots() {
        u0.extend_from_slice(&st.u0[k * nu_fixed..(k + 1) * nu_fixed]);
        u0.extend(std::iter::repeat_n(0.0, m));
    }
    assert!(!pr.uses_exact_dynamics_jacobians());
    check(
        "handle robot co-design",
        &pr,
        pr.nq(),
        &x0,
        &u0,
        sts_exact_dynamics,
    );
}
