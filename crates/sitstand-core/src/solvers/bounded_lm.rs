//! Box-bounded Levenberg-Marquardt for a nonlinear least-squares problem
//! `min ½ |r(p)|²`, `lo ≤ p ≤ hi`, with the Jacobian supplied by the caller, and
//! the identifiability of the optimum from its Gauss-Newton Hessian `JᵀJ`.
//!
//! The step solves `(JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr` (Marquardt 1963's scaling, so
//! that the step does not depend on the units of the parameters) on the free
//! set: a parameter at a bound whose gradient pushes it outward is held (the
//! projected step of active-set bounded LM, as in Kanzow, Yamashita & Fukushima
//! 2004, simplified); the step is then clipped into the box. A step is accepted
//! when it lowers the cost, and `λ` falls; otherwise `λ` rises and the step is
//! retried. Every evaluation is expensive here (optimal control solves), so
//! the caller is told which evaluated point was accepted: it keeps its warm
//! starts from that one.
//!
//! Rejected: a trust-region-reflective method (fmincon's, the seed's): more
//! evaluations per iteration for a handful of parameters; no maintained Rust
//! crate offers bounded LM or L-BFGS-B with a user Jacobian and a hook for the
//! accepted point (`levenberg-marquardt` has no bounds; `argmin`'s L-BFGS-B
//! solver needs only gradients but converges slower on a least-squares problem
//! with a good Gauss-Newton model).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// What the caller evaluates: residuals and their Jacobian at `p`.
pub trait Residuals {
    /// `r(p)` and `∂r/∂p` (`m × n`, row-major), or why the evaluation failed.
    fn evaluate(&mut self, p: &[f64]) -> Result<(Vec<f64>, Vec<f64>), String>;
    /// The last evaluated point became the iterate.
    fn accept(&mut self) {}
}

/// How the minimisation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum LmStatus {
    /// The projected gradient, the step or the relative cost change met its
    /// tolerance.
    Converged(String),
    /// The iteration cap came first.
    IterationLimit,
    /// No step lowered the cost before `λ` passed its cap: the iterate is the best
    /// point found (at the noise floor of the evaluations, or a kink).
    Stalled,
    /// The first evaluation failed: nothing was minimised.
    EvaluationFailed(String),
}

#[derive(Clone, Debug)]
/// Stopping rules, damping and trust radius of [`minimise`].
pub struct LmSettings {
    /// Cap on iterations (each one Gauss-Newton model and one or more evaluations).
    pub max_iterations: usize,
    /// Converged when the relative decrease of an accepted step, or the one the
    /// Gauss-Newton model predicts for the next step, is below this...
    pub cost_tolerance: f64,
    /// ...or the largest step component is below this...
    pub step_tolerance: f64,
    /// ...or the largest projected gradient component relative to the cost is.
    pub gradient_tolerance: f64,
    /// Starting Marquardt damping `λ`: ÷3 after an accepted step, ×4 after a rejected one.
    pub lambda_init: f64,
    /// Stalled once `λ` passes this.
    pub lambda_max: f64,
    /// Stalled after this many rejected steps in a row (each an evaluation):
    /// after `k` of them the damping is `4^k` times larger and the step that
    /// much shorter, below what noisy evaluations can tell apart.
    pub max_rejections: usize,
    /// Largest step component (a trust radius in the parameters; infinite:
    /// none). A longer damped step is scaled down to it; a rejected step halves
    /// the radius below the step's length, an accepted one doubles it back
    /// towards this. Where each evaluation is warm-started from the last
    /// accepted point, a far step is both likelier to be rejected and dearer to
    /// evaluate.
    pub max_step: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        LmSettings {
            max_iterations: 30,
            cost_tolerance: 1e-6,
            step_tolerance: 1e-4,
            gradient_tolerance: 1e-8,
            lambda_init: 1e-3,
            lambda_max: 1e8,
            max_rejections: usize::MAX,
            max_step: f64::INFINITY,
        }
    }
}

