//! Three-dimensional dynamics: planar motion equals the planar core, energy is
//! conserved in genuinely 3D motion, and dual-number derivatives match finite
//! differences.

mod common;
use common::*;
use num_dual::Dual64;
use sitstand_core::dynamics::spatial3d::{
    Body3, Data3, Joint3, Model3, kinetic_energy, mass_matrix, point_position, rnea,
};
use sitstand_core::dynamics::{self, Data};
use sitstand_core::model::presets::NARVAEZ_2017;
use sitstand_core::papers::kuzelicki2005::{SUBJECTS, table2};

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Seed 002's three links as a spatial chain of z-axis revolutes.
fn planar_as_3d() -> Model3 {
    let p = NARVAEZ_2017;
    let bodies = (0..3)
        .map(|k: usize| Body3 {
            name: format!("link{k}"),
            parent: k.checked_sub(1),
            joint: Joint3::Revolute {
                axis: [0.0, 0.0, 1.0],
            },
            placement_rotation: I3,
            placement: if k == 0 {
                [0.0; 3]
            } else {
                [p.l[k - 1], 0.0, 0.0]
            },
            mass: p.m[k],
            com: [p.lc[k], 0.0, 0.0],
            // the out-of-plane inertias do not matter for planar motion
            inertia: [[0.3, 0.0, 0.0], [0.0, 0.7, 0.0], [0.0, 0.0, p.i[k]]],
        })
        .collect();
    Model3::new(bodies, [0.0, -9.81, 0.0]).unwrap()
}

#[test]
fn planar_motion_equals_the_planar_core() {
    let m3 = planar_as_3d();
    let m2 = NARVAEZ_2017.model("p").unwrap();
    let (mut d3, mut d2) = (Data3::new(&m3), Data::new(&m2));
    let mut r = rng(51);
    for _ in 0..30 {
        let (q, v, a) = (
            vec(&mut r, 3, -3.0, 3.0),
            vec(&mut r, 3, -3.0, 3.0),
            vec(&mut r, 3, -5.0, 5.0),
        );
        let t3 = rnea(&m3, &mut d3, &q, &v, &a).to_vec();
        let t2 = dynamics::rnea(&m2, &mut d2, &q, &v, &a).to_vec();
        assert_close(&t3, &t2, 1e-10, "tau");
        let mm3 = mass_matrix(&m3, &mut d3, &q).to_vec();
        let mm2 = dynamics::crba(&m2, &mut d2, &q).to_vec();
        assert_close(&mm3, &mm2, 1e-10, "M");
    }
}

/// A 3D chain: a spherical hip (three revolutes on massless bodies), a knee about
/// a tilted axis, a lumpy shank.
fn leg() -> Model3 {
    let z = [[0.0; 3]; 3];
    let massless = |name: &str, parent: usize, axis: [f64; 3]| Body3 {
        name: name.into(),
        parent: Some(parent),
        joint: Joint3::Revolute { axis },
        placement_rotation: I3,
        placement: [0.0; 3],
        mass: 0.0,
        com: [0.0; 3],
        inertia: z,
    };
    let s = 1.0 / 3f64.sqrt();
    let bodies = vec![
        Body3 {
            name: "hip_x".into(),
            parent: None,
            joint: Joint3::Revolute {
                axis: [1.0, 0.0, 0.0],
            },
            placement_rotation: I3,
            placement: [0.1, 1.0, 0.05],
            mass: 0.0,
            com: [0.0; 3],
            inertia: z,
        },
        massless("hip_y", 0, [0.0, 1.0, 0.0]),
        Body3 {
            name: "thigh".into(),
            parent: Some(1),
            joint: Joint3::Revolute {
                axis: [0.0, 0.0, 1.0],
            },
            placement_rotation: I3,
            placement: [0.0; 3],
            mass: 9.0,
            com: [0.02, -0.2, 0.01],
            inertia: [[0.15, 0.01, 0.0], [0.01, 0.04, 0.02], [0.0, 0.02, 0.16]],
        },
        Body3 {
            name: "shank".into(),
            parent: Some(2),
            joint: Joint3::Revolute { axis: [s, s, s] },
            placement_rotation: I3,
            placement: [0.0, -0.45, 0.0],
            mass: 4.0,
            com: [0.0, -0.2, 0.03],
            inertia: [[0.06, 0.0, 0.005], [0.0, 0.01, 0.0], [0.005, 0.0, 0.06]],
        },
    ];
    Model3::new(bodies, [0.0, -9.81, 0.0]).unwrap()
}

fn potential(m: &Model3, d: &Data3<f64>) -> f64 {
    m.bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let c = point_position(d, i, b.com);
            -b.mass * (m.gravity[0] * c[0] + m.gravity[1] * c[1] + m.gravity[2] * c[2])
        })
        .sum()
}

