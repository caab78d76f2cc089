//! Every term of the library against central finite differences (Crocoddyl's
//! factory test): the dual-number derivative of each residual with respect to
//! every input a knot carries (q, q̇, q̈, τ, τ₋, q̈₋, the assist) equals the
//! difference quotient, on random knots of several models. A term added to the
//! library without a case here fails `every_term_has_a_case`.

mod common;

use num_dual::Dual64;
use sitstand_core::dynamics::{Data, ExternalForce};
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, SegmentSet};
use sitstand_core::model::{Model, presets};
use sitstand_core::ocp::terms::Args;
use sitstand_core::ocp::{
    Activation, CostSum, CostTerm, Knot, Residual, Stage, TERMS, Term, parse_cost_term,
};
use sitstand_core::scalar::Scalar;

/// The keys that make a term of kind `kind` on `model`.
fn case(kind: &str, model: &Model) -> Option<toml::Table> {
    let n = model.nq;
    let last = &model.bodies[model.nbodies() - 1].name;
    let second = &model.bodies[1].name;
    let rows: Vec<String> = (0..3)
        .map(|i| {
            format!(
                "[{}]",
                vec![format!("{}", 0.1 * i as f64 + 0.2); n].join(", ")
            )
        })
        .collect();
    let text = match kind {
        "effort" | "torque_change" | "acceleration" | "jerk" | "zmp" | "ground_force"
        | "joint_speeds" | "assist_wrench" => String::new(),
        "com" => "target = [0.1, 0.9]".into(),
        "com_path" => "time = [0.0, 0.5, 1.0]\nx = [0.2, 0.1, 0.0]\ny = [0.5, 0.7, 0.9]".into(),
        "joint_angles" => format!("reference = [{}]", vec!["0.3"; n].join(", ")),
        "joint_path" => format!("time = [0.0, 0.5, 1.0]\nangles = [{}]", rows.join(", ")),
        "point" => format!("body = \"{last}\"\ntarget = [0.3, 1.0]"),
        "joint_reaction" => format!("body = \"{second}\""),
        _ => return None,
    };
    Some(text.parse().unwrap())
}

fn models() -> Vec<Model> {
    vec![
        presets::by_name("geravand2016_s1").unwrap().model,
        presets::by_name("rakshit2017").unwrap().model,
        human::build(60.0, 1.6, Sex::Female, SegmentSet::SixBody)
            .unwrap()
            .model,
    ]
}

/// The term's residual at the knot packed in `z = [q, q̇, q̈, τ, τ₋, q̈₋, F_x, F_y, M_z]`.
fn eval<T: Scalar>(term: &Term, model: &Model, z: &[T], time: f64) -> Vec<T> {
    let n = model.nq;
    let mut data = Data::<T>::new(model);
    let part = |i: usize| &z[i * n..(i + 1) * n];
    let mut knot = Knot::new(model, &mut data, part(0), part(1));
    knot.time = time;
    knot.dt = 0.01;
    knot.qdd = part(2);
    knot.tau = part(3);
    knot.tau_prev = part(4);
    knot.qdd_prev = part(5);
    let body = model.nbodies() - 1;
    knot.assist = Some(ExternalForce {
        body,
        point: [model.bodies[body].length, 0.0],
        force: [z[6 * n], z[6 * n + 1]],
        moment: z[6 * n + 2],
    });
    let mut r = vec![T::c(0.0); term.dim()];
    term.eval(&mut knot, &mut r);
    r
}

#[test]
fn every_term_has_a_case() {
    let model = &models()[0];
    for (kind, _) in TERMS {
        assert!(
            case(kind, model).is_some(),
            "no finite-difference case for term `{kind}`"
        );
    }
}

