//! Devices held by either method (issue 27, "one scene, any method"): every
//! device's `hold` rows (what a freely moving person holding it must keep)
//! against central finite differences and closed forms; a held device in seed
//! 003's DDP problem (its constraint Jacobian through the problem, a solve
//! holding the wall bar and its force balance); and the same wall bar in seed
//! 000's direct B-spline problem (devices from their own keys: device_keys.rs).

mod common;
use common::*;
use sitstand_core::devices::handle_robot::{HOLD_MARGIN, ROBOT_THETA_MAX, robot_arm_ik};
use sitstand_core::devices::{
    self, Actuation, AnyDevice, Closure, DEVICES, Device, DeviceD, HOLD_BAND, HandleRobot,
    Orthosis, PointMotion, VerticalLift, WallBar,
};
use sitstand_core::dynamics::{self, Data, ExternalForce};
use sitstand_core::io::scenario::{DirectSpec, LiftGuide, Scenario};
use sitstand_core::methods::ddp::{self, Setup};
use sitstand_core::model::Model;
use sitstand_core::problems::device_sts::DeviceStsProblem;
use sitstand_core::problems::sts::{HeldDevice, RobotWorkspace, StsProblem};
use sitstand_core::solvers::autodiff::{self, D};
use sitstand_core::solvers::ddp::{Ddp, DdpStatus, OptimalControlProblem};
use sitstand_core::solvers::sqp::{NlpProblem, Sqp, SqpSettings};
use sitstand_core::splines::BSpline;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    Scenario::load(&p).unwrap()
}

/// examples/ddp_moderate_assist_a.toml as `methods::ddp::setup` builds it
/// (six-body person with arms, the assist at the hands), and the sitting hand.
fn moderate_assist() -> (Scenario, Setup, [f64; 2]) {
    let sc = scenario("ddp_moderate_assist_a");
    let st = ddp::setup(&sc).unwrap();
    let a = st.problem.assist.clone().unwrap();
    let mut data = Data::new(&st.problem.model);
    dynamics::forward_kinematics(&st.problem.model, &mut data, &st.q0);
    let hand = dynamics::point_position(&data, a.body, a.point);
    (sc, st, hand)
}

/// The seated start of `st` with the arm reaching to `reach` (m) from the
/// shoulder, elbow bent (its relative angle in (−π, 0)): the two-link inverse
/// kinematics of upper arm and forearm, checked by forward kinematics.
fn reaching_start(st: &Setup, reach: [f64; 2]) -> (Vec<f64>, [f64; 2]) {
    let m = &st.problem.model;
    let (ua, fa) = (m.body("upper_arm").unwrap(), m.body("forearm").unwrap());
    let (l4, l5) = (m.bodies[ua].length, m.bodies[fa].length);
    let mut q = st.q0.clone();
    let mut data = Data::new(m);
    dynamics::forward_kinematics(m, &mut data, &q);
    let s = dynamics::point_position(&data, ua, [0.0, 0.0]);
    let d2 = reach[0] * reach[0] + reach[1] * reach[1];
    let elbow = -((d2 - l4 * l4 - l5 * l5) / (2.0 * l4 * l5)).acos();
    let arm = reach[1].atan2(reach[0]) - (l5 * elbow.sin()).atan2(l4 + l5 * elbow.cos());
    let trunk: f64 = q[..3].iter().sum();
    q[3] = (arm - trunk).rem_euclid(2.0 * std::f64::consts::PI);
    q[4] = elbow;
    dynamics::forward_kinematics(m, &mut data, &q);
    let hand = dynamics::point_position(&data, fa, [l5, 0.0]);
    assert!((hand[0] - s[0] - reach[0]).abs() < 1e-12 && (hand[1] - s[1] - reach[1]).abs() < 1e-12);
    (q, hand)
}

