//! Seed 000 (Rakshit & Akella): the open-chain torque formula (eq. 4), the
//! reaction-force formulas (eqs. 5-8) and the closed-chain torque (eq. 10), against
//! RNEA and free-body Newton-Euler balances.

mod common;
use common::*;
use sitstand_core::dynamics::{self, Data, ExternalForce};
use sitstand_core::model::{Model, presets};

const G: f64 = 9.81;

struct Chain {
    m: Vec<f64>,
    i: Vec<f64>,
    r: Vec<f64>,
    l: Vec<f64>,
}

fn chain(model: &Model) -> Chain {
    let b = &model.bodies;
    Chain {
        m: b.iter().map(|b| b.mass).collect(),
        i: b.iter().map(|b| b.inertia).collect(),
        r: b.iter().map(|b| b.com[0]).collect(),
        l: b.iter().map(|b| b.length).collect(),
    }
}

/// Absolute angles, rates and accelerations from relative coordinates.
fn absolute(q: &[f64]) -> Vec<f64> {
    q.iter()
        .scan(0.0, |s, x| {
            *s += x;
            Some(*s)
        })
        .collect()
}

/// Eq. 4 of seed 000 as printed (0-based indices), the torque at joint i.
fn eq4(c: &Chain, th: &[f64], thd: &[f64], thdd: &[f64]) -> Vec<f64> {
    let n = th.len();
    let mut tau = vec![0.0; n + 1];
    for i in (0..n).rev() {
        let mut t = c.i[i] * thdd[i];
        let mut own = c.r[i] * c.r[i] * thdd[i];
        for k in 0..i {
            own += c.r[i]
                * c.l[k]
                * ((th[i] - th[k]).sin() * thd[k].powi(2) + (th[i] - th[k]).cos() * thdd[k]);
        }
        t += c.m[i] * own;
        for j in i + 1..n {
            let mut s = 0.0;
            for k in 0..j {
                s += c.l[i]
                    * c.l[k]
                    * ((th[i] - th[k]).sin() * thd[k].powi(2) + (th[i] - th[k]).cos() * thdd[k]);
            }
            s += c.r[j]
                * c.l[i]
                * ((th[j] - th[i]).cos() * thdd[j] - (th[j] - th[i]).sin() * thd[j].powi(2));
            t += c.m[j] * s;
        }
        let beyond: f64 = c.m[i + 1..].iter().sum();
        t += (c.m[i] * c.r[i] + c.l[i] * beyond) * G * th[i].cos() + tau[i + 1];
        tau[i] = t;
    }
    tau.truncate(n);
    tau
}

/// Eqs. 5-6 as printed: m_i times the acceleration of link i's centre of mass, plus m_i g.
fn eq56(c: &Chain, i: usize, th: &[f64], thd: &[f64], thdd: &[f64]) -> [f64; 2] {
    let mut ax = 0.0;
    let mut ay = 0.0;
    for j in 0..i {
        ax -= c.l[j] * (th[j].cos() * thd[j].powi(2) + th[j].sin() * thdd[j]);
        ay += c.l[j] * (-th[j].sin() * thd[j].powi(2) + th[j].cos() * thdd[j]);
    }
    ax -= c.r[i] * (th[i].cos() * thd[i].powi(2) + th[i].sin() * thdd[i]);
    ay += c.r[i] * (-th[i].sin() * thd[i].powi(2) + th[i].cos() * thdd[i]);
    [c.m[i] * ax, c.m[i] * (ay + G)]
}

