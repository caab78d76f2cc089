//! Control-limited differential dynamic programming (Tassa, Mansard & Todorov 2014)
//! for discrete dynamics `x_{k+1} = f_k(x_k, u_k)` with box limits on `u`, inside an
//! augmented-Lagrangian loop for state constraints `g_k(x_k) ≤ 0` (as ALTRO does).
//!
//! The solver knows nothing of people. A problem gives its dynamics, its cost as
//! weighted squared residuals `Σ wᵢ rᵢ(x, u)²` (hinges such as `max(0, ·)` are
//! residuals too), its constraints and its bounds, all generic over the scalar:
//! the solver differentiates them exactly with vector dual numbers, and uses the
//! Gauss-Newton Hessian `2 Jᵀ W J` of the cost and first-order dynamics (iLQR, as in
//! Tassa et al.). The backward pass solves a box QP per knot and keeps clamped
//! directions out of the feedback gains; Levenberg-Marquardt regularisation of
//! `Q_uu` follows Tassa's adaptive schedule; the forward pass is a backtracking line
//! search on the actual cost.

use super::box_qp::BoxQp;
use crate::scalar::Scalar;
use num_dual::DualSVec64;
use rayon::prelude::*;
use std::time::Instant;

/// Directions per dual pass.
const W: usize = 8;
type D = DualSVec64<W>;

/// A discrete-time optimal control problem over knots `0..N`: states `x_0..x_N`
/// (`x_0` given), controls `u_0..u_{N−1}`.
pub trait OptimalControlProblem: Sync {
    /// Scratch space of the problem's functions, one per thread and scalar type.
    type Scratch<T: Scalar>;
    fn scratch<T: Scalar>(&self) -> Self::Scratch<T>;
    fn state_dim(&self) -> usize;
    fn control_dim(&self) -> usize;
    /// N, the number of controls.
    fn knots(&self) -> usize;
    /// Residuals of the running cost at a knot, and of the terminal cost.
    fn running_dim(&self) -> usize;
    fn terminal_dim(&self) -> usize;
    /// State constraints `g_k(x_k) ≤ 0` per knot (`k = 1..=N`); 0 for none.
    fn constraint_dim(&self) -> usize {
        0
    }
    fn dynamics<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
    );
    /// Running residuals at knot `k < N`: the cost there is `Σ wᵢ rᵢ²`.
    fn running<T: Scalar>(&self, s: &mut Self::Scratch<T>, k: usize, x: &[T], u: &[T], r: &mut [T]);
    fn running_weights(&self, k: usize, w: &mut [f64]);
    /// `dynamics` then `running` at the same knot; a problem may override it to share
    /// work between the two (a forward dynamics, say).
    fn dynamics_and_running<T: Scalar>(
        &self,
        s: &mut Self::Scratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        next: &mut [T],
        r: &mut [T],
    ) {
        self.dynamics(s, k, x, u, next);
        self.running(s, k, x, u, r);
    }
    fn terminal<T: Scalar>(&self, s: &mut Self::Scratch<T>, x: &[T], r: &mut [T]);
    fn terminal_weights(&self, w: &mut [f64]);
    fn constraints<T: Scalar>(&self, _s: &mut Self::Scratch<T>, _k: usize, _x: &[T], _g: &mut [T]) {
    }
    /// Control bounds at knot `k` (infinite for none).
    fn control_bounds(&self, k: usize, lower: &mut [f64], upper: &mut [f64]);
}

/// How a solve ended.
#[derive(Clone, Debug, PartialEq)]
pub enum DdpStatus {
    /// The cost change and the expected improvement met their tolerances, and the
    /// constraints hold to tolerance.
    Converged,
    /// The iteration cap was reached first.
    IterationLimit,
    /// The constraints could not be met: the augmented-Lagrangian loop ended with
    /// a violation above tolerance.
    ConstraintsUnmet { violation: f64 },
    /// A non-finite value, or regularisation beyond its cap (no descent direction).
    NumericalFailure(String),
}

