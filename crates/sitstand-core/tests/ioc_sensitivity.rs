//! The implicit sensitivity of a DDP optimum to its cost weights
//! (solvers::sensitivity) against central finite differences of whole,
//! tightly converged, warm-started solves.

use sitstand_core::scalar::Scalar;
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DdpStatus, OptimalControlProblem};
use sitstand_core::solvers::sensitivity::{WeightDirection, weight_sensitivity};

/// A damped pendulum swung up, its five weights the parameters: effort, a
/// posture-speed mix, a speed hinge above 3 rad/s, and the terminal angle and
/// speed; a torque limit that binds at the start, and optionally a hard state
/// constraint (augmented Lagrangian) on the speed.
#[derive(Clone)]
struct Pendulum {
    w: [f64; 5],
    umax: f64,
    speed_cap: Option<f64>,
}

impl OptimalControlProblem for Pendulum {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn knots(&self) -> usize {
        60
    }
    fn running_dim(&self) -> usize {
        3
    }
    fn terminal_dim(&self) -> usize {
        2
    }
    fn constraint_dim(&self) -> usize {
        usize::from(self.speed_cap.is_some())
    }
    fn dynamics<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], next: &mut [T]) {
        // semi-implicit Euler: the new speed moves the angle
        let h = 0.05;
        let acc = u[0] - x[0].sin() * 9.81 - x[1] * 0.1;
        next[1] = x[1] + acc * h;
        next[0] = x[0] + next[1] * h;
    }
    fn running<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], u: &[T], r: &mut [T]) {
        r[0] = u[0];
        r[1] = x[1] * 0.3 + x[0].sin() * 0.1;
        let e = x[1] - 3.0;
        r[2] = if e.val() > 0.0 { e } else { T::c(0.0) };
    }
    fn running_weights(&self, _k: usize, w: &mut [f64]) {
        w.copy_from_slice(&[self.w[0], self.w[1], self.w[2]]);
    }
    fn terminal<T: Scalar>(&self, _: &mut (), x: &[T], r: &mut [T]) {
        r[0] = x[0] - std::f64::consts::PI;
        r[1] = x[1];
    }
    fn terminal_weights(&self, w: &mut [f64]) {
        w.copy_from_slice(&[self.w[3], self.w[4]]);
    }
    fn constraints<T: Scalar>(&self, _: &mut (), _k: usize, x: &[T], g: &mut [T]) {
        if let Some(c) = self.speed_cap {
            g[0] = x[1] - c;
        }
    }
    fn control_bounds(&self, _k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = -self.umax;
        hi[0] = self.umax;
    }
}

/// Converged, or stopped at the noise floor of the cost (no step decreases it):
/// both leave an iterate as stationary as double precision allows.
fn at_optimum(s: &DdpStatus) -> bool {
    match s {
        DdpStatus::Converged => true,
        DdpStatus::NumericalFailure(why) => why.starts_with("no step decreases the cost"),
        _ => false,
    }
}

fn tight() -> DdpSettings {
    DdpSettings {
        max_iterations: 3000,
        cost_tolerance: 1e-15,
        gradient_tolerance: 1e-11,
        constraint_tolerance: 1e-4,
        max_outer_iterations: 30,
        parallel: false,
        ..DdpSettings::default()
    }
}

/// The direction of weight `p` (log scale: `θ_p ∂w/∂θ_p`).
fn direction(pb: &Pendulum, p: usize) -> WeightDirection {
    let n = pb.knots();
    let mut running = vec![0.0; n * 3];
    let mut terminal = vec![0.0; 2];
    if p < 3 {
        for k in 0..n {
            running[k * 3 + p] = pb.w[p];
        }
    } else {
        terminal[p - 3] = pb.w[p];
    }
    WeightDirection { running, terminal }
}

