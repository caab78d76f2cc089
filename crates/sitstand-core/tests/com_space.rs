//! Seed 002's CoM-space map h(z, ż, z̈): round trips and singularities.

mod common;
use common::*;
use sitstand_core::model::presets::{NARVAEZ_2017, NARVAEZ_2017_PRECISE};
use sitstand_core::planning::com_space::{
    ComSpaceMap, JointState, rest_to_rest_cubic, rest_to_rest_quintic,
};

const DEG: f64 = std::f64::consts::PI / 180.0;

#[test]
fn round_trip_through_forward_kinematics_at_random_poses() {
    let mut r = rng(2002);
    for p in [NARVAEZ_2017, NARVAEZ_2017_PRECISE] {
        let model = p.model("t").unwrap();
        let mut h = ComSpaceMap::new(&model).unwrap();
        let mut tested = 0;
        while tested < 200 {
            let s = JointState {
                q: [
                    uniform(&mut r, 60.0, 130.0) * DEG,
                    uniform(&mut r, -130.0, 0.0) * DEG,
                    uniform(&mut r, -20.0, 130.0) * DEG,
                ],
                v: [
                    uniform(&mut r, -2.0, 2.0),
                    uniform(&mut r, -2.0, 2.0),
                    uniform(&mut r, -2.0, 2.0),
                ],
                a: [
                    uniform(&mut r, -5.0, 5.0),
                    uniform(&mut r, -5.0, 5.0),
                    uniform(&mut r, -5.0, 5.0),
                ],
            };
            let psi = h.psi(&s.q);
            if !(psi > 2.0 * DEG && psi < 170.0 * DEG) {
                continue; // the other branch, or too close to the singularity for a random test
            }
            let (z, zd, zdd) = h.to_com_space(&s);
            let back = h.to_joint_space(z, zd, zdd).unwrap();
            let tol = 1e-9 / psi.sin();
            for k in 0..3 {
                assert!(
                    (back.q[k] - s.q[k]).abs() < tol,
                    "θ: {:?} vs {:?}",
                    back.q,
                    s.q
                );
                assert!(
                    (back.v[k] - s.v[k]).abs() < tol * 10.0,
                    "θ̇: {:?} vs {:?}",
                    back.v,
                    s.v
                );
                assert!(
                    (back.a[k] - s.a[k]).abs() < tol * 100.0,
                    "θ̈: {:?} vs {:?}",
                    back.a,
                    s.a
                );
            }
            tested += 1;
        }
    }
}

#[test]
fn the_seed_poses_and_the_end_pose_near_the_boundary() {
    let model = NARVAEZ_2017_PRECISE.model("t").unwrap();
    let mut h = ComSpaceMap::new(&model).unwrap();
    let zero = [0.0; 3];
    // STS 1 and STS 2 start poses come back from their CoM
    for q in [
        [90.0 * DEG, -90.0 * DEG, 90.0 * DEG],
        [120.0 * DEG, -120.0 * DEG, 110.87 * DEG],
    ] {
        let (z, _, _) = h.to_com_space(&JointState {
            q,
            v: zero,
            a: zero,
        });
        let s = h.to_joint_space(z, zero, zero).unwrap();
        assert_close(&s.q, &q, 1e-12, "start pose");
    }
    // the end pose: θ2 = −5°, CoM at (0, 0.974); the seed's ψ is about 8°
    let end = h
        .to_joint_space([-5.0 * DEG, 0.0, 0.974], zero, zero)
        .unwrap();
    let psi = h.psi(&end.q);
    assert!(
        (7.5 * DEG..8.5 * DEG).contains(&psi),
        "ψ at the end pose = {:.3}°",
        psi / DEG
    );
    // the boundary: fully straightened at θ2 = −5° puts the CoM 2-3 mm higher
    let (z_straight, _, _) = {
        let k = &NARVAEZ_2017_PRECISE;
        let (k1, k2) = (
            k.lc[0] * k.m[0] + k.l[0] * (k.m[1] + k.m[2]),
            k.lc[1] * k.m[1] + k.l[1] * k.m[2],
        );
        let gamma = (k2 * end.q[1].sin()).atan2(k1 + k2 * end.q[1].cos());
        let q = [end.q[0], end.q[1], gamma - end.q[1]];
        h.to_com_space(&JointState {
            q,
            v: zero,
            a: zero,
        })
    };
    let reach = (z_straight[1].powi(2) + z_straight[2].powi(2)).sqrt();
    assert!(
        (0.001..0.004).contains(&(reach - 0.974)),
        "margin {:.4} m",
        reach - 0.974
    );
    // 0.1 mm below the boundary still solves; at it, and beyond, a clear error
    let ok = h
        .to_joint_space([-5.0 * DEG, 0.0, reach - 1e-4], zero, zero)
        .unwrap();
    assert!(ok.q.iter().all(|x| x.is_finite()));
    let e = h
        .to_joint_space([-5.0 * DEG, 0.0, reach - 1e-9], zero, zero)
        .unwrap_err()
        .to_string();
    assert!(e.contains("singular") && e.contains("straightened"), "{e}");
    let e = h
        .to_joint_space([-5.0 * DEG, 0.0, reach + 0.01], zero, zero)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unreachable"), "{e}");
    let e = h
        .to_joint_space([f64::NAN, 0.0, 0.9], zero, zero)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not finite"), "{e}");
}