/// Every device, placed about the sitting hand `grip` of the six-body person.
fn case(name: &str, grip: [f64; 2]) -> AnyDevice {
    match name {
        "d" => DeviceD::new([grip[0] - 0.8, 0.0], 12.0, 0.85, 6.0, 0.8)
            .unwrap()
            .into(),
        "vertical_lift" => VerticalLift {
            x: grip[0],
            guide: LiftGuide::Exact,
        }
        .into(),
        // the arm's base 0.25 m in front of the hand and level with it
        "handle_robot" => HandleRobot::from_base([grip[0] - 0.25, grip[1]], [0.285, 0.285]).into(),
        "orthosis" => Orthosis::default().into(),
        "wall_bar" => WallBar {
            y: grip[1],
            x_min: grip[0] - 0.3,
            x_max: grip[0] + 0.3,
        }
        .into(),
        other => panic!("no case for device `{other}`"),
    }
}

/// Random points where the device's rows are smooth: the handle robot's inside
/// its reach (its elbow neither straight nor folded), the others about the grip.
fn random_point(r: &mut rand_chacha::ChaCha8Rng, d: &AnyDevice, grip: [f64; 2]) -> [f64; 2] {
    match d {
        AnyDevice::HandleRobot(h) => {
            let b = h.base();
            let (rad, ang) = (uniform(r, 0.1, 0.5), uniform(r, -1.2, 1.2));
            [b[0] + rad * ang.sin(), b[1] + rad * ang.cos()]
        }
        _ => [
            grip[0] + uniform(r, -0.4, 0.4),
            grip[1] + uniform(r, -0.4, 0.4),
        ],
    }
}

/// A device written only for the default `hold`: two path rows and two knot
/// equalities (no device of the library keeps the default with knot rows).
#[derive(Clone, Debug)]
struct Knotted;

impl Device for Knotted {
    fn name(&self) -> &'static str {
        "knotted"
    }
    fn n_path(&self) -> usize {
        2
    }
    fn path<T: sitstand_core::Scalar>(&self, p: [T; 2], closure: T, out: &mut [T]) {
        out[0] = p[0] * p[1] - 0.3 + closure;
        out[1] = p[1].sin() + closure * 2.0;
    }
    fn n_knot(&self) -> usize {
        2
    }
    fn knot<T: sitstand_core::Scalar>(&self, p: [T; 2], out: &mut [T]) {
        out[0] = p[0] - 0.5;
        out[1] = p[0] * p[0] + p[1] - 1.0;
    }
    fn actuator_wrenches(&self, _: &PointMotion, _: [f64; 3]) -> Actuation {
        Actuation::default()
    }
}

/// The rows of `hold` at `p`, checked to fill exactly `n_hold` entries.
fn hold_rows<Dv: Device>(d: &Dv, p: [f64; 2]) -> Vec<f64> {
    let n = d.n_hold();
    let mut out = vec![f64::NAN; n + 1];
    out[n] = 12345.0;
    d.hold(p, &mut out[..n]);
    assert_eq!(out[n], 12345.0, "{}: wrote past n_hold", d.name());
    out.truncate(n);
    assert!(out.iter().all(|v| v.is_finite()), "{}: {out:?}", d.name());
    out
}