/// One accepted iterate.
#[derive(Clone, Debug)]
pub struct LmIterate {
    /// The iteration that accepted it (0: the start).
    pub iteration: usize,
    /// `½ |r|²` there.
    pub cost: f64,
    /// The damping `λ` after the step.
    pub lambda: f64,
    /// The parameters.
    pub p: Vec<f64>,
}

#[derive(Clone, Debug)]
/// What [`minimise`] returns: the iterate, its residuals and Jacobian, and the counts.
pub struct LmResult {
    /// How the minimisation ended.
    pub status: LmStatus,
    /// The iterate: the last accepted point (the start clamped into the box when none was).
    pub p: Vec<f64>,
    /// `½ |r|²` at `p`.
    pub cost: f64,
    /// `r(p)`.
    pub residuals: Vec<f64>,
    /// `∂r/∂p` at `p`, `m × n` row-major.
    pub jacobian: Vec<f64>,
    /// Iterations made.
    pub iterations: usize,
    /// Evaluations of the residuals, the failed ones included.
    pub evaluations: usize,
    /// Evaluations that failed (treated as an infinite cost).
    pub failed_evaluations: Vec<String>,
    /// Every accepted iterate, the start first.
    pub history: Vec<LmIterate>,
}

fn half_sq(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// `JᵀJ` (`n × n`) and `Jᵀr`.
fn normal_equations(j: &[f64], r: &[f64], n: usize) -> (DMatrix<f64>, DVector<f64>) {
    let m = r.len();
    let jm = DMatrix::from_row_slice(m, n, j);
    let jt = jm.transpose();
    (&jt * &jm, &jt * DVector::from_column_slice(r))
}

/// The free set at `p`: not at a bound that the descent direction `−g` leaves.
fn free_set(p: &[f64], g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| {
            let at_lo = p[i] <= lo[i] + 1e-12 * (1.0 + lo[i].abs()) && g[i] > 0.0;
            let at_hi = p[i] >= hi[i] - 1e-12 * (1.0 + hi[i].abs()) && g[i] < 0.0;
            !(at_lo || at_hi)
        })
        .collect()
}

/// The damped Gauss-Newton step on the free set (zero elsewhere).
fn damped_step(a: &DMatrix<f64>, g: &DVector<f64>, free: &[usize], lambda: f64) -> Vec<f64> {
    let n = g.len();
    let f = free.len();
    let mut m = DMatrix::zeros(f, f);
    let mut b = DVector::zeros(f);
    let dmax = (0..n).map(|i| a[(i, i)]).fold(0.0f64, f64::max);
    for (i, &fi) in free.iter().enumerate() {
        for (j, &fj) in free.iter().enumerate() {
            m[(i, j)] = a[(fi, fj)];
        }
        // Marquardt's scaling with a floor, so that a parameter the data do not
        // see still takes a bounded step
        m[(i, i)] += lambda * a[(fi, fi)].max(1e-9 * dmax.max(1e-300));
        b[i] = -g[fi];
    }
    let mut step = vec![0.0; n];
    if let Some(ch) = m.cholesky() {
        let x = ch.solve(&b);
        for (i, &fi) in free.iter().enumerate() {
            step[fi] = x[i];
        }
    }
    step
}

/// `−(gᵀs + ½ sᵀAs)` for the Gauss-Newton step `s` on the free set with a
/// negligible damping (so that a parameter the data do not see keeps the
/// system definite). Not clipped into the box: a clipped Gauss-Newton step can
/// raise the model while a shorter one lowers it, and the unclipped decrease
/// bounds what any step on the free set can promise.
fn predicted_decrease(a: &DMatrix<f64>, g: &DVector<f64>, free: &[usize]) -> f64 {
    let s = DVector::from_vec(damped_step(a, g, free, 1e-6));
    -(g.dot(&s) + 0.5 * s.dot(&(a * &s)))
}

