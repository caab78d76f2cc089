//! The three-link model of seed 002 through the general algorithms, against the
//! M(θ), F(θ, θ̇) and A_τ(θ) printed in the report.

mod common;
use common::*;
use sitstand_core::dynamics::{self, Data, ExternalForce};
use sitstand_core::model::presets::{NARVAEZ_2017, NARVAEZ_2017_PRECISE, ThreeLinkParams};

const G: f64 = 9.81;

/// The printed formulas of seed 002 (transcribed, not derived).
fn printed(
    p: &ThreeLinkParams,
    th: &[f64],
    thd: &[f64],
) -> ([[f64; 3]; 3], [f64; 3], [[f64; 4]; 3]) {
    let [m1, m2, m3] = p.m;
    let [i1, i2, i3] = p.i;
    let [l1, l2, l3] = p.l;
    let [lc1, lc2, lc3] = p.lc;
    let (c1, s1) = (th[0].cos(), th[0].sin());
    let (c2, s2) = (th[1].cos(), th[1].sin());
    let (c3, s3) = (th[2].cos(), th[2].sin());
    let (c12, s12) = ((th[0] + th[1]).cos(), (th[0] + th[1]).sin());
    let (c23, s23) = ((th[1] + th[2]).cos(), (th[1] + th[2]).sin());
    let (c123, s123) = ((th[0] + th[1] + th[2]).cos(), (th[0] + th[1] + th[2]).sin());
    let k1 = lc1 * m1 + l1 * m2 + l1 * m3;
    let k2 = lc2 * m2 + l2 * m3;
    let k3 = lc3 * m3;
    let m11 = i1
        + i2
        + i3
        + lc1 * lc1 * m1
        + m2 * (l1 * l1 + 2.0 * l1 * lc2 * c2 + lc2 * lc2)
        + m3 * (l1 * l1
            + 2.0 * l1 * l2 * c2
            + 2.0 * l1 * lc3 * c23
            + l2 * l2
            + 2.0 * l2 * lc3 * c3
            + lc3 * lc3);
    let m12 = i2
        + i3
        + lc2 * m2 * (l1 * c2 + lc2)
        + m3 * (l1 * l2 * c2 + l1 * lc3 * c23 + l2 * l2 + 2.0 * l2 * lc3 * c3 + lc3 * lc3);
    let m13 = i3 + lc3 * m3 * (l1 * c23 + l2 * c3 + lc3);
    let m22 = i2 + i3 + lc2 * lc2 * m2 + m3 * (l2 * l2 + 2.0 * l2 * lc3 * c3 + lc3 * lc3);
    let m23 = i3 + lc3 * m3 * (l2 * c3 + lc3);
    let m33 = i3 + lc3 * lc3 * m3;
    let mm = [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]];
    let om = [
        [
            l1 * (k2 * s2 + k3 * s23),
            -k2 * l1 * s2 + k3 * l2 * s3,
            -k3 * l1 * s23 - k3 * l2 * s3,
        ],
        [l1 * (k2 * s2 + k3 * s23), k3 * l2 * s3, -k3 * l2 * s3],
        [l1 * k3 * s23, k3 * l2 * s3, 0.0],
    ];
    let w = [
        thd[0].powi(2),
        (thd[0] + thd[1]).powi(2),
        (thd[0] + thd[1] + thd[2]).powi(2),
    ];
    let grav = [
        G * (k1 * c1 + k2 * c12 + k3 * c123),
        G * (k2 * c12 + k3 * c123),
        G * k3 * c123,
    ];
    let mut f = [0.0; 3];
    for r in 0..3 {
        f[r] = om[r][0] * w[0] + om[r][1] * w[1] + om[r][2] * w[2] + grav[r];
    }
    let a = [
        [
            0.0,
            -1.0,
            -l1 * s1 - l2 * s12 - l3 * s123,
            l1 * c1 + l2 * c12 + l3 * c123,
        ],
        [0.0, -1.0, -l2 * s12 - l3 * s123, l2 * c12 + l3 * c123],
        [1.0, -1.0, -l3 * s123, l3 * c123],
    ];
    (mm, f, a)
}

/// A_τ through the general machinery: the generalised force of each input.
fn a_tau(model: &sitstand_core::model::Model, data: &mut Data<f64>, q: &[f64]) -> [[f64; 4]; 3] {
    let z = [0.0; 3];
    let base = dynamics::rnea(model, data, q, &z, &z).to_vec();
    let hat = 2;
    let l3 = model.bodies[hat].length;
    let inputs = [
        None, // hip torque: a joint actuator
        Some(ExternalForce {
            body: hat,
            point: [0.0, 0.0],
            force: [0.0, 0.0],
            moment: -1.0,
        }),
        Some(ExternalForce {
            body: hat,
            point: [l3, 0.0],
            force: [1.0, 0.0],
            moment: 0.0,
        }),
        Some(ExternalForce {
            body: hat,
            point: [l3, 0.0],
            force: [0.0, 1.0],
            moment: 0.0,
        }),
    ];
    let mut a = [[0.0; 4]; 3];
    for (c, inp) in inputs.iter().enumerate() {
        match inp {
            None => a[2][c] = 1.0,
            Some(f) => {
                let t = dynamics::rnea_with_fext(model, data, q, &z, &z, &[*f]);
                for r in 0..3 {
                    a[r][c] = base[r] - t[r];
                }
            }
        }
    }
    a
}