/// `hold`'s Jacobian in `p` by dual numbers against central differences.
fn check_hold_jacobian<Dv: Device>(d: &Dv, p: [f64; 2]) -> f64 {
    let n = d.n_hold();
    let mut zd = vec![D::from(0.0); 2];
    let mut out = vec![D::from(0.0); n];
    let (mut val, mut jac) = (vec![0.0; n], vec![0.0; 2 * n]);
    autodiff::jacobian(&p, &mut zd, &mut out, &mut val, &mut jac, |z, o| {
        d.hold([z[0], z[1]], o)
    });
    assert_close(&val, &hold_rows(d, p), 1e-14, d.name());
    let mut worst = 0.0f64;
    for j in 0..2 {
        let h = 1e-6;
        let (mut pp, mut pm) = (p, p);
        pp[j] += h;
        pm[j] -= h;
        let (fp, fm) = (hold_rows(d, pp), hold_rows(d, pm));
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let e = (jac[i * 2 + j] - fd).abs() / fd.abs().max(1.0);
            assert!(
                e < 1e-7,
                "{}: ∂hold[{i}]/∂p[{j}] at {p:?}: dual {} vs fd {fd}",
                d.name(),
                jac[i * 2 + j]
            );
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn every_devices_hold_rows_match_finite_differences() {
    let grip = [-0.5, 0.5];
    let mut r = rng(27);
    for (name, _) in DEVICES {
        let d = case(name, grip);
        assert_eq!(d.name(), *name);
        let mut worst = 0.0f64;
        for _ in 0..25 {
            let p = random_point(&mut r, &d, grip);
            if d.n_hold() > 0 {
                worst = worst.max(check_hold_jacobian(&d, p));
            }
        }
        println!(
            "{name}: {} hold rows, worst relative error {worst:.1e}",
            d.n_hold()
        );
    }
    for _ in 0..25 {
        let p = [uniform(&mut r, -1.0, 1.0), uniform(&mut r, -1.0, 1.0)];
        check_hold_jacobian(&Knotted, p);
    }
}

#[test]
fn hold_rows_say_what_each_device_holds() {
    let grip = [-0.5, 0.5];
    let mut r = rng(3);
    // the default: the path with no closure residual, each knot equality a band
    let p: [f64; 2] = [0.3, -0.7];
    let k = [p[0] - 0.5, p[0] * p[0] + p[1] - 1.0];
    let want = [
        p[0] * p[1] - 0.3,
        p[1].sin(),
        k[0] - HOLD_BAND,
        -k[0] - HOLD_BAND,
        k[1] - HOLD_BAND,
        -k[1] - HOLD_BAND,
    ];
    assert_close(&hold_rows(&Knotted, p), &want, 1e-15, "default hold");
    for guide in [LiftGuide::Exact, LiftGuide::Knots] {
        let lift = VerticalLift { x: -0.4, guide };
        // the guide whatever its mode: |p_x − x| ≤ 1 mm
        for (x, inside) in [(-0.4005, true), (-0.3985, false), (-0.4015, false)] {
            let g = hold_rows(&lift, [x, 0.9]);
            assert_eq!(
                g.iter().all(|v| *v <= 0.0),
                inside,
                "lift {guide:?} at x {x}"
            );
        }
    }
    let dd = DeviceD::new([-1.2, 0.1], 12.0, 0.85, 6.0, 0.8).unwrap();
    for _ in 0..50 {
        let q = [uniform(&mut r, -3.0, 1.0), uniform(&mut r, -1.5, 1.5)];
        let dist = ((q[0] + 1.2).powi(2) + (q[1] - 0.1).powi(2)).sqrt();
        let g = hold_rows(&dd, q);
        assert_close(&g, &[0.8 - dist, dist - 1.65], 1e-14, "device D's annulus");
    }
    // the handle robot: inside its joint ranges (less the margin) exactly where
    // its inverse kinematics says so
    let robot = HandleRobot::from_base([-0.75, 0.48], [0.285, 0.285]);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..400 {
        let q = random_point(&mut r, &robot.clone().into(), grip);
        let [x, y] = robot.robot_frame(q);
        let (t1, t2) = robot_arm_ik(x, y, 0.285, 0.285).unwrap();
        let m = HOLD_MARGIN;
        let ok = t1 > m && t1 < ROBOT_THETA_MAX[0] - m && t2 > m && t2 < ROBOT_THETA_MAX[1] - m;
        let g = hold_rows(&robot, q);
        assert_eq!(g.iter().all(|v| *v < 0.0), ok, "robot at {q:?}: {g:?}");
        if ok { inside += 1 } else { outside += 1 }
    }
    assert!(
        inside > 20 && outside > 20,
        "{inside} inside, {outside} outside"
    );
    let bar = WallBar {
        y: 0.5,
        x_min: -0.8,
        x_max: -0.2,
    };
    for (q, on) in [
        ([-0.5, 0.5009], true),
        ([-0.5, 0.5011], false),
        ([-0.81, 0.5], false),
        ([-0.19, 0.5], false),
    ] {
        assert_eq!(
            hold_rows(&bar, q).iter().all(|v| *v <= 0.0),
            on,
            "wall bar at {q:?}"
        );
    }
    assert_eq!(Orthosis::default().n_hold(), 0);
}

#[test]
fn wrench_bounds_follow_the_closure() {
    let inf = f64::INFINITY;
    for (name, _) in DEVICES {
        let d = case(name, [-0.5, 0.5]);
        let (lo, hi) = d.wrench_bounds();
        match d.closure() {
            Closure::Weld => assert_eq!((lo, hi), ([-inf; 3], [inf; 3]), "{name}"),
            Closure::Pin => assert_eq!((lo[2], hi[2]), (0.0, 0.0), "{name}: a pin bears no moment"),
        }
    }
    // the orthosis: a pinned crutch that only pushes
    let o = Orthosis::default();
    assert_eq!(o.wrench_bounds(), ([-inf, 0.0, 0.0], [inf, inf, 0.0]));
    let model = sitstand_core::model::presets::by_name("narvaez2017")
        .unwrap()
        .model;
    assert_eq!(o.attachment(&model).closure, Closure::Pin);
}

/// The example's problem holding `device` in place of its assist (W6 as the
/// example's, the robot's box dropped: the device says what the hand holds).
fn holding(st: &Setup, device: AnyDevice) -> StsProblem {
    let mut p = st.problem.clone();
    let w6 = p.assist.as_ref().unwrap().weights;
    p.workspace = None;
    let held = HeldDevice::new(device, &p.model);
    p.hold_device(held, w6);
    p.build_cost().unwrap();
    p
}

/// `g(x)` of the problem at knot `k` in `f64`.
fn constraints_at(p: &StsProblem, k: usize, x: &[f64]) -> Vec<f64> {
    let mut s = p.scratch::<f64>();
    let mut g = vec![0.0; p.constraint_dim()];
    p.constraints(&mut s, k, x, &mut g);
    g
}

#[test]
fn ddp_constraint_jacobian_with_a_held_device_matches_finite_differences() {
    let (_, st, grip) = moderate_assist();
    // the rows without a device: the hard joint and speed limits (the robot's
    // box is dropped with its assist)
    let mut bare = st.problem.clone();
    bare.workspace = None;
    bare.build_cost().unwrap();
    let base = bare.constraint_dim();
    let (nx, nu) = (st.problem.state_dim(), st.problem.control_dim());
    let n = st.problem.nq();
    let mut r = rng(2027);
    for (name, _) in DEVICES {
        let p = holding(&st, case(name, grip));
        let dev = &p.design.held.as_ref().unwrap().device;
        assert_eq!(p.constraint_dim(), base + dev.n_hold(), "{name}");
        assert_eq!(
            (p.state_dim(), p.control_dim()),
            (nx, nu),
            "{name}: the wrench is the assist's"
        );
        let nr = p.running_dim();
        let ng = p.constraint_dim();
        let mut worst = 0.0f64;
        for k in [1, 40, 97] {
            let mut x = st.x0.clone();
            for (i, v) in x.iter_mut().enumerate() {
                *v += match i / n {
                    0 => uniform(&mut r, -0.08, 0.08),
                    1 => uniform(&mut r, -0.5, 0.5),
                    _ => uniform(&mut r, -5.0, 5.0),
                };
            }
            let u: Vec<f64> = st.u0[..nu]
                .iter()
                .map(|v| v + uniform(&mut r, -20.0, 20.0))
                .collect();
            // the held rows are the last ones: the device's hold at the hand
            let g = constraints_at(&p, k, &x);
            let h = p.design.held.as_ref().unwrap();
            let mut data = Data::new(&p.model);
            dynamics::forward_kinematics(&p.model, &mut data, &x[..n]);
            let hand = dynamics::point_position(&data, h.body, h.point);
            assert_close(&g[base..], &hold_rows(dev, hand), 1e-14, name);
            // the solver's hook: the exact-dynamics dual pass, constraints included
            let z: Vec<f64> = x.iter().chain(&u).copied().collect();
            let m = nx + nr + ng;
            let (mut val, mut jac) = (vec![0.0; m], vec![0.0; m * z.len()]);
            let mut s = p.scratch::<D>();
            assert!(
                p.knot_derivatives(&mut s, k, &z, &mut val, &mut jac),
                "{name}: hook declined"
            );
            assert_close(&val[nx + nr..], &g, 1e-12, name);
            for j in 0..z.len() {
                let step = 1e-6 * (1.0 + z[j].abs());
                let (mut gp, mut gm) = (g.clone(), g.clone());
                if j < nx {
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[j] += step;
                    xm[j] -= step;
                    gp = constraints_at(&p, k, &xp);
                    gm = constraints_at(&p, k, &xm);
                }
                for i in 0..ng {
                    let fd = (gp[i] - gm[i]) / (2.0 * step);
                    let dual = jac[(nx + nr + i) * z.len() + j];
                    let e = (dual - fd).abs() / fd.abs().max(1.0);
                    assert!(
                        e < 1e-6,
                        "{name}: ∂g[{i}]/∂z[{j}] at knot {k}: {dual} vs fd {fd}"
                    );
                    if i >= base {
                        worst = worst.max(e);
                    }
                }
            }
        }
        println!(
            "{name}: {} held rows, worst relative error of their Jacobian {worst:.1e}",
            dev.n_hold()
        );
    }
}

#[test]
fn a_held_handle_robot_imposes_the_codesign_rows_to_the_bit() {
    let (_, st, grip) = moderate_assist();
    let robot = HandleRobot::from_base([grip[0] - 0.25, grip[1]], [0.285, 0.285]);
    let held = holding(&st, robot.clone().into());
    // today's path: the robot's workspace as a (held) design part
    let mut designed = st.problem.clone();
    designed.workspace = None;
    let a = designed.assist.clone().unwrap();
    designed.design.robot = Some(RobotWorkspace {
        body: a.body,
        point: a.point,
        robot,
        margin: HOLD_MARGIN,
    });
    designed.build_cost().unwrap();
    assert_eq!(designed.constraint_dim(), held.constraint_dim());
    let mut r = rng(5);
    for k in [1, 75, 150] {
        let x: Vec<f64> = st
            .x0
            .iter()
            .map(|v| v + uniform(&mut r, -0.1, 0.1))
            .collect();
        let (gd, gh) = (
            constraints_at(&designed, k, &x),
            constraints_at(&held, k, &x),
        );
        let bits = |g: &[f64]| g.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&gd), bits(&gh), "knot {k}");
    }
}

