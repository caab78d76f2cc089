//! Bounded minimisation of a function of one variable where every evaluation is
//! expensive (a whole optimal control solve): Brent's (1973) method,
//! golden-section steps with parabolic interpolation, without derivatives.
//! Every evaluation is kept, so the caller can report the optima it saw, and the
//! best point evaluated is returned whatever the shape of the function.

/// How a bounded scalar minimisation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ScalarStatus {
    /// The minimum is bracketed to the tolerance inside the bounds.
    Converged,
    /// The minimum lies at the lower bound (within 1e-3 of the interval's width).
    AtLowerBound,
    /// The minimum lies at the upper bound (likewise).
    AtUpperBound,
    /// The evaluation budget ran out first.
    EvaluationLimit,
    /// An evaluation failed (its message).
    EvaluationFailed(String),
}

/// One evaluation: the point and the value there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarSample {
    /// The point.
    pub x: f64,
    /// The function's value there.
    pub value: f64,
}

#[derive(Clone, Debug)]
/// What [`minimise_brent`] returns.
pub struct ScalarMinimum {
    /// How the minimisation ended.
    pub status: ScalarStatus,
    /// The best point evaluated.
    pub best: ScalarSample,
    /// Every evaluation, in order.
    pub samples: Vec<ScalarSample>,
}

/// Settings: the bounds, the first point, the bracket width at which to stop
/// and the evaluation budget.
#[derive(Clone, Copy, Debug)]
pub struct ScalarSettings {
    /// The interval's lower bound.
    pub lower: f64,
    /// The interval's upper bound.
    pub upper: f64,
    /// The first point evaluated (clamped into the interval).
    pub start: f64,
    /// Stop when the minimum is bracketed to this width (in the variable's units).
    pub tolerance: f64,
    /// The evaluation budget.
    pub max_evaluations: usize,
}

/// Brent's (1973) bounded minimisation without derivatives: golden-section
/// steps with parabolic interpolation, for a function whose derivative is not
/// to be trusted (the optimal cost of a solve that converged only to a
/// tolerance, whose envelope derivative can be wrong by orders of magnitude).
/// Stops when the minimum is bracketed to `tolerance`; the best point is
/// returned with every evaluation.
pub fn minimise_brent<F>(settings: ScalarSettings, mut f: F) -> ScalarMinimum
where
    F: FnMut(f64) -> Result<f64, String>,
{
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let mut samples: Vec<ScalarSample> = vec![];
    let mut eval = |x: f64, samples: &mut Vec<ScalarSample>| -> Result<f64, String> {
        let value = f(x)?;
        samples.push(ScalarSample { x, value });
        Ok(value)
    };
    let x = settings.start.clamp(settings.lower, settings.upper);
    let fx = match eval(x, &mut samples) {
        Ok(v) => v,
        Err(why) => return finish(ScalarStatus::EvaluationFailed(why), samples),
    };
    let mut br = Brent::new(settings.lower, settings.upper, x, fx);
    loop {
        let m = 0.5 * (br.a + br.b);
        let tol1 = 1e-10 * br.x.abs() + 0.25 * settings.tolerance;
        let tol2 = 2.0 * tol1;
        if (br.x - m).abs() <= tol2 - 0.5 * (br.b - br.a) {
            break;
        }
        if samples.len() >= settings.max_evaluations {
            return finish(ScalarStatus::EvaluationLimit, samples);
        }
        let u = br.trial(m, tol1, tol2, golden);
        let fu = match eval(u, &mut samples) {
            Ok(v) => v,
            Err(why) => return finish(ScalarStatus::EvaluationFailed(why), samples),
        };
        br.update(u, fu);
    }
    finish(bound_status(&settings, br.x), samples)
}

/// The state of Brent's method: the bracket `[a, b]`, the best point `x`, the
/// second best `w` and the previous `w`, `v`, with their values, and the last
/// step `d` and the one before, `e`.
struct Brent {
    a: f64,
    b: f64,
    x: f64,
    w: f64,
    v: f64,
    fx: f64,
    fw: f64,
    fv: f64,
    d: f64,
    e: f64,
}

impl Brent {
    /// The start: the bracket and the one point evaluated.
    fn new(a: f64, b: f64, x: f64, fx: f64) -> Self {
        let (w, v, fw, fv) = (x, x, fx, fx);
        let (d, e) = (0.0f64, 0.0f64);
        Brent {
            a,
            b,
            x,
            w,
            v,
            fx,
            fw,
            fv,
            d,
            e,
        }
    }

