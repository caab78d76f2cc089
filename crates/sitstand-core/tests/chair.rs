//! The chair (issue 13): a compliant seat (Hunt-Crossley) under the hips, the
//! seated start built from the chair's geometry, seat-off found by the dynamics,
//! and a free movement time.

use sitstand_core::dynamics::{self, Data, SeatContact};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{Setup, settings, setup, weight_moment};
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use sitstand_core::solvers::ddp::OptimalControlProblem;
use sitstand_core::strategies::free_time::{cost_derivative, solve_at};
use std::path::PathBuf;

fn example_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/chair_rise.toml")
}

/// The shipped example with `edit` applied to its text.
fn scenario(edit: impl Fn(String) -> String) -> Scenario {
    let path = example_path();
    let src = edit(std::fs::read_to_string(&path).unwrap());
    Scenario::parse(&src, &path).unwrap()
}

/// Prints dJ*/dT at the population's mean natural duration, the calibration of
/// the example's time weight (docs/validation.md). Run by hand:
/// `cargo test --release --test chair calibrate -- --ignored --nocapture`;
/// `EXAMPLE=chair_rise_natural.toml` tries it on that example, its fitted
/// preset's solve started from its continuation as a run starts it (the
/// attempt of docs/validation.md: at 1.32 s that solve does not rise).
#[test]
#[ignore]
fn calibrate_time_weight() {
    let name = std::env::var("EXAMPLE").unwrap_or("chair_rise.toml".into());
    let sc = Scenario::load(&example_path().with_file_name(name)).unwrap();
    let mut st: Setup = setup(&sc).unwrap();
    let set = settings(sc.ddp().unwrap());
    if let Some(start) = sitstand_core::methods::ddp::fitted_preset_start(&sc.task, &st, &set) {
        st.u0 = start.unwrap().0;
    }
    let (x0, u0) = (st.x0.clone(), st.u0.clone());
    let mid = solve_at(&mut st.problem, &set, &x0, &u0, 1.32).unwrap_or_else(|_| panic!("solve"));
    let mut j = vec![];
    for t in [1.27, 1.37] {
        let s = solve_at(&mut st.problem, &set, &x0, &mid.solution.u, t)
            .unwrap_or_else(|_| panic!("solve"));
        j.push(s.solution.cost);
    }
    let slope = (j[1] - j[0]) / 0.1;
    let envelope = cost_derivative(&mut st.problem, &set, &x0, &mid.solution.u, 1.32).unwrap();
    let m = weight_moment(&st);
    println!(
        "T = 1.32 s: J* = {}, dJ*/dT by solves {slope}, by the envelope {envelope}, (m g h)^2 = {}, weight = {}",
        mid.solution.cost,
        m * m,
        -slope / (m * m)
    );
}

/// The example with a fixed horizon (the free-time search takes several solves).
fn fixed(t: &str) -> Scenario {
    scenario(|s| {
        let i = s.find("[task.free_time]").unwrap();
        let j = s[i..].find("\n\n").map_or(s.len(), |j| i + j);
        let s = format!("{}{}", &s[..i], &s[j..]);
        s.replace("horizon = \"free\"", &format!("horizon = {t}"))
            .replace("[ddp]\n", "[ddp]\ndt = 0.02\n")
    })
}

#[test]
fn the_seat_only_pushes_and_lets_go_for_good_at_seat_off() {
    let r = pipelines::run(&fixed("1.4")).unwrap();
    assert_eq!(
        r.summary.status,
        Status::Converged,
        "{:?}",
        r.summary.message
    );
    let t = r.trajectory.unwrap();
    let (time, fy, fx) = (
        t.column("time").unwrap(),
        t.column("seat_fy").unwrap(),
        t.column("seat_fx").unwrap(),
    );
    assert!(fy.iter().all(|f| *f >= 0.0), "the seat pulled");
    assert!(
        fx.iter().all(|f| *f == 0.0),
        "a frictionless seat pushed sideways"
    );
    let off = r.summary.metrics["seat_off_s"].as_f64().unwrap();
    assert!(off > 0.1 && off < 1.2, "seat-off at {off} s");
    for (ti, f) in time.iter().zip(&fy) {
        if *ti >= off {
            assert_eq!(
                *f, 0.0,
                "seat force {f} N at {ti} s, after seat-off at {off} s"
            );
        }
    }
    // seated at rest first: the seat carries most of the weight at the start
    let w = 75.0 * 9.81;
    assert!(
        fy[0] > 0.5 * w && fy[0] < w,
        "seat carries {} N of {w}",
        fy[0]
    );
    // and the person stands: the checks hold
    assert!(
        r.summary.checks.iter().all(|c| c.passed),
        "{:?}",
        r.summary.checks
    );
}

