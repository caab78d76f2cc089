//! The SQP solver on standard test problems with known optima, and on an
//! infeasible one.

use sitstand_core::Scalar;
use sitstand_core::solvers::sqp::{NlpProblem, Sqp, SqpSettings, SqpStatus};

/// Hock-Schittkowski 71: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1x2x3x4 ≥ 25,
/// Σ x² = 40, 1 ≤ x ≤ 5. Optimum 17.0140173 at (1, 4.7429994, 3.8211503, 1.3794082).
struct Hs71;
impl NlpProblem for Hs71 {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn n(&self) -> usize {
        4
    }
    fn n_eq(&self) -> usize {
        1
    }
    fn n_ineq(&self) -> usize {
        1
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        lo.fill(1.0);
        hi.fill(5.0);
    }
    fn evaluate<T: Scalar>(&self, _: &mut (), x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        ce[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] - 40.0;
        ci[0] = -(x[0] * x[1] * x[2] * x[3]) + 25.0;
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
}

/// Hock-Schittkowski 35: a convex quadratic with one linear inequality, x ≥ 0.
/// Optimum 1/9 at (4/3, 7/9, 4/9).
struct Hs35;
impl NlpProblem for Hs35 {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn n(&self) -> usize {
        3
    }
    fn n_eq(&self) -> usize {
        0
    }
    fn n_ineq(&self) -> usize {
        1
    }
    fn bounds(&self, lo: &mut [f64], _hi: &mut [f64]) {
        lo.fill(0.0);
    }
    fn evaluate<T: Scalar>(&self, _: &mut (), x: &[T], _ce: &mut [T], ci: &mut [T]) -> T {
        ci[0] = x[0] + x[1] + x[2] * 2.0 - 3.0;
        -(x[0] * 8.0) - x[1] * 6.0 - x[2] * 4.0
            + 9.0
            + x[0] * x[0] * 2.0
            + x[1] * x[1] * 2.0
            + x[2] * x[2]
            + x[0] * x[1] * 2.0
            + x[0] * x[2] * 2.0
    }
}

/// No point is both in the unit disc and on the far side of x1 + x2 = 4.
struct Infeasible;
impl NlpProblem for Infeasible {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn n(&self) -> usize {
        2
    }
    fn n_eq(&self) -> usize {
        0
    }
    fn n_ineq(&self) -> usize {
        2
    }
    fn bounds(&self, _lo: &mut [f64], _hi: &mut [f64]) {}
    fn evaluate<T: Scalar>(&self, _: &mut (), x: &[T], _ce: &mut [T], ci: &mut [T]) -> T {
        ci[0] = -(x[0] + x[1]) + 4.0;
        ci[1] = x[0] * x[0] + x[1] * x[1] - 1.0;
        x[0] * x[0] + x[1] * x[1]
    }
}

/// Rosenbrock's valley on a circle: an equality, a curved objective.
struct RosenbrockCircle;
impl NlpProblem for RosenbrockCircle {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn n(&self) -> usize {
        2
    }
    fn n_eq(&self) -> usize {
        1
    }
    fn n_ineq(&self) -> usize {
        0
    }
    fn bounds(&self, _lo: &mut [f64], _hi: &mut [f64]) {}
    fn evaluate<T: Scalar>(&self, _: &mut (), x: &[T], ce: &mut [T], _ci: &mut [T]) -> T {
        ce[0] = x[0] * x[0] + x[1] * x[1] - 2.0;
        let a = -x[0] + 1.0;
        let b = x[1] - x[0] * x[0];
        a * a + b * b * 100.0
    }
}

#[test]
fn hock_schittkowski_71() {
    let s = Sqp::new(&Hs71, SqpSettings::default()).solve(&[1.0, 5.0, 5.0, 1.0]);
    assert_eq!(s.status, SqpStatus::Converged, "{s:?}");
    assert!((s.objective - 17.0140173).abs() < 1e-6, "{}", s.objective);
    let want = [1.0, 4.7429994, 3.8211503, 1.3794082];
    for i in 0..4 {
        assert!((s.x[i] - want[i]).abs() < 1e-5, "{:?}", s.x);
    }
    assert!(s.constraint_violation < 1e-8 && s.kkt_residual < 1e-4);
}

#[test]
fn hock_schittkowski_35() {
    let s = Sqp::new(&Hs35, SqpSettings::default()).solve(&[0.5, 0.5, 0.5]);
    assert_eq!(s.status, SqpStatus::Converged, "{s:?}");
    assert!((s.objective - 1.0 / 9.0).abs() < 1e-8, "{}", s.objective);
    for (x, w) in s.x.iter().zip([4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]) {
        assert!((x - w).abs() < 1e-6);
    }
    // the multiplier of the active inequality: 2/9
    assert!(
        (s.multipliers_ineq[0] - 2.0 / 9.0).abs() < 1e-5,
        "{:?}",
        s.multipliers_ineq
    );
}

#[test]
fn equality_on_a_curved_valley() {
    // from the right half of the circle; from the left a local minimum near (−1, 1) is as valid
    let s = Sqp::new(&RosenbrockCircle, SqpSettings::default()).solve(&[1.3, 0.4]);
    assert_eq!(s.status, SqpStatus::Converged, "{s:?}");
    // (1, 1) lies on the circle and zeroes the objective
    assert!(
        s.objective < 1e-10 && (s.x[0] - 1.0).abs() < 1e-5 && (s.x[1] - 1.0).abs() < 1e-5,
        "{s:?}"
    );
}

#[test]
fn an_infeasible_problem_is_reported() {
    let s = Sqp::new(&Infeasible, SqpSettings::default()).solve(&[0.1, 0.2]);
    assert!(
        matches!(s.status, SqpStatus::Infeasible { .. }),
        "{:?}",
        s.status
    );
    assert!(s.constraint_violation > 0.5);
}

/// HS71 with its objective in other units (× 10⁵).
struct Hs71Scaled;
impl NlpProblem for Hs71Scaled {
    type Scratch<T: Scalar> = ();
    fn scratch<T: Scalar>(&self) {}
    fn n(&self) -> usize {
        4
    }
    fn n_eq(&self) -> usize {
        1
    }
    fn n_ineq(&self) -> usize {
        1
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        Hs71.bounds(lo, hi)
    }
    fn evaluate<T: Scalar>(&self, s: &mut (), x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        Hs71.evaluate(s, x, ce, ci) * 1e5
    }
}

#[test]
fn objective_scaling_reports_the_unscaled_optimum_and_multipliers() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let plain = Sqp::new(&Hs71, SqpSettings::default()).solve(&x0);
    let s = Sqp::new(
        &Hs71Scaled,
        SqpSettings {
            scale_objective: true,
            ..SqpSettings::default()
        },
    )
    .solve(&x0);
    assert!(s.status.is_solution(), "{:?}", s.status);
    // the same point; the objective and the multipliers in the problem's units
    for i in 0..4 {
        assert!((s.x[i] - plain.x[i]).abs() < 1e-5, "{:?}", s.x);
    }
    assert!(
        (s.objective / 1e5 - 17.0140173).abs() < 1e-6,
        "{}",
        s.objective
    );
    let (le, li) = (s.multipliers_eq[0] / 1e5, s.multipliers_ineq[0] / 1e5);
    assert!(
        (le - plain.multipliers_eq[0]).abs() < 1e-4 * (1.0 + le.abs())
            && (li - plain.multipliers_ineq[0]).abs() < 1e-4 * (1.0 + li.abs()),
        "{le} {li} against {:?} {:?}",
        plain.multipliers_eq,
        plain.multipliers_ineq
    );
    assert!(s.kkt_residual < 1e-4 * 1e5);
}