    /// The next point to evaluate: the minimum of the parabola through `x`,
    /// `w`, `v` when it falls inside the bracket and the step shrinks, else a
    /// golden-section step into the larger part; at least `tol1` from `x`.
    fn trial(&mut self, m: f64, tol1: f64, tol2: f64, golden: f64) -> f64 {
        let Brent {
            a,
            b,
            x,
            w,
            v,
            fx,
            fw,
            fv,
            ..
        } = *self;
        let (mut d, mut e) = (self.d, self.e);
        let mut golden_step = true;
        if e.abs() > tol1 {
            // a parabola through x, w, v
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let e_old = e;
            if p.abs() < (0.5 * q * e_old).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if x < m { tol1 } else { -tol1 };
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x < m { b - x } else { a - x };
            d = golden * e;
        }
        (self.d, self.e) = (d, e);
        if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        }
    }

    /// The bracket and the three best points after evaluating `f(u) = fu`.
    fn update(&mut self, u: f64, fu: f64) {
        let x = self.x;
        if fu <= self.fx {
            if u < x {
                self.b = x;
            } else {
                self.a = x;
            }
            (self.v, self.fv, self.w, self.fw, self.x, self.fx) =
                (self.w, self.fw, x, self.fx, u, fu);
        } else {
            if u < x {
                self.a = u;
            } else {
                self.b = u;
            }
            if fu <= self.fw || self.w == x {
                (self.v, self.fv, self.w, self.fw) = (self.w, self.fw, u, fu);
            } else if fu <= self.fv || self.v == x || self.v == self.w {
                (self.v, self.fv) = (u, fu);
            }
        }
    }
}

/// Where the minimum was found: within 1e-3 of the interval's width from a
/// bound, or inside.
fn bound_status(settings: &ScalarSettings, x: f64) -> ScalarStatus {
    let span = settings.upper - settings.lower;
    if x - settings.lower < 1e-3 * span {
        ScalarStatus::AtLowerBound
    } else if settings.upper - x < 1e-3 * span {
        ScalarStatus::AtUpperBound
    } else {
        ScalarStatus::Converged
    }
}

/// The result: the best finite sample (NaN when none) and every evaluation.
fn finish(status: ScalarStatus, samples: Vec<ScalarSample>) -> ScalarMinimum {
    let best = samples
        .iter()
        .copied()
        .filter(|s| s.value.is_finite())
        .min_by(|p, q| p.value.total_cmp(&q.value))
        .unwrap_or(ScalarSample {
            x: f64::NAN,
            value: f64::NAN,
        });
    ScalarMinimum {
        status,
        best,
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(start: f64) -> ScalarSettings {
        ScalarSettings {
            lower: 0.5,
            upper: 4.0,
            start,
            tolerance: 1e-6,
            max_evaluations: 60,
        }
    }

    #[test]
    fn brent_finds_the_interior_minimum_without_derivatives() {
        // a/T + b T: minimum at sqrt(a/b), the shape of effort against time
        let (a, b) = (3.0, 1.3);
        for start in [0.6, 1.0, 3.9] {
            let m = minimise_brent(settings(start), |t| Ok(a / t + b * t));
            assert_eq!(m.status, ScalarStatus::Converged);
            assert!((m.best.x - (a / b).sqrt()).abs() < 1e-5, "{:?}", m.best);
            assert!(m.samples.len() < 40, "{} evaluations", m.samples.len());
        }
    }

    #[test]
    fn reports_a_minimum_at_a_bound() {
        let m = minimise_brent(settings(2.0), Ok);
        assert_eq!(m.status, ScalarStatus::AtLowerBound);
        assert!((m.best.x - 0.5).abs() < 1e-5, "{:?}", m.best);
        let m = minimise_brent(settings(2.0), |t| Ok(-t));
        assert_eq!(m.status, ScalarStatus::AtUpperBound);
        assert!((m.best.x - 4.0).abs() < 1e-5, "{:?}", m.best);
    }

    #[test]
    fn a_failed_evaluation_is_reported() {
        let m = minimise_brent(settings(2.0), |t| {
            if t > 2.1 { Err("no".into()) } else { Ok(-t) }
        });
        assert_eq!(m.status, ScalarStatus::EvaluationFailed("no".into()));
        assert_eq!(m.best.x, 2.0);
    }
}