/// The ground's vertical force on the person (N) and the centre of mass's
/// vertical acceleration (m/s²) at state `x` under control `u`: the forward
/// dynamics with the device's wrench, then the inverse dynamics' root force.
fn ground_and_com_acceleration(p: &StsProblem, x: &[f64], u: &[f64]) -> (f64, f64) {
    let n = p.nq();
    let a = p.assist.as_ref().unwrap();
    let f = ExternalForce {
        body: a.body,
        point: a.point,
        force: [u[n], u[n + 1]],
        moment: u[n + 2],
    };
    let (q, v) = (&x[..n], &x[n..2 * n]);
    let mut data = Data::new(&p.model);
    let qdd = dynamics::forward_dynamics(&p.model, &mut data, q, v, &u[..n], &[f])
        .unwrap()
        .to_vec();
    dynamics::rnea_with_fext(&p.model, &mut data, q, v, &qdd, &[f]);
    let ground = dynamics::ground_reaction(&p.model, &data).fy;
    // the CoM's acceleration from the bodies' own, an independent sum
    dynamics::update_kinematics(&p.model, &mut data, q, v, &qdd);
    let acc: f64 = p
        .model
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| b.mass * dynamics::point_acceleration(&data, i, b.com)[1])
        .sum::<f64>()
        / p.model.total_mass();
    (ground, acc)
}