/// Settings, with Tassa's defaults where he gives them.
#[derive(Clone, Debug)]
pub struct DdpSettings {
    pub max_iterations: usize,
    /// Converged when an accepted step changes the cost by less than this, relatively.
    pub cost_tolerance: f64,
    /// Converged when the mean over knots of max_i |kᵢ| / (|uᵢ| + 1) is below this.
    pub gradient_tolerance: f64,
    pub regularization_init: f64,
    pub regularization_min: f64,
    pub regularization_max: f64,
    pub regularization_factor: f64,
    /// Line-search step lengths, tried in order.
    pub line_search: Vec<f64>,
    /// Accept a step when actual / expected reduction exceeds this.
    pub armijo: f64,
    /// Augmented Lagrangian: initial penalty, growth factor, cap, outer iterations
    /// and the constraint tolerance.
    pub penalty_init: f64,
    pub penalty_factor: f64,
    pub penalty_max: f64,
    pub max_outer_iterations: usize,
    pub constraint_tolerance: f64,
    /// Cost tolerance of the inner solves while the constraints are still violated
    /// (ALTRO's looser intermediate tolerance).
    pub intermediate_cost_tolerance: f64,
    /// Differentiate the knots in parallel (rayon).
    pub parallel: bool,
}

impl Default for DdpSettings {
    fn default() -> Self {
        DdpSettings {
            max_iterations: 200,
            cost_tolerance: 1e-7,
            gradient_tolerance: 1e-4,
            regularization_init: 0.0,
            regularization_min: 1e-8,
            regularization_max: 1e10,
            regularization_factor: 1.6,
            line_search: (0..11).map(|i| 10f64.powf(-0.3 * i as f64)).collect(),
            armijo: 1e-4,
            penalty_init: 1.0,
            penalty_factor: 10.0,
            penalty_max: 1e9,
            max_outer_iterations: 12,
            constraint_tolerance: 1e-4,
            intermediate_cost_tolerance: 1e-4,
            parallel: true,
        }
    }
}

/// A solve's result. Trajectories are flat, knot-major.
#[derive(Clone, Debug)]
pub struct DdpSolution {
    pub status: DdpStatus,
    /// States, `(N + 1) × nx`.
    pub x: Vec<f64>,
    /// Controls, `N × nu`.
    pub u: Vec<f64>,
    /// Feedforward terms of the last backward pass, `N × nu`.
    pub feedforward: Vec<f64>,
    /// Feedback gains `K_k`, `N × nu × nx` row-major: `u = ū + K (x − x̄)`.
    pub gains: Vec<f64>,
    /// The cost (without the augmented-Lagrangian terms).
    pub cost: f64,
    /// DDP iterations over all outer loops.
    pub iterations: usize,
    pub outer_iterations: usize,
    /// Cost after every accepted iteration (with the AL terms of its outer loop).
    pub cost_history: Vec<f64>,
    /// Line-search step of every accepted iteration.
    pub step_history: Vec<f64>,
    /// Largest `max(0, g)` over knots and constraints.
    pub constraint_violation: f64,
    /// The last gradient measure and regularisation.
    pub gradient: f64,
    pub regularization: f64,
    pub seconds: f64,
    /// Time in the expansions, the backward passes and the line searches (s).
    pub phase_seconds: [f64; 3],
}

impl DdpSolution {
    pub fn state(&self, k: usize, nx: usize) -> &[f64] {
        &self.x[k * nx..(k + 1) * nx]
    }
    pub fn control(&self, k: usize, nu: usize) -> &[f64] {
        &self.u[k * nu..(k + 1) * nu]
    }
}

/// The expansion of one knot: dynamics Jacobians and the Gauss-Newton cost
/// gradient and Hessian (row-major).
#[derive(Clone, Debug)]
pub struct KnotDerivs {
    /// ∂f/∂x, `nx × nx`.
    pub fx: Vec<f64>,
    /// ∂f/∂u, `nx × nu`.
    pub fu: Vec<f64>,
    pub lx: Vec<f64>,
    pub lu: Vec<f64>,
    pub lxx: Vec<f64>,
    pub luu: Vec<f64>,
    /// ∂²ℓ/∂u∂x, `nu × nx`.
    pub lux: Vec<f64>,
}

impl KnotDerivs {
    fn new(nx: usize, nu: usize) -> Self {
        KnotDerivs {
            fx: vec![0.0; nx * nx],
            fu: vec![0.0; nx * nu],
            lx: vec![0.0; nx],
            lu: vec![0.0; nu],
            lxx: vec![0.0; nx * nx],
            luu: vec![0.0; nu * nu],
            lux: vec![0.0; nu * nx],
        }
    }
}

/// Per-thread scratch of the derivative pass.
struct DerivScratch<P: OptimalControlProblem> {
    s: P::Scratch<D>,
    x: Vec<D>,
    u: Vec<D>,
    next: Vec<D>,
    r: Vec<D>,
    g: Vec<D>,
    /// Residual Jacobian, rows of `nz`.
    jr: Vec<f64>,
    rv: Vec<f64>,
    w: Vec<f64>,
}