/// Eq. 8 for joints j < i (the joint with the constraint), with the gravity sum
/// over p > j either as printed (including p = i) or excluding p = i.
fn eq8(
    c: &Chain,
    (i, j): (usize, usize),
    (th, thd, thdd): (&[f64], &[f64], &[f64]),
    tau_next: f64,
    printed: bool,
) -> f64 {
    let n = th.len();
    let f = eq56(c, i, th, thd, thdd);
    let mut t = c.i[j] * thdd[j];
    let mut own = c.r[j] * c.r[j] * thdd[j];
    for k in 0..j {
        own += c.r[j]
            * c.l[k]
            * ((th[j] - th[k]).sin() * thd[k].powi(2) + (th[j] - th[k]).cos() * thdd[k]);
    }
    t += c.m[j] * own;
    for p in (j + 1..n).filter(|&p| p != i) {
        let mut s = 0.0;
        for k in 0..p {
            s += c.l[j]
                * c.l[k]
                * ((th[j] - th[k]).sin() * thd[k].powi(2) + (th[j] - th[k]).cos() * thdd[k]);
        }
        s += c.r[p]
            * c.l[j]
            * ((th[p] - th[j]).cos() * thdd[p] - (th[p] - th[j]).sin() * thd[p].powi(2));
        t += c.m[p] * s;
    }
    let beyond: f64 = (j + 1..n)
        .filter(|&p| printed || p != i)
        .map(|p| c.m[p])
        .sum();
    t += (c.m[j] * c.r[j] + c.l[j] * beyond) * G * th[j].cos();
    t += f[1] * c.l[j] * th[j].cos() - f[0] * c.l[j] * th[j].sin() + tau_next;
    t
}

fn random_state(r: &mut rand_chacha::ChaCha8Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (
        vec(r, 5, -2.5, 2.5),
        vec(r, 5, -3.0, 3.0),
        vec(r, 5, -10.0, 10.0),
    )
}

#[test]
fn eq4_open_chain_torques_equal_rnea() {
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let c = chain(model);
    let mut data = Data::new(model);
    let mut r = rng(4);
    for _ in 0..30 {
        let (q, qd, qdd) = random_state(&mut r);
        let tau = dynamics::rnea(model, &mut data, &q, &qd, &qdd).to_vec();
        let want = eq4(&c, &absolute(&q), &absolute(&qd), &absolute(&qdd));
        assert_close(&tau, &want, 1e-10, "eq. 4");
    }
}

#[test]
fn joint_reactions_balance_every_link_beyond_the_joint() {
    // Free-body Newton-Euler: the force a joint transmits equals Σ m (a_c + g ŷ)
    // over every link beyond it, minus the external forces on them.
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let mut data = Data::new(model);
    let mut r = rng(5);
    for _ in 0..20 {
        let (q, qd, qdd) = random_state(&mut r);
        let hand = ExternalForce {
            body: 4,
            point: [model.bodies[4].length, 0.0],
            force: [uniform(&mut r, -50.0, 50.0), uniform(&mut r, -50.0, 50.0)],
            moment: 3.0,
        };
        dynamics::rnea_with_fext(model, &mut data, &q, &qd, &qdd, &[hand]);
        for i in 0..5 {
            let w = dynamics::joint_wrench(model, &data, i);
            let mut want = [-hand.force[0], -hand.force[1]];
            for j in i..5 {
                let a = dynamics::point_acceleration(&data, j, model.bodies[j].com);
                want[0] += model.bodies[j].mass * a[0];
                want[1] += model.bodies[j].mass * (a[1] + G);
            }
            assert_close(&[w.fx, w.fy], &want, 1e-10, "reaction");
            // for a revolute joint the moment about the joint centre is the joint torque
            assert!(rel_err(w.moment, data.tau[i]) < 1e-10);
        }
    }
}

#[test]
fn eqs_5_6_give_the_net_force_on_link_i_not_the_joint_reaction() {
    // As printed, eqs. 5-6 count only link i's own inertia: they equal the joint
    // reaction at joint i minus the reaction at joint i+1 (the net constraint force
    // on link i), and the joint reaction itself only for the last link.
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let c = chain(model);
    let mut data = Data::new(model);
    let mut r = rng(6);
    for _ in 0..20 {
        let (q, qd, qdd) = random_state(&mut r);
        dynamics::rnea(model, &mut data, &q, &qd, &qdd);
        let (th, thd, thdd) = (absolute(&q), absolute(&qd), absolute(&qdd));
        for i in 0..5 {
            let f = eq56(&c, i, &th, &thd, &thdd);
            let here = dynamics::joint_wrench(model, &data, i);
            let next = if i < 4 {
                dynamics::joint_wrench(model, &data, i + 1)
            } else {
                dynamics::JointWrench {
                    fx: 0.0,
                    fy: 0.0,
                    moment: 0.0,
                }
            };
            assert_close(
                &f,
                &[here.fx - next.fx, here.fy - next.fy],
                1e-10,
                "eqs. 5-6 = net force on link i",
            );
            if i < 4 {
                assert!(
                    (f[1] - here.fy).abs() > 1.0,
                    "eqs. 5-6 would equal the reaction at joint {i}"
                );
            }
        }
    }
}