#[test]
fn free_3d_motion_conserves_energy_and_the_mass_matrix_is_spd() {
    let m = leg();
    let n = m.nq;
    assert_eq!(n, 4);
    let mut d = Data3::new(&m);
    let fd = |d: &mut Data3<f64>, q: &[f64], v: &[f64]| -> Vec<f64> {
        let h = rnea(&m, d, q, v, &vec![0.0; n]).to_vec();
        let mut mm = mass_matrix(&m, d, q).to_vec();
        let mut rhs: Vec<f64> = h.iter().map(|x| -x).collect();
        assert!(sitstand_core::dynamics::linalg::lu_solve(
            &mut mm, n, &mut rhs, 1e-14
        ));
        rhs
    };
    let mut q = vec![0.3, -0.2, 0.5, -0.8];
    let mut v = vec![0.5, 1.0, -0.7, 0.4];
    let energy = |d: &mut Data3<f64>, q: &[f64], v: &[f64]| {
        rnea(&m, d, q, v, &vec![0.0; n]);
        kinetic_energy(&m, d) + potential(&m, d)
    };
    let e0 = energy(&mut d, &q, &v);
    let h = 2e-4;
    for _ in 0..5000 {
        let a1 = fd(&mut d, &q, &v);
        let (q2, v2): (Vec<f64>, Vec<f64>) = (
            (0..n).map(|i| q[i] + 0.5 * h * v[i]).collect(),
            (0..n).map(|i| v[i] + 0.5 * h * a1[i]).collect(),
        );
        let a2 = fd(&mut d, &q2, &v2);
        let (q3, v3): (Vec<f64>, Vec<f64>) = (
            (0..n).map(|i| q[i] + 0.5 * h * v2[i]).collect(),
            (0..n).map(|i| v[i] + 0.5 * h * a2[i]).collect(),
        );
        let a3 = fd(&mut d, &q3, &v3);
        let (q4, v4): (Vec<f64>, Vec<f64>) = (
            (0..n).map(|i| q[i] + h * v3[i]).collect(),
            (0..n).map(|i| v[i] + h * a3[i]).collect(),
        );
        let a4 = fd(&mut d, &q4, &v4);
        for i in 0..n {
            q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
    }
    let e1 = energy(&mut d, &q, &v);
    assert!(
        (e1 - e0).abs() < 1e-7 * e0.abs().max(1.0),
        "energy {e0} → {e1}"
    );
    // M symmetric positive definite at random poses; kinetic energy = ½ q̇ᵀ M q̇
    let mut r = rng(52);
    for _ in 0..20 {
        let (q, v) = (vec(&mut r, n, -2.0, 2.0), vec(&mut r, n, -2.0, 2.0));
        let mm = mass_matrix(&m, &mut d, &q).to_vec();
        for i in 0..n {
            for j in 0..n {
                assert!((mm[i * n + j] - mm[j * n + i]).abs() < 1e-12);
            }
        }
        let mut c = mm.clone();
        assert!(sitstand_core::dynamics::linalg::cholesky_in_place(
            &mut c, n
        ));
        rnea(&m, &mut d, &q, &v, &vec![0.0; n]);
        let ke = kinetic_energy(&m, &d);
        let quad: f64 = (0..n)
            .map(|i| (0..n).map(|j| v[i] * mm[i * n + j] * v[j]).sum::<f64>())
            .sum::<f64>()
            * 0.5;
        assert!((ke - quad).abs() < 1e-12 * (1.0 + ke));
    }
}

#[test]
fn dual_number_derivatives_match_finite_differences() {
    let m = leg();
    let n = m.nq;
    let (mut df, mut dd) = (Data3::<f64>::new(&m), Data3::<Dual64>::new(&m));
    let mut r = rng(53);
    for _ in 0..10 {
        let (q, v, a) = (
            vec(&mut r, n, -2.0, 2.0),
            vec(&mut r, n, -2.0, 2.0),
            vec(&mut r, n, -2.0, 2.0),
        );
        for j in 0..n {
            let qd: Vec<Dual64> = (0..n)
                .map(|i| {
                    if i == j {
                        Dual64::from(q[i]).derivative()
                    } else {
                        Dual64::from(q[i])
                    }
                })
                .collect();
            let vd: Vec<Dual64> = v.iter().map(|x| Dual64::from(*x)).collect();
            let ad: Vec<Dual64> = a.iter().map(|x| Dual64::from(*x)).collect();
            let t = rnea(&m, &mut dd, &qd, &vd, &ad).to_vec();
            let h = 1e-6;
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let tp = rnea(&m, &mut df, &qp, &v, &a).to_vec();
            let tm = rnea(&m, &mut df, &qm, &v, &a).to_vec();
            for i in 0..n {
                let fd = (tp[i] - tm[i]) / (2.0 * h);
                assert!(
                    (t[i].eps - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "∂τ{i}/∂q{j}: {} vs {fd}",
                    t[i].eps
                );
            }
        }
    }
    assert!(
        Model3::new(
            vec![Body3 {
                name: "b".into(),
                parent: None,
                joint: Joint3::Revolute {
                    axis: [1.0, 1.0, 0.0]
                },
                placement_rotation: I3,
                placement: [0.0; 3],
                mass: 1.0,
                com: [0.0; 3],
                inertia: I3
            }],
            [0.0, -9.81, 0.0]
        )
        .is_err()
    );
}

#[test]
fn frame_jacobian_and_forward_dynamics() {
    use sitstand_core::dynamics::spatial3d::{
        Wrench3, forward_dynamics, forward_kinematics, frame_jacobian, rnea_with_fext,
    };
    let m = leg();
    let n = m.nq;
    let mut d = Data3::<f64>::new(&m);
    let mut r = rng(54);
    let pt = [0.01, -0.4, 0.02];
    for _ in 0..10 {
        let (q, v) = (vec(&mut r, n, -1.5, 1.5), vec(&mut r, n, -2.0, 2.0));
        forward_kinematics(&m, &mut d, &q);
        let mut j = vec![0.0; 6 * n];
        frame_jacobian(&m, &d, 3, pt, &mut j);
        // the linear rows are ∂p/∂q: finite differences of the point's position
        let h = 1e-6;
        for k in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            forward_kinematics(&m, &mut d, &qp);
            let a = point_position(&d, 3, pt);
            forward_kinematics(&m, &mut d, &qm);
            let b = point_position(&d, 3, pt);
            for rr in 0..3 {
                let fd = (a[rr] - b[rr]) / (2.0 * h);
                assert!(
                    (j[(3 + rr) * n + k] - fd).abs() < 1e-7,
                    "J[{}][{k}]",
                    3 + rr
                );
            }
        }
        // the angular rows times q̇ are the body's angular velocity from RNEA
        rnea(&m, &mut d, &q, &v, &vec![0.0; n]);
        for rr in 0..3 {
            let w: f64 = (0..n).map(|k| j[rr * n + k] * v[k]).sum();
            assert!((w - d.v[3].top[rr]).abs() < 1e-12);
        }
        // forward dynamics inverts inverse dynamics, with an external wrench
        let tau = vec(&mut r, n, -20.0, 20.0);
        let f = Wrench3 {
            body: 3,
            point: pt,
            force: [5.0, -30.0, 2.0],
            moment: [0.5, 0.0, -1.0],
        };
        let qdd = forward_dynamics(&m, &mut d, &q, &v, &tau, &[f])
            .unwrap()
            .to_vec();
        let back = rnea_with_fext(&m, &mut d, &q, &v, &qdd, &[f]).to_vec();
        assert_close(&back, &tau, 1e-10, "ID(FD(τ))");
        // and the external wrench enters as Jᵀ f
        let t0 = rnea(&m, &mut d, &q, &v, &qdd).to_vec();
        forward_kinematics(&m, &mut d, &q);
        frame_jacobian(&m, &d, 3, pt, &mut j);
        for k in 0..n {
            let jt_f: f64 = (0..3)
                .map(|rr| j[rr * n + k] * f.moment[rr] + j[(3 + rr) * n + k] * f.force[rr])
                .sum();
            assert!((t0[k] - back[k] - jt_f).abs() < 1e-9, "Jᵀf at {k}");
        }
    }
}

/// The mass matrix as it was computed before the CRBA: unit accelerations through
/// RNEA on a copy of the model without gravity, at rest (`nq` inverse dynamics).
fn mass_matrix_by_rnea(m: &Model3, q: &[f64]) -> Vec<f64> {
    let n = m.nq;
    let mut m0 = m.clone();
    m0.gravity = [0.0; 3];
    let mut d = Data3::new(&m0);
    let mut out = vec![0.0; n * n];
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let col = rnea(&m0, &mut d, q, &vec![0.0; n], &e);
        for i in 0..n {
            out[i * n + j] = col[i];
        }
    }
    out
}

