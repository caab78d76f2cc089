//! A free movement time for the DDP pipeline: `min over T of J*(T) + w_T T`,
//! `J*(T)` the optimal cost of the problem on `N` knots of `T / N`.
//!
//! The outer problem has one variable, and each evaluation is a whole DDP solve,
//! so it is solved by Brent's bounded minimisation ([`crate::solvers::scalar`]),
//! each solve warm-started from the feedback policy of the solve at the nearest
//! T already evaluated, rolled out on the new grid (the knots keep their index
//! as T changes), and started cold from the seated controls if that diverges.
//!
//! Why not a derivative: the envelope theorem gives `dJ*/dT = ∂J(u*, T)/∂T` at
//! fixed optimal controls, a central difference of two rollouts. Tried on
//! `examples/chair_rise.toml` at T = 1.32 s it gives +4.8e6 per second where
//! whole solves give about −8e3: the optimum is converged to a relative cost
//! change of 1e-7, not to a zero gradient, and the open-loop rollout of the
//! stretched grid moves the final CoM, which its 7e7 N/m² weight turns into a
//! large slope. [`cost_derivative`] is kept for that comparison (a test shows
//! it), the search uses values only.

use crate::problems::sts::StsProblem;
use crate::solvers::ddp::{Ddp, DdpSettings, DdpSolution, DdpStatus, OptimalControlProblem};
use crate::solvers::scalar::{self, ScalarSettings, ScalarStatus};

/// The optimum at one movement time.
pub struct TimedSolve {
    /// The movement time `T` (s).
    pub horizon: f64,
    /// The DDP's solution on that horizon.
    pub solution: DdpSolution,
}

/// Solves `problem` on a horizon `T` (its knots kept, `dt = T / knots`) from the
/// controls `warm`. `Err` carries the solve when it did not converge.
pub fn solve_at(
    problem: &mut StsProblem,
    settings: &DdpSettings,
    x0: &[f64],
    warm: &[f64],
    horizon: f64,
) -> Result<TimedSolve, Box<DdpSolution>> {
    let n = problem.knots as f64;
    problem.dt = horizon / n;
    let solution = Ddp::new(problem, settings.clone()).solve(x0, warm);
    if solution.status != DdpStatus::Converged {
        return Err(Box::new(solution));
    }
    Ok(TimedSolve { horizon, solution })
}

/// `∂J(u, T)/∂T` at fixed controls, by a central difference of two rollouts
/// (relative step 1e-5): the envelope theorem's `dJ*/dT` at an exact optimum,
/// and far from it at a solve's tolerance (see the module's documentation).
pub fn cost_derivative(
    problem: &mut StsProblem,
    settings: &DdpSettings,
    x0: &[f64],
    u: &[f64],
    horizon: f64,
) -> Option<f64> {
    let n = problem.knots as f64;
    let h = 1e-5 * horizon;
    let mut at = |t: f64| {
        problem.dt = t / n;
        Ddp::new(problem, settings.clone())
            .trajectory_cost(x0, u)
            .ok()
    };
    let (up, down) = (at(horizon + h)?, at(horizon - h)?);
    problem.dt = horizon / n;
    Some((up - down) / (2.0 * h))
}

/// The controls of a solution's feedback policy `u = ū + K (x − x̄)` (clamped
/// to the bounds) rolled out on the problem's current grid: a warm start that
/// stays near the old motion where the open-loop controls, on a stretched grid,
/// would drift away from it (the standing person is an inverted pendulum).
pub(crate) fn closed_loop_controls(
    problem: &StsProblem,
    x0: &[f64],
    sol: &DdpSolution,
) -> Vec<f64> {
    let (nx, nu, n) = (problem.state_dim(), problem.control_dim(), problem.knots);
    let mut s = problem.scratch::<f64>();
    let mut x = x0.to_vec();
    let mut next = vec![0.0; nx];
    let mut u = vec![0.0; n * nu];
    let (mut lo, mut hi) = (vec![0.0; nu], vec![0.0; nu]);
    for k in 0..n {
        problem.control_bounds(k, &mut lo, &mut hi);
        let xb = sol.state(k, nx);
        let gains = &sol.gains[k * nu * nx..(k + 1) * nu * nx];
        for i in 0..nu {
            let fb: f64 = (0..nx).map(|j| gains[i * nx + j] * (x[j] - xb[j])).sum();
            let v = sol.u[k * nu + i] + fb;
            u[k * nu + i] = if v.is_finite() {
                v.clamp(lo[i], hi[i])
            } else {
                sol.u[k * nu + i]
            };
        }
        problem.dynamics(&mut s, k, &x, &u[k * nu..(k + 1) * nu], &mut next);
        if next.iter().any(|v| !v.is_finite()) {
            return sol.u.clone();
        }
        x.copy_from_slice(&next);
    }
    u
}