fn check_against_finite_differences(pb: &Pendulum, with_bounds_active: bool, tol: f64) {
    let u0 = vec![0.0; pb.knots()];
    let x0 = [0.0, 0.0];
    let base = Ddp::new(pb, tight()).solve(&x0, &u0);
    assert!(at_optimum(&base.status), "{:?}", base.status);
    let dirs: Vec<WeightDirection> = (0..5).map(|p| direction(pb, p)).collect();
    let sens = weight_sensitivity(pb, &base, &dirs).unwrap();
    println!(
        "stationarity {:.2e}, active bounds {}",
        sens.stationarity, sens.active_bounds
    );
    assert!(sens.stationarity < 1e-5, "{}", sens.stationarity);
    if with_bounds_active {
        assert!(sens.active_bounds > 0, "the torque limit should bind");
    }
    // a step well above the solves' convergence noise (stationarity ~1e-8 in a
    // Hessian with small eigenvalues) and small enough for an O(h²) truncation
    // error near 1e-4 relative
    let h = 1e-2;
    for p in (0..5).filter(|p| pb.w[*p] != 0.0) {
        let solve_at = |s: f64| {
            let mut q = pb.clone();
            q.w[p] *= s.exp();
            // warm start from the base optimum
            let sol = Ddp::new(&q, tight()).solve(&x0, &base.u);
            assert!(at_optimum(&sol.status), "{:?}", sol.status);
            sol
        };
        let (plus, minus) = (solve_at(h), solve_at(-h));
        let scale = sens.dx[p].iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(scale > 1e-6, "weight {p} moves nothing");
        let mut worst = 0.0f64;
        for i in 0..base.x.len() {
            let fd = (plus.x[i] - minus.x[i]) / (2.0 * h);
            worst = worst.max((fd - sens.dx[p][i]).abs());
        }
        let mut worst_u = 0.0f64;
        let scale_u = sens.du[p].iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for i in 0..base.u.len() {
            let fd = (plus.u[i] - minus.u[i]) / (2.0 * h);
            worst_u = worst_u.max((fd - sens.du[p][i]).abs());
        }
        println!(
            "weight {p}: max |dx| {scale:.3e}, max error {worst:.2e}; max |du| {scale_u:.3e}, error {worst_u:.2e}"
        );
        assert!(
            worst < tol * scale,
            "weight {p}: {worst:.3e} vs {scale:.3e}"
        );
        assert!(
            worst_u < 3.0 * tol * scale_u,
            "weight {p}: {worst_u:.3e} vs {scale_u:.3e}"
        );
    }
}

#[test]
fn the_implicit_gradient_equals_finite_differences_of_whole_solves_on_a_pendulum() {
    // the hinge's weight zero: where a hinge switches on or off the optimum is
    // not twice differentiable in the weights (docs/ioc.md)
    let pb = Pendulum {
        w: [0.02, 1.0, 0.0, 300.0, 30.0],
        umax: 400.0,
        speed_cap: None,
    };
    check_against_finite_differences(&pb, false, 3e-3);
    // a torque limit that binds on 15 knots: the finite differences cross
    // knots where the bound is weakly active, so the agreement is looser
    let bounded = Pendulum { umax: 6.0, ..pb };
    check_against_finite_differences(&bounded, true, 2e-2);
}

#[test]
fn the_augmented_lagrangian_terms_count_as_cost_in_the_sensitivity() {
    // a hard speed cap that binds: the multipliers of the last inner solve
    // shape the optimum, and the sensitivity must see them
    let pb = Pendulum {
        w: [0.02, 1.0, 0.0, 300.0, 30.0],
        umax: 40.0,
        speed_cap: Some(1.5),
    };
    let sol = Ddp::new(&pb, tight()).solve(&[0.0, 0.0], &vec![0.0; pb.knots()]);
    assert!(
        sol.multipliers.iter().any(|l| *l > 0.0),
        "the cap should bind"
    );
    let peak = (0..=pb.knots())
        .map(|k| sol.x[2 * k + 1])
        .fold(0.0f64, f64::max);
    println!("peak speed {peak:.4} rad/s against the cap 1.5");
    // the multipliers move between the perturbed solves' outer loops and the
    // penalty is finite: the fixed-multiplier sensitivity is the O(1/μ)
    // approximation (5 % here; without the AL terms the capped knots would move
    // freely and the error would be of the order of the change itself)
    check_against_finite_differences(&pb, false, 0.1);
}

#[test]
fn a_direction_of_the_wrong_length_is_refused() {
    let pb = Pendulum {
        w: [0.02, 1.0, 50.0, 300.0, 30.0],
        umax: 4.0,
        speed_cap: None,
    };
    let sol = Ddp::new(&pb, tight()).solve(&[0.0, 0.0], &vec![0.0; pb.knots()]);
    let bad = WeightDirection {
        running: vec![0.0; 3],
        terminal: vec![0.0; 2],
    };
    let e = weight_sensitivity(&pb, &sol, &[bad]).unwrap_err();
    assert!(e.contains("weight direction 0"), "{e}");
}

