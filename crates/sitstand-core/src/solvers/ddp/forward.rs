//! The forward pass and the line search on the actual cost.

use super::{Ddp, IterationLog, OptimalControlProblem, SolveState};

impl<P: OptimalControlProblem> Ddp<'_, P> {
    /// The rollout of the policy `u = ū + α k + K (x − x̄)`, controls clamped into
    /// their bounds, into `st.x_new`, `st.u_new`: its cost with the AL terms, or none
    /// when the state became non-finite. With gaps (multiple shooting) each state is
    /// `f(x̂, û) − (1 − α) f_k`, which leaves the gaps `(1 − α) f_k` in `st.gaps_new`
    /// (Crocoddyl's FDDP forward pass), and `st.dv_trial` is set.
    fn forward_pass(&self, st: &mut SolveState<P>, x0: &[f64], alpha: f64) -> Option<f64> {
        let (nx, nu) = (self.nx, self.nu);
        let gapped = !st.feasible;
        let SolveState {
            x,
            u,
            x_new,
            u_new,
            lo,
            hi,
            kff,
            gains,
            fs,
            rbuf,
            wbuf,
            gaps,
            gaps_new,
            ..
        } = st;
        x_new[..nx].copy_from_slice(x0);
        let mut running = 0.0;
        for k in 0..self.n {
            for i in 0..nu {
                let mut v = u[k * nu + i] + alpha * kff[k * nu + i];
                for j in 0..nx {
                    v += gains[(k * nu + i) * nx + j] * (x_new[k * nx + j] - x[k * nx + j]);
                }
                u_new[k * nu + i] = v.clamp(lo[k * nu + i], hi[k * nu + i]);
            }
            let (cur, rest) = x_new.split_at_mut((k + 1) * nx);
            self.problem.dynamics_and_running(
                fs,
                k,
                &cur[k * nx..],
                &u_new[k * nu..(k + 1) * nu],
                &mut rest[..nx],
                rbuf,
            );
            if gapped {
                for i in 0..nx {
                    let next = rest[i];
                    rest[i] = next - (1.0 - alpha) * gaps[(k + 1) * nx + i];
                    gaps_new[(k + 1) * nx + i] = next - rest[i];
                }
            }
            self.problem.running_weights(k, wbuf);
            running += (0..self.nr)
                .map(|i| wbuf[i] * rbuf[i] * rbuf[i])
                .sum::<f64>();
            if rest[..nx].iter().any(|v| !v.is_finite()) {
                return None;
            }
        }
        if gapped {
            st.dv_trial = self.trial_gap_term(st);
        }
        let (c, a) = self.final_and_constraint_cost(&mut st.fs, &st.x_new, &st.al);
        Some(running + c + a)
    }

    /// `Σ f_kᵀ V_xx,k (x̂_k − x_k)` over the trial: the part of the expected
    /// improvement of multiple shooting that depends on where the trial went
    /// (Crocoddyl's `dv`).
    fn trial_gap_term(&self, st: &SolveState<P>) -> f64 {
        let nx = self.nx;
        let mut dv = 0.0;
        for k in 1..=self.n {
            let f = &st.gaps[k * nx..(k + 1) * nx];
            let vxx = &st.vxx_all[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                if f[i] == 0.0 {
                    continue;
                }
                let row: f64 = (0..nx)
                    .map(|j| vxx[i * nx + j] * (st.x_new[k * nx + j] - st.x[k * nx + j]))
                    .sum();
                dv += f[i] * row;
            }
        }
        dv
    }

    /// Backtracking on the actual cost (Tassa et al. 2014, Sec. II-D): the first
    /// step length whose actual reduction is above `armijo` × the expected one is
    /// accepted, and the regularisation decreased. None when no step was accepted;
    /// otherwise whether the cost change met its tolerance.
    pub(super) fn line_search(&self, st: &mut SolveState<P>, x0: &[f64]) -> Option<bool> {
        let set = &self.settings;
        for &alpha in &set.line_search {
            let Some(new_cost) = self.forward_pass(st, x0, alpha) else {
                continue;
            };
            let expected = self.expected_reduction(st, alpha);
            let actual = st.cost - new_cost;
            let ratio = if expected > 0.0 {
                actual / expected
            } else if !st.feasible {
                // closing gaps may cost: accept up to twice the predicted increase
                // (Crocoddyl's th_acceptnegstep)
                if actual > 2.0 * expected { 1.0 } else { -1.0 }
            } else {
                actual.signum()
            };
            if new_cost.is_finite() && ratio > set.armijo {
                std::mem::swap(&mut st.x, &mut st.x_new);
                std::mem::swap(&mut st.u, &mut st.u_new);
                if !st.feasible {
                    std::mem::swap(&mut st.gaps, &mut st.gaps_new);
                    // a full step closes every gap: from here on it is DDP
                    if alpha == 1.0 {
                        st.feasible = true;
                        st.gaps.iter_mut().for_each(|g| *g = 0.0);
                    }
                }
                let change = actual;
                st.cost = new_cost;
                st.history.push(st.cost);
                st.steps.push(alpha);
                self.decrease_regularization(&mut st.rho, &mut st.drho);
                let viol_now = if self.ng > 0 {
                    self.violation(&st.x)
                } else {
                    0.0
                };
                if let Some(obs) = self.observer {
                    obs(&IterationLog {
                        iteration: st.iterations,
                        outer: st.outer,
                        cost: st.cost,
                        step: alpha,
                        regularization: st.rho,
                        violation: viol_now,
                    });
                }
                st.violation = viol_now;
                if !st.feasible {
                    return Some(false);
                }
                // ALTRO's looser tolerance while the constraints are still violated
                let tol = if self.ng > 0 && viol_now > set.constraint_tolerance {
                    set.intermediate_cost_tolerance
                } else if self.kkt_rule_applies(st) {
                    set.stall_tolerance
                } else {
                    set.cost_tolerance
                };
                return Some(change.abs() < tol * st.cost.abs().max(1.0));
            }
        }
        None
    }

    /// Whether the KKT rule decides convergence: it is on, the gaps are closed and
    /// the constraints hold to tolerance (before, the AL loop's looser
    /// intermediate cost-change rule stays in charge).
    pub(super) fn kkt_rule_applies(&self, st: &SolveState<P>) -> bool {
        let set = &self.settings;
        set.kkt_tolerance > 0.0
            && st.feasible
            && (self.ng == 0 || st.violation <= set.constraint_tolerance)
    }

    /// The cost reduction the quadratic model predicts for a step of length α:
    /// `−(α dv₀ + α² dv₁)` without gaps; with them Crocoddyl's FDDP model
    /// `α (d₀ + ½ α d₁)`, `d₀ = −dv₀ + g₀ + dv`, `d₁ = −2 dv₁ + g₁ − 2 dv` (`g` the gap
    /// terms of the backward pass, `dv` the trial's).
    fn expected_reduction(&self, st: &SolveState<P>, alpha: f64) -> f64 {
        if st.feasible {
            return -(alpha * st.dv[0] + alpha * alpha * st.dv[1]);
        }
        let d0 = -st.dv[0] + st.gap_terms[0] + st.dv_trial;
        let d1 = -2.0 * st.dv[1] + st.gap_terms[1] - 2.0 * st.dv_trial;
        alpha * (d0 + 0.5 * alpha * d1)
    }
}