/// Augmented-Lagrangian state: multipliers `(N + 1) × ng` and the penalty.
struct Lagrangian {
    lambda: Vec<f64>,
    mu: f64,
}

/// What the solver reports after every accepted iteration.
#[derive(Clone, Copy, Debug)]
pub struct IterationLog {
    pub iteration: usize,
    pub outer: usize,
    pub cost: f64,
    pub step: f64,
    pub regularization: f64,
    pub violation: f64,
}

/// The solver.
pub struct Ddp<'a, P: OptimalControlProblem> {
    pub problem: &'a P,
    pub settings: DdpSettings,
    /// Called after every accepted iteration (a progress line, a log).
    pub observer: Option<&'a (dyn Fn(&IterationLog) + Sync)>,
    nx: usize,
    nu: usize,
    n: usize,
    nr: usize,
    nt: usize,
    ng: usize,
}

fn seeded(v: f64, dir: Option<usize>) -> D {
    match dir {
        Some(d) => D::from_re(v).derivative(d),
        None => D::from_re(v),
    }
}

fn eps(v: &D, d: usize) -> f64 {
    v.eps.unwrap_generic(nalgebra::Const::<W>, nalgebra::U1)[d]
}

impl<'a, P: OptimalControlProblem> Ddp<'a, P> {
    pub fn new(problem: &'a P, settings: DdpSettings) -> Self {
        Ddp {
            problem,
            settings,
            observer: None,
            nx: problem.state_dim(),
            nu: problem.control_dim(),
            n: problem.knots(),
            nr: problem.running_dim(),
            nt: problem.terminal_dim(),
            ng: problem.constraint_dim(),
        }
    }

    /// Roll out `u` from `x0`; returns the states. Fails on a non-finite state.
    pub fn rollout(&self, x0: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        let (nx, nu) = (self.nx, self.nu);
        let mut s = self.problem.scratch::<f64>();
        let mut x = vec![0.0; (self.n + 1) * nx];
        x[..nx].copy_from_slice(x0);
        for k in 0..self.n {
            let (cur, rest) = x.split_at_mut((k + 1) * nx);
            self.problem.dynamics(
                &mut s,
                k,
                &cur[k * nx..],
                &u[k * nu..(k + 1) * nu],
                &mut rest[..nx],
            );
            if rest[..nx].iter().any(|v| !v.is_finite()) {
                return Err(format!("the state became non-finite at knot {}", k + 1));
            }
        }
        Ok(x)
    }

    /// The cost of a trajectory: (plain cost, augmented-Lagrangian terms).
    fn cost(&self, x: &[f64], u: &[f64], al: &Lagrangian) -> (f64, f64) {
        let (nx, nu, p) = (self.nx, self.nu, self.problem);
        let mut s = p.scratch::<f64>();
        let mut r = vec![0.0; self.nr];
        let mut w = vec![0.0; self.nr];
        let mut running = 0.0;
        for k in 0..self.n {
            p.running(
                &mut s,
                k,
                &x[k * nx..(k + 1) * nx],
                &u[k * nu..(k + 1) * nu],
                &mut r,
            );
            p.running_weights(k, &mut w);
            running += (0..self.nr).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        }
        let (fin, aug) = self.final_and_constraint_cost(&mut s, x, al);
        (running + fin, aug)
    }

    /// Terminal cost and augmented-Lagrangian terms of a trajectory.
    fn final_and_constraint_cost(
        &self,
        s: &mut P::Scratch<f64>,
        x: &[f64],
        al: &Lagrangian,
    ) -> (f64, f64) {
        let (nx, p) = (self.nx, self.problem);
        let mut r = vec![0.0; self.nt];
        let mut w = vec![0.0; self.nt];
        p.terminal(s, &x[self.n * nx..], &mut r);
        p.terminal_weights(&mut w);
        let fin = (0..self.nt).map(|i| w[i] * r[i] * r[i]).sum::<f64>();
        let mut aug = 0.0;
        if self.ng > 0 {
            let mut g = vec![0.0; self.ng];
            for k in 1..=self.n {
                p.constraints(s, k, &x[k * nx..(k + 1) * nx], &mut g);
                for i in 0..self.ng {
                    let lam = al.lambda[k * self.ng + i];
                    let a = (g[i] + lam / al.mu).max(0.0);
                    aug += 0.5 * al.mu * a * a - lam * lam / (2.0 * al.mu);
                }
            }
        }
        (fin, aug)
    }