#[test]
fn printed_m_f_and_a_tau_match_general_algorithms() {
    let mut r = rng(2017);
    for p in [NARVAEZ_2017, NARVAEZ_2017_PRECISE] {
        let model = p.model("t").unwrap();
        let mut data = Data::new(&model);
        for _ in 0..25 {
            let q = vec(&mut r, 3, -3.0, 3.0);
            let qd = vec(&mut r, 3, -4.0, 4.0);
            let (mp, fp, ap) = printed(&p, &q, &qd);
            let m = dynamics::crba(&model, &mut data, &q).to_vec();
            for i in 0..3 {
                assert_close(&m[3 * i..3 * i + 3], &mp[i], 1e-10, "M");
            }
            let f = dynamics::bias_forces(&model, &mut data, &q, &qd).to_vec();
            assert_close(&f, &fp, 1e-10, "F");
            let a = a_tau(&model, &mut data, &q);
            for i in 0..3 {
                assert_close(&a[i], &ap[i], 1e-10, "A_tau");
            }
        }
    }
}

#[test]
fn centre_of_mass_at_the_two_start_poses() {
    let deg = std::f64::consts::PI / 180.0;
    let sts1 = [90.0 * deg, -90.0 * deg, 90.0 * deg];
    let sts2 = [120.0 * deg, -120.0 * deg, 110.87 * deg];
    let cases = [
        (NARVAEZ_2017, sts1, [0.3120, 0.6650]),
        (NARVAEZ_2017, sts2, [0.0044, 0.5878]),
        (NARVAEZ_2017_PRECISE, sts1, [0.309, 0.6678]),
        (NARVAEZ_2017_PRECISE, sts2, [0.000, 0.590]),
    ];
    for (p, q, want) in cases {
        let model = p.model("t").unwrap();
        let mut data = Data::new(&model);
        dynamics::forward_kinematics(&model, &mut data, &q);
        let c = dynamics::center_of_mass(&model, &data);
        for d in 0..2 {
            assert!((c[d] - want[d]).abs() <= 5e-4, "CoM {c:?} vs {want:?}");
        }
        // and against eqs. 3-4 of the seed, with k0..k3
        let k0 = 1.0 / p.m.iter().sum::<f64>();
        let k1 = p.lc[0] * p.m[0] + p.l[0] * (p.m[1] + p.m[2]);
        let k2 = p.lc[1] * p.m[1] + p.l[1] * p.m[2];
        let k3 = p.lc[2] * p.m[2];
        let x = k0 * (k1 * q[0].cos() + k2 * (q[0] + q[1]).cos() + k3 * (q[0] + q[1] + q[2]).cos());
        let y = k0 * (k1 * q[0].sin() + k2 * (q[0] + q[1]).sin() + k3 * (q[0] + q[1] + q[2]).sin());
        assert!((c[0] - x).abs() < 1e-14 && (c[1] - y).abs() < 1e-14);
    }
}

#[test]
fn closed_form_three_link_equals_the_general_algorithms() {
    use sitstand_core::dynamics::three_link::ThreeLink;
    let mut r = rng(2018);
    for p in [NARVAEZ_2017, NARVAEZ_2017_PRECISE] {
        let model = p.model("t").unwrap();
        let mut data = Data::new(&model);
        let tl = ThreeLink::new(p).unwrap();
        for _ in 0..25 {
            let q = vec(&mut r, 3, -3.0, 3.0);
            let qd = vec(&mut r, 3, -4.0, 4.0);
            let u = vec(&mut r, 4, -50.0, 50.0);
            let (q3, v3) = ([q[0], q[1], q[2]], [qd[0], qd[1], qd[2]]);
            let t = tl.terms(&q3, &v3);
            let m = dynamics::crba(&model, &mut data, &q).to_vec();
            for i in 0..3 {
                assert_close(&m[3 * i..3 * i + 3], &t.m[i], 1e-12, "M");
            }
            let f = dynamics::bias_forces(&model, &mut data, &q, &qd).to_vec();
            assert_close(&f, &t.f, 1e-12, "F");
            let a = a_tau(&model, &mut data, &q);
            for i in 0..3 {
                assert_close(&a[i], &t.a_tau[i], 1e-12, "A_tau");
            }
            // forward dynamics: M⁻¹(A_τ u − F) against the general ABA-free solver
            let mut tau = [0.0; 3];
            for i in 0..3 {
                tau[i] = (0..4).map(|c| a[i][c] * u[c]).sum::<f64>();
            }
            let want = dynamics::forward_dynamics(&model, &mut data, &q, &qd, &tau, &[])
                .unwrap()
                .to_vec();
            let got = tl
                .forward_dynamics(&q3, &v3, &[u[0], u[1], u[2], u[3]])
                .unwrap();
            assert_close(&got, &want, 1e-10, "qdd");
            // centre of mass and its velocity
            dynamics::update_kinematics(&model, &mut data, &q, &qd, &[0.0; 3]);
            let c = dynamics::center_of_mass(&model, &data);
            let cv = dynamics::com_velocity(&model, &data);
            assert_close(&tl.com(&q3), &c, 1e-14, "com");
            assert_close(&tl.com_velocity(&q3, &v3), &cv, 1e-13, "com velocity");
        }
    }
    // bad parameters are refused with the link named
    let mut bad = NARVAEZ_2017;
    bad.m[1] = -1.0;
    assert!(
        ThreeLink::new(bad)
            .unwrap_err()
            .to_string()
            .contains("link 2")
    );
    let mut bad = NARVAEZ_2017;
    bad.lc[2] = 0.6;
    assert!(
        ThreeLink::new(bad)
            .unwrap_err()
            .to_string()
            .contains("not on the link")
    );
}