/// The three test chains: z-axis revolutes, the 3D leg, seed 001's 11-DOF human.
fn crba_models() -> Vec<(&'static str, Model3)> {
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    let human = five_segment(74.0, 1.72, Sex::Male).unwrap().model;
    vec![
        ("planar", planar_as_3d()),
        ("leg", leg()),
        ("five_segment", human),
    ]
}

#[test]
fn crba_equals_unit_accelerations_through_rnea_and_is_spd() {
    use sitstand_core::dynamics::spatial3d::{bias_forces, crba, gravity_torques};
    let mut worst = 0.0f64;
    for (name, m) in crba_models() {
        let n = m.nq;
        let mut d = Data3::new(&m);
        let mut r = rng(61);
        for _ in 0..25 {
            // within ±1.2 rad the Euler sequences stay clear of their singularity
            let (q, v, a) = (
                vec(&mut r, n, -1.2, 1.2),
                vec(&mut r, n, -2.0, 2.0),
                vec(&mut r, n, -5.0, 5.0),
            );
            let mm = crba(&m, &mut d, &q).to_vec();
            let old = mass_matrix_by_rnea(&m, &q);
            for (x, y) in mm.iter().zip(&old) {
                worst = worst.max(rel_err(*x, *y));
            }
            assert_close(&mm, &old, 1e-12, name);
            // symmetric by construction, positive definite
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(mm[i * n + j], mm[j * n + i], "{name}: M[{i}][{j}]");
                }
            }
            let eig = nalgebra::DMatrix::from_row_slice(n, n, &mm).symmetric_eigen();
            assert!(
                eig.eigenvalues.min() > 0.0,
                "{name}: M not positive definite"
            );
            // M a + C v + g is inverse dynamics; g is RNEA at rest
            let h = bias_forces(&m, &mut d, &q, &v).to_vec();
            let tau = rnea(&m, &mut d, &q, &v, &a).to_vec();
            let ma: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| mm[i * n + j] * a[j]).sum::<f64>() + h[i])
                .collect();
            assert_close(&ma, &tau, 1e-10, "M a + h = RNEA");
            let g = gravity_torques(&m, &mut d, &q).to_vec();
            let g_rnea = rnea(&m, &mut d, &q, &vec![0.0; n], &vec![0.0; n]).to_vec();
            assert_close(&g, &g_rnea, 0.0, "g");
        }
    }
    eprintln!("CRBA vs unit accelerations through RNEA: worst rel err {worst:.1e}");
}