    /// Largest constraint violation along a trajectory.
    pub fn violation(&self, x: &[f64]) -> f64 {
        if self.ng == 0 {
            return 0.0;
        }
        let mut s = self.problem.scratch::<f64>();
        let mut g = vec![0.0; self.ng];
        let mut v = 0.0f64;
        for k in 1..=self.n {
            self.problem
                .constraints(&mut s, k, &x[k * self.nx..(k + 1) * self.nx], &mut g);
            v = g.iter().fold(v, |a, b| a.max(*b));
        }
        v.max(0.0)
    }

    fn new_deriv_scratch(&self) -> DerivScratch<P> {
        let nz = self.nx + self.nu;
        let nres = self.nr.max(self.nt);
        DerivScratch {
            s: self.problem.scratch::<D>(),
            x: vec![D::from_re(0.0); self.nx],
            u: vec![D::from_re(0.0); self.nu],
            next: vec![D::from_re(0.0); self.nx],
            r: vec![D::from_re(0.0); nres],
            g: vec![D::from_re(0.0); self.ng],
            jr: vec![0.0; (nres + self.ng) * nz],
            rv: vec![0.0; nres + self.ng],
            w: vec![0.0; nres + self.ng],
        }
    }

    /// Dynamics Jacobians and the Gauss-Newton cost expansion at knot `k`
    /// (`k = N`: terminal, `u` empty).
    fn differentiate(
        &self,
        ds: &mut DerivScratch<P>,
        k: usize,
        x: &[f64],
        u: &[f64],
        al: &Lagrangian,
        out: &mut KnotDerivs,
    ) {
        let (nx, nu, p) = (self.nx, self.nu, self.problem);
        let terminal = k == self.n;
        let nuk = if terminal { 0 } else { nu };
        let nz = nx + nuk;
        let nres = if terminal { self.nt } else { self.nr };
        let nc = if k > 0 { self.ng } else { 0 };
        let rows = nres + nc;
        let mut c0 = 0;
        while c0 < nz {
            for i in 0..nx {
                let d = (i >= c0 && i < c0 + W).then(|| i - c0);
                ds.x[i] = seeded(x[i], d);
            }
            for j in 0..nuk {
                let z = nx + j;
                let d = (z >= c0 && z < c0 + W).then(|| z - c0);
                ds.u[j] = seeded(u[j], d);
            }
            let width = W.min(nz - c0);
            if !terminal {
                p.dynamics_and_running(&mut ds.s, k, &ds.x, &ds.u, &mut ds.next, &mut ds.r[..nres]);
                for i in 0..nx {
                    for d in 0..width {
                        let z = c0 + d;
                        let v = eps(&ds.next[i], d);
                        if z < nx {
                            out.fx[i * nx + z] = v;
                        } else {
                            out.fu[i * nu + z - nx] = v;
                        }
                    }
                }
            } else {
                p.terminal(&mut ds.s, &ds.x, &mut ds.r[..nres]);
            }
            for i in 0..nres {
                ds.rv[i] = ds.r[i].re;
                for d in 0..width {
                    ds.jr[i * nz + c0 + d] = eps(&ds.r[i], d);
                }
            }
            if nc > 0 {
                p.constraints(&mut ds.s, k, &ds.x, &mut ds.g);
                for i in 0..nc {
                    // AL residual max(0, g + λ/μ), weight μ/2
                    let lam = al.lambda[k * self.ng + i];
                    let a = ds.g[i].re + lam / al.mu;
                    let row = nres + i;
                    ds.rv[row] = a.max(0.0);
                    for d in 0..width {
                        let z = c0 + d;
                        ds.jr[row * nz + z] = if a > 0.0 && z < nx {
                            eps(&ds.g[i], d)
                        } else {
                            0.0
                        };
                    }
                }
            }
            c0 += W;
        }
        if terminal {
            p.terminal_weights(&mut ds.w[..nres]);
        } else {
            p.running_weights(k, &mut ds.w[..nres]);
        }
        for i in 0..nc {
            ds.w[nres + i] = 0.5 * al.mu;
        }
        // Gauss-Newton: ℓ_z = 2 Jᵀ W r, ℓ_zz = 2 Jᵀ W J
        out.lx.iter_mut().for_each(|v| *v = 0.0);
        out.lu.iter_mut().for_each(|v| *v = 0.0);
        out.lxx.iter_mut().for_each(|v| *v = 0.0);
        out.luu.iter_mut().for_each(|v| *v = 0.0);
        out.lux.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..rows {
            let wr = 2.0 * ds.w[i];
            if wr == 0.0 {
                continue;
            }
            let row = &ds.jr[i * nz..(i + 1) * nz];
            let r = ds.rv[i];
            for a in 0..nz {
                let ja = row[a];
                if ja == 0.0 {
                    continue;
                }
                let wja = wr * ja;
                if a < nx {
                    out.lx[a] += wja * r;
                    for b in 0..nx {
                        out.lxx[a * nx + b] += wja * row[b];
                    }
                } else {
                    let au = a - nx;
                    out.lu[au] += wja * r;
                    for b in 0..nuk {
                        out.luu[au * nu + b] += wja * row[nx + b];
                    }
                    for b in 0..nx {
                        out.lux[au * nx + b] += wja * row[b];
                    }
                }
            }
        }
    }

