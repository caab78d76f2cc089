//! Each algorithm against another one and every derivative against finite differences.

mod common;
use common::*;
use num_dual::Dual64;
use sitstand_core::dynamics::{
    self, Constraint, ConstraintData, ConstraintSet, Data, DynamicsDerivatives, fd_jacobian,
};
use sitstand_core::integrators::Rk4;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, SegmentSet};
use sitstand_core::model::{Body, GRAVITY, JointType, Model, Placement, presets};

/// A body, in the order of `Body`'s fields (length, mass, CoM and inertia together).
fn body(
    name: &str,
    joint: &str,
    parent: Option<usize>,
    jt: JointType,
    placement: Placement,
    (length, mass, com, inertia): (f64, f64, [f64; 2], f64),
) -> Body {
    Body {
        name: name.into(),
        joint_name: joint.into(),
        parent,
        joint: jt,
        placement,
        length,
        mass,
        com,
        inertia,
    }
}

/// A branched tree with a prismatic joint: a device with a rotary base and a
/// telescopic link, and a second arm branching from the base link.
fn device_tree() -> Model {
    Model::new(
        "device_tree",
        vec![
            body(
                "base",
                "rot",
                None,
                JointType::Revolute,
                Placement {
                    x: 0.3,
                    y: 0.1,
                    angle: 1.2,
                },
                (0.85, 12.0, [0.4, 0.02], 0.8),
            ),
            body(
                "shaft",
                "lift",
                Some(0),
                JointType::Prismatic,
                Placement {
                    x: 0.2,
                    y: 0.0,
                    angle: 0.0,
                },
                (0.8, 6.0, [0.35, -0.01], 0.3),
            ),
            body(
                "rest",
                "rest",
                Some(1),
                JointType::Revolute,
                Placement::at(0.8, 0.0),
                (0.3, 1.5, [0.15, 0.0], 0.02),
            ),
            body(
                "side",
                "side",
                Some(0),
                JointType::Revolute,
                Placement {
                    x: 0.5,
                    y: 0.05,
                    angle: -0.4,
                },
                (0.4, 2.0, [0.2, 0.03], 0.05),
            ),
            body(
                "slide2",
                "slide2",
                Some(3),
                JointType::Prismatic,
                Placement {
                    x: 0.4,
                    y: 0.0,
                    angle: 0.7,
                },
                (0.2, 1.0, [0.1, 0.0], 0.01),
            ),
        ],
        GRAVITY,
    )
    .unwrap()
}

fn models() -> Vec<Model> {
    let mut v = vec![device_tree()];
    for set in [
        SegmentSet::ThreeLink,
        SegmentSet::FiveLink,
        SegmentSet::SixBody,
    ] {
        v.push(human::build(70.0, 1.75, Sex::Female, set).unwrap().model);
    }
    v.push(presets::by_name("geravand2016_s1").unwrap().model);
    v
}

#[test]
fn crba_columns_equal_rnea_differences_and_forward_dynamics_inverts_rnea() {
    let mut r = rng(11);
    for model in models() {
        let n = model.nq;
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let q = vec(&mut r, n, -1.5, 1.5);
            let v = vec(&mut r, n, -2.0, 2.0);
            let a = vec(&mut r, n, -5.0, 5.0);
            let m = dynamics::crba(&model, &mut data, &q).to_vec();
            let z = vec![0.0; n];
            let g = dynamics::rnea(&model, &mut data, &q, &z, &z).to_vec();
            for k in 0..n {
                let mut e = z.clone();
                e[k] = 1.0;
                let t = dynamics::rnea(&model, &mut data, &q, &z, &e).to_vec();
                for i in 0..n {
                    assert!(
                        rel_err(t[i] - g[i], m[i * n + k]) < 1e-12,
                        "{}: M[{i},{k}]",
                        model.name
                    );
                }
            }
            let tau = dynamics::rnea(&model, &mut data, &q, &v, &a).to_vec();
            let qdd = dynamics::forward_dynamics(&model, &mut data, &q, &v, &tau, &[])
                .unwrap()
                .to_vec();
            assert_close(&qdd, &a, 1e-9, "forward dynamics of rnea");
        }
    }
}