#[test]
fn every_term_matches_finite_differences() {
    let mut rng = common::rng(12);
    for model in models() {
        let n = model.nq;
        for (kind, _) in TERMS {
            let mut args = Args::new(case(kind, &model).unwrap());
            let term = Term::from_args(kind, &mut args, &model).unwrap();
            args.finish().unwrap();
            for trial in 0..4 {
                // joint angles near a seated pose, everything else moderate
                let mut z = common::vec(&mut rng, 6 * n + 3, -1.0, 1.0);
                for j in 0..n {
                    z[j] = 0.6 * z[j] + if j == 0 { 1.5 } else { 0.3 };
                }
                for f in &mut z[6 * n..] {
                    *f *= 50.0;
                }
                let time = 0.13 + 0.3 * trial as f64;
                let r0 = eval(&term, &model, &z, time);
                for i in 0..z.len() {
                    let mut zd: Vec<Dual64> = z.iter().map(|&x| Dual64::from(x)).collect();
                    zd[i].eps = 1.0;
                    let exact: Vec<f64> = eval(&term, &model, &zd, time)
                        .iter()
                        .map(|d| d.eps)
                        .collect();
                    let h = 1e-6 * z[i].abs().max(1.0);
                    let (mut zp, mut zm) = (z.clone(), z.clone());
                    zp[i] += h;
                    zm[i] -= h;
                    let (rp, rm) = (
                        eval(&term, &model, &zp, time),
                        eval(&term, &model, &zm, time),
                    );
                    for c in 0..r0.len() {
                        let fd = (rp[c] - rm[c]) / (2.0 * h);
                        let scale = 1.0 + exact[c].abs().max(fd.abs());
                        assert!(
                            (exact[c] - fd).abs() <= 2e-5 * scale,
                            "{} on {}: ∂r[{c}]/∂z[{i}] = {} (dual) vs {fd} (finite differences)",
                            kind,
                            model.name,
                            exact[c]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn hinges_vanish_inside_their_bounds_and_grow_linearly_outside() {
    let a = Activation::Box {
        lower: vec![-1.0],
        upper: vec![2.0],
    };
    for (r, want) in [(0.5, [0.0, 0.0]), (3.0, [1.0, 0.0]), (-4.0, [0.0, 3.0])] {
        let mut v = [r, f64::NAN];
        a.apply(1, &mut v);
        assert_eq!(v, want, "box at {r}");
        let mut g = [r, f64::NAN];
        a.apply_as_constraint(1, &mut g);
        assert_eq!(g, [r - 2.0, -1.0 - r], "as constraint at {r}");
    }
}

#[test]
fn a_cost_sum_stacks_weights_switches_and_ranges_by_name() {
    let model = presets::by_name("geravand2016_s1").unwrap().model;
    let n = model.nq;
    let mut c = CostSum::new();
    c.add(CostTerm::new(
        "effort",
        Term::from_args("effort", &mut Args::new(Default::default()), &model).unwrap(),
        2.0,
    ))
    .unwrap();
    let limits =
        Term::from_args("joint_angles", &mut Args::new(Default::default()), &model).unwrap();
    c.add(
        CostTerm::new("limits", limits, 3.0)
            .with_activation(Activation::Box {
                lower: vec![-1.0; n],
                upper: vec![1.0; n],
            })
            .with_element_weights((1..=n).map(|j| j as f64).collect())
            .from_knot(1),
    )
    .unwrap();
    assert_eq!(c.dim(), 3 * n);
    let names: Vec<_> = c
        .ranges()
        .into_iter()
        .map(|(s, r)| (s.to_string(), r))
        .collect();
    assert_eq!(
        names,
        vec![("effort".into(), 0..n), ("limits".into(), n..3 * n)]
    );
    let mut w = vec![0.0; c.dim()];
    c.weights(1, 0.5, &mut w);
    assert_eq!(w[0], 1.0);
    // a box's two hinges share the element weights
    assert_eq!(w[n + 1], 3.0 * 2.0 * 0.5);
    assert_eq!(w[2 * n + 1], 3.0 * 2.0 * 0.5);
    c.weights(0, 0.5, &mut w);
    assert_eq!(w[n], 0.0, "before from_knot the term has no weight");
    // names are unique; a switched-off term leaves the residual vector
    assert!(
        c.add(CostTerm::new(
            "effort",
            Term::from_args("effort", &mut Args::new(Default::default()), &model).unwrap(),
            1.0
        ))
        .is_err()
    );
    assert!(c.set_active("effort", false));
    assert_eq!(c.dim(), 2 * n);
    assert!(!c.set_weight("nothing", 1.0));
}

#[test]
fn scenario_terms_are_parsed_with_errors_that_name_the_key() {
    let model = presets::by_name("geravand2016_s1").unwrap().model;
    let parse = |s: &str| parse_cost_term(&s.parse().unwrap(), &model);
    let (stage, t) =
        parse("term = \"com\"\ntarget = [0.0, 0.9]\nweight = 5.0\nstage = \"terminal\"").unwrap();
    assert_eq!(
        (stage, t.name.as_str(), t.weight),
        (Stage::Terminal, "com", 5.0)
    );
    let (_, t) = parse("term = \"jerk\"\nname = \"smooth\"").unwrap();
    assert_eq!(
        (t.name.as_str(), t.from_knot),
        ("smooth", 1),
        "a jerk starts at knot 1"
    );
    let (_, t) = parse("term = \"zmp\"\nlower = [-0.2]\nupper = [0.05]").unwrap();
    assert!(matches!(t.activation, Activation::Box { .. }));
    for (text, want) in [
        ("term = \"nope\"", "unknown term `nope`"),
        ("weight = 1.0", "term: missing"),
        ("term = \"effort\"\ncolour = 3", "colour: unknown key"),
        ("term = \"com\"", "target: missing"),
        (
            "term = \"com\"\ntarget = [1.0]",
            "target: 1 values, expected 2",
        ),
        ("term = \"effort\"\nweights = [1.0]", "weights: 1 values"),
        (
            "term = \"effort\"\nweight = -1.0",
            "weight: -1 must be finite",
        ),
        ("term = \"point\"\nbody = \"wing\"", "no body `wing`"),
        (
            "term = \"zmp\"\nlower = [1.0]\nupper = [0.0]",
            "lower[0] = 1 is not at most upper[0] = 0",
        ),
        (
            "term = \"com_path\"\ntime = [0.0, 0.0]\nx = [0.0, 0.0]\ny = [0.0, 0.0]",
            "time[1]: not after time[0]",
        ),
        ("term = \"effort\"\nstage = \"middle\"", "stage: `middle`"),
    ] {
        let e = parse(text).unwrap_err();
        assert!(e.contains(want), "{text:?}: got {e:?}, want {want:?}");
    }
}
