//! Weights are the cost terms' weights, read and set by Table 2's names
//! (`StsProblem::{weight, set_weight}`): setting one in place on a built problem
//! gives, to the bit, the problem a scenario with that weight builds from
//! scratch — the same residual weights at every knot and the same cost of a
//! fixed trajectory — and an unknown name is refused.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{Setup, setup};
use sitstand_core::papers::geravand2016::WEIGHT_NAMES;
use sitstand_core::problems::sts::StsProblem;
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, OptimalControlProblem};
use std::path::Path;

fn source(example: &str) -> (String, std::path::PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{example}.toml"));
    (std::fs::read_to_string(&path).unwrap(), path)
}

/// The example's setup, with `extra` appended to its scenario.
fn setup_with(example: &str, extra: &str) -> Setup {
    let (src, path) = source(example);
    setup(&Scenario::parse(&format!("{src}\n{extra}"), &path).unwrap()).unwrap()
}

/// The `[task.weight]` override that sets Table 2's `name` to `value` on `p`.
fn override_table(p: &StsProblem, name: &str, value: f64) -> String {
    let key = match name {
        "final_com" => "final_com_per_newton".to_string(),
        "final_velocity" => "final_velocity_per_newton".to_string(),
        n if n.starts_with("effort_") => {
            let mut e = ["effort_ankle", "effort_knee", "effort_hip"].map(|n| p.weight(n).unwrap());
            let i = ["effort_ankle", "effort_knee", "effort_hip"]
                .iter()
                .position(|n| *n == name)
                .unwrap();
            e[i] = value;
            return format!(
                "[task.weight]\neffort = [{:?}, {:?}, {:?}]\n",
                e[0], e[1], e[2]
            );
        }
        n => n.to_string(),
    };
    format!("[task.weight]\n{key} = {value:?}\n")
}

/// Every residual weight: running `N × nr`, then terminal.
fn all_weights(p: &StsProblem) -> Vec<f64> {
    let (n, nr, nt) = (p.knots(), p.running_dim(), p.terminal_dim());
    let mut w = vec![0.0; n * nr + nt];
    for k in 0..n {
        p.running_weights(k, &mut w[k * nr..(k + 1) * nr]);
    }
    p.terminal_weights(&mut w[n * nr..]);
    w
}

/// The cost of rolling the setup's start controls out from its start state.
fn cost(p: &StsProblem, st: &Setup) -> f64 {
    Ddp::new(p, DdpSettings::default())
        .trajectory_cost(&st.x0, &st.u0)
        .unwrap()
}

fn check(example: &str) {
    let base = setup_with(example, "");
    for name in WEIGHT_NAMES {
        let old = base.problem.weight(name).unwrap();
        let value = 0.37 * old + 0.011;
        let mut set = base.problem.clone();
        assert!(set.set_weight(name, value), "{example}: {name}");
        let scratch = setup_with(example, &override_table(&base.problem, name, value));
        assert_eq!(
            set.weight(name),
            scratch.problem.weight(name),
            "{example}: {name}"
        );
        assert_ne!(all_weights(&set), all_weights(&base.problem), "{name}");
        assert!(
            all_weights(&set) == all_weights(&scratch.problem),
            "{example}: {name}: residual weights differ"
        );
        assert_eq!(
            cost(&set, &base).to_bits(),
            cost(&scratch.problem, &scratch).to_bits(),
            "{example}: {name}: cost differs"
        );
        // and back: the problem as built
        assert!(set.set_weight(name, old));
        assert!(all_weights(&set) == all_weights(&base.problem), "{name}");
    }
    let mut p = base.problem.clone();
    assert_eq!(p.weight("no_such_weight"), None);
    assert!(!p.set_weight("no_such_weight", 1.0));
    assert!(all_weights(&p) == all_weights(&base.problem));
}

#[test]
fn setting_a_weight_by_name_is_building_with_it() {
    check("ddp_healthy");
}

#[test]
fn setting_a_weight_by_name_is_building_with_it_from_a_seat() {
    // the seat's support terms carry 100 × W5
    check("chair_rise");
}

#[test]
fn a_rebuild_keeps_the_weights_set_by_name() {
    let st = setup_with("ddp_healthy", "");
    let mut p = st.problem.clone();
    for name in WEIGHT_NAMES {
        p.set_weight(name, 1.5 * p.weight(name).unwrap());
    }
    let before = all_weights(&p);
    p.build_cost().unwrap();
    assert!(all_weights(&p) == before);
}