    fn differentiate_all(&self, x: &[f64], u: &[f64], al: &Lagrangian, d: &mut [KnotDerivs]) {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        let work = |ds: &mut DerivScratch<P>, (k, out): (usize, &mut KnotDerivs)| {
            let uk = if k < n {
                &u[k * nu..(k + 1) * nu]
            } else {
                &u[..0]
            };
            self.differentiate(ds, k, &x[k * nx..(k + 1) * nx], uk, al, out);
        };
        if self.settings.parallel {
            d.par_iter_mut()
                .enumerate()
                .for_each_init(|| self.new_deriv_scratch(), work);
        } else {
            let mut ds = self.new_deriv_scratch();
            d.iter_mut()
                .enumerate()
                .for_each(|item| work(&mut ds, item));
        }
    }

    /// The expansion at knot `k` (`k = N`: terminal): what the backward pass sees,
    /// with the constraint terms at multipliers 0 and penalty 1.
    pub fn expansion(&self, k: usize, x: &[f64], u: &[f64]) -> KnotDerivs {
        let mut ds = self.new_deriv_scratch();
        let al = Lagrangian {
            lambda: vec![0.0; (self.n + 1) * self.ng],
            mu: 1.0,
        };
        let mut out = KnotDerivs::new(self.nx, self.nu);
        self.differentiate(&mut ds, k, x, u, &al, &mut out);
        out
    }