#[test]
fn ddp_rises_holding_the_wall_bar() {
    let (sc, mut st, _) = moderate_assist();
    // the example's hands rest at knee height (0.50 m above the ankle), which
    // no upright stance reaches (the hanging hand is at 0.76 m): here the
    // person sits reaching 0.3 m forward at the seated shoulder's height, to a
    // rail some 0.9 m above the floor, a grab bar's
    let (q0, grip) = reaching_start(&st, [-0.3, 0.0]);
    st.q0 = q0;
    st.x0 = st.problem.initial_state(&st.q0);
    let bar = WallBar {
        y: grip[1],
        x_min: grip[0] - 0.3,
        x_max: grip[0] + 0.3,
    };
    let p = holding(&st, bar.clone().into());
    let settings = ddp::settings(sc.ddp().unwrap());
    let tol = settings.constraint_tolerance;
    let sol = Ddp::new(&p, settings).solve(&st.x0, &p.initial_controls(&st.q0));
    println!(
        "status {:?}, {} iterations ({} outer), cost {:.6e}, violation {:.2e}, {:.2} s",
        sol.status,
        sol.iterations,
        sol.outer_iterations,
        sol.cost,
        sol.constraint_violation,
        sol.seconds
    );
    assert_eq!(sol.status, DdpStatus::Converged);
    let (nx, nu, n) = (p.state_dim(), p.control_dim(), p.nq());
    let h = p.design.held.as_ref().unwrap();
    let mut data = Data::new(&p.model);
    let (mut off_y, mut x_range) = (0.0f64, [f64::INFINITY, f64::NEG_INFINITY]);
    for k in 0..=p.knots {
        dynamics::forward_kinematics(&p.model, &mut data, &sol.state(k, nx)[..n]);
        let hand = dynamics::point_position(&data, h.body, h.point);
        off_y = off_y.max((hand[1] - bar.y).abs());
        x_range = [x_range[0].min(hand[0]), x_range[1].max(hand[0])];
    }
    println!(
        "hand off the rail by at most {off_y:.2e} m; along it from {:.3} to {:.3} m",
        x_range[0], x_range[1]
    );
    assert!(
        off_y <= HOLD_BAND + tol,
        "the hand left the rail by {off_y} m"
    );
    assert!(x_range[0] >= bar.x_min - tol && x_range[1] <= bar.x_max + tol);
    // Newton on the whole body at every knot, exactly: ground + rail − m g = m a_y
    let (m, g) = (p.model.total_mass(), p.model.gravity);
    for k in 0..p.knots {
        let (ground, acc) = ground_and_com_acceleration(&p, sol.state(k, nx), sol.control(k, nu));
        let rail = sol.control(k, nu)[n + 1];
        assert!(
            (ground + rail - m * g - m * acc).abs() < 1e-8 * m * g,
            "knot {k}"
        );
    }
    // at the last control knot the person stands, still slowing the rise: the
    // ground and the rail carry the weight to within that deceleration
    let k = p.knots - 1;
    let (ground, acc) = ground_and_com_acceleration(&p, sol.state(k, nx), sol.control(k, nu));
    let rail = sol.control(k, nu)[n + 1];
    let speed = sol.state(k, nx)[n..2 * n]
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    println!(
        "final knot: ground {ground:.2} N + rail {rail:.2} N = {:.2} N, m g = {:.2} N, m a_y = {:.2} N, |q̇| = {speed:.3} rad/s",
        ground + rail,
        m * g,
        m * acc
    );
    assert!((ground + rail - m * g).abs() < 0.1 * m * g);
    // the rail's actuation along the solution: its load is the control's wrench
    let acts = p.held_actuation(&sol.x, &sol.u).unwrap();
    assert_eq!(acts.len(), p.knots);
    let peak = acts
        .iter()
        .fold(0.0f64, |m, a| m.max(a.joints[0].force.abs()));
    println!(
        "the rail's peak vertical load {peak:.1} N ({:.0} % of the weight)",
        100.0 * peak / (m * g)
    );
    for (k, a) in acts.iter().enumerate() {
        assert_eq!(a.joints[0].force, sol.control(k, nu)[n + 1]);
        assert_eq!(a.moment, sol.control(k, nu)[n + 2]);
        assert!(
            a.closure <= HOLD_BAND + tol,
            "knot {k}: closure {}",
            a.closure
        );
    }
}