#[test]
fn eq7_and_eq8_recover_eq4_once_the_double_counted_weight_is_removed() {
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let c = chain(model);
    let mut data = Data::new(model);
    let mut r = rng(7);
    let i = 1; // the knee: the joint of the injured-knee case
    for _ in 0..20 {
        let (q, qd, qdd) = random_state(&mut r);
        let tau = dynamics::rnea(model, &mut data, &q, &qd, &qdd).to_vec();
        let (th, thd, thdd) = (absolute(&q), absolute(&qd), absolute(&qdd));
        // eq. 7 at joint i
        let f = eq56(&c, i, &th, &thd, &thdd);
        let mut t7 = c.i[i] * thdd[i]
            + c.m[i + 1..].iter().sum::<f64>() * G * c.l[i] * th[i].cos()
            + f[1] * c.r[i] * th[i].cos()
            - f[0] * c.r[i] * th[i].sin()
            + tau[i + 1];
        for j in i + 1..5 {
            let mut s = 0.0;
            for k in 0..j {
                s += c.l[i]
                    * c.l[k]
                    * ((th[i] - th[k]).sin() * thd[k].powi(2) + (th[i] - th[k]).cos() * thdd[k]);
            }
            s += c.r[j]
                * c.l[i]
                * ((th[j] - th[i]).cos() * thdd[j] - (th[j] - th[i]).sin() * thd[j].powi(2));
            t7 += c.m[j] * s;
        }
        assert!(rel_err(t7, tau[i]) < 1e-10, "eq. 7: {t7} vs {}", tau[i]);
        // eq. 8 at joint 0 < i
        let fixed = eq8(&c, (i, 0), (&th, &thd, &thdd), tau[1], false);
        assert!(
            rel_err(fixed, tau[0]) < 1e-10,
            "eq. 8 corrected: {fixed} vs {}",
            tau[0]
        );
        let printed = eq8(&c, (i, 0), (&th, &thd, &thdd), tau[1], true);
        let extra = c.m[i] * G * c.l[0] * th[0].cos();
        assert!(
            rel_err(printed - extra, tau[0]) < 1e-10,
            "eq. 8 as printed counts m_i g l_j c_j twice"
        );
    }
}

#[test]
fn eq10_closed_chain_torque_is_the_tip_force_the_chain_applies() {
    // Eq. 10: τ_j = τ_j⁽⁴⁾ + F_y l_j c_j − F_x l_j s_j summed down the chain, i.e.
    // τ = τ⁽⁴⁾ + Jᵀ F with F the force the chain exerts on the closing joint;
    // the world pushes the chain with −F.
    let human = presets::by_name("rakshit2017").unwrap();
    let model = &human.model;
    let c = chain(model);
    let mut data = Data::new(model);
    let mut r = rng(8);
    for _ in 0..20 {
        let (q, qd, qdd) = random_state(&mut r);
        let f = [
            uniform(&mut r, -300.0, 300.0),
            uniform(&mut r, -300.0, 300.0),
        ];
        let tip = ExternalForce {
            body: 4,
            point: [model.bodies[4].length, 0.0],
            force: [-f[0], -f[1]],
            moment: 0.0,
        };
        let tau = dynamics::rnea_with_fext(model, &mut data, &q, &qd, &qdd, &[tip]).to_vec();
        let (th, thd, thdd) = (absolute(&q), absolute(&qd), absolute(&qdd));
        let t4 = eq4(&c, &th, &thd, &thdd);
        let mut want = vec![0.0; 5];
        let mut acc = 0.0;
        for j in (0..5).rev() {
            acc += f[1] * c.l[j] * th[j].cos() - f[0] * c.l[j] * th[j].sin();
            want[j] = t4[j] + acc;
        }
        assert_close(&tau, &want, 1e-10, "eq. 10");
    }
}
