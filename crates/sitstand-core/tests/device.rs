//! Seed 000 end to end: the three shipped cases, the device's inverse dynamics
//! against a free-body derivation, and eqs. 14-15 as printed, term by term.

mod common;
use common::*;
use sitstand_core::devices::DeviceD;
use sitstand_core::devices::device_d::{device_d_configuration, device_d_model};
use sitstand_core::dynamics::{self, Data, ExternalForce};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::GRAVITY;
use sitstand_core::outcome::{RunResult, Status};
use sitstand_core::pipelines;
use std::path::Path;

fn run(name: &str) -> RunResult {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    pipelines::run(&Scenario::load(&p).unwrap()).unwrap()
}

fn m(r: &RunResult, k: &str) -> f64 {
    r.summary.metrics[k]
        .as_f64()
        .unwrap_or_else(|| panic!("{k}"))
}

#[test]
fn the_three_cases_converge_and_device_d_needs_less_effort() {
    let (d, lift, knee) = (
        run("device_d"),
        run("vertical_lift"),
        run("device_d_injured_knee"),
    );
    for (name, r) in [("device D", &d), ("lift", &lift), ("injured knee", &knee)] {
        // the SQP converges; the balance check then finds seed 000's optimum
        // puts the ZMP 3-5 cm behind the heel while the device and the feet
        // carry the seated body (the seed's problem has no seat and no
        // balance term): a warning, and the only check that fails
        assert_eq!(
            r.summary.status,
            Status::ConvergedWithWarnings,
            "{name}: {:?}",
            r.summary.message
        );
        let failed: Vec<&str> = r
            .summary
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        assert_eq!(failed, ["zmp_inside_support"], "{name}");
        let behind = -m(r, "balance_margin_m");
        assert!(behind > 0.02 && behind < 0.06, "{name}: {behind}");
        assert!(m(r, "closure_residual_m") < 1e-8, "{name}");
        assert!(m(r, "constraint_violation") < 1e-6, "{name}");
        // the wrench regularisation is a negligible part of the objective
        assert!(m(r, "wrench_regularisation_share") < 1e-4, "{name}");
    }
    let (fd, fl) = (
        m(&d, "objective_on_grid_N2m2"),
        m(&lift, "objective_on_grid_N2m2"),
    );
    assert!(fd < fl, "device D {fd} vs lift {fl}");
    // the injured knee: the bound holds on every grid point and, to 1 %, between
    // them (a 1 ms grid); the objective is not lower
    let kb = &knee.summary.metrics["knee_bound"];
    assert!(kb["max_on_grid_N"].as_f64().unwrap() <= 200.0 + 1e-6);
    let dense = kb["max_on_dense_grid_N"].as_f64().unwrap();
    assert!(dense > 199.0 && dense <= 202.0, "{dense}");
    assert!(m(&knee, "objective_on_grid_N2m2") >= fd);
    // the global search finds the lift's better optimum (knee forward, trunk
    // upright: 9.96956e4, IPOPT's), not 1.00770e5
    assert!(lift.summary.objective.unwrap() <= 9.9696e4 * (1.0 + 1e-4));
}