/// Seed 000's problem for examples/device_d.toml as `pipelines/device.rs`
/// builds it (grid, spline, joint ranges, seat), holding `device`.
fn direct_problem(spec: &DirectSpec, model: &Model, device: AnyDevice) -> DeviceStsProblem {
    let d = std::f64::consts::PI / 180.0;
    let arr4 = |v: &[f64]| [v[0], v[1], v[2], v[3]];
    let mut p = DeviceStsProblem {
        model: model.clone(),
        spline: BSpline::new(3, spec.control_points, 0.0, spec.duration).unwrap(),
        grid: (0..spec.grid_points)
            .map(|i| spec.duration * i as f64 / (spec.grid_points - 1) as f64)
            .collect(),
        sit: arr4(spec.sit.as_ref().unwrap()),
        stand: arr4(&spec.stand),
        device,
        seat_y: 0.0,
        seat: None,
        support: None,
        q_min: [70.0 * d, -140.0 * d, -20.0 * d, 0.0, -150.0 * d],
        q_max: [120.0 * d, 0.0, 120.0 * d, 230.0 * d, 0.0],
        wrench_regularisation: spec.wrench_regularisation,
        knee_bound: None,
        tau_max: [f64::INFINITY; 5],
        max_angle_step: spec.max_step,
        cost: DeviceStsProblem::default_cost(model.nq).unwrap(),
    };
    let mut data = p.scratch::<f64>();
    p.dynamics_at(&mut data, &p.initial_guess(), 0.0);
    let hip = dynamics::point_position(&data, 1, [p.model.bodies[1].length, 0.0]);
    p.seat_y = hip[1] - 0.01;
    p
}