#[test]
fn jacobians_match_finite_differences() {
    let mut r = rng(12);
    for model in models() {
        let n = model.nq;
        let mut data = Data::new(&model);
        let last = model.nbodies() - 1;
        let point = [model.bodies[last].length, 0.03];
        for _ in 0..5 {
            let q = vec(&mut r, n, -1.5, 1.5);
            let v = vec(&mut r, n, -2.0, 2.0);
            dynamics::forward_kinematics(&model, &mut data, &q);
            let mut j = vec![0.0; 3 * n];
            dynamics::point_jacobian(&model, &data, last, point, &mut j);
            let mut d2 = Data::new(&model);
            let fd = fd_jacobian(
                |x| {
                    dynamics::forward_kinematics(&model, &mut d2, x);
                    let p = dynamics::point_position(&d2, last, point);
                    vec![d2.pose[last].angle, p[0], p[1]]
                },
                &q,
                1e-6,
            );
            assert_close(&j, &fd, 1e-7, "point Jacobian");
            let mut jc = vec![0.0; 2 * n];
            dynamics::com_jacobian(&model, &data, &mut jc);
            let fdc = fd_jacobian(
                |x| {
                    dynamics::forward_kinematics(&model, &mut d2, x);
                    dynamics::center_of_mass(&model, &d2).to_vec()
                },
                &q,
                1e-6,
            );
            assert_close(&jc, &fdc, 1e-7, "CoM Jacobian");
            // velocities are J v
            dynamics::update_kinematics(&model, &mut data, &q, &v, &vec![0.0; n]);
            let pv = dynamics::point_velocity(&data, last, point);
            let cv = dynamics::com_velocity(&model, &data);
            for d in 0..2 {
                let jv: f64 = (0..n).map(|k| j[(d + 1) * n + k] * v[k]).sum();
                let jcv: f64 = (0..n).map(|k| jc[d * n + k] * v[k]).sum();
                assert!(rel_err(pv[d], jv) < 1e-12 && rel_err(cv[d], jcv) < 1e-12);
            }
        }
    }
}

#[test]
fn accelerations_match_finite_differences_of_velocities_along_a_path() {
    let mut r = rng(13);
    for model in models() {
        let n = model.nq;
        let mut data = Data::new(&model);
        let last = model.nbodies() - 1;
        let point = [0.1, -0.02];
        let (q0, v0, a0) = (
            vec(&mut r, n, -1.0, 1.0),
            vec(&mut r, n, -2.0, 2.0),
            vec(&mut r, n, -3.0, 3.0),
        );
        // path q(t) = q0 + v0 t + a0 t²/2
        let at = |t: f64, d: &mut Data<f64>| {
            let q: Vec<f64> = (0..n)
                .map(|k| q0[k] + v0[k] * t + 0.5 * a0[k] * t * t)
                .collect();
            let v: Vec<f64> = (0..n).map(|k| v0[k] + a0[k] * t).collect();
            dynamics::update_kinematics(&model, d, &q, &v, &a0);
            let pv = dynamics::point_velocity(d, last, point);
            let cv = dynamics::com_velocity(&model, d);
            [pv[0], pv[1], cv[0], cv[1], d.v[last].w]
        };
        let h = 1e-6;
        let p = at(h, &mut data);
        let m = at(-h, &mut data);
        at(0.0, &mut data);
        let pa = dynamics::point_acceleration(&data, last, point);
        let ca = dynamics::com_acceleration(&model, &data);
        let got = [pa[0], pa[1], ca[0], ca[1], data.a[last].w];
        let fd: Vec<f64> = (0..5).map(|i| (p[i] - m[i]) / (2.0 * h)).collect();
        assert_close(&got, &fd, 1e-7, "accelerations");
    }
}

