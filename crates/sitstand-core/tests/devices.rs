//! Every device of `sitstand_core::devices`, one case each (a device without one
//! fails `every_device_has_a_case`): the derivatives the SQP takes of seed 000's
//! problem holding it (objective, equalities, inequalities, through the problem's
//! dual numbers) against central finite differences; and the handle robot's
//! statics against virtual work.

mod common;
use common::*;
use sitstand_core::devices::{
    AnyDevice, DEVICES, Device, DeviceD, HandleRobot, Orthosis, PointMotion, VerticalLift, WallBar,
};
use sitstand_core::io::scenario::LiftGuide;
use sitstand_core::model::presets;
use sitstand_core::problems::device_sts::DeviceStsProblem;
use sitstand_core::solvers::autodiff::{self, D};
use sitstand_core::solvers::sqp::NlpProblem;
use sitstand_core::splines::BSpline;
use std::f64::consts::FRAC_PI_2;

/// The sitting grip's x of examples/device_d.toml's poses (m), where the lift's
/// guide stands (the pipeline reads it off the pose the same way).
fn grip_x() -> f64 {
    let p = problem(case("d").unwrap());
    let mut data = p.scratch::<f64>();
    p.dynamics_at(&mut data, &p.initial_guess(), 0.0).2[0]
}

/// The device of each name, placed where seed 000's person can hold it.
fn case(name: &str) -> Option<AnyDevice> {
    Some(match name {
        "d" => DeviceD::new([-1.2, 0.0], 12.0, 0.85, 6.0, 0.8)
            .unwrap()
            .into(),
        "vertical_lift" => VerticalLift {
            x: grip_x(),
            guide: LiftGuide::Exact,
        }
        .into(),
        "handle_robot" => HandleRobot {
            origin: [-0.5, 1.1],
            links: [0.285, 0.285],
        }
        .into(),
        "orthosis" => Orthosis::default().into(),
        // at the sitting grip's height, running 1 m forward of it
        "wall_bar" => WallBar {
            y: 0.81,
            x_min: -1.2,
            x_max: 0.2,
        }
        .into(),
        _ => return None,
    })
}

fn problem(device: AnyDevice) -> DeviceStsProblem {
    let model = presets::by_name("rakshit2017").unwrap().model;
    let d = std::f64::consts::PI / 180.0;
    let nq = model.nq;
    DeviceStsProblem {
        model,
        spline: BSpline::new(3, 8, 0.0, 4.0).unwrap(),
        grid: (0..9).map(|i| 0.5 * i as f64).collect(),
        sit: [FRAC_PI_2, 0.0, FRAC_PI_2, 3.7350045992678623],
        stand: [FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, 4.537856055185257],
        device,
        seat_y: 0.4,
        seat: None,
        support: None,
        q_min: [70.0 * d, -140.0 * d, -20.0 * d, 0.0, -150.0 * d],
        q_max: [120.0 * d, 0.0, 120.0 * d, 230.0 * d, 0.0],
        wrench_regularisation: 1e-3,
        knee_bound: Some(200.0),
        tau_max: [
            f64::INFINITY,
            150.0,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ],
        max_angle_step: f64::INFINITY,
        cost: DeviceStsProblem::default_cost(nq).unwrap(),
    }
}

/// `[f, ce, ci]` of the problem at `x`.
fn outputs<T: sitstand_core::Scalar>(p: &DeviceStsProblem, x: &[T]) -> Vec<T> {
    let (ne, ni) = (p.n_eq(), p.n_ineq());
    let mut ce = vec![T::c(0.0); ne];
    let mut ci = vec![T::c(0.0); ni];
    let mut data = p.scratch::<T>();
    let f = p.evaluate(&mut data, x, &mut ce, &mut ci);
    let mut out = vec![f];
    out.extend(ce);
    out.extend(ci);
    out
}

#[test]
fn every_device_has_a_case() {
    for (name, _) in DEVICES {
        let d = case(name).unwrap_or_else(|| panic!("no case for device `{name}`"));
        assert_eq!(d.name(), *name);
    }
}

