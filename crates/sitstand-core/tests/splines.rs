//! B-splines against the plain Cox-de Boor recursion, finite differences, their
//! end conditions and the convex-hull property.

mod common;
use common::*;
use sitstand_core::splines::BSpline;

/// Cox-de Boor, written straight from the definition (independent of the library's
/// algorithm A2.3): N_{i,0} = [u_i ≤ t < u_{i+1}], then the two-term recursion.
fn cox_de_boor(knots: &[f64], i: usize, p: usize, t: f64) -> f64 {
    if p == 0 {
        let last = knots[knots.len() - 1];
        let inside = knots[i] <= t && t < knots[i + 1];
        // the closed right end belongs to the last non-empty span
        let at_end = t == last && knots[i + 1] == last && knots[i] < last;
        return if inside || at_end { 1.0 } else { 0.0 };
    }
    let mut v = 0.0;
    let d1 = knots[i + p] - knots[i];
    if d1 > 0.0 {
        v += (t - knots[i]) / d1 * cox_de_boor(knots, i, p - 1, t);
    }
    let d2 = knots[i + p + 1] - knots[i + 1];
    if d2 > 0.0 {
        v += (knots[i + p + 1] - t) / d2 * cox_de_boor(knots, i + 1, p - 1, t);
    }
    v
}

#[test]
fn basis_equals_cox_de_boor_and_sums_to_one() {
    let mut r = rng(31);
    for (p, n) in [(3, 8), (5, 9), (3, 4), (2, 6), (5, 12)] {
        let b = BSpline::new(p, n, 0.0, 4.0).unwrap();
        assert_eq!(b.knots.len(), n + p + 1);
        for k in 0..60 {
            let t = if k == 0 {
                0.0
            } else if k == 1 {
                4.0
            } else {
                uniform(&mut r, 0.0, 4.0)
            };
            let full = b.row(t, 0);
            let sum: f64 = full.iter().sum();
            assert!(
                (sum - 1.0).abs() < 1e-13,
                "partition of unity at {t}: {sum}"
            );
            for i in 0..n {
                let want = cox_de_boor(&b.knots, i, p, t);
                assert!(
                    (full[i] - want).abs() < 1e-13,
                    "p={p} n={n} N_{i}({t}) = {} vs {want}",
                    full[i]
                );
                assert!(full[i] >= -1e-15);
            }
            // derivatives of a partition of unity sum to zero
            for d in 1..=3.min(p) {
                let s: f64 = b.row(t, d).iter().sum();
                assert!(s.abs() < 1e-9, "d={d}: {s}");
            }
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    let mut r = rng(32);
    for (p, n) in [(3, 8), (5, 10)] {
        let b = BSpline::new(p, n, 0.0, 2.0).unwrap();
        let c = vec(&mut r, n, -1.0, 1.0);
        let h = 1e-5;
        for _ in 0..40 {
            let t = uniform(&mut r, 0.05, 1.95);
            for d in 0..3 {
                let fd = (b.eval(&c, t + h, d) - b.eval(&c, t - h, d)) / (2.0 * h);
                let an = b.eval(&c, t, d + 1);
                assert!(
                    (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                    "p={p} d={}: {an} vs {fd}",
                    d + 1
                );
            }
        }
        // past the degree, derivatives vanish
        assert_eq!(b.eval(&c, 1.0, p + 1), 0.0);
    }
}

#[test]
fn end_conditions_and_the_convex_hull() {
    let b = BSpline::new(3, 8, 0.0, 4.0).unwrap();
    let mut c = vec![0.3; 8];
    // a cubic holds value and rate at each end (the paper's rest-to-rest poses)
    b.clamp_ends(&mut c, &[1.2, 0.0], &[-0.1, 0.0]).unwrap();
    assert!((b.eval(&c, 0.0, 0) - 1.2).abs() < 1e-14 && b.eval(&c, 0.0, 1).abs() < 1e-13);
    assert!((b.eval(&c, 4.0, 0) + 0.1).abs() < 1e-14 && b.eval(&c, 4.0, 1).abs() < 1e-13);
    // the clamped end points are the boundary values
    assert!((c[0] - 1.2).abs() < 1e-15 && (c[7] + 0.1).abs() < 1e-15);
    let b5 = BSpline::new(5, 10, 0.0, 1.0).unwrap();
    let mut c5 = vec![0.0; 10];
    b5.clamp_ends(&mut c5, &[1.0, 0.5, -2.0], &[0.0, 0.0, 0.0])
        .unwrap();
    for (d, want) in [1.0, 0.5, -2.0].iter().enumerate() {
        assert!((b5.eval(&c5, 0.0, d) - want).abs() < 1e-10, "d={d}");
        assert!(b5.eval(&c5, 1.0, d).abs() < 1e-10);
    }
    assert!(b.clamp_ends(&mut c, &[0.0, 0.0, 0.0, 0.0], &[0.0]).is_err());
    // bounds on the control points bound the curve everywhere
    let mut r = rng(33);
    for _ in 0..50 {
        let c = vec(&mut r, 8, -200.0, 200.0);
        for k in 0..=400 {
            let v = b.eval(&c, 4.0 * k as f64 / 400.0, 0);
            assert!(v.abs() <= 200.0 + 1e-9);
        }
    }
    assert!(BSpline::new(3, 3, 0.0, 1.0).is_err() && BSpline::new(3, 8, 1.0, 1.0).is_err());
}