/// The chair rise of `examples/chair_rise.toml` on a fixed horizon of 1.4 s.
fn chair_scenario() -> sitstand_core::io::scenario::Scenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/chair_rise.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let start = src.find("[task.free_time]").unwrap();
    let end = src.find("[ddp]").unwrap();
    let src = format!("{}{}", &src[..start], &src[end..])
        .replace("horizon = \"free\"", "horizon = 1.4")
        .replace("[ddp]\n", "[ddp]\ndt = 0.028\n");
    sitstand_core::io::scenario::Scenario::parse(&src, &path).unwrap()
}

#[test]
fn the_implicit_gradient_equals_finite_differences_on_the_chair_rise() {
    use sitstand_core::solvers::sensitivity::polish;
    use sitstand_core::strategies::continuation::{
        POLISH_TOLERANCE, get_weight, lower_settings, lower_solve, set_weight, weight_direction,
    };
    let sc = chair_scenario();
    let st = sitstand_core::methods::ddp::setup(&sc).unwrap();
    let wb = st.body_weight;
    // the fit's lower level: the DDP stopped early (relative cost change 1e-8),
    // then Newton steps applied as a feedback policy
    let settings = lower_settings(&DdpSettings::default());
    let p = &st.problem;
    let mut base = Ddp::new(p, settings.clone()).solve(&st.x0, &st.u0);
    assert!(at_optimum(&base.status), "{:?}", base.status);
    let before = sitstand_core::solvers::sensitivity::weight_sensitivity(p, &base, &[])
        .unwrap()
        .stationarity;
    let pol = polish(p, &st.x0, &mut base, 8, POLISH_TOLERANCE).unwrap();
    println!(
        "Newton polish: stationarity {before:.2e} -> {:.2e}, decrement {:.1e} in {} steps",
        pol.stationarity, pol.decrement, pol.steps
    );
    assert!(pol.decrement <= POLISH_TOLERANCE, "{pol:?}");
    assert!(pol.stationarity < 1e-6 * before, "{before:.2e} -> {pol:?}");
    // the same optimum as the former lower level's (the DDP run to a relative
    // cost change of 1e-14, itself still at |∇_u L| ~ 40, then polished): a
    // different path to it, so agreement is not built in
    let tight = DdpSettings {
        cost_tolerance: 1e-14,
        ..settings.clone()
    };
    let mut reference = Ddp::new(p, tight).solve(&st.x0, &st.u0);
    let unpolished = reference.cost;
    polish(p, &st.x0, &mut reference, 8, POLISH_TOLERANCE).unwrap();
    let dq = base
        .x
        .iter()
        .zip(&reference.x)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!(
        "cost {:.13e} polished from 1e-8, {:.13e} from 1e-14 ({unpolished:.13e} before); max |dx| {dq:.1e}",
        base.cost, reference.cost
    );
    assert!(base.cost <= unpolished, "{} {unpolished}", base.cost);
    assert!((base.cost - reference.cost).abs() < 1e-13 * base.cost);
    assert!(dq < 1e-6, "{dq:.2e}");
    let names = ["smoothness", "effort_knee", "final_velocity", "zmp"];
    let dirs: Vec<_> = names
        .iter()
        .map(|n| weight_direction(p, n, wb).unwrap())
        .collect();
    let sens = weight_sensitivity(p, &base, &dirs).unwrap();
    println!(
        "chair: {} iterations, stationarity {:.2e}",
        base.iterations, sens.stationarity
    );
    let nx = p.state_dim();
    let nq = p.nq();
    let h = 1e-2;
    for (i, name) in names.iter().enumerate() {
        let solve_at = |s: f64| {
            let mut q = p.clone();
            let w = get_weight(&q, name, wb).unwrap();
            set_weight(&mut q, name, w * s.exp(), wb);
            q.build_cost().unwrap();
            let (sol, pol) = lower_solve(&q, &st.x0, &base.u, &settings).unwrap();
            assert!(pol.decrement <= POLISH_TOLERANCE, "{name}: {pol:?}");
            sol
        };
        let (plus, minus) = (solve_at(h), solve_at(-h));
        // the joint angles along the motion
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for k in 0..=p.knots() {
            for j in 0..nq {
                let idx = k * nx + j;
                let fd = (plus.x[idx] - minus.x[idx]) / (2.0 * h);
                worst = worst.max((fd - sens.dx[i][idx]).abs());
                scale = scale.max(fd.abs());
            }
        }
        println!("{name}: max |dq/dlnw| {scale:.3e} rad, max error {worst:.2e}");
        if *name == "zmp" {
            // the ZMP window's hinge is inactive along this rise: W1 moves nothing
            assert!(scale < 1e-6 && worst < 1e-6, "{scale:.2e} {worst:.2e}");
            continue;
        }
        assert!(scale > 1e-4, "{name} should move the motion");
        // O(h²) truncation and the solves' rounding: 1.5e-5 of the largest
        // change seen with the policy polish (a few % with the DDP alone at 1e-14)
        let tol = 1e-3;
        assert!(worst < tol * scale, "{name}: {worst:.3e} vs {scale:.3e}");
    }
}