/// The sitting grip of the problem's poses (m), as the pipeline reads it.
fn direct_grip(spec: &DirectSpec, model: &Model) -> [f64; 2] {
    let probe = direct_problem(
        spec,
        model,
        DeviceD::new([0.0, 0.0], 12.0, 0.85, 6.0, 0.8)
            .unwrap()
            .into(),
    );
    let mut data = probe.scratch::<f64>();
    probe.dynamics_at(&mut data, &probe.initial_guess(), 0.0).2
}

#[test]
fn the_direct_method_rises_along_the_wall_bar() {
    let sc = scenario("device_d");
    let (spec, model) = (sc.direct().unwrap(), &sc.human.model);
    let grip = direct_grip(spec, model);
    let l: Vec<f64> = model.bodies.iter().map(|b| b.length).collect();
    // the forearm stays horizontal here, so a rail at the sitting grip is out of
    // reach of the upright standing arm: the end pose says so
    let low = WallBar {
        y: grip[1],
        x_min: grip[0] - 0.3,
        x_max: grip[0] + 0.3,
    };
    let mut stand = direct_problem(spec, model, low.clone().into()).stand;
    let e = low.end_pose(model, &mut stand).unwrap_err();
    assert!(e.contains("cannot reach the wall bar"), "{e}");
    // the same rail is held standing with the trunk leant forward, the arm
    // reaching down to it: the least lean the arm allows (φ with the shoulder
    // (1 − margin) l₄ above the rail, legs straight), and a quarter degree more;
    // the hand then slides forward along the rail, so it runs 1 m ahead of the grip
    let shoulder = low.y + (1.0 - devices::wall_bar::REACH_MARGIN) * l[3];
    let lean = ((shoulder - l[0] - l[1]) / l[2]).acos() + 0.25f64.to_radians();
    let bar = WallBar {
        x_min: grip[0] - 1.0,
        ..low
    };
    let y = bar.y;
    let mut p = direct_problem(spec, model, bar.clone().into());
    p.stand[2] = std::f64::consts::FRAC_PI_2 + lean;
    bar.end_pose(model, &mut p.stand).unwrap();
    let settings = SqpSettings {
        max_iterations: spec.max_iterations,
        active_set_qp: true,
        structured_hessian: true,
        ..SqpSettings::default()
    };
    let sol = Sqp::new(&p, settings).solve(&p.initial_guess());
    println!(
        "rail at y = {y:.4} m, standing lean {:.2}°: status {:?}, {} iterations, objective {:.6e}",
        lean.to_degrees(),
        sol.status,
        sol.iterations,
        sol.objective
    );
    assert!(sol.status.is_solution(), "{:?}", sol.status);
    hand_stays_on_the_rail(&p, &sol.x, &bar);
    closure_rates_match_time_differences(&p, &sol.x);
    let mut data = p.scratch::<f64>();
    let mut ci = vec![0.0; p.n_ineq()];
    let mut ce = vec![0.0; p.n_eq()];
    p.constraints(&mut data, &sol.x, &mut ce, &mut ci);
    let worst = ci.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
    println!("largest inequality {worst:.2e}");
    assert!(worst <= 1e-6);
}