#[test]
fn every_device_matches_finite_differences_through_the_problem() {
    let mut guides = DEVICES
        .iter()
        .map(|d| case(d.0).unwrap())
        .collect::<Vec<_>>();
    // the lift's guide imposed at the knots only: equalities instead of a solved angle
    guides.push(
        VerticalLift {
            x: grip_x(),
            guide: LiftGuide::Knots,
        }
        .into(),
    );
    let mut r = rng(12);
    for device in guides {
        let name = device.name();
        let p = problem(device);
        let n = p.n();
        let mut x = p.initial_guess();
        // a random point near the first guess: moving angles, a wrench and a knee force
        for (i, v) in x.iter_mut().enumerate() {
            *v += if i < p.wrench_offset() {
                uniform(&mut r, -0.05, 0.05)
            } else {
                uniform(&mut r, -40.0, 40.0)
            };
        }
        let m = 1 + p.n_eq() + p.n_ineq();
        let mut zd = vec![D::from(0.0); n];
        let mut out = vec![D::from(0.0); m];
        let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * n]);
        autodiff::jacobian(&x, &mut zd, &mut out, &mut val, &mut jac, |z, o| {
            o.copy_from_slice(&outputs(&p, z))
        });
        assert_close(&val, &outputs(&p, &x), 1e-12, name);
        for j in 0..n {
            let h = 1e-6 * (1.0 + x[j].abs());
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (outputs(&p, &xp), outputs(&p, &xm));
            for i in 0..m {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let ad = jac[i * n + j];
                let scale = 1.0 + val[i].abs().max(1.0) * 1e-3 + ad.abs();
                assert!(
                    (fd - ad).abs() < 1e-5 * scale,
                    "{name}: d out[{i}] / d x[{j}]: dual {ad}, finite differences {fd}"
                );
            }
        }
    }
}

#[test]
fn the_handle_robot_holds_the_handle_by_virtual_work() {
    let robot = HandleRobot {
        origin: [0.1, 1.1],
        links: [0.285, 0.285],
    };
    let [l1, l2] = robot.links;
    // the handle in the world from the arm's angles (the arm's base at l₁ + l₂ below the origin)
    let fk = |t: [f64; 2]| {
        let (a, b) = (
            l1 * t[0].sin() + l2 * (t[0] + t[1]).sin(),
            l1 * t[0].cos() + l2 * (t[0] + t[1]).cos(),
        );
        [robot.origin[0] + a, robot.origin[1] - l1 - l2 + b]
    };
    let mut r = rng(3);
    for _ in 0..20 {
        let t = [uniform(&mut r, 0.1, 0.8), uniform(&mut r, 0.2, 1.5)];
        let w = [
            uniform(&mut r, -100.0, 100.0),
            uniform(&mut r, -100.0, 100.0),
            uniform(&mut r, -10.0, 10.0),
        ];
        let path = PointMotion {
            p: fk(t),
            v: [0.0; 2],
            a: [0.0; 2],
        };
        let act = robot.actuator_wrenches(&path, w);
        assert!(act.closure == 0.0);
        for i in 0..2 {
            assert!((act.joints[i].q - t[i]).abs() < 1e-9, "inverse kinematics");
            // τᵢ δθᵢ = F·δp − T_c δφ, the handle turning clockwise with each angle
            let h = 1e-6;
            let (mut tp, mut tm) = (t, t);
            tp[i] += h;
            tm[i] -= h;
            let (pp, pm) = (fk(tp), fk(tm));
            let dp = [(pp[0] - pm[0]) / (2.0 * h), (pp[1] - pm[1]) / (2.0 * h)];
            let tau = w[0] * dp[0] + w[1] * dp[1] - w[2];
            assert!(
                (act.joints[i].force - tau).abs() < 1e-6 * (1.0 + tau.abs()),
                "τ{}: {} vs {tau}",
                i + 1,
                act.joints[i].force
            );
        }
    }
}
