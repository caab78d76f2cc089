//! Starting a solve: input checks, the initial iterate, and the result of a
//! solve that failed before it had a cost.

use super::backward::BackwardScratch;
use super::{
    Ddp, DdpSolution, DdpStatus, KnotDerivs, Lagrangian, OptimalControlProblem, Shooting,
    SolveState,
};
use std::time::Instant;

impl<P: OptimalControlProblem> Ddp<'_, P> {
    /// Why `(x0, u_init)` cannot start a solve, if it cannot.
    pub(super) fn check_input(&self, x0: &[f64], u_init: &[f64]) -> Option<String> {
        if x0.len() != self.nx {
            return Some(format!(
                "x0 has {} entries, the state dimension is {}",
                x0.len(),
                self.nx
            ));
        }
        if u_init.len() != self.n * self.nu {
            return Some(format!(
                "u_init has {} entries, knots × control dimension is {} × {} = {}",
                u_init.len(),
                self.n,
                self.nu,
                self.n * self.nu
            ));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Some(format!("x0[{i}] = {} is not finite", x0[i]));
        }
        if let Some(i) = u_init.iter().position(|v| v.is_nan()) {
            return Some(format!("u_init[{i}] is NaN"));
        }
        None
    }

    /// A solve that ended before it had a cost.
    pub(super) fn failed(
        &self,
        status: DdpStatus,
        x: Vec<f64>,
        u: Vec<f64>,
        it: usize,
        start: Instant,
    ) -> DdpSolution {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        DdpSolution {
            status,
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
            multipliers: vec![],
            penalty: 1.0,
        }
    }

    /// Clamps the initial controls into their bounds and rolls them out (single
    /// shooting), or takes the state guess and its gaps (multiple shooting; `x_k = x_0`
    /// without a guess).
    pub(super) fn initial_state(
        &self,
        x0: &[f64],
        x_init: Option<&[f64]>,
        u_init: &[f64],
    ) -> Result<SolveState<P>, (Vec<f64>, String)> {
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
        let multiple = set.shooting == Shooting::Multiple;
        let x = match (multiple, x_init) {
            (false, _) => match self.rollout(x0, &u) {
                Ok(x) => x,
                Err(e) => return Err((u, format!("initial rollout: {e}"))),
            },
            (true, Some(xi)) => {
                let mut x = xi.to_vec();
                x[..nx].copy_from_slice(x0);
                x
            }
            (true, None) => x0.repeat(n + 1),
        };
        let gaps = if multiple {
            match self.defects(&x, &u) {
                Ok(g) => g,
                Err(e) => return Err((u, format!("initial gaps: {e}"))),
            }
        } else {
            vec![]
        };
        let ms = |len: usize| if multiple { vec![0.0; len] } else { vec![] };
        Ok(SolveState {
            gaps_new: ms(gaps.len()),
            gaps,
            feasible: !multiple,
            vxx_all: ms((n + 1) * nx * nx),
            gap_terms: [0.0; 2],
            dv_trial: 0.0,
            free_lo: if multiple {
                vec![f64::NEG_INFINITY; n * nu]
            } else {
                vec![]
            },
            free_hi: if multiple {
                vec![f64::INFINITY; n * nu]
            } else {
                vec![]
            },
            x_new: x.clone(),
            u_new: u.clone(),
            x,
            u,
            lo,
            hi,
            al: Lagrangian {
                lambda: vec![0.0; (n + 1) * ng],
                mu: set.penalty_init,
            },
            derivs: (0..=n).map(|_| KnotDerivs::new(nx, nu)).collect(),
            kff: vec![0.0; n * nu],
            gains: vec![0.0; n * nu * nx],
            dv: [0.0; 2],
            cost: f64::NAN,
            violation: f64::INFINITY,
            rho: set.regularization_init,
            drho: 1.0,
            gnorm: f64::INFINITY,
            iterations: 0,
            outer: 0,
            history: Vec::new(),
            steps: Vec::new(),
            phases: [0.0; 3],
            bw: BackwardScratch::new(nx, nu),
            fs: self.problem.scratch::<f64>(),
            rbuf: vec![0.0; self.nr],
            wbuf: vec![0.0; self.nr],
        })
    }
}
