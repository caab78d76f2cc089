//! Terms a scenario adds through `[[cost]]` (examples/ddp_custom_cost.toml) change
//! the optimum the way they should: a CoM reference brings the CoM path closer to
//! it, a second torque-change term makes the torques change less, and the solver
//! converges with either, with both and with neither.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{Setup, setup};
use sitstand_core::solvers::ddp::{
    Ddp, DdpSettings, DdpSolution, DdpStatus, OptimalControlProblem,
};
use std::path::PathBuf;

fn custom() -> Setup {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/ddp_custom_cost.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    setup(&Scenario::parse(&src, &path).unwrap()).unwrap()
}

/// Solves the example with only the named user terms kept.
fn solve_with(keep: &[&str]) -> (Setup, DdpSolution) {
    let mut st = custom();
    st.problem
        .extra_terms
        .retain(|(_, t)| keep.contains(&t.name.as_str()));
    st.problem.build_cost().unwrap();
    let sol = Ddp::new(&st.problem, DdpSettings::default()).solve(&st.x0, &st.u0);
    assert_eq!(sol.status, DdpStatus::Converged, "with {keep:?}");
    (st, sol)
}

/// RMS distance (m) of the CoM from the example's reference path over the knots.
fn com_rms(st: &Setup, sol: &DdpSolution) -> f64 {
    let p = &st.problem;
    let (nx, n) = (p.state_dim(), p.nq());
    let (time, x, y) = (
        [0.0, 0.3, 0.6, 0.9, 1.5],
        [0.043, 0.035, 0.020, 0.005, -0.002],
        [0.573, 0.660, 0.800, 0.930, 0.982],
    );
    let lerp = |v: &[f64; 5], t: f64| {
        let i = (1..5).find(|&i| time[i] >= t).unwrap_or(4);
        let s = ((t - time[i - 1]) / (time[i] - time[i - 1])).clamp(0.0, 1.0);
        v[i - 1] + s * (v[i] - v[i - 1])
    };
    let mut s = p.scratch::<f64>();
    let mut sum = 0.0;
    for k in 0..=p.knots {
        let t = k as f64 * p.dt;
        let c = p.com(&mut s, &sol.state(k, nx)[..n]);
        sum += (c[0] - lerp(&x, t)).powi(2) + (c[1] - lerp(&y, t)).powi(2);
    }
    (sum / (p.knots + 1) as f64).sqrt()
}

/// Σ over knots and joints of ((τ_k − τ_{k−1})/Δt)² (N²m²/s²).
fn torque_change(st: &Setup, sol: &DdpSolution) -> f64 {
    let p = &st.problem;
    let (nu, n) = (p.control_dim(), p.nq());
    (1..p.knots)
        .map(|k| {
            let (a, b) = (sol.control(k - 1, nu), sol.control(k, nu));
            (0..n).map(|j| ((b[j] - a[j]) / p.dt).powi(2)).sum::<f64>()
        })
        .sum()
}

#[test]
fn added_terms_move_the_optimum_the_way_they_should() {
    let (st0, base) = solve_with(&[]);
    let (st1, tracked) = solve_with(&["com_reference"]);
    let (st2, smooth) = solve_with(&["smoother_torques"]);
    let (st3, both) = solve_with(&["com_reference", "smoother_torques"]);
    let (rms0, rms1) = (com_rms(&st0, &base), com_rms(&st1, &tracked));
    assert!(
        rms1 < 0.9 * rms0,
        "CoM reference: RMS {rms1:.4} m vs {rms0:.4} m without it"
    );
    let (tc0, tc2) = (torque_change(&st0, &base), torque_change(&st2, &smooth));
    assert!(
        tc2 < 0.98 * tc0,
        "smoother torques: {tc2:.1} vs {tc0:.1} without the term"
    );
    // with both, each still pulls its way against the other's optimum
    assert!(com_rms(&st3, &both) < rms0);
    assert!(torque_change(&st3, &both) < torque_change(&st1, &tracked));
    // the cost the solver reports includes the added terms: the baseline's
    // trajectory is worse than the optimum under the extended cost
    assert!(both.cost > base.cost);
    // without added terms the example is ddp_healthy: the same optimum
    assert!(
        (base.cost - 632.6509820911926).abs() < 1e-9 * 632.65,
        "{}",
        base.cost
    );
}

#[test]
fn replacing_the_default_cost_keeps_only_the_listed_terms() {
    let mut st = custom();
    st.problem.replace_default_cost = true;
    st.problem.build_cost().unwrap();
    let names: Vec<&str> = st
        .problem
        .cost
        .running
        .terms()
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    assert_eq!(names, ["com_reference", "smoother_torques"]);
    assert!(st.problem.cost.terminal.terms().is_empty());
}

#[test]
fn a_bad_cost_entry_names_file_line_and_key() {
    let path = PathBuf::from("custom.toml");
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/ddp_custom_cost.toml"),
    )
    .unwrap();
    let cases = [
        (
            "target = [0.0, 0.9]\n",
            "[[cost]]\nterm = \"com\"\nweight = 1.0\ntarget = [0.0]\n",
            "cost[2]: target: 1 values, expected 2",
        ),
        (
            "",
            "[[cost]]\nterm = \"com_path\"\ntime = [0.0]\nx = [0.0]\ny = [0.0]\nspeed = 2\n",
            "cost[2]: speed: unknown key",
        ),
        (
            "",
            "[[cost]]\nterm = \"torque_change\"\nname = \"smoother_torques\"\n",
            "already in the cost",
        ),
        (
            "",
            "[[cost]]\nterm = \"jerk\"\n",
            "needs the previous knot's accelerations",
        ),
        (
            "",
            "[[cost]]\nterm = \"effort\"\nstage = \"terminal\"\n",
            "needs joint torques",
        ),
    ];
    for (_, extra, want) in cases {
        // appended after [output], so the entry's header is at a known line
        let src = format!("{base}\n{extra}");
        let line = base.lines().count() + 2;
        // refused at load since issue 19 (the problem is built there), or by setup
        let err = Scenario::parse(&src, &path)
            .and_then(|sc| setup(&sc).map(|_| ()))
            .expect_err("an error")
            .to_string();
        assert!(err.contains(want), "{extra:?}: {err}");
        if want.starts_with("cost[2]") {
            assert!(
                err.starts_with(&format!("custom.toml:{line}: cost[2]")),
                "{err}"
            );
        }
    }
}