#[test]
fn dual_number_derivatives_match_finite_differences() {
    let mut r = rng(14);
    for model in models() {
        let n = model.nq;
        let mut dd = DynamicsDerivatives::new(&model);
        let mut data = Data::new(&model);
        let (q, v, a) = (
            vec(&mut r, n, -1.0, 1.0),
            vec(&mut r, n, -2.0, 2.0),
            vec(&mut r, n, -3.0, 3.0),
        );
        dd.rnea(&model, &q, &v, &a);
        let fq = fd_jacobian(
            |x| dynamics::rnea(&model, &mut data, x, &v, &a).to_vec(),
            &q,
            1e-6,
        );
        assert_close(&dd.d_dq, &fq, 1e-6, "drnea/dq");
        let fv = fd_jacobian(
            |x| dynamics::rnea(&model, &mut data, &q, x, &a).to_vec(),
            &v,
            1e-6,
        );
        assert_close(&dd.d_dv, &fv, 1e-6, "drnea/dv");
        let tau = dynamics::rnea(&model, &mut data, &q, &v, &a).to_vec();
        dd.forward_dynamics(&model, &q, &v, &tau).unwrap();
        assert_close(&dd.value, &a, 1e-9, "forward dynamics value");
        let fq = fd_jacobian(
            |x| {
                dynamics::forward_dynamics(&model, &mut data, x, &v, &tau, &[])
                    .unwrap()
                    .to_vec()
            },
            &q,
            1e-6,
        );
        assert_close(&dd.d_dq, &fq, 1e-5, "dqdd/dq");
        let fv = fd_jacobian(
            |x| {
                dynamics::forward_dynamics(&model, &mut data, &q, x, &tau, &[])
                    .unwrap()
                    .to_vec()
            },
            &v,
            1e-6,
        );
        assert_close(&dd.d_dv, &fv, 1e-6, "dqdd/dv");
        // dq̈/dτ is M⁻¹: M (dq̈/dτ) = I
        let m = dynamics::crba(&model, &mut data, &q).to_vec();
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n).map(|k| m[i * n + k] * dd.d_dtau[k * n + j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9);
            }
        }
        // the mass matrix derivative by duals, against FD of crba
        let mut ddata = Data::<Dual64>::new(&model);
        let mut qd: Vec<Dual64> = q.iter().map(|&x| Dual64::from(x)).collect();
        qd[0].eps = 1.0;
        let dm: Vec<f64> = dynamics::crba(&model, &mut ddata, &qd)
            .iter()
            .map(|x| x.eps)
            .collect();
        let fm = fd_jacobian(|x| dynamics::crba(&model, &mut data, x).to_vec(), &q, 1e-6);
        let fm0: Vec<f64> = (0..n * n).map(|i| fm[i * n]).collect();
        assert_close(&dm, &fm0, 1e-6, "dM/dq0");
    }
}

fn simulate_passive(
    model: &Model,
    set: Option<&ConstraintSet>,
    q0: &[f64],
    t_end: f64,
    h: f64,
) -> (Vec<f64>, f64, f64) {
    let n = model.nq;
    let mut data = Data::new(model);
    let mut cd = set.map(|s| ConstraintData::new(model, s));
    let mut x: Vec<f64> = q0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, n))
        .collect();
    let energy = |x: &[f64], d: &mut Data<f64>| {
        dynamics::update_kinematics(model, d, &x[..n], &x[n..], &vec![0.0; n]);
        dynamics::mechanical_energy(model, d)
    };
    let e0 = energy(&x, &mut data);
    let mut rk = Rk4::new(2 * n);
    let tau = vec![0.0; n];
    let mut max_res: f64 = 0.0;
    let steps = (t_end / h).round() as usize;
    for k in 0..steps {
        rk.step(k as f64 * h, h, &mut x, |_, s, ds| {
            ds[..n].copy_from_slice(&s[n..]);
            match (set, cd.as_mut()) {
                (Some(set), Some(cd)) => {
                    dynamics::constrained_forward_dynamics(
                        model,
                        &mut data,
                        set,
                        cd,
                        dynamics::DynamicsInputs {
                            q: &s[..n],
                            v: &s[n..],
                            tau: &tau,
                            fext: &[],
                        },
                        None,
                    )?;
                    ds[n..].copy_from_slice(&cd.qdd);
                }
                _ => {
                    let qdd =
                        dynamics::forward_dynamics(model, &mut data, &s[..n], &s[n..], &tau, &[])?;
                    ds[n..].copy_from_slice(qdd);
                }
            }
            Ok::<(), sitstand_core::Error>(())
        })
        .unwrap();
        if let (Some(set), Some(cd)) = (set, cd.as_mut()) {
            dynamics::update_kinematics(model, &mut data, &x[..n], &x[n..], &vec![0.0; n]);
            set.evaluate(model, &data, cd);
            max_res = cd.phi.iter().fold(max_res, |m, p| m.max(p.abs()));
        }
    }
    let e1 = energy(&x, &mut data);
    (x, (e1 - e0).abs() / e0.abs(), max_res)
}

#[test]
fn passive_swing_conserves_energy() {
    for model in models() {
        let q0: Vec<f64> = (0..model.nq).map(|k| 0.9 - 0.35 * k as f64).collect();
        let (_, drift, _) = simulate_passive(&model, None, &q0, 2.0, 2e-4);
        assert!(
            drift < 1e-6,
            "{}: relative energy drift {drift:.2e}",
            model.name
        );
    }
}