#[test]
fn the_rest_to_rest_cubic() {
    let tf = 3.5;
    // at the ends the acceleration is the one-sided limit inside the movement: an
    // RK4 stage at t = 0 needs +6/t_f², not the zero of the rest before it
    assert_eq!(rest_to_rest_cubic(0.0, tf), (0.0, 0.0, 6.0 / (tf * tf)));
    assert_eq!(rest_to_rest_cubic(-0.1, tf), (0.0, 0.0, 0.0));
    let end = rest_to_rest_cubic(tf, tf);
    assert!((end.0 - 1.0).abs() < 1e-15 && end.1.abs() < 1e-15);
    assert!((end.2 + 6.0 / (tf * tf)).abs() < 1e-12);
    assert_eq!(rest_to_rest_cubic(tf + 0.1, tf), (1.0, 0.0, 0.0));
    let (p, v, _) = rest_to_rest_cubic(tf / 2.0, tf);
    assert!((p - 0.5).abs() < 1e-15 && (v - 1.5 / tf).abs() < 1e-12);
    // derivatives against finite differences
    for t in [0.3, 1.1, 2.9] {
        let h = 1e-6;
        let (a, b) = (rest_to_rest_cubic(t + h, tf), rest_to_rest_cubic(t - h, tf));
        let (_, v, acc) = rest_to_rest_cubic(t, tf);
        assert!(((a.0 - b.0) / (2.0 * h) - v).abs() < 1e-8);
        assert!(((a.1 - b.1) / (2.0 * h) - acc).abs() < 1e-7);
    }
}

#[test]
fn the_rest_to_rest_quintic() {
    let tf = 2.0;
    let (p0, v0, a0) = rest_to_rest_quintic(0.0, tf);
    let (p1, v1, a1) = rest_to_rest_quintic(tf, tf);
    assert!(p0 == 0.0 && v0 == 0.0 && a0 == 0.0);
    assert!((p1 - 1.0).abs() < 1e-15 && v1.abs() < 1e-15 && a1.abs() < 1e-12);
    // peak velocity of the minimum-jerk profile: 15/8 per t_f, at mid-time
    let (p, v, a) = rest_to_rest_quintic(tf / 2.0, tf);
    assert!((p - 0.5).abs() < 1e-15 && (v - 1.875 / tf).abs() < 1e-12 && a.abs() < 1e-12);
    for t in [0.3, 1.1, 1.9] {
        let h = 1e-6;
        let (a, b) = (
            rest_to_rest_quintic(t + h, tf),
            rest_to_rest_quintic(t - h, tf),
        );
        let (_, v, acc) = rest_to_rest_quintic(t, tf);
        assert!(((a.0 - b.0) / (2.0 * h) - v).abs() < 1e-8);
        assert!(((a.1 - b.1) / (2.0 * h) - acc).abs() < 1e-7);
    }
}

#[test]
fn only_the_three_link_chain_is_accepted() {
    let five = sitstand_core::model::presets::by_name("rakshit2017").unwrap();
    let e = ComSpaceMap::new(&five.model).unwrap_err().to_string();
    assert!(e.contains("three-link"), "{e}");
}