    /// Solve from `x0` with the initial controls `u_init` (`N × nu`).
    pub fn solve(&self, x0: &[f64], u_init: &[f64]) -> DdpSolution {
        let start = Instant::now();
        let (nx, nu, n, ng) = (self.nx, self.nu, self.n, self.ng);
        let set = &self.settings;
        let mut u = u_init.to_vec();
        // controls start inside their bounds
        let mut lo = vec![0.0; n * nu];
        let mut hi = vec![0.0; n * nu];
        for k in 0..n {
            self.problem.control_bounds(
                k,
                &mut lo[k * nu..(k + 1) * nu],
                &mut hi[k * nu..(k + 1) * nu],
            );
        }
        for i in 0..n * nu {
            u[i] = u[i].clamp(lo[i], hi[i]);
        }
        let fail = |x: Vec<f64>, u: Vec<f64>, why: String, it: usize| DdpSolution {
            status: DdpStatus::NumericalFailure(why),
            x,
            u,
            feedforward: vec![0.0; n * nu],
            gains: vec![0.0; n * nu * nx],
            cost: f64::NAN,
            iterations: it,
            outer_iterations: 0,
            cost_history: vec![],
            step_history: vec![],
            constraint_violation: f64::NAN,
            gradient: f64::NAN,
            regularization: f64::NAN,
            seconds: start.elapsed().as_secs_f64(),
            phase_seconds: [0.0; 3],
        };
        let mut x = match self.rollout(x0, &u) {
            Ok(x) => x,
            Err(e) => return fail(vec![], u, format!("initial rollout: {e}"), 0),
        };
        let mut al = Lagrangian {
            lambda: vec![0.0; (n + 1) * ng],
            mu: set.penalty_init,
        };
        let mut derivs: Vec<KnotDerivs> = (0..=n).map(|_| KnotDerivs::new(nx, nu)).collect();
        let mut kff = vec![0.0; n * nu];
        let mut gains = vec![0.0; n * nu * nx];
        let mut qp = BoxQp::new(nu);
        let mut history = Vec::new();
        let mut steps = Vec::new();
        let mut phases = [0.0f64; 3];
        let mut iterations = 0;
        let mut outer = 0;
        let mut rho = set.regularization_init;
        let mut drho = 1.0;
        let mut gnorm = f64::INFINITY;
        let mut status = DdpStatus::IterationLimit;
        // scratch of the backward pass
        let mut vx = vec![0.0; nx];
        let mut vxx = vec![0.0; nx * nx];
        let mut qx = vec![0.0; nx];
        let mut qu = vec![0.0; nu];
        let mut qxx = vec![0.0; nx * nx];
        let mut quu = vec![0.0; nu * nu];
        let mut quu_reg = vec![0.0; nu * nu];
        let mut qux = vec![0.0; nu * nx];
        let mut vfx = vec![0.0; nx * nx];
        let mut vfu = vec![0.0; nx * nu];
        let mut du = vec![0.0; nu];
        let mut quu_k = vec![0.0; nu];
        let mut lo_k = vec![0.0; nu];
        let mut hi_k = vec![0.0; nu];
        let mut x_new = x.clone();
        let mut u_new = u.clone();
        let mut fs = self.problem.scratch::<f64>();
        let mut rbuf = vec![0.0; self.nr];
        let mut wbuf = vec![0.0; self.nr];

        'outer: while outer < set.max_outer_iterations.max(1) {
            outer += 1;
            let (c, a) = self.cost(&x, &u, &al);
            let mut cost = c + a;
            if !cost.is_finite() {
                return fail(x, u, "the initial cost is not finite".into(), iterations);
            }
            let mut inner_converged = false;
            while iterations < set.max_iterations {
                iterations += 1;
                let t_phase = Instant::now();
                self.differentiate_all(&x, &u, &al, &mut derivs);
                phases[0] += t_phase.elapsed().as_secs_f64();
                let t_phase = Instant::now();
                if derivs.iter().any(|d| {
                    d.fx.iter()
                        .chain(&d.fu)
                        .chain(&d.lx)
                        .chain(&d.lxx)
                        .any(|v| !v.is_finite())
                }) {
                    return fail(
                        x,
                        u,
                        format!("non-finite derivatives at iteration {iterations}"),
                        iterations,
                    );
                }
                // backward pass, raising the regularisation until every Q_uu is positive definite
                let mut dv: [f64; 2];
                let backward_ok = loop {
                    let t = &derivs[n];
                    vx.copy_from_slice(&t.lx);
                    vxx.copy_from_slice(&t.lxx);
                    dv = [0.0; 2];
                    let mut ok = true;
                    for k in (0..n).rev() {
                        let d = &derivs[k];
                        // Q terms
                        for i in 0..nx {
                            let mut s = d.lx[i];
                            for j in 0..nx {
                                s += d.fx[j * nx + i] * vx[j];
                            }
                            qx[i] = s;
                        }
                        for i in 0..nu {
                            let mut s = d.lu[i];
                            for j in 0..nx {
                                s += d.fu[j * nu + i] * vx[j];
                            }
                            qu[i] = s;
                        }
                        // V fx, V fu
                        for i in 0..nx {
                            for j in 0..nx {
                                let mut s = 0.0;
                                for m in 0..nx {
                                    s += vxx[i * nx + m] * d.fx[m * nx + j];
                                }
                                vfx[i * nx + j] = s;
                            }
                            for j in 0..nu {
                                let mut s = 0.0;
                                for m in 0..nx {
                                    s += vxx[i * nx + m] * d.fu[m * nu + j];
                                }
                                vfu[i * nu + j] = s;
                            }
                        }
                        for i in 0..nx {
                            for j in i..nx {
                                let mut s = d.lxx[i * nx + j];
                                for m in 0..nx {
                                    s += d.fx[m * nx + i] * vfx[m * nx + j];
                                }
                                qxx[i * nx + j] = s;
                                qxx[j * nx + i] = s;
                            }
                        }
                        for i in 0..nu {
                            for j in i..nu {
                                let mut s = d.luu[i * nu + j];
                                for m in 0..nx {
                                    s += d.fu[m * nu + i] * vfu[m * nu + j];
                                }
                                quu[i * nu + j] = s;
                                quu[j * nu + i] = s;
                            }
                            for j in 0..nx {
                                let mut s = d.lux[i * nx + j];
                                for m in 0..nx {
                                    s += d.fu[m * nu + i] * vfx[m * nx + j];
                                }
                                qux[i * nx + j] = s;
                            }
                        }
                        quu_reg.copy_from_slice(&quu);
                        for i in 0..nu {
                            quu_reg[i * nu + i] += rho;
                        }
                        // feedforward by the box QP, warm-started
                        for i in 0..nu {
                            let uk = u[k * nu + i];
                            lo_k[i] = lo[k * nu + i] - uk;
                            hi_k[i] = hi[k * nu + i] - uk;
                        }
                        let kk = &mut kff[k * nu..(k + 1) * nu];
                        let st = qp.solve(&quu_reg, &qu, &lo_k, &hi_k, kk);
                        if !st.is_solution() && st != super::box_qp::BoxQpStatus::IterationLimit {
                            ok = false;
                            break;
                        }
                        // feedback on the free set: K_f = −Q_uu,ff⁻¹ Q_ux,f; clamped rows zero
                        let gk = &mut gains[k * nu * nx..(k + 1) * nu * nx];
                        gk.iter_mut().for_each(|v| *v = 0.0);
                        let m = qp.n_free;
                        if m > 0 {
                            for j in 0..nx {
                                for a in 0..m {
                                    du[a] = -qux[qp.free_index[a] * nx + j];
                                }
                                crate::dynamics::linalg::cholesky_solve(
                                    &qp.chol[..m * m],
                                    m,
                                    &mut du[..m],
                                );
                                for a in 0..m {
                                    gk[qp.free_index[a] * nx + j] = du[a];
                                }
                            }
                        }
                        // expected improvement and the value function
                        let kk = &kff[k * nu..(k + 1) * nu];
                        for i in 0..nu {
                            quu_k[i] = (0..nu).map(|j| quu[i * nu + j] * kk[j]).sum();
                        }
                        dv[0] += (0..nu).map(|i| kk[i] * qu[i]).sum::<f64>();
                        dv[1] += 0.5 * (0..nu).map(|i| kk[i] * quu_k[i]).sum::<f64>();
                        for i in 0..nx {
                            let mut s = qx[i];
                            for a in 0..nu {
                                s += gk[a * nx + i] * (quu_k[a] + qu[a]) + qux[a * nx + i] * kk[a];
                            }
                            vx[i] = s;
                        }
                        for i in 0..nx {
                            for j in i..nx {
                                let mut s = qxx[i * nx + j];
                                for a in 0..nu {
                                    let mut kq = 0.0; // (Kᵀ Q_uu K)_ij
                                    for b in 0..nu {
                                        kq += quu[a * nu + b] * gk[b * nx + j];
                                    }
                                    s += gk[a * nx + i] * kq
                                        + gk[a * nx + i] * qux[a * nx + j]
                                        + qux[a * nx + i] * gk[a * nx + j];
                                }
                                vxx[i * nx + j] = s;
                                vxx[j * nx + i] = s;
                            }
                        }
                    }
                    if ok {
                        break true;
                    }
                    drho = (drho * set.regularization_factor).max(set.regularization_factor);
                    rho = (rho * drho).max(set.regularization_min);
                    if rho > set.regularization_max {
                        break false;
                    }
                };
                phases[1] += t_phase.elapsed().as_secs_f64();
                if !backward_ok {
                    status = DdpStatus::NumericalFailure(format!(
                        "regularisation above {:.1e} without a positive-definite Q_uu (iteration {iterations})",
                        set.regularization_max
                    ));
                    break 'outer;
                }
                gnorm = (0..n)
                    .map(|k| {
                        (0..nu)
                            .map(|i| kff[k * nu + i].abs() / (u[k * nu + i].abs() + 1.0))
                            .fold(0.0, f64::max)
                    })
                    .sum::<f64>()
                    / n.max(1) as f64;
                if gnorm < set.gradient_tolerance && rho < 1e-5 {
                    inner_converged = true;
                    break;
                }
                // forward pass: backtracking on the actual cost
                let t_phase = Instant::now();
                let mut accepted = false;
                for &alpha in &set.line_search {
                    x_new[..nx].copy_from_slice(x0);
                    let mut finite = true;
                    let mut running = 0.0;
                    for k in 0..n {
                        for i in 0..nu {
                            let mut v = u[k * nu + i] + alpha * kff[k * nu + i];
                            for j in 0..nx {
                                v += gains[(k * nu + i) * nx + j]
                                    * (x_new[k * nx + j] - x[k * nx + j]);
                            }
                            u_new[k * nu + i] = v.clamp(lo[k * nu + i], hi[k * nu + i]);
                        }
                        let (cur, rest) = x_new.split_at_mut((k + 1) * nx);
                        self.problem.dynamics_and_running(
                            &mut fs,
                            k,
                            &cur[k * nx..],
                            &u_new[k * nu..(k + 1) * nu],
                            &mut rest[..nx],
                            &mut rbuf,
                        );
                        self.problem.running_weights(k, &mut wbuf);
                        running += (0..self.nr)
                            .map(|i| wbuf[i] * rbuf[i] * rbuf[i])
                            .sum::<f64>();
                        if rest[..nx].iter().any(|v| !v.is_finite()) {
                            finite = false;
                            break;
                        }
                    }
                    if !finite {
                        continue;
                    }
                    let (c, a) = self.final_and_constraint_cost(&mut fs, &x_new, &al);
                    let new_cost = running + c + a;
                    let expected = -(alpha * dv[0] + alpha * alpha * dv[1]);
                    let actual = cost - new_cost;
                    let ratio = if expected > 0.0 {
                        actual / expected
                    } else {
                        actual.signum()
                    };
                    if new_cost.is_finite() && ratio > set.armijo {
                        std::mem::swap(&mut x, &mut x_new);
                        std::mem::swap(&mut u, &mut u_new);
                        let change = actual;
                        cost = new_cost;
                        history.push(cost);
                        steps.push(alpha);
                        accepted = true;
                        // decrease the regularisation
                        drho =
                            (drho / set.regularization_factor).min(1.0 / set.regularization_factor);
                        rho *= drho;
                        if rho < set.regularization_min {
                            rho = 0.0;
                        }
                        let viol_now = if ng > 0 { self.violation(&x) } else { 0.0 };
                        if let Some(obs) = self.observer {
                            obs(&IterationLog {
                                iteration: iterations,
                                outer,
                                cost,
                                step: alpha,
                                regularization: rho,
                                violation: viol_now,
                            });
                        }
                        let tol = if ng > 0 && viol_now > set.constraint_tolerance {
                            set.intermediate_cost_tolerance
                        } else {
                            set.cost_tolerance
                        };
                        if change.abs() < tol * cost.abs().max(1.0) {
                            inner_converged = true;
                        }
                        break;
                    }
                }
                phases[2] += t_phase.elapsed().as_secs_f64();
                if inner_converged {
                    break;
                }
                if !accepted {
                    drho = (drho * set.regularization_factor).max(set.regularization_factor);
                    rho = (rho * drho).max(set.regularization_min);
                    if rho > set.regularization_max {
                        status = DdpStatus::NumericalFailure(format!(
                            "no step decreases the cost (regularisation above {:.1e}, iteration {iterations})",
                            set.regularization_max
                        ));
                        break 'outer;
                    }
                }
            }
            let viol = self.violation(&x);
            if !inner_converged {
                status = DdpStatus::IterationLimit;
                break;
            }
            if ng == 0 || viol <= set.constraint_tolerance {
                status = DdpStatus::Converged;
                break;
            }
            if outer >= set.max_outer_iterations || al.mu >= set.penalty_max {
                status = DdpStatus::ConstraintsUnmet { violation: viol };
                break;
            }
            // multiplier and penalty updates
            let mut g = vec![0.0; ng];
            for k in 1..=n {
                self.problem
                    .constraints(&mut fs, k, &x[k * nx..(k + 1) * nx], &mut g);
                for i in 0..ng {
                    let l = &mut al.lambda[k * ng + i];
                    *l = (*l + al.mu * g[i]).max(0.0);
                }
            }
            al.mu = (al.mu * set.penalty_factor).min(set.penalty_max);
            // the new penalty changes the landscape: restart the regularisation
            rho = set.regularization_init;
            drho = 1.0;
        }
        let plain = Lagrangian {
            lambda: vec![0.0; (n + 1) * ng],
            mu: 1.0,
        };
        let (cost, _) = self.cost(&x, &u, &plain);
        let constraint_violation = self.violation(&x);
        DdpSolution {
            status,
            x,
            u,
            feedforward: kff,
            gains,
            cost,
            iterations,
            outer_iterations: outer,
            cost_history: history,
            step_history: steps,
            constraint_violation,
            gradient: gnorm,
            regularization: rho,
            seconds: start.elapsed().as_secs_f64(),
            phase_seconds: phases,
        }
    }
}