/// Minimise `½ |r(p)|²` in the box from `p0` (clamped into it).
pub fn minimise<R: Residuals>(
    res: &mut R,
    p0: &[f64],
    lo: &[f64],
    hi: &[f64],
    settings: &LmSettings,
    observer: &dyn Fn(&LmIterate),
) -> LmResult {
    let n = p0.len();
    let p: Vec<f64> = (0..n).map(|i| p0[i].clamp(lo[i], hi[i])).collect();
    let ctx = Search {
        lo,
        hi,
        settings,
        observer,
    };
    let mut st = match LmState::start(res, p, &ctx) {
        Ok(st) => st,
        Err((p, e)) => return evaluation_failed(p, e),
    };
    let mut status = LmStatus::IterationLimit;
    let mut it = 0;
    while it < settings.max_iterations {
        it += 1;
        let (a, g) = normal_equations(&st.j, &st.r, n);
        let free = free_set(&st.p, &g, lo, hi);
        let model = Model { a, g, free };
        if let Some(s) = stationary(settings, &model, st.cost) {
            status = s;
            break;
        }
        if let Some(s) = damped_search(res, &mut st, &ctx, &model, it) {
            status = s;
            break;
        }
    }
    st.result(status, it)
}

/// The fixed inputs of a minimisation: the box, the settings and the observer
/// of accepted iterates.
struct Search<'a> {
    lo: &'a [f64],
    hi: &'a [f64],
    settings: &'a LmSettings,
    observer: &'a dyn Fn(&LmIterate),
}

/// The Gauss-Newton model at the iterate: `JᵀJ`, `Jᵀr` and the free set.
struct Model {
    a: DMatrix<f64>,
    g: DVector<f64>,
    free: Vec<usize>,
}

/// The iterate `p` with its residuals, Jacobian and cost, the damping `λ` and
/// trust radius, and the bookkeeping of the minimisation.
struct LmState {
    p: Vec<f64>,
    r: Vec<f64>,
    j: Vec<f64>,
    cost: f64,
    lambda: f64,
    radius: f64,
    evaluations: usize,
    failed: Vec<String>,
    history: Vec<LmIterate>,
}

/// An evaluated trial point: how far it moved from the iterate (largest
/// component), the evaluation and its cost (infinite when it failed).
struct Trial {
    p: Vec<f64>,
    moved: f64,
    out: Result<(Vec<f64>, Vec<f64>), String>,
    cost: f64,
}

impl LmState {
    /// The first evaluation, at `p`, accepted and observed as iterate 0; `p`
    /// and why when it failed.
    fn start<R: Residuals>(
        res: &mut R,
        p: Vec<f64>,
        ctx: &Search<'_>,
    ) -> Result<Self, (Vec<f64>, String)> {
        let failed = vec![];
        let (r, j) = match res.evaluate(&p) {
            Ok(v) => v,
            Err(e) => return Err((p, e)),
        };
        res.accept();
        let cost = half_sq(&r);
        let lambda = ctx.settings.lambda_init;
        let evaluations = 1;
        let history = vec![LmIterate {
            iteration: 0,
            cost,
            lambda,
            p: p.clone(),
        }];
        (ctx.observer)(&history[0]);
        Ok(LmState {
            p,
            r,
            j,
            cost,
            lambda,
            radius: ctx.settings.max_step,
            evaluations,
            failed,
            history,
        })
    }

    /// The result of the minimisation, after `it` iterations.
    fn result(self, status: LmStatus, it: usize) -> LmResult {
        LmResult {
            status,
            p: self.p,
            cost: self.cost,
            residuals: self.r,
            jacobian: self.j,
            iterations: it,
            evaluations: self.evaluations,
            failed_evaluations: self.failed,
            history: self.history,
        }
    }
}

/// The result when the first evaluation, at `p`, failed: nothing was minimised.
fn evaluation_failed(p: Vec<f64>, e: String) -> LmResult {
    LmResult {
        status: LmStatus::EvaluationFailed(e),
        p,
        cost: f64::NAN,
        residuals: vec![],
        jacobian: vec![],
        iterations: 0,
        evaluations: 1,
        failed_evaluations: vec![],
        history: vec![],
    }
}