#[test]
fn closed_loop_keeps_its_constraint_and_conserves_energy() {
    // The five-link human holding a fixed grab bar at the pose's hand position.
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let q0 = [1.4, -1.2, 1.3, -1.9, 0.9];
    let mut data = Data::new(model);
    dynamics::forward_kinematics(model, &mut data, &q0);
    let grip = [model.bodies[4].length, 0.0];
    let target = dynamics::point_position(&data, 4, grip);
    let set = ConstraintSet::new(
        model,
        vec![Constraint::PointToWorld {
            body: 4,
            point: grip,
            target,
        }],
    )
    .unwrap();
    let (x, drift, res) = simulate_passive(model, Some(&set), &q0, 2.0, 2e-4);
    assert!(res < 1e-8, "constraint residual {res:.2e}");
    assert!(drift < 1e-6, "energy drift {drift:.2e}");
    // it did move
    assert!((x[0] - q0[0]).abs() > 1e-2);
}

#[test]
fn constraint_forces_are_the_reactions_of_a_pinned_point() {
    // A chain whose tip is pinned to the world: λ from constrained dynamics equals
    // the force a free-body balance of the whole chain needs at the pin.
    let human = presets::by_name("narvaez2017").unwrap();
    let model = &human.model;
    let q = [1.9, -1.4, 1.1];
    let v = [0.4, -0.3, 0.8];
    let mut data = Data::new(model);
    dynamics::forward_kinematics(model, &mut data, &q);
    let tip = [model.bodies[2].length, 0.0];
    let target = dynamics::point_position(&data, 2, tip);
    let set = ConstraintSet::new(
        model,
        vec![Constraint::PointToWorld {
            body: 2,
            point: tip,
            target,
        }],
    )
    .unwrap();
    let mut cd = ConstraintData::new(model, &set);
    let tau = [10.0, -5.0, 20.0];
    dynamics::constrained_forward_dynamics(
        model,
        &mut data,
        &set,
        &mut cd,
        dynamics::DynamicsInputs {
            q: &q,
            v: &v,
            tau: &tau,
            fext: &[],
        },
        None,
    )
    .unwrap();
    let qdd = cd.qdd.clone();
    let lambda = cd.lambda.clone();
    // constraint acceleration is zero
    dynamics::update_kinematics(model, &mut data, &q, &v, &qdd);
    let a = dynamics::point_acceleration(&data, 2, tip);
    assert!(a[0].abs() < 1e-9 && a[1].abs() < 1e-9);
    // Newton: ankle reaction + λ = Σ m (a_c + g ŷ)
    let fext = set.external_forces(&lambda);
    let t = dynamics::rnea_with_fext(model, &mut data, &q, &v, &qdd, &fext).to_vec();
    assert_close(&t, &tau, 1e-9, "rnea with constraint forces reproduces τ");
    let ankle = dynamics::joint_wrench(model, &data, 0);
    let mut sum = [0.0, 0.0];
    for i in 0..3 {
        let ac = dynamics::point_acceleration(&data, i, model.bodies[i].com);
        sum[0] += model.bodies[i].mass * ac[0];
        sum[1] += model.bodies[i].mass * (ac[1] + GRAVITY);
    }
    assert_close(
        &[ankle.fx + lambda[0], ankle.fy + lambda[1]],
        &sum,
        1e-9,
        "Newton balance",
    );
}

#[test]
fn zmp_matches_the_moment_balance_of_all_segments() {
    let human = presets::by_name("geravand2016_s1").unwrap();
    let model = &human.model;
    let yg = -human.foot.ankle_height;
    let mut data = Data::new(model);
    let mut r = rng(15);
    for _ in 0..20 {
        let q = [
            uniform(&mut r, 1.2, 2.0),
            uniform(&mut r, -1.6, 0.0),
            uniform(&mut r, 0.0, 1.6),
        ];
        let v = vec(&mut r, 3, -1.0, 1.0);
        let a = vec(&mut r, 3, -2.0, 2.0);
        let push = dynamics::ExternalForce {
            body: 3,
            point: [0.5, 0.0],
            force: [uniform(&mut r, -40.0, 40.0), uniform(&mut r, 0.0, 80.0)],
            moment: 2.0,
        };
        dynamics::rnea_with_fext(model, &mut data, &q, &v, &a, &[push]);
        let p = match dynamics::zmp(model, &data, yg) {
            Ok(p) => p,
            Err(_) => continue,
        };
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..model.nbodies() {
            let b = &model.bodies[i];
            let c = dynamics::point_position(&data, i, b.com);
            let ac = dynamics::point_acceleration(&data, i, b.com);
            num += b.mass * (ac[1] + GRAVITY) * c[0] - b.mass * ac[0] * (c[1] - yg)
                + b.inertia * data.a[i].w;
            den += b.mass * (ac[1] + GRAVITY);
        }
        // the push acts on the body: subtract its contribution
        let pp = dynamics::point_position(&data, push.body, push.point);
        num -= push.force[1] * pp[0] - push.force[0] * (pp[1] - yg) + push.moment;
        den -= push.force[1];
        assert!(rel_err(p, num / den) < 1e-10, "ZMP {p} vs {}", num / den);
    }
    // static: the ZMP is under the centre of mass
    let q = [1.7, -0.3, 0.4];
    dynamics::rnea(model, &mut data, &q, &[0.0; 3], &[0.0; 3]);
    let c = dynamics::center_of_mass(model, &data);
    assert!((dynamics::zmp(model, &data, yg).unwrap() - c[0]).abs() < 1e-12);
}