#[test]
fn device_inverse_dynamics_equals_the_free_body_derivation() {
    let (m_i, l_i, m_ii, l_ii) = (12.0, 0.85, 6.0, 0.8);
    let base = [-1.2, 0.1];
    let model = device_d_model(base, m_i, l_i, m_ii, l_ii).unwrap();
    let dev = DeviceD::new(base, m_i, l_i, m_ii, l_ii).unwrap();
    let mut data = Data::new(&model);
    let mut r = rng(41);
    for _ in 0..50 {
        let q = [uniform(&mut r, 0.2, 1.4), uniform(&mut r, 0.0, 0.85)];
        let v = [uniform(&mut r, -1.0, 1.0), uniform(&mut r, -0.5, 0.5)];
        let a = [uniform(&mut r, -2.0, 2.0), uniform(&mut r, -1.0, 1.0)];
        let w = [
            uniform(&mut r, -300.0, 300.0),
            uniform(&mut r, -300.0, 300.0),
            uniform(&mut r, -30.0, 30.0),
        ];
        // the human's wrench on the device acts on link II's end
        let f = ExternalForce {
            body: 1,
            point: [l_ii, 0.0],
            force: [w[0], w[1]],
            moment: w[2],
        };
        let act = dynamics::rnea_with_fext(&model, &mut data, &q, &v, &a, &[f]).to_vec();
        let (fd, td) = dev.derived_eq14_15(q, v, a, w);
        assert!(
            (act[0] - td).abs() < 1e-9 * (1.0 + td.abs()),
            "T_D {} vs {td}",
            act[0]
        );
        assert!(
            (act[1] - fd).abs() < 1e-9 * (1.0 + fd.abs()),
            "F_D {} vs {fd}",
            act[1]
        );
        // eqs. 14-15 as printed differ by exactly the terms the docs list
        let (pf, pt) = dev.printed_eq14_15(q, v, a, w);
        let (c, s) = (q[0].cos(), q[0].sin());
        let rr = q[1] + 0.5 * l_ii;
        let f_gap = m_ii * rr * v[0] * v[0] + m_ii * GRAVITY * (1.0 - s);
        assert!((pf - fd - f_gap).abs() < 1e-9 * (1.0 + fd.abs()), "eq. 14");
        let t_gap = -(m_ii * l_ii * l_ii / 12.0) * a[0]
            + (q[1] + l_ii) * ((-w[1] * s + w[0] * c) + (w[1] * c - w[0] * s))
            + 2.0 * w[2];
        assert!((pt - td - t_gap).abs() < 1e-9 * (1.0 + td.abs()), "eq. 15");
    }
    // the configuration from the hand path: back to the grab bar exactly
    let (p, vv, aa) = ([-0.2, 0.9], [0.1, 0.3], [0.5, -0.2]);
    let (q, qd, qdd) = device_d_configuration(base, l_ii, p, vv, aa);
    dynamics::update_kinematics(&model, &mut data, &q, &qd, &qdd);
    let e = dynamics::point_position(&data, 1, [l_ii, 0.0]);
    let ev = dynamics::point_velocity(&data, 1, [l_ii, 0.0]);
    let ea = dynamics::point_acceleration(&data, 1, [l_ii, 0.0]);
    for k in 0..2 {
        assert!(
            (e[k] - p[k]).abs() < 1e-12
                && (ev[k] - vv[k]).abs() < 1e-12
                && (ea[k] - aa[k]).abs() < 1e-12
        );
    }
}

#[test]
fn the_lift_guide_at_the_knots_drifts_between_them() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/vertical_lift.toml");
    let src = std::fs::read_to_string(&p)
        .unwrap()
        .replace(
            "kind = \"vertical_lift\"",
            "kind = \"vertical_lift\"\nguide = \"knots\"",
        )
        .replace("starts = 4", "starts = 1\nglobal_starts = 0");
    let r = pipelines::run(&Scenario::parse(&src, &p).unwrap()).unwrap();
    // converged, and the closure check says the hand left the guide
    assert_eq!(
        r.summary.status,
        Status::ConvergedWithWarnings,
        "{:?}",
        r.summary.message
    );
    let failed: Vec<&str> = r
        .summary
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(failed, ["closure_residual"]);
    let drift = m(&r, "guide_drift_m");
    assert!(drift > 1e-5 && drift < 0.05, "drift {drift} m");
    // and it is zero at the knots
    let t = r.trajectory.as_ref().unwrap();
    // the lift's actuator is its slide: no rotary or printed-equation column
    // of NaN in its table (issue 28), its slide's force there
    for (i, c) in t.columns.iter().enumerate() {
        assert!(
            t.rows.iter().any(|r| r[i].is_finite()),
            "column {c} undefined"
        );
    }
    assert!(t.column_index("device_theta").is_none() && t.column_index("device_force").is_some());
    let (tc, xc) = (
        0,
        t.columns
            .iter()
            .position(|c| c == "assist_point_x")
            .unwrap(),
    );
    let x0 = t.rows[0][xc];
    for row in &t.rows {
        let k = row[tc] / 0.8;
        if (k - k.round()).abs() < 1e-9 {
            assert!((row[xc] - x0).abs() < 1e-7, "at t = {}", row[tc]);
        }
    }
    // the exact guide does not drift
    let exact = run("vertical_lift");
    assert!(m(&exact, "guide_drift_m") < 1e-12);
}