/// Converged when the projected gradient is small relative to the cost (or
/// nothing is free), or when the decrease the Gauss-Newton model promises for
/// its (nearly) undamped step is below the cost tolerance: then no step can be
/// told apart from the noise of the evaluations, and trying (λ rising until it
/// passes its cap) costs an evaluation per try.
fn stationary(settings: &LmSettings, m: &Model, cost: f64) -> Option<LmStatus> {
    let pg = m.free.iter().map(|&i| m.g[i].abs()).fold(0.0f64, f64::max);
    if pg <= settings.gradient_tolerance * cost.max(1e-300) || m.free.is_empty() {
        return Some(LmStatus::Converged(format!("projected gradient {pg:.2e}")));
    }
    let promised = predicted_decrease(&m.a, &m.g, &m.free);
    if promised <= settings.cost_tolerance * cost {
        return Some(LmStatus::Converged(format!(
            "predicted decrease {:.2e} of the cost",
            promised / cost.max(1e-300)
        )));
    }
    None
}

/// Damped steps from the iterate until one lowers the cost (`λ ×4` and the
/// radius halved below the step after each rejection). None once a step is
/// accepted and the minimisation goes on; the status when it ends (converged
/// on the accepted step, or stalled).
fn damped_search<R: Residuals>(
    res: &mut R,
    st: &mut LmState,
    ctx: &Search<'_>,
    m: &Model,
    it: usize,
) -> Option<LmStatus> {
    let settings = ctx.settings;
    let mut rejected = 0;
    loop {
        let trial = evaluate_step(res, st, ctx, m);
        if trial.cost < st.cost {
            return accept_trial(res, st, ctx, it, trial);
        }
        let moved = trial.moved;
        st.lambda *= 4.0;
        if settings.max_step.is_finite() {
            st.radius = 0.5 * moved;
        }
        rejected += 1;
        if st.lambda > settings.lambda_max || moved < 1e-12 || rejected >= settings.max_rejections {
            return Some(LmStatus::Stalled);
        }
    }
}

/// The damped step at the current `λ`, shortened to the trust radius and
/// clipped into the box, and its evaluation (a failure recorded, its cost
/// infinite).
fn evaluate_step<R: Residuals>(
    res: &mut R,
    st: &mut LmState,
    ctx: &Search<'_>,
    m: &Model,
) -> Trial {
    let (n, lo, hi, p) = (st.p.len(), ctx.lo, ctx.hi, &st.p);
    let mut step = damped_step(&m.a, &m.g, &m.free, st.lambda);
    let longest = step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if longest > st.radius {
        step.iter_mut().for_each(|v| *v *= st.radius / longest);
    }
    let trial: Vec<f64> = (0..n)
        .map(|i| (p[i] + step[i]).clamp(lo[i], hi[i]))
        .collect();
    let moved = (0..n)
        .map(|i| (trial[i] - p[i]).abs())
        .fold(0.0f64, f64::max);
    st.evaluations += 1;
    let out = res.evaluate(&trial);
    let new_cost = match &out {
        Ok((rn, _)) => half_sq(rn),
        Err(e) => {
            st.failed.push(e.clone());
            f64::INFINITY
        }
    };
    Trial {
        p: trial,
        moved,
        out,
        cost: new_cost,
    }
}

/// The trial becomes the iterate: `λ ÷3`, the radius doubled back towards
/// `max_step`, the iterate observed; converged when its relative decrease or
/// its step met the tolerance.
fn accept_trial<R: Residuals>(
    res: &mut R,
    st: &mut LmState,
    ctx: &Search<'_>,
    it: usize,
    trial: Trial,
) -> Option<LmStatus> {
    let settings = ctx.settings;
    let Trial {
        p: trial,
        moved,
        out,
        cost: new_cost,
    } = trial;
    res.accept();
    let (rn, jn) = out.expect("a finite cost comes from an evaluation");
    let decrease = (st.cost - new_cost) / st.cost.max(1e-300);
    (st.p, st.r, st.j, st.cost) = (trial, rn, jn, new_cost);
    st.lambda = (st.lambda / 3.0).max(1e-12);
    st.radius = (2.0 * st.radius).min(settings.max_step);
    let rec = LmIterate {
        iteration: it,
        cost: st.cost,
        lambda: st.lambda,
        p: st.p.clone(),
    };
    (ctx.observer)(&rec);
    st.history.push(rec);
    if decrease < settings.cost_tolerance {
        return Some(LmStatus::Converged(format!(
            "relative decrease {decrease:.2e}"
        )));
    }
    if moved < settings.step_tolerance {
        return Some(LmStatus::Converged(format!("step {moved:.2e}")));
    }
    None
}