#[test]
fn crba_is_the_dual_derivative_of_rnea_and_differentiates_by_dual_numbers() {
    use sitstand_core::dynamics::spatial3d::crba;
    let lift = |x: &[f64], seed: Option<usize>| -> Vec<Dual64> {
        x.iter()
            .enumerate()
            .map(|(i, &v)| match seed {
                Some(k) if k == i => Dual64::from(v).derivative(),
                _ => Dual64::from(v),
            })
            .collect()
    };
    for (name, m) in crba_models() {
        let n = m.nq;
        let (mut df, mut dd) = (Data3::<f64>::new(&m), Data3::<Dual64>::new(&m));
        let mut r = rng(62);
        for _ in 0..5 {
            let (q, v, a) = (
                vec(&mut r, n, -1.2, 1.2),
                vec(&mut r, n, -2.0, 2.0),
                vec(&mut r, n, -5.0, 5.0),
            );
            let mm = crba(&m, &mut df, &q).to_vec();
            let (qd, vd) = (lift(&q, None), lift(&v, None));
            for j in 0..n {
                // column j of M is ∂τ/∂a_j: one RNEA with a_j seeded
                let t = rnea(&m, &mut dd, &qd, &vd, &lift(&a, Some(j))).to_vec();
                for i in 0..n {
                    let mij = mm[i * n + j];
                    assert!(
                        (t[i].eps - mij).abs() < 1e-12 * (1.0 + mij.abs()),
                        "{name}: ∂τ{i}/∂a{j} = {} vs M = {mij}",
                        t[i].eps
                    );
                }
                // ∂M/∂q_j by the CRBA in dual numbers against central differences
                let dm: Vec<f64> = crba(&m, &mut dd, &lift(&q, Some(j)))
                    .iter()
                    .map(|x| x.eps)
                    .collect();
                let hq = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[j] += hq;
                qm[j] -= hq;
                let mp = crba(&m, &mut df, &qp).to_vec();
                let mn = crba(&m, &mut df, &qm).to_vec();
                for k in 0..n * n {
                    let fd = (mp[k] - mn[k]) / (2.0 * hq);
                    assert!(
                        (dm[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{name}: ∂M[{k}]/∂q{j}: {} vs {fd}",
                        dm[k]
                    );
                }
            }
        }
    }
}

#[test]
fn the_five_segment_chain_stands_symmetric() {
    use sitstand_core::dynamics::spatial3d::{base_wrench, forward_kinematics};
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    let h = five_segment(74.0, 1.72, Sex::Male).unwrap();
    let m = &h.model;
    assert_eq!(m.nq, 11);
    assert_eq!(h.coordinates.len(), 11);
    // each coordinate's name says its axis: flexion and knees about z, adduction x, rotation y
    for (k, name) in h.coordinates.iter().enumerate() {
        // every body has one revolute joint: body k moves coordinate k
        assert_eq!(m.bodies.len(), 11);
        let axis = match m.bodies[k].joint {
            sitstand_core::dynamics::spatial3d::Joint3::Revolute { axis } => axis,
            _ => panic!("{name} is not revolute"),
        };
        let want = if name.ends_with("adduction") {
            [1.0, 0.0, 0.0]
        } else if name.ends_with("rotation") {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        assert_eq!(axis, want, "coordinate {k} {name}");
    }
    // the feet are not in the chain: every other segment is (two legs, HAT with arms and head)
    let feet = 2.0
        * sitstand_core::model::anthropometry::Anthropometry::new(74.0, 1.72, Sex::Male)
            .segment("foot")
            .mass;
    assert!(
        (m.total_mass() + feet - 74.0).abs() < 1e-9,
        "{}",
        m.total_mass()
    );
    let mut d = Data3::<f64>::new(m);
    let q = vec![0.0; 11];
    forward_kinematics(m, &mut d, &q);
    // standing at q = 0: the free left ankle is the mirror of the right one
    let la = point_position(&d, h.left_shank, h.left_ankle);
    let w = h.half_hip_width;
    assert!(
        la[0].abs() < 1e-12 && la[1].abs() < 1e-12 && (la[2] + w).abs() < 1e-12,
        "{la:?}"
    );
    // the centre of mass on the midline, at 50-60 % of stature above the ankles
    let mut c = [0.0; 3];
    for (i, b) in m.bodies.iter().enumerate() {
        let p = point_position(&d, i, b.com);
        for k in 0..3 {
            c[k] += b.mass * p[k] / m.total_mass();
        }
    }
    assert!(c[2].abs() < 1e-12, "lateral CoM {}", c[2]);
    assert!(
        c[1] > 0.45 * 1.72 && c[1] < 0.6 * 1.72,
        "CoM height {}",
        c[1]
    );
    // held at the right ankle alone, at rest: the base carries the whole weight
    rnea(m, &mut d, &q, &[0.0; 11], &[0.0; 11]);
    let f = base_wrench(m, &d);
    assert!((f.bottom[1] - m.total_mass() * 9.81).abs() < 1e-9 && f.bottom[0].abs() < 1e-12);
    // the same flexion angles on both legs keep the left ankle mirrored: the left
    // frames are turned by π about x and the chain runs down that leg, two sign flips
    let mut q = vec![0.0; 11];
    q[0] = 0.3; // right ankle flexion
    q[3] = -0.7; // right knee
    q[4] = 0.9; // right hip
    q[9] = 0.9; // left hip flexion: the thighs parallel
    q[10] = -0.7; // left knee: the shanks parallel
    forward_kinematics(m, &mut d, &q);
    let la = point_position(&d, h.left_shank, h.left_ankle);
    assert!(
        la[0].abs() < 1e-12 && la[1].abs() < 1e-12 && (la[2] + w).abs() < 1e-12,
        "{la:?}"
    );
}

#[test]
fn symmetric_sagittal_motion_equals_the_planar_model_with_lumped_legs() {
    use sitstand_core::dynamics::spatial3d::{forward_kinematics, frame_jacobian};
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    use sitstand_core::model::{Body, JointType, Model, Placement};
    let h = five_segment(74.0, 1.72, Sex::Male).unwrap();
    let m3 = &h.model;
    let b = &m3.bodies;
    let (rs, rt, hat) = (2, 3, 6);
    // the planar chain: both legs lumped (twice the mass and the flexion inertia);
    // a 3D frame's (x, y) at upright is the planar frame's (−y, x): com [c_y, −c_x]
    let leg = |i: usize, name: &str, joint: &str, parent: Option<usize>, at: f64| Body {
        name: name.into(),
        joint_name: joint.into(),
        parent,
        joint: JointType::Revolute,
        placement: Placement::at(at, 0.0),
        length: 0.0,
        mass: 2.0 * b[i].mass,
        com: [b[i].com[1], -b[i].com[0]],
        inertia: 2.0 * b[i].inertia[2][2],
    };
    let l_shank = b[rt].placement[1];
    let l_thigh = b[4].placement[1];
    let bodies = vec![
        leg(rs, "shank", "ankle", None, 0.0),
        leg(rt, "thigh", "knee", Some(0), l_shank),
        Body {
            name: "trunk".into(),
            joint_name: "hip".into(),
            parent: Some(1),
            joint: JointType::Revolute,
            placement: Placement::at(l_thigh, 0.0),
            length: 0.0,
            mass: b[hat].mass,
            com: [b[hat].com[1], -b[hat].com[0]],
            inertia: b[hat].inertia[2][2],
        },
    ];
    let mp = Model::new("lumped", bodies, 9.81).unwrap();
    let mut d2 = Data::new(&mp);
    let mut d3 = Data3::<f64>::new(m3);
    // q3 = T q_p + offset: the ankle's flexion counts from upright, both legs alike
    let map: [(usize, usize); 5] = [(0, 0), (3, 1), (4, 2), (9, 2), (10, 1)];
    let lift = |qp: &[f64], offset: bool| {
        let mut q = vec![0.0; 11];
        for (k3, kp) in map {
            q[k3] = qp[kp];
        }
        if offset {
            q[0] -= std::f64::consts::FRAC_PI_2;
        }
        q
    };
    let mut r = rng(55);
    for _ in 0..25 {
        let qp = vec![
            uniform(&mut r, 1.2, 2.3),
            uniform(&mut r, -2.0, 0.0),
            uniform(&mut r, -0.3, 2.0),
        ];
        let vp = vec(&mut r, 3, -2.0, 2.0);
        let ap = vec(&mut r, 3, -4.0, 4.0);
        let (q3, v3, a3) = (lift(&qp, true), lift(&vp, false), lift(&ap, false));
        // the closure holds: the left ankle stays put and does not move
        forward_kinematics(m3, &mut d3, &q3);
        let la = point_position(&d3, h.left_shank, h.left_ankle);
        assert!(
            la[0].abs() < 1e-12 && la[1].abs() < 1e-12 && (la[2] + h.half_hip_width).abs() < 1e-12
        );
        let mut j = vec![0.0; 66];
        frame_jacobian(m3, &d3, h.left_shank, h.left_ankle, &mut j);
        for row in 3..6 {
            let vel: f64 = (0..11).map(|k| j[row * 11 + k] * v3[k]).sum();
            assert!(vel.abs() < 1e-12, "left ankle moves at {vel} m/s");
        }
        // Tᵀ τ₃ = τ_planar and Tᵀ M₃ T = M_planar
        let t3 = rnea(m3, &mut d3, &q3, &v3, &a3).to_vec();
        let t2 = dynamics::rnea(&mp, &mut d2, &qp, &vp, &ap).to_vec();
        let mut tp = [0.0; 3];
        for (k3, kp) in map {
            tp[kp] += t3[k3];
        }
        assert_close(&tp, &t2, 1e-10, "Tᵀτ");
        let mm3 = mass_matrix(m3, &mut d3, &q3).to_vec();
        let mm2 = dynamics::crba(&mp, &mut d2, &qp).to_vec();
        let mut mr = [0.0; 9];
        for (a3i, ap_) in map {
            for (b3, bp) in map {
                mr[ap_ * 3 + bp] += mm3[a3i * 11 + b3];
            }
        }
        assert_close(&mr, &mm2, 1e-10, "TᵀMT");
    }
}

#[test]
fn seed_001_weights_follow_eqs_4_to_11() {
    use sitstand_core::problems::standing3d::{amputee, intact};
    let w = intact(&table2("intact").unwrap());
    // eq. 5: d_HP = 0.5, d_KN = d_AK = 0.01 · 0.5; eq. 6: e = E · d
    assert_eq!(w.d_tau[4], 0.5);
    assert_eq!(w.d_tau[9], 0.5);
    assert!((w.d_tau[3] - 0.005).abs() < 1e-15 && (w.d_tau[10] - 0.005).abs() < 1e-15);
    assert!((w.d_tau[0] - 0.005).abs() < 1e-15 && (w.d_lambda[5] - 0.005).abs() < 1e-15);
    assert!((w.e_tau[4] - 0.05).abs() < 1e-15 && (w.e_tau[3] - 0.005).abs() < 1e-15);
    // eq. 4: the non-sagittal joints and the left ankle's m_x, m_y carry E₀
    for i in [1, 2, 5, 6, 7, 8] {
        assert_eq!((w.e_tau[i], w.d_tau[i]), (1.0, 0.0), "joint {}", i + 1);
    }
    assert_eq!((w.e_lambda[3], w.e_lambda[4]), (1.0, 1.0));
    assert_eq!(&w.s[..2], &[1.0, 1.0]);
    // eqs. 10-11 for A3: D₀ on the non-sagittal joints and the left hip, the prosthesis free
    let a = amputee(&table2("amputee_a3").unwrap());
    for i in [1, 2, 5, 6, 7, 8, 9] {
        assert_eq!(a.d_tau[i], 1.0, "joint {}", i + 1);
    }
    assert_eq!((a.e_tau[10], a.d_tau[10]), (0.0, 0.0), "prosthetic knee");
    assert!((a.d_tau[4] - 0.01).abs() < 1e-15 && (a.e_tau[4] - 0.004).abs() < 1e-15);
    assert_eq!(a.d_lambda, vec![10.0, 10.0]);
    assert!((a.e_lambda[0] - 0.15).abs() < 1e-15 && a.e_lambda[1] == 0.0);
    assert_eq!(a.s, [0.0; 6]);
    assert_eq!(SUBJECTS.len(), 10);
    assert!(table2("amputee_a6").is_none());
}

#[test]
fn intact_3d_standing_up_is_symmetric_and_keeps_the_left_ankle() {
    use sitstand_core::dynamics::spatial3d::forward_kinematics;
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    use sitstand_core::problems::standing3d::{
        LeftAnkle, Standing3dProblem, default_bounds, default_poses, intact,
    };
    use sitstand_core::solvers::sqp::{NlpProblem, Sqp, SqpSettings};
    use sitstand_core::splines::BSpline;
    // subject I2 of Table 1: 77 kg, 1.72 m
    let chain = five_segment(77.0, 1.72, Sex::Male).unwrap();
    let w = chain.half_hip_width;
    let (q0, qf) = default_poses();
    let (q_min, q_max) = default_bounds();
    let t = 1.6;
    let p = Standing3dProblem {
        chain,
        spline: BSpline::new(5, 8, 0.0, t).unwrap(),
        grid: (0..=20).map(|i| t * i as f64 / 20.0).collect(),
        collocation: (0..=20).map(|i| t * i as f64 / 20.0).collect(),
        q0,
        qf,
        weights: intact(&table2("intact").unwrap()),
        left_ankle: LeftAnkle::Intact,
        closure: sitstand_core::problems::standing3d::Closure::Collocation,
        left_ankle_world: [0.0, 0.0, -w],
        q_min,
        q_max,
        tau_max: None,
    };
    let s = Sqp::new(
        &p,
        SqpSettings {
            scale_objective: true,
            ..SqpSettings::default()
        },
    )
    .solve(&p.initial_guess());
    assert!(s.status.is_solution(), "{:?}", s.status);
    // stationary to 1e-4 of the objective even when only at the acceptable level
    assert!(
        s.kkt_residual < 1e-4 * s.objective,
        "KKT {} of {}",
        s.kkt_residual,
        s.objective
    );
    let mut d = p.scratch::<f64>();
    let (mut worst_sym, mut worst_between, mut worst_lat) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..=160 {
        let tk = t * k as f64 / 160.0;
        let ([q, ..], _) = p.state(&s.x, tk);
        // the two legs' sagittal angles agree
        worst_sym = worst_sym.max((q[4] - q[9]).abs()).max((q[3] - q[10]).abs());
        forward_kinematics(&p.chain.model, &mut d, &q);
        let la = point_position(&d, p.chain.left_shank, p.chain.left_ankle);
        let e = ((la[0]).powi(2) + (la[1]).powi(2) + (la[2] + w).powi(2)).sqrt();
        worst_between = worst_between.max(e);
        // the HAT's CoM stays on the midline
        let hat = &p.chain.model.bodies[6];
        let c = point_position(&d, 6, hat.com);
        worst_lat = worst_lat.max(c[2].abs());
    }
    assert!(worst_sym < 1e-3, "legs differ by {worst_sym} rad");
    assert!(worst_lat < 1e-3, "HAT lateral motion {worst_lat} m");
    assert!(
        worst_between < 1e-6,
        "closure between collocation points {worst_between} m"
    );
    assert!(
        s.constraint_violation < 1e-8,
        "closure at collocation points {}",
        s.constraint_violation
    );
    // each leg carries about half the weight, equally
    let sm = p.dynamics_at(&mut d, &s.x, t);
    let (lr, l) = (sm.lambda_r, sm.lambda_l);
    let weight = p.chain.model.total_mass() * 9.81;
    assert!(
        (l[1] - lr[1]).abs() < 2.0 && (l[1] + lr[1] - weight).abs() < 1.0,
        "λ_L {} λ_R {} of {weight}",
        l[1],
        lr[1]
    );
}

/// `x` as dual numbers, differentiating along coordinate `i`.
fn seeded(x: &[f64], i: usize) -> Vec<Dual64> {
    x.iter()
        .enumerate()
        .map(|(k, v)| {
            if k == i {
                Dual64::from(*v).derivative()
            } else {
                Dual64::from(*v)
            }
        })
        .collect()
}

/// A seed-001 problem (8 control points, 9 grid points) for the derivative checks.
fn small_standing_problem(amputee: bool) -> sitstand_core::problems::standing3d::Standing3dProblem {
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    use sitstand_core::problems::standing3d::{
        LeftAnkle, Standing3dProblem, default_bounds, default_poses, intact,
    };
    use sitstand_core::splines::BSpline;
    let chain = five_segment(77.0, 1.77, Sex::Male).unwrap();
    let w = chain.half_hip_width;
    let (q0, qf) = default_poses();
    let (q_min, q_max) = default_bounds();
    let (weights, left_ankle) = if amputee {
        (
            sitstand_core::problems::standing3d::amputee(&table2("amputee_a5").unwrap()),
            LeftAnkle::Prosthesis {
                start: [-300.0, 5.0],
                end: [-290.0, -3.0],
            },
        )
    } else {
        (intact(&table2("intact").unwrap()), LeftAnkle::Intact)
    };
    Standing3dProblem {
        chain,
        spline: BSpline::new(5, 8, 0.0, 1.6).unwrap(),
        grid: (0..=8).map(|i| 1.6 * i as f64 / 8.0).collect(),
        collocation: (0..=8).map(|i| 1.6 * i as f64 / 8.0).collect(),
        q0,
        qf,
        weights,
        left_ankle,
        closure: sitstand_core::problems::standing3d::Closure::Collocation,
        left_ankle_world: [0.0, 0.0, -w],
        q_min,
        q_max,
        tau_max: None,
    }
}

#[test]
fn the_prosthesis_carries_no_knee_torque_and_equals_plain_inverse_dynamics() {
    use sitstand_core::dynamics::spatial3d::{Wrench3, base_wrench, rnea_with_fext};
    use sitstand_core::solvers::sqp::NlpProblem;
    let p = small_standing_problem(true);
    let m = &p.chain.model;
    let mut x = p.initial_guess();
    for (i, v) in x.iter_mut().enumerate() {
        *v += if i < p.lambda_offset() { 0.05 } else { 20.0 } * ((i as f64) * 0.37).sin();
    }
    let mut d = p.scratch::<f64>();
    let w = p.chain.half_hip_width;
    for &t in &[0.0, 0.3, 0.77, 1.6] {
        let sm = p.dynamics_at(&mut d, &x, t);
        // the prosthetic knee is passive and the ankle transmits no moment
        assert!(sm.tau[10].abs() < 1e-9, "knee torque {}", sm.tau[10]);
        assert_eq!(&sm.lambda_l[3..], &[0.0; 3]);
        // the ankle force applied as a plain external force gives the same torques and λ_R
        let ([q, qd, qdd], [l, _]) = p.state(&x, t);
        let f = [sm.lambda_l[0], sm.lambda_l[1], sm.lambda_l[2]];
        let wr = Wrench3 {
            body: p.chain.left_shank,
            point: p.chain.left_ankle,
            force: f,
            moment: [0.0; 3],
        };
        let tau = rnea_with_fext(m, &mut d, &q, &qd, &qdd, &[wr]).to_vec();
        for i in 0..11 {
            assert!(
                (tau[i] - sm.tau[i]).abs() < 1e-9,
                "τ{} {} vs {}",
                i + 1,
                tau[i],
                sm.tau[i]
            );
        }
        let b = base_wrench(m, &d);
        let mr = [
            b.top[0] + w * b.bottom[1],
            b.top[1] - w * b.bottom[0],
            b.top[2],
        ];
        for k in 0..3 {
            assert!((b.bottom[k] - sm.lambda_r[k]).abs() < 1e-9);
            assert!((mr[k] - sm.lambda_r[3 + k]).abs() < 1e-9);
        }
        // the spline components are the force along the shank and along the knee axis
        let r = d.rotation[p.chain.left_shank];
        let along = (0..3).map(|i| r[i][1] * f[i]).sum::<f64>();
        let lateral = (0..3).map(|i| r[i][2] * f[i]).sum::<f64>();
        assert!((along - l[0]).abs() < 1e-9 && (lateral - l[1]).abs() < 1e-9);
        // and they take the prescribed values at both ends (seed 001's eq. 9)
        if t == 0.0 {
            assert!((l[0] + 300.0).abs() < 1e-9 && (l[1] - 5.0).abs() < 1e-9);
        }
        if t == 1.6 {
            assert!((l[0] + 290.0).abs() < 1e-9 && (l[1] + 3.0).abs() < 1e-9);
        }
    }
    // exact derivatives through the knee condition, against central differences
    let mut dd = p.scratch::<Dual64>();
    let h = 1e-6;
    for i in (0..p.n()).step_by(7) {
        let xd = seeded(&x, i);
        let sd = p.dynamics_at(&mut dd, &xd, 0.77);
        let (mut xa, mut xb) = (x.clone(), x.clone());
        xa[i] += h;
        xb[i] -= h;
        let (sa, sb) = (
            p.dynamics_at(&mut d, &xa, 0.77),
            p.dynamics_at(&mut d, &xb, 0.77),
        );
        for k in 0..11 {
            let fd = (sa.tau[k] - sb.tau[k]) / (2.0 * h);
            assert!(
                (sd.tau[k].eps - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                "∂τ{}/∂x{i}",
                k + 1
            );
        }
        for k in 0..3 {
            let fd = (sa.lambda_l[k] - sb.lambda_l[k]) / (2.0 * h);
            assert!(
                (sd.lambda_l[k].eps - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                "∂f{k}/∂x{i}"
            );
        }
    }
}

#[test]
fn the_amputee_leans_over_the_intact_leg_and_the_prosthesis_takes_its_share() {
    use sitstand_core::dynamics::spatial3d::forward_kinematics;
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    use sitstand_core::problems::standing3d::{
        LeftAnkle, Standing3dProblem, amputee, centre_of_mass, default_bounds, default_poses,
        project_pose,
    };
    use sitstand_core::solvers::sqp::{NlpProblem, Sqp, SqpSettings};
    use sitstand_core::splines::BSpline;
    // amputee A5 of Table 1: 77 kg, 1.77 m, 40 % on the prosthesis at both ends
    let chain = five_segment(77.0, 1.77, Sex::Male).unwrap();
    let w = chain.half_hip_width;
    let target = [0.0, 0.0, -w];
    let weight = chain.model.total_mass() * 9.81;
    let share = 0.4;
    // the poses lean so that static balance with no frontal ankle moments holds
    let lean = (1.0 - 2.0 * share) * w;
    let (s0, sf) = default_poses();
    let q0 = project_pose(&chain, &s0, target, Some(lean)).unwrap();
    let qf = project_pose(&chain, &sf, target, Some(lean)).unwrap();
    let mut d = sitstand_core::dynamics::spatial3d::Data3::<f64>::new(&chain.model);
    for q in [&q0, &qf] {
        forward_kinematics(&chain.model, &mut d, q);
        let c = centre_of_mass(&chain.model, &d);
        let la = point_position(&d, chain.left_shank, chain.left_ankle);
        assert!((c[2] - lean).abs() < 1e-12, "CoM {c:?}");
        assert!(
            (0..3).all(|k| (la[k] - target[k]).abs() < 1e-12),
            "ankle {la:?}"
        );
    }
    let (q_min, q_max) = default_bounds();
    let t = 1.76;
    let p = Standing3dProblem {
        chain,
        spline: BSpline::new(5, 10, 0.0, t).unwrap(),
        grid: (0..=30).map(|i| t * i as f64 / 30.0).collect(),
        collocation: vec![],
        q0,
        qf,
        weights: amputee(&table2("amputee_a5").unwrap()),
        left_ankle: LeftAnkle::Prosthesis {
            start: [-share * weight, 0.0],
            end: [-share * weight, 0.0],
        },
        closure: sitstand_core::problems::standing3d::Closure::Exact,
        left_ankle_world: target,
        q_min,
        q_max,
        tau_max: None,
    };
    let s = Sqp::new(
        &p,
        SqpSettings {
            scale_objective: true,
            ..SqpSettings::default()
        },
    )
    .solve(&p.initial_guess());
    // the exact closure leaves a plain bounded least-squares problem: converged to
    // tolerance, not just to the acceptable level
    assert_eq!(s.status, sitstand_core::solvers::sqp::SqpStatus::Converged);
    assert!(
        s.constraint_violation < 1e-8,
        "bounds {}",
        s.constraint_violation
    );
    let (mut between, mut min_lean, mut asym) = (0.0f64, f64::INFINITY, 0.0f64);
    let mut d = p.scratch::<f64>();
    for k in 0..=176 {
        let tk = t * k as f64 / 176.0;
        let sm = p.dynamics_at(&mut d, &s.x, tk);
        let ([q, ..], _) = p.state(&s.x, tk);
        forward_kinematics(&p.chain.model, &mut d, &q);
        let la = point_position(&d, p.chain.left_shank, p.chain.left_ankle);
        between = between.max((0..3).fold(0.0f64, |a, c| a.max((la[c] - target[c]).abs())));
        let c = point_position(&d, 6, p.chain.model.bodies[6].com);
        min_lean = min_lean.min(c[2]);
        asym = asym.max((q[4] - q[9]).abs());
        assert!(sm.tau[10].abs() < 1e-9, "prosthetic knee torque at {tk}");
        // the intact (right) leg bears more than the prosthesis throughout
        assert!(
            sm.lambda_r[1] > sm.lambda_l[1],
            "at {tk}: {} vs {}",
            sm.lambda_r[1],
            sm.lambda_l[1]
        );
        // the prescribed share at both ends
        if k == 0 || k == 176 {
            let sh = sm.lambda_l[1] / weight;
            assert!((sh - share).abs() < 0.01, "share {sh} at {tk}");
        }
    }
    assert!(
        between < 1e-12,
        "closure between the grid points {between} m"
    );
    // the HAT stays over the intact (right, +z) side, and the legs move differently
    assert!(min_lean > 0.005, "HAT lateral position {min_lean}");
    assert!(asym > 0.01, "legs' hip flexion differs by {asym} only");
}

#[test]
fn the_exact_closure_gives_consistent_rates_and_accelerations() {
    use sitstand_core::dynamics::spatial3d::forward_kinematics;
    use sitstand_core::problems::standing3d::Closure;
    use sitstand_core::solvers::sqp::NlpProblem;
    for amputee in [false, true] {
        let mut p = small_standing_problem(amputee);
        p.closure = Closure::Exact;
        assert_eq!(p.n_eq(), 0);
        let mut x = p.initial_guess();
        for (i, v) in x.iter_mut().enumerate().take(p.lambda_offset()) {
            *v += 0.05 * ((i as f64) * 0.61).sin();
        }
        let mut d = p.scratch::<f64>();
        let target = p.left_ankle_world;
        let h = 1e-5;
        for &t in &[0.2, 0.8, 1.3] {
            let ([q, qd, qdd], _) = p.state(&x, t);
            // the left ankle is where it is held
            forward_kinematics(&p.chain.model, &mut d, &q);
            let la = point_position(&d, p.chain.left_shank, p.chain.left_ankle);
            assert!((0..3).all(|c| (la[c] - target[c]).abs() < 1e-12), "{la:?}");
            // the dependent coordinates' rates and accelerations are the time
            // derivatives of their values (J q̇ = 0 and J q̈ + J̇q̇ = 0 solved right)
            let ([qa, qda, _], _) = p.state(&x, t + h);
            let ([qb, qdb, _], _) = p.state(&x, t - h);
            for j in 0..11 {
                let v = (qa[j] - qb[j]) / (2.0 * h);
                let a = (qda[j] - qdb[j]) / (2.0 * h);
                assert!(
                    (v - qd[j]).abs() < 1e-6 * (1.0 + v.abs()),
                    "q̇{j} {v} vs {}",
                    qd[j]
                );
                assert!(
                    (a - qdd[j]).abs() < 1e-4 * (1.0 + a.abs()),
                    "q̈{j} {a} vs {}",
                    qdd[j]
                );
            }
        }
        // dual-number derivatives through the Newton solve, against differences
        let mut dd = p.scratch::<Dual64>();
        let mut r = vec![Dual64::from(0.0); p.n_residuals()];
        let mut rf = vec![0.0; p.n_residuals()];
        let mut rb = vec![0.0; p.n_residuals()];
        for i in (0..p.n()).step_by(5) {
            p.residuals(&mut dd, &seeded(&x, i), &mut r);
            let (mut xa, mut xb) = (x.clone(), x.clone());
            xa[i] += 1e-6;
            xb[i] -= 1e-6;
            p.residuals(&mut d, &xa, &mut rf);
            p.residuals(&mut d, &xb, &mut rb);
            for k in 0..r.len() {
                let fd = (rf[k] - rb[k]) / 2e-6;
                assert!(
                    (r[k].eps - fd).abs() < 1e-4 * (1.0 + fd.abs()),
                    "∂r{k}/∂x{i}: {} vs {fd}",
                    r[k].eps
                );
            }
        }
    }
}

/// Every amputee of Tables 1-2 (mass, height, the durations and prosthesis shares
/// the paper gives, 40 % and 1.76 s otherwise), through the pipeline with the
/// shipped example's settings.
#[test]
fn every_table_2_amputee_stands_up() {
    use sitstand_core::io::scenario::Scenario;
    use sitstand_core::outcome::Status;
    use sitstand_core::pipelines::run;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = root.join("examples/standing3d_amputee.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    for (name, mass, height, duration, share) in [
        ("a1", 90.0, 1.72, 2.64, 0.4),
        ("a2", 85.0, 1.79, 1.76, 0.4),
        ("a3", 80.0, 1.84, 1.76, 0.25),
        ("a4", 94.0, 1.70, 1.12, 0.52),
        ("a5", 77.0, 1.77, 1.76, 0.4),
    ] {
        // the scene describes the body once, in [subject]
        let text = src
            .replace("mass = 77.0", &format!("mass = {mass}"))
            .replace("height = 1.77", &format!("height = {height}"))
            .replace("amputee_a5", &format!("amputee_{name}"))
            .replace("horizon = 1.76", &format!("horizon = {duration}"))
            .replace(
                "prosthesis_share = 0.4",
                &format!("prosthesis_share = {share}"),
            );
        let sc = Scenario::parse(&text, &path).unwrap();
        let r = run(&sc).unwrap();
        // converged; the seatless start's centre of pressure behind the heel is a
        // physics warning (issue 19), not the solver's
        assert!(
            matches!(
                r.summary.status,
                Status::Converged | Status::ConvergedWithWarnings
            ),
            "{name}: {:?}",
            r.summary.message
        );
        let m = &r.summary.metrics;
        let closure = m["closure_between_collocation_points_m"].as_f64().unwrap();
        assert!(closure < 1e-12, "{name}: closure {closure}");
        let p = &m["prosthesis"];
        for end in ["weight_share_start", "weight_share_end"] {
            let s = p[end].as_f64().unwrap();
            assert!(
                (s - share).abs() < 0.01,
                "{name}: {end} {s} against {share}"
            );
        }
    }
}
