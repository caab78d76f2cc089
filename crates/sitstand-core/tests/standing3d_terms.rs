//! Seed 001's cost and closure as named terms (`ocp::Term3d` in a `CostSum` and a
//! `ConstraintManager`): the terms in their row order, and the objective they
//! compose equals eq. 1 evaluated by hand from the problem's own dynamics.

use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human3d::five_segment;
use sitstand_core::problems::standing3d::{
    Closure, LeftAnkle, Standing3dProblem, amputee, default_bounds, default_poses, intact, table2,
};
use sitstand_core::solvers::sqp::NlpProblem;
use sitstand_core::splines::BSpline;

fn problem(is_amputee: bool) -> Standing3dProblem {
    let chain = five_segment(77.0, 1.77, Sex::Male).unwrap();
    let w = chain.half_hip_width;
    let (q0, qf) = default_poses();
    let (q_min, q_max) = default_bounds();
    let (weights, left_ankle) = if is_amputee {
        (
            amputee(&table2("amputee_a5").unwrap()),
            LeftAnkle::Prosthesis {
                start: [-300.0, 5.0],
                end: [-290.0, -3.0],
            },
        )
    } else {
        (intact(&table2("intact").unwrap()), LeftAnkle::Intact)
    };
    let grid: Vec<f64> = (0..=8).map(|i| 1.6 * i as f64 / 8.0).collect();
    Standing3dProblem {
        chain,
        spline: BSpline::new(5, 8, 0.0, 1.6).unwrap(),
        collocation: grid.clone(),
        grid,
        q0,
        qf,
        weights,
        left_ankle,
        closure: Closure::Collocation,
        left_ankle_world: [0.0, 0.0, -w],
        q_min,
        q_max,
        tau_max: None,
    }
}

/// A point away from the straight line, so that every term is non-zero.
fn perturbed(p: &Standing3dProblem) -> Vec<f64> {
    let mut x = p.initial_guess();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.05 * ((i as f64) * 0.7).sin();
    }
    x
}

#[test]
fn the_cost_is_seed_001s_named_terms_in_row_order() {
    for is_amputee in [false, true] {
        let p = problem(is_amputee);
        let cost = p.cost();
        let names: Vec<&str> = cost.terms().iter().map(|t| t.name.as_str()).collect();
        let mut want = vec!["effort", "ankle_load", "ankle_load_rate"];
        if !is_amputee {
            want.push("leg_symmetry");
        }
        want.push("torque_rate");
        assert_eq!(names, want);
        // no torque rate at the first grid point
        assert_eq!(p.n_residuals(), p.grid.len() * cost.dim() - 11);
    }
}

#[test]
fn the_composed_objective_is_eq_1_by_hand() {
    for is_amputee in [false, true] {
        let p = problem(is_amputee);
        let x = perturbed(&p);
        let mut d = p.scratch::<f64>();
        let (mut ce, mut ci) = (vec![0.0; p.n_eq()], vec![0.0; p.n_ineq()]);
        let f = p.evaluate(&mut d, &x, &mut ce, &mut ci);
        let w = &p.weights;
        let tt = p.spline.t1 - p.spline.t0;
        let dt = tt / (p.grid.len() - 1) as f64;
        let nl = p.left_ankle.n_components();
        let mut by_hand = 0.0;
        let mut prev: Option<[f64; 11]> = None;
        for &t in &p.grid {
            let sm = p.dynamics_at(&mut d, &x, t);
            let (_, [l, ld]) = p.state(&x, t);
            let mut c = 0.0;
            for i in 0..11 {
                c += w.e_tau[i] * sm.tau[i].powi(2);
                if let Some(tp) = prev {
                    c += tt * tt * w.d_tau[i] * ((sm.tau[i] - tp[i]) / dt).powi(2);
                }
            }
            for k in 0..nl {
                c += w.e_lambda[k] * l[k].powi(2) + tt * tt * w.d_lambda[k] * ld[k].powi(2);
            }
            if !is_amputee {
                for k in 0..6 {
                    c += w.s[k] * (sm.lambda_l[k] - sm.lambda_r[k]).powi(2);
                }
            }
            by_hand += dt / tt * c;
            prev = Some(sm.tau);
        }
        assert!(f > 0.0);
        assert!(
            ((f - by_hand) / by_hand).abs() < 1e-12,
            "amputee {is_amputee}: composed {f}, by hand {by_hand}"
        );
        // the closure rows: the left ankle's error, scaled by the free share
        for (k, &t) in p.collocation.iter().enumerate() {
            let la = p.dynamics_at(&mut d, &x, t).left_ankle;
            let share = p.free_share(t);
            let sc = if share > 1e-6 { 1.0 / share } else { 1.0 };
            for c in 0..3 {
                let want = (la[c] - p.left_ankle_world[c]) * sc;
                assert!((ce[3 * k + c] - want).abs() < 1e-12, "closure row {k}.{c}");
            }
        }
    }
}
