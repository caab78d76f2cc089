//! The two ways to choose the design: the bilevel projected-gradient search,
//! and one DDP with the design as states.

use super::{Lower, Setup, cohort_objective, ddp, keep_start, restart, solve_all};
use crate::io::scenario::CodesignSpec;
use crate::outcome::Progress;
use crate::problems::sts::FreeDesign;
use crate::solvers::ddp::{Ddp, DdpSolution, OptimalControlProblem};

/// The outer search's record.
#[derive(Clone, Debug, Default)]
pub(crate) struct Outer {
    /// The design reached, in the parameters' own units.
    pub(crate) design: Vec<f64>,
    /// The cohort's objective there.
    pub(crate) objective: f64,
    /// The objective's gradient there, per parameter unit (0 for held ones).
    pub(crate) gradient: Vec<f64>,
    /// Accepted steps.
    pub(crate) iterations: usize,
    /// Designs at which every subject was solved (accepted or not).
    pub(crate) evaluations: usize,
    /// The objective after the start and each accepted step.
    pub(crate) history: Vec<f64>,
}

/// The bilevel search: projected gradient on the parameters scaled to their
/// box, Barzilai-Borwein steps with Armijo backtracking; it stops when the
/// projected step moves less than 10⁻⁴ of the box, or after
/// `cs.max_iterations` accepted steps.
pub(crate) fn bilevel(
    lowers: &mut [Lower],
    cs: &CodesignSpec,
    start: &[f64],
    progress: &dyn Progress,
) -> Outer {
    let np = cs.dim();
    let w: Vec<f64> = (0..np).map(|j| cs.upper[j] - cs.lower[j]).collect();
    let to_p = |s: &[f64]| -> Vec<f64> { (0..np).map(|j| cs.lower[j] + w[j] * s[j]).collect() };
    let mut s: Vec<f64> = (0..np)
        .map(|j| {
            if w[j] > 0.0 {
                (start[j] - cs.lower[j]) / w[j]
            } else {
                0.0
            }
        })
        .collect();
    let eval = |lowers: &mut [Lower], s: &[f64], keep: bool| {
        let solved = solve_all(lowers, cs, &to_p(s), keep);
        let (f, g) = cohort_objective(cs, &solved);
        // the gradient in the scaled variables
        (
            f,
            (0..np).map(|j| g[j] * w[j]).collect::<Vec<f64>>(),
            solved,
        )
    };
    let (mut f, mut g, _) = eval(lowers, &s, true);
    let mut out = Outer {
        evaluations: 1,
        history: vec![f],
        ..Default::default()
    };
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // the first step moves at most a twentieth of the box: a lower level
    // started from a policy far from its own optimum may settle in a worse one
    let mut step = if gmax > 0.0 { 0.05 / gmax } else { 0.0 };
    let project = |v: f64| v.clamp(0.0, 1.0);
    while out.iterations < cs.max_iterations && step > 0.0 {
        let trial: Vec<f64> = (0..np)
            .map(|j| {
                if w[j] > 0.0 {
                    project(s[j] - step * g[j])
                } else {
                    0.0
                }
            })
            .collect();
        let ds: Vec<f64> = (0..np).map(|j| trial[j] - s[j]).collect();
        if ds.iter().all(|d| d.abs() < 1e-4) {
            break;
        }
        let (ft, gt, solved) = eval(lowers, &trial, false);
        out.evaluations += 1;
        let decrease: f64 = (0..np).map(|j| -g[j] * ds[j]).sum();
        if ft.is_finite() && ft <= f - 1e-4 * decrease {
            let dg: Vec<f64> = (0..np).map(|j| gt[j] - g[j]).collect();
            let sy: f64 = (0..np).map(|j| ds[j] * dg[j]).sum();
            let ss: f64 = ds.iter().map(|d| d * d).sum();
            step = if sy > 0.0 { ss / sy } else { 2.0 * step };
            // the accepted point's optima are the next starts
            for (l, sv) in lowers.iter_mut().zip(&solved) {
                keep_start(l, &sv.solution);
            }
            s = trial;
            f = ft;
            g = gt;
            out.iterations += 1;
            out.history.push(f);
            progress.message(&format!(
                "co-design iteration {}: objective {f:.6e}, design {:?}",
                out.iterations,
                to_p(&s)
            ));
        } else {
            step *= 0.3;
            if step < 1e-8 {
                break;
            }
        }
    }
    out.design = to_p(&s);
    out.objective = f;
    out.gradient = (0..np)
        .map(|j| if w[j] > 0.0 { g[j] / w[j] } else { 0.0 })
        .collect();
    out
}

/// One problem: the design as states of the subject's DDP, from the fixed
/// design's optimum (its controls, the design's step zero). Returns the design
/// chosen and the solution.
pub(crate) fn one_problem(
    lower: &Lower,
    cs: &CodesignSpec,
    start: &[f64],
    warm: &[f64],
) -> (Vec<f64>, DdpSolution) {
    let mut setup = Setup {
        problem: lower.setup.problem.clone(),
        x0: vec![],
        u0: vec![],
        q0: lower.setup.q0.clone(),
        stand: lower.setup.stand.clone(),
        body_weight: lower.setup.body_weight,
    };
    let pr = &mut setup.problem;
    pr.design.set_values(start);
    let nu_fixed = pr.control_dim();
    // a weight far below the cost: it only keeps the design's Hessian definite
    let scale = Ddp::new(&*pr, ddp::settings(&lower.spec))
        .trajectory_cost(&lower.setup.x0, warm)
        .unwrap_or(1.0)
        .abs()
        .max(1.0);
    pr.design.free = Some(FreeDesign {
        lower: cs.lower.clone(),
        upper: cs.upper.clone(),
        weight: 1e-8 * scale,
    });
    restart(&mut setup, &lower.spec);
    let pr = &setup.problem;
    let nu = pr.control_dim();
    let mut u = vec![0.0; pr.knots() * nu];
    for k in 0..pr.knots() {
        u[k * nu..k * nu + nu_fixed].copy_from_slice(&warm[k * nu_fixed..(k + 1) * nu_fixed]);
    }
    let sol = Ddp::new(pr, ddp::settings(&lower.spec)).solve(&setup.x0, &u);
    let design = if sol.x.is_empty() {
        start.to_vec()
    } else {
        pr.design_at(sol.state(pr.knots(), pr.state_dim()))
    };
    (design, sol)
}
