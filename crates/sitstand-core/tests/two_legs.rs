//! Two legs with their own torque limits (`[ddp.legs]`, issue 19): an even split
//! is the lumped model's optimum; a weak knee shifts the load to the other leg
//! and its own bound holds; the per-leg torques add up to the lumped ones.

use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::RunResult;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> (String, PathBuf) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    (std::fs::read_to_string(&p).unwrap(), p)
}

fn run(src: &str, path: &Path) -> RunResult {
    pipelines::run(&Scenario::parse(src, path).unwrap()).unwrap()
}

fn col(t: &Table, name: &str) -> Vec<f64> {
    t.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

fn with_legs(src: &str, left: [f64; 3], right: [f64; 3]) -> String {
    let at = src.find("[output]").unwrap();
    format!(
        "{}[ddp.legs]\nleft_torque_limits = {left:?}\nright_torque_limits = {right:?}\n\n{}",
        &src[..at],
        &src[at..]
    )
}

#[test]
fn an_even_split_is_the_lumped_optimum() {
    let (src, path) = example("ddp_elderly");
    let lumped = src.replace(
        "[output]",
        "torque_limits = [300.0, 300.0, 300.0]\n\n[output]",
    );
    let lumped = lumped.replacen("\n\ntorque_limits", "\ntorque_limits", 1);
    let a = run(&lumped, &path);
    let b = run(&with_legs(&src, [150.0; 3], [150.0; 3]), &path);
    assert!(a.summary.status.is_success() && b.summary.status.is_success());
    let (ja, jb) = (a.summary.objective.unwrap(), b.summary.objective.unwrap());
    assert!((ja - jb).abs() < 1e-6 * ja, "lumped {ja}, two legs {jb}");
    let (ta, tb) = (a.trajectory.unwrap(), b.trajectory.unwrap());
    for j in ["ankle", "knee", "hip"] {
        let (l, r, sum) = (
            col(&tb, &format!("tau_{j}_left")),
            col(&tb, &format!("tau_{j}_right")),
            col(&tb, &format!("tau_{j}")),
        );
        let lumped = col(&ta, &format!("tau_{j}"));
        for k in 0..l.len() {
            assert!(
                (l[k] - r[k]).abs() < 1e-6 * (1.0 + l[k].abs()),
                "{j} knot {k}: {} vs {}",
                l[k],
                r[k]
            );
            assert!((l[k] + r[k] - sum[k]).abs() < 1e-9 * (1.0 + sum[k].abs()));
            assert!(
                (sum[k] - lumped[k]).abs() < 1e-3 * (1.0 + lumped[k].abs()),
                "{j} knot {k}"
            );
        }
    }
}

#[test]
fn a_weak_knee_shifts_the_load_to_the_other_leg() {
    let (src, path) = example("ddp_elderly");
    let r = run(
        &with_legs(&src, [150.0, 25.0, 150.0], [150.0, 150.0, 150.0]),
        &path,
    );
    assert!(
        r.summary.status.is_success(),
        "{:?} {:?}",
        r.summary.status,
        r.summary.message
    );
    let t = r.trajectory.unwrap();
    let (l, rt) = (col(&t, "tau_knee_left"), col(&t, "tau_knee_right"));
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(
        peak(&l) <= 25.0 + 1e-9,
        "the weak knee's bound: {}",
        peak(&l)
    );
    assert!(
        peak(&rt) > 1.5 * peak(&l),
        "left {} right {}",
        peak(&l),
        peak(&rt)
    );
    let legs = &r.summary.metrics["leg_torques"];
    assert_eq!(legs["knee_left"]["limit_nm"], 25.0);
    assert!((legs["knee_right"]["peak_nm"].as_f64().unwrap() - peak(&rt)).abs() < 1e-9);
}

#[test]
fn bad_legs_are_located_errors() {
    let (src, path) = example("ddp_elderly");
    let good = with_legs(&src, [150.0; 3], [150.0; 3]);
    let cases = [
        (
            good.replace(
                "right_torque_limits = [150.0, 150.0, 150.0]",
                "right_torque_limits = [150.0, 150.0]",
            ),
            "ddp.legs.right_torque_limits",
        ),
        (
            good.replace(
                "left_torque_limits = [150.0, 150.0, 150.0]",
                "left_torque_limits = [-1.0, 150.0, 150.0]",
            ),
            "ddp.legs.left_torque_limits",
        ),
        (
            good.replace("[ddp.legs]", "[ddp.legs]\nleft_knee = 3"),
            "ddp.legs",
        ),
    ];
    for (bad, field) in cases {
        let e = Scenario::parse(&bad, &path)
            .err()
            .unwrap_or_else(|| panic!("accepted {field}"));
        assert!(
            e.to_string().contains(field) && e.to_string().contains("ddp_elderly.toml:"),
            "{field}: {e}"
        );
    }
}