#[test]
fn human_holding_a_device_closes_the_loop() {
    // Two trees in one model: the five-link human hinged at the ankle and a device
    // with a rotary base and a telescopic shaft (seed 000's device D). The hand
    // holds the shaft's tip (point-to-point) and the forearm stays at its angle.
    let human = presets::by_name("rakshit2017").unwrap();
    let mut bodies = human.model.bodies.clone();
    bodies.push(body(
        "device_base",
        "device_rot",
        None,
        JointType::Revolute,
        Placement::at(0.55, -0.05),
        (0.85, 12.0, [0.425, 0.0], 0.75),
    ));
    bodies.push(body(
        "device_shaft",
        "device_lift",
        Some(5),
        JointType::Prismatic,
        Placement::ORIGIN,
        (0.8, 6.0, [0.4, 0.0], 0.33),
    ));
    let model = Model::new("human_device", bodies, GRAVITY).unwrap();
    assert_eq!(model.nq, 7);
    // a closed pose: choose the human pose, then put the shaft tip at the hand
    let qh = [1.45, -1.3, 1.25, -1.6, 0.55];
    let mut data = Data::new(&model);
    let mut q: Vec<f64> = qh.iter().copied().chain([0.0, 0.0]).collect();
    dynamics::forward_kinematics(&model, &mut data, &q);
    let grip = [model.bodies[4].length, 0.0];
    let hand = dynamics::point_position(&data, 4, grip);
    let base = [0.55, -0.05];
    let (dx, dy) = (hand[0] - base[0], hand[1] - base[1]);
    q[5] = dy.atan2(dx);
    q[6] = (dx * dx + dy * dy).sqrt() - 0.8;
    dynamics::forward_kinematics(&model, &mut data, &q);
    let forearm_angle = data.pose[4].angle;
    let set = ConstraintSet::new(
        &model,
        vec![
            Constraint::PointToPoint {
                body_a: 4,
                point_a: grip,
                body_b: 6,
                point_b: [0.8, 0.0],
            },
            Constraint::Angle {
                body: 4,
                angle: forearm_angle,
            },
        ],
    )
    .unwrap();
    let mut cd = ConstraintData::new(&model, &set);
    set.evaluate(&model, &data, &mut cd);
    assert!(
        cd.phi.iter().all(|p| p.abs() < 1e-12),
        "closed at the start: {:?}",
        cd.phi
    );
    let (x, drift, res) = simulate_passive(&model, Some(&set), &q, 1.5, 2e-4);
    assert!(res < 1e-8, "loop residual {res:.2e}");
    assert!(drift < 1e-6, "energy drift {drift:.2e}");
    assert!((x[6] - q[6]).abs() > 1e-3, "the shaft moved");
    // the multipliers are the interaction wrench: with them as external forces the
    // open-chain RNEA of both trees reproduces the (zero) joint torques
    let n = model.nq;
    let v = x[n..].to_vec();
    dynamics::constrained_forward_dynamics(
        &model,
        &mut data,
        &set,
        &mut cd,
        dynamics::DynamicsInputs {
            q: &x[..n],
            v: &v,
            tau: &vec![0.0; n],
            fext: &[],
        },
        None,
    )
    .unwrap();
    let (qdd, lambda) = (cd.qdd.clone(), cd.lambda.clone());
    let tau = dynamics::rnea_with_fext(
        &model,
        &mut data,
        &x[..n],
        &v,
        &qdd,
        &set.external_forces(&lambda),
    )
    .to_vec();
    assert!(tau.iter().all(|t| t.abs() < 1e-8), "{tau:?}");
    // Baumgarte stabilisation keeps the residual down as well
    dynamics::constrained_forward_dynamics(
        &model,
        &mut data,
        &set,
        &mut cd,
        dynamics::DynamicsInputs {
            q: &x[..n],
            v: &v,
            tau: &vec![0.0; n],
            fext: &[],
        },
        Some((5.0, 5.0)),
    )
    .unwrap();
    assert!(
        cd.qdd
            .iter()
            .zip(&qdd)
            .all(|(a, b)| (a - b).abs() < 1e-6 * (1.0 + b.abs()))
    );
}