/// What the free-time search found.
pub(crate) struct FreeTimeResult {
    /// The best solve, with `problem.dt` set to its grid.
    pub best: TimedSolve,
    /// How the scalar search over `T` ended.
    pub status: ScalarStatus,
    /// Every evaluation: `(T, J* + w T)`.
    pub samples: Vec<[f64; 2]>,
    /// DDP iterations over every solve.
    pub iterations: usize,
    /// Wall-clock time of the search (s).
    pub seconds: f64,
}

/// The outer search's settings.
pub(crate) struct FreeTime {
    /// The range of movement times searched (s).
    pub bounds: [f64; 2],
    /// The first movement time tried (s).
    pub guess: f64,
    /// `w_T` in cost per second (already scaled to the subject).
    pub weight: f64,
    /// The search stops when `T` is known to within this (s).
    pub tolerance: f64,
}

/// Minimises `J*(T) + w_T T` over the bounds. `Err` is the first solve that did
/// not converge (an honest failure of the run: the cost of a failed solve says
/// nothing about T).
pub(crate) fn solve_free_time(
    problem: &mut StsProblem,
    settings: &DdpSettings,
    x0: &[f64],
    u0: &[f64],
    ft: &FreeTime,
    report: &dyn Fn(&str),
) -> Result<FreeTimeResult, Box<DdpSolution>> {
    let start = std::time::Instant::now();
    let mut solves: Vec<TimedSolve> = vec![];
    let mut failure: Option<Box<DdpSolution>> = None;
    let mut iterations = 0;
    let search = scalar::minimise_brent(
        ScalarSettings {
            lower: ft.bounds[0],
            upper: ft.bounds[1],
            start: ft.guess,
            tolerance: ft.tolerance,
            max_evaluations: 40,
        },
        |t| {
            let nearest = solves
                .iter()
                .min_by(|a, b| (a.horizon - t).abs().total_cmp(&(b.horizon - t).abs()));
            let warm = match nearest {
                Some(s) => {
                    problem.dt = t / problem.knots as f64;
                    closed_loop_controls(problem, x0, &s.solution)
                }
                None => u0.to_vec(),
            };
            // a warm start stretched too far can diverge on its first rollout (the
            // standing person is unstable open loop): then start cold, from the
            // controls that hold the seated pose
            let attempt = match solve_at(problem, settings, x0, &warm, t) {
                Err(failed) if nearest.is_some() => {
                    iterations += failed.iterations;
                    solve_at(problem, settings, x0, u0, t)
                }
                other => other,
            };
            match attempt {
                Ok(s) => {
                    iterations += s.solution.iterations;
                    let value = s.solution.cost + ft.weight * t;
                    report(&format!(
                        "free time: T = {t:.4} s, cost {value:.6e} ({} DDP iterations)",
                        s.solution.iterations
                    ));
                    solves.push(s);
                    Ok(value)
                }
                Err(sol) => {
                    iterations += sol.iterations;
                    let why = format!("the solve at T = {t:.4} s ended {:?}", sol.status);
                    failure = Some(sol);
                    Err(why)
                }
            }
        },
    );
    if let Some(f) = failure {
        return Err(f);
    }
    let best_t = search.best.x;
    let best = solves
        .into_iter()
        .find(|s| s.horizon == best_t)
        .expect("the best sample is one of the solves");
    problem.dt = best.horizon / problem.knots as f64;
    Ok(FreeTimeResult {
        best,
        status: search.status,
        samples: search.samples.iter().map(|s| [s.x, s.value]).collect(),
        iterations,
        seconds: start.elapsed().as_secs_f64(),
    })
}