/// What the Gauss-Newton Hessian at an optimum says of each parameter.
#[derive(Clone, Debug)]
pub struct Identifiability {
    /// Condition number of `JᵀJ` over the free parameters (∞ when singular).
    pub condition: f64,
    /// Standard errors `sqrt(σ² [(JᵀJ)⁻¹]_ii)`, `σ² = |r|² / (m − n)`; ∞ where the
    /// data do not determine the parameter.
    pub standard_errors: Vec<f64>,
    /// Eigenvalues of `JᵀJ`, ascending.
    pub eigenvalues: Vec<f64>,
}

/// Standard errors and conditioning at `(r, J)`: the covariance is the
/// pseudo-inverse over eigenvalues above `1e-12 ×` the largest; a parameter
/// with weight in a dropped direction has an infinite error.
pub fn identifiability(r: &[f64], j: &[f64], n: usize) -> Identifiability {
    let m = r.len();
    let (a, _) = normal_equations(j, r, n);
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|x, y| eig.eigenvalues[*x].total_cmp(&eig.eigenvalues[*y]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let top = eigenvalues.last().copied().unwrap_or(0.0);
    let bottom = eigenvalues.first().copied().unwrap_or(0.0);
    let condition = if bottom > 0.0 {
        top / bottom
    } else {
        f64::INFINITY
    };
    let dof = m.saturating_sub(n).max(1) as f64;
    let sigma2 = 2.0 * half_sq(r) / dof;
    let mut se = vec![0.0; n];
    for i in 0..n {
        let mut var = 0.0;
        for k in 0..n {
            let l = eig.eigenvalues[k];
            let v = eig.eigenvectors[(i, k)];
            if l > 1e-12 * top && l > 0.0 {
                var += v * v / l;
            } else if v.abs() > 1e-3 {
                var = f64::INFINITY;
            }
        }
        se[i] = (sigma2 * var).sqrt();
    }
    Identifiability {
        condition,
        standard_errors: se,
        eigenvalues,
    }
}

/// Standard errors of the parameters that measurement noise of known standard
/// deviation `row_sd` (one per residual, independent) would give a
/// least-squares fit at `J`: the sandwich `(JᵀJ)⁻¹ Jᵀ Σ J (JᵀJ)⁻¹`, `Σ =
/// diag(row_sd²)`, which is `σ² (JᵀJ)⁻¹` for equal deviations. Unlike
/// [`identifiability`] it needs no residuals, so it can be computed before a
/// fit, at the truth of a synthetic check. Infinite where `JᵀJ` is singular
/// (an eigenvalue below `1e-12 ×` the largest).
pub fn predicted_standard_errors(j: &[f64], n: usize, row_sd: &[f64]) -> Vec<f64> {
    let m = row_sd.len();
    let jm = DMatrix::from_row_slice(m, n, j);
    let a = jm.transpose() * &jm;
    let eig = SymmetricEigen::new(a.clone());
    let top = eig.eigenvalues.iter().copied().fold(0.0f64, f64::max);
    if eig.eigenvalues.iter().any(|l| !(*l > 1e-12 * top)) {
        return vec![f64::INFINITY; n];
    }
    let Some(inv) = a.try_inverse() else {
        return vec![f64::INFINITY; n];
    };
    let mut js = jm.clone();
    for (r, sd) in row_sd.iter().enumerate() {
        js.row_mut(r).scale_mut(*sd);
    }
    let meat = js.transpose() * js;
    let cov = &inv * meat * &inv;
    (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as residuals `(10 (y − x²), 1 − x)`.
    struct Rosen;
    impl Residuals for Rosen {
        fn evaluate(&mut self, p: &[f64]) -> Result<(Vec<f64>, Vec<f64>), String> {
            let (x, y) = (p[0], p[1]);
            Ok((
                vec![10.0 * (y - x * x), 1.0 - x],
                vec![-20.0 * x, 10.0, -1.0, 0.0],
            ))
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum_and_respects_a_bound() {
        let s = LmSettings {
            max_iterations: 200,
            cost_tolerance: 1e-14,
            step_tolerance: 1e-10,
            ..LmSettings::default()
        };
        let r = minimise(&mut Rosen, &[-1.2, 1.0], &[-5.0; 2], &[5.0; 2], &s, &|_| {});
        assert!(matches!(r.status, LmStatus::Converged(_)), "{:?}", r.status);
        assert!((r.p[0] - 1.0).abs() < 1e-5 && (r.p[1] - 1.0).abs() < 1e-5);
        // with x ≤ 0.5 the constrained minimum is on the bound, y = x²
        let r = minimise(
            &mut Rosen,
            &[-1.2, 1.0],
            &[-5.0; 2],
            &[0.5, 5.0],
            &s,
            &|_| {},
        );
        assert!((r.p[0] - 0.5).abs() < 1e-9, "{:?}", r.p);
        assert!((r.p[1] - 0.25).abs() < 1e-5, "{:?}", r.p);
    }

    #[test]
    fn a_trust_radius_bounds_every_step_and_still_reaches_the_minimum() {
        let s = LmSettings {
            max_iterations: 400,
            cost_tolerance: 1e-14,
            step_tolerance: 1e-10,
            max_step: 0.1,
            ..LmSettings::default()
        };
        let r = minimise(&mut Rosen, &[-1.2, 1.0], &[-5.0; 2], &[5.0; 2], &s, &|_| {});
        assert!(matches!(r.status, LmStatus::Converged(_)), "{:?}", r.status);
        assert!((r.p[0] - 1.0).abs() < 1e-5 && (r.p[1] - 1.0).abs() < 1e-5);
        for w in r.history.windows(2) {
            let d = (0..2)
                .map(|i| (w[1].p[i] - w[0].p[i]).abs())
                .fold(0.0, f64::max);
            assert!(d <= 0.1 + 1e-12, "step {d} from {:?}", w[0].p);
        }
        // the unbounded fit takes a longer first step than the radius allows
        let free = LmSettings {
            max_step: f64::INFINITY,
            ..s
        };
        let u = minimise(
            &mut Rosen,
            &[-1.2, 1.0],
            &[-5.0; 2],
            &[5.0; 2],
            &free,
            &|_| {},
        );
        let first = (0..2)
            .map(|i| (u.history[1].p[i] - u.history[0].p[i]).abs())
            .fold(0.0, f64::max);
        assert!(first > 0.1, "{first}");
    }

    /// A linear fit `r = (p0 + p1 t − y)` whose evaluations carry a noise of
    /// 1e-7 in the residuals and the Jacobian (a lower level solved to a
    /// tolerance): at the optimum the gradient is that noise, far above the
    /// gradient tolerance, and no step lowers the cost reliably.
    struct NoisyLine {
        calls: u64,
    }
    impl Residuals for NoisyLine {
        fn evaluate(&mut self, p: &[f64]) -> Result<(Vec<f64>, Vec<f64>), String> {
            self.calls += 1;
            let noise = |i: u64| {
                let h = (self.calls * 7919 + i * 104_729) % 1000;
                1e-7 * (h as f64 / 500.0 - 1.0)
            };
            let mut r = vec![];
            let mut j = vec![];
            for i in 0..10u64 {
                let t = i as f64 / 3.0;
                let y = 1.0 + 2.0 * t + if i % 2 == 0 { 0.1 } else { -0.1 };
                r.push(p[0] + p[1] * t - y + noise(i));
                j.extend([1.0 + noise(i + 20), t + noise(i + 40)]);
            }
            Ok((r, j))
        }
    }

    #[test]
    fn stops_when_the_model_promises_less_than_the_cost_tolerance() {
        let mut f = NoisyLine { calls: 0 };
        let s = LmSettings {
            step_tolerance: 0.0,
            ..LmSettings::default()
        };
        let r = minimise(&mut f, &[0.0, 0.0], &[-5.0; 2], &[5.0; 2], &s, &|_| {});
        // one step reaches the optimum of a linear problem; the next is not tried
        let LmStatus::Converged(why) = &r.status else {
            panic!("{:?}", r.status);
        };
        assert!(why.contains("predicted decrease"), "{why}");
        assert!(r.evaluations <= 3, "{} evaluations", r.evaluations);
        assert!(
            (r.p[0] - 1.0).abs() < 0.1 && (r.p[1] - 2.0).abs() < 0.05,
            "{:?}",
            r.p
        );
    }

    #[test]
    fn standard_errors_match_the_linear_regression_closed_form() {
        // r = a + b t − y: the OLS covariance σ² (XᵀX)⁻¹
        let t: Vec<f64> = (0..20).map(|i| i as f64 / 4.0).collect();
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 1.0 + 2.0 * t + 0.1 * ((i * 7 % 5) as f64 - 2.0))
            .collect();
        let n = t.len() as f64;
        let (st, stt) = (t.iter().sum::<f64>(), t.iter().map(|v| v * v).sum::<f64>());
        let sy = y.iter().sum::<f64>();
        let sty = t.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
        let det = n * stt - st * st;
        let b = (n * sty - st * sy) / det;
        let a = (sy - b * st) / n;
        let r: Vec<f64> = t.iter().zip(&y).map(|(t, y)| a + b * t - y).collect();
        let j: Vec<f64> = t.iter().flat_map(|t| [1.0, *t]).collect();
        let s2 = r.iter().map(|v| v * v).sum::<f64>() / (n - 2.0);
        let id = identifiability(&r, &j, 2);
        assert!((id.standard_errors[0] - (s2 * stt / det).sqrt()).abs() < 1e-10);
        assert!((id.standard_errors[1] - (s2 * n / det).sqrt()).abs() < 1e-10);
        // a parameter the residuals do not depend on is not identified
        let j0: Vec<f64> = t.iter().flat_map(|t| [1.0, *t, 0.0]).collect();
        let id = identifiability(&r, &j0, 3);
        assert!(id.standard_errors[2].is_infinite() && id.condition.is_infinite());
        assert!(id.standard_errors[0].is_finite());
        // the noise-predicted errors: σ √[(XᵀX)⁻¹]_ii for equal deviations σ
        let sd = vec![0.3; t.len()];
        let pse = predicted_standard_errors(&j, 2, &sd);
        assert!((pse[0] - 0.3 * (stt / det).sqrt()).abs() < 1e-12, "{pse:?}");
        assert!((pse[1] - 0.3 * (n / det).sqrt()).abs() < 1e-12, "{pse:?}");
        // noise on the first half only: the intercept's error from the
        // estimator's weights c = (XᵀX)⁻¹ Xᵀ, Var = Σ c_i² σ_i²
        let half: Vec<f64> = (0..t.len())
            .map(|i| if i < 10 { 0.3 } else { 0.0 })
            .collect();
        let var_a: f64 = t
            .iter()
            .zip(&half)
            .map(|(ti, s)| ((stt - st * ti) / det * s).powi(2))
            .sum();
        let pse = predicted_standard_errors(&j, 2, &half);
        assert!(
            (pse[0] - var_a.sqrt()).abs() < 1e-12,
            "{pse:?} {}",
            var_a.sqrt()
        );
        assert!(predicted_standard_errors(&j0, 3, &sd)[2].is_infinite());
    }
}