/// The contact stores and returns energy without making any: a passive body
/// dropped on an undamped seat keeps kinetic + potential + seat energy to the
/// integrator's accuracy; with damping that total only falls.
#[test]
fn the_seat_contact_creates_no_energy() {
    let sc = fixed("1.4");
    let st = setup(&sc).unwrap();
    for damping in [0.0, 1.0] {
        let mut p = st.problem.clone();
        let seat: SeatContact = SeatContact {
            damping,
            ..p.seat.unwrap()
        };
        p.seat = Some(seat);
        p.dt = 1e-4;
        let model = &p.model;
        let n = p.nq();
        // lifted 2 cm above the seated pose, no torques: it falls, hits the seat
        let mut x = st.x0.clone();
        let mut data = Data::new(model);
        let lift = |q: &[f64], data: &mut Data<f64>| seat.point_height(model, data, q);
        let y0 = lift(&x[..n], &mut data);
        x[0] += 0.0; // the hip height is moved by the knee below
        let mut q = x[..n].to_vec();
        while lift(&q, &mut data) < y0 + 0.02 {
            q[1] += 1e-4;
            q[2] -= 1e-4;
        }
        x[..n].copy_from_slice(&q);
        let energy = |x: &[f64], data: &mut Data<f64>| {
            dynamics::update_kinematics(model, data, &x[..n], &x[n..2 * n], &x[n..2 * n]);
            dynamics::mechanical_energy(model, data) + seat.elastic_energy(lift(&x[..n], data))
        };
        let e0 = energy(&x, &mut data);
        let u = vec![0.0; p.control_dim()];
        let mut s = p.scratch::<f64>();
        let mut next = vec![0.0; p.state_dim()];
        let (mut peak_force, mut prev) = (0.0f64, e0);
        let mut drift = 0.0f64;
        for k in 0..3000 {
            p.dynamics(&mut s, k, &x, &u, &mut next);
            x.copy_from_slice(&next);
            let e = energy(&x, &mut data);
            let f = p
                .seat_force(&mut data, &x[..n], &x[n..2 * n])
                .unwrap()
                .force[1];
            peak_force = peak_force.max(f);
            drift = drift.max((e - e0).abs());
            if damping > 0.0 {
                assert!(
                    e <= prev + 1e-6,
                    "energy rose by {} J at step {k}",
                    e - prev
                );
            }
            prev = e;
        }
        assert!(
            peak_force > 100.0,
            "the body did not land on the seat ({peak_force} N)"
        );
        if damping == 0.0 {
            assert!(drift < 1e-5, "undamped contact: energy drift {drift} J");
        } else {
            assert!(e0 - prev > 1.0, "damping removed only {} J", e0 - prev);
        }
    }
}

/// The free time is a minimum of cost plus time term: whole solves 30 ms either
/// side cost more (the search's value at its optimum is checked against
/// independent solves, not against its own samples).
#[test]
fn the_free_time_is_a_minimum_of_the_total_cost() {
    let sc = scenario(|s| s);
    let r = pipelines::run(&sc).unwrap();
    assert_eq!(
        r.summary.status,
        Status::Converged,
        "{:?}",
        r.summary.message
    );
    let t = r.summary.metrics["duration_s"].as_f64().unwrap();
    let best = r.summary.objective.unwrap();
    assert!(t > 0.8 && t < 2.5, "duration {t} s");
    let mut st = setup(&sc).unwrap();
    let set = settings(sc.ddp().unwrap());
    let w = 0.0155 * weight_moment(&st).powi(2);
    let (x0, u0) = (st.x0.clone(), st.u0.clone());
    let at = solve_at(&mut st.problem, &set, &x0, &u0, t).unwrap_or_else(|_| panic!("solve at T*"));
    for dt in [-0.03, 0.03] {
        let s = solve_at(&mut st.problem, &set, &x0, &at.solution.u, t + dt)
            .unwrap_or_else(|_| panic!("solve at T* + {dt}"));
        let phi = s.solution.cost + w * (t + dt);
        assert!(phi > best, "T* + {dt}: {phi} is below the optimum's {best}");
    }
    // the envelope derivative at the solve's tolerance is not the slope (docs)
    let envelope = cost_derivative(&mut st.problem, &set, &x0, &at.solution.u, t).unwrap();
    assert!(envelope.is_finite());
}

#[test]
fn a_subject_too_weak_to_rise_is_told_so() {
    let src = std::fs::read_to_string(example_path())
        .unwrap()
        .replace("horizon = \"free\"", "horizon = 1.4")
        .replace(
            "[ddp]\n",
            "[ddp]\ndt = 0.02\ntorque_limits = [40.0, 30.0, 40.0]\n",
        );
    // the fixed horizon without the free-time table
    let i = src.find("[task.free_time]").unwrap();
    let j = src.find("[ddp]").unwrap();
    let sc = Scenario::parse(&format!("{}{}", &src[..i], &src[j..]), &example_path()).unwrap();
    let r = pipelines::run(&sc).unwrap();
    assert!(!r.summary.status.is_success(), "{:?}", r.summary.status);
    let msg = r.summary.message.unwrap_or_default();
    assert!(msg.contains("cannot rise"), "{msg}");
}

#[test]
fn impossible_chairs_are_errors_naming_the_field() {
    let path = example_path();
    let src = std::fs::read_to_string(&path).unwrap();
    for (from, to, field) in [
        ("height = 0.45 ", "height = 1.2 ", "chair.height"),
        ("height = 0.45 ", "height = -0.4 ", "chair.height"),
        ("front = 0.12 ", "front = -0.1 ", "chair.front"),
        ("front = 0.12 ", "front = 0.0 ", "chair.front"),
    ] {
        let bad = src.replacen(from, to, 1);
        let e = Scenario::parse(&bad, &path).unwrap_err().to_string();
        assert!(e.contains(field), "{to}: {e}");
        assert!(e.contains("chair_rise.toml:"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}