/// The direct solution `x` keeps the hand on `bar` at every grid point (the
/// closure solved exactly where the arm reaches) and between them (the reach
/// is imposed on the grid only), within the rail's ends.
fn hand_stays_on_the_rail(p: &DeviceStsProblem, x: &[f64], bar: &WallBar) {
    let (y, t_end) = (bar.y, *p.grid.last().unwrap());
    let mut data = p.scratch::<f64>();
    let (mut off, mut between, mut xs) = (0.0f64, 0.0f64, [f64::INFINITY, f64::NEG_INFINITY]);
    for &t in &p.grid {
        let (_, _, hand, _, reach) = p.dynamics_at(&mut data, x, t);
        assert!(
            reach <= 1e-6,
            "t {t}: the arm cannot reach the rail ({reach})"
        );
        off = off.max((hand[1] - y).abs());
        xs = [xs[0].min(hand[0]), xs[1].max(hand[0])];
    }
    for i in 0..=400 {
        let t = t_end * i as f64 / 400.0;
        let hand = p.dynamics_at(&mut data, x, t).2;
        between = between.max((hand[1] - y).abs());
    }
    println!(
        "hand off the rail by at most {off:.1e} m on the grid, {between:.1e} m between; along it from {:.3} to {:.3} m",
        xs[0], xs[1]
    );
    assert!(off < 1e-6, "the hand left the rail by {off} m");
    assert!(
        between < 1e-4,
        "the hand left the rail between the grid points by {between} m"
    );
    assert!(xs[0] >= bar.x_min - 1e-6 && xs[1] <= bar.x_max + 1e-6);
}

/// The closure's θ₄ along the direct solution `x` and its rates: θ̇₄, θ̈₄
/// against central differences in time.
fn closure_rates_match_time_differences(p: &DeviceStsProblem, x: &[f64]) {
    let h = 1e-5;
    for t in [0.4, 1.3, 2.0, 2.9, 3.6] {
        let th = |t: f64| p.absolute(x, t);
        let ((a, ad, add, _), (m, md, _, _), (q, qd, _, _)) = (th(t), th(t - h), th(t + h));
        let (rate, accel) = ((q[3] - m[3]) / (2.0 * h), (qd[3] - md[3]) / (2.0 * h));
        println!(
            "t {t}: θ₄ {:.4} rad, θ̇₄ {:.5} vs {rate:.5}, θ̈₄ {:.4} vs {accel:.4}",
            a[3], ad[3], add[3]
        );
        assert!(
            (ad[3] - rate).abs() < 1e-6 * (1.0 + rate.abs()),
            "t {t}: θ̇₄"
        );
        assert!(
            (add[3] - accel).abs() < 1e-4 * (1.0 + accel.abs()),
            "t {t}: θ̈₄"
        );
    }
}