#[test]
fn the_predicted_warm_start_is_second_order_and_the_near_solve_finds_the_same_optimum() {
    use sitstand_core::strategies::continuation::{
        POLISH_TOLERANCE, Predictor, get_weight, lower_settings, lower_solve, lower_solve_near,
        predicted_warm_start, set_weight, weight_direction,
    };
    let sc = chair_scenario();
    let st = sitstand_core::methods::ddp::setup(&sc).unwrap();
    let wb = st.body_weight;
    let settings = lower_settings(&DdpSettings::default());
    let p = &st.problem;
    let names = ["smoothness", "effort_ankle"];
    let logw0: Vec<f64> = names
        .iter()
        .map(|n| get_weight(p, n, wb).unwrap().ln())
        .collect();
    let (base, _) = lower_solve(p, &st.x0, &st.u0, &settings).unwrap();
    let dirs: Vec<_> = names
        .iter()
        .map(|n| weight_direction(p, n, wb).unwrap())
        .collect();
    let sens = weight_sensitivity(p, &base, &dirs).unwrap();
    let near = Predictor {
        logw: logw0.clone(),
        sol: base.clone(),
        dx: sens.dx,
        du: sens.du,
    };
    let (nx, nq) = (p.state_dim(), p.nq());
    let angles_apart = |a: &[f64], b: &[f64]| {
        (0..=p.knots())
            .flat_map(|k| (0..nq).map(move |j| k * nx + j))
            .fold(0.0f64, |m, i| m.max((a[i] - b[i]).abs()))
    };
    // a step in both weights at once, at two lengths
    let mut errors = vec![];
    for step in [0.2, 0.1] {
        let logw: Vec<f64> = logw0
            .iter()
            .zip([1.0, -0.7])
            .map(|(w, d)| w + d * step)
            .collect();
        let mut q = p.clone();
        for (n, lw) in names.iter().zip(&logw) {
            set_weight(&mut q, n, lw.exp(), wb);
        }
        q.build_cost().unwrap();
        let (truth, pol) = lower_solve(&q, &st.x0, &base.u, &settings).unwrap();
        assert!(pol.decrement <= POLISH_TOLERANCE, "{pol:?}");
        let (xp, _, cost_pred) = predicted_warm_start(&q, &st.x0, &near, &logw).unwrap();
        let zero = angles_apart(&base.x, &truth.x);
        let first = angles_apart(&xp, &truth.x);
        let (near_sol, near_pol) = lower_solve_near(&q, &st.x0, &near, &logw, &settings).unwrap();
        println!(
            "step {step}: max |q − q*| {zero:.3e} from the old optimum, {first:.3e} predicted; \
             cost {cost_pred:.10e} predicted, {:.10e} optimum; near solve {} DDP iterations, {} Newton steps",
            truth.cost, near_sol.iterations, near_pol.steps
        );
        assert!(cost_pred >= truth.cost * (1.0 - 1e-12));
        // the near solve lands on the same optimum
        assert!(near_pol.decrement <= POLISH_TOLERANCE, "{near_pol:?}");
        assert!((near_sol.cost - truth.cost).abs() <= 1e-11 * truth.cost);
        assert!(angles_apart(&near_sol.x, &truth.x) < 1e-6);
        errors.push((zero, first));
    }
    let (z2, f2) = errors[0];
    let (z1, f1) = errors[1];
    // the old optimum is off by O(step), the prediction by O(step²): halving
    // the step halves the one and quarters the other
    assert!(f1 < 0.2 * z1, "prediction {f1:.2e} vs old optimum {z1:.2e}");
    let (r0, r1) = (z2 / z1, f2 / f1);
    println!("ratios at half the step: old optimum {r0:.2}, prediction {r1:.2}");
    assert!((1.6..2.5).contains(&r0), "{r0}");
    assert!((3.0..5.5).contains(&r1), "{r1}");
}