#[test]
fn an_invalid_start_is_reported_not_solved() {
    let sqp = Sqp::new(&Hs71, SqpSettings::default());
    for (x0, what) in [
        (
            vec![1.0, 5.0, 5.0],
            "x0 has 3 entries, the problem has 4 variables",
        ),
        (vec![1.0, 5.0, 5.0, 1.0, 0.0], "x0 has 5 entries"),
        (vec![1.0, f64::NAN, 5.0, 1.0], "x0[1] = NaN is not finite"),
        (
            vec![1.0, 5.0, 5.0, f64::NEG_INFINITY],
            "x0[3] = -inf is not finite",
        ),
    ] {
        let s = sqp.solve(&x0);
        match &s.status {
            SqpStatus::InvalidInput(why) => assert!(why.contains(what), "{why}"),
            st => panic!("{st:?}"),
        }
        assert!(!s.status.is_solution());
        assert_eq!(s.iterations, 0);
        assert!(s.objective.is_nan());
        assert_eq!((s.multipliers_eq.len(), s.multipliers_ineq.len()), (1, 1));
    }
}

#[test]
fn the_active_set_subproblem_reaches_the_same_optima_and_verdicts() {
    let set = SqpSettings {
        active_set_qp: true,
        ..SqpSettings::default()
    };
    let a = Sqp::new(&Hs71, set.clone()).solve(&[1.0, 5.0, 5.0, 1.0]);
    assert_eq!(a.status, SqpStatus::Converged, "{a:?}");
    assert!((a.objective - 17.0140173).abs() < 1e-6, "{}", a.objective);
    let b = Sqp::new(&Hs35, set.clone()).solve(&[0.5, 0.5, 0.5]);
    assert_eq!(b.status, SqpStatus::Converged, "{b:?}");
    assert!((b.objective - 1.0 / 9.0).abs() < 1e-8);
    assert!((b.multipliers_ineq[0] - 2.0 / 9.0).abs() < 1e-5);
    let c = Sqp::new(&RosenbrockCircle, set.clone()).solve(&[1.3, 0.4]);
    assert!(c.objective < 1e-10, "{c:?}");
    // infeasible linearisations fall back to the elastic QP, which says so
    let d = Sqp::new(&Infeasible, set).solve(&[0.1, 0.2]);
    assert!(
        matches!(d.status, SqpStatus::Infeasible { .. }),
        "{:?}",
        d.status
    );
}
