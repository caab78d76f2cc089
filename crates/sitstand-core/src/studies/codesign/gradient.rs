//! The envelope-theorem gradient of a lower level's optimal cost in the design.

use super::Setup;
use crate::io::scenario::CodesignSpec;
use crate::problems::sts::FreeDesign;
use crate::solvers::ddp::{DdpSolution, OptimalControlProblem};
use num_dual::Dual64;

/// `dJ*/dp` at design `p` by the envelope theorem: the lower level's policy is
/// optimal, so the total derivative of `J*` is the partial one with the policy
/// held. The policy is DDP's, `u = ū + K (x − x̄)` (clamped to the bounds): the
/// optimum's controls with its feedback gains, whose per-knot stationarity
/// (`Q_u = 0`) is what the theorem needs. Holding the open-loop controls
/// instead is not usable here: the open-loop rollout of a rising person is an
/// unstable inverted pendulum and the joint-limit hinges (W5) are stiff, so the
/// small control gradient a converged DDP leaves times the controls' large
/// sensitivity to `p` swamps the answer (10⁴ against 2 in the knee-spring
/// test); the gains damp that growth. The derivative is exact, in forward mode
/// (dual numbers, one direction per parameter), through the problem with the
/// design as states (held: its step zero), seeded on the start state's design
/// entries. Held parameters get 0. The augmented-Lagrangian terms are not in
/// it: the springs' problems here have no hard constraints active.
pub fn envelope_gradient(
    setup: &Setup,
    cs: &CodesignSpec,
    p: &[f64],
    sol: &DdpSolution,
) -> Vec<f64> {
    let u = &sol.u;
    let nx_fixed = setup.problem.state_dim();
    let mut pr = setup.problem.clone();
    pr.design.set_values(p);
    let nu_fixed = pr.control_dim();
    pr.design.free = Some(FreeDesign {
        lower: cs.lower.clone(),
        upper: cs.upper.clone(),
        weight: 0.0,
    });
    // the start state, the design (scaled) appended
    let mut x0 = setup.x0.clone();
    x0.extend(pr.design.scaled(p));
    let (nu, n) = (pr.control_dim(), pr.knots());
    let (mut lo, mut hi) = (vec![0.0; nu], vec![0.0; nu]);
    let m = x0.len() - pr.design_dim();
    let (nr, nt) = (pr.running_dim(), pr.terminal_dim());
    let mut uf = vec![Dual64::from(0.0); n * nu];
    for k in 0..n {
        for i in 0..nu_fixed {
            uf[k * nu + i] = Dual64::from(u[k * nu_fixed + i]);
        }
    }
    let mut wr = vec![0.0; nr];
    let mut wt = vec![0.0; nt];
    pr.terminal_weights(&mut wt);
    (0..p.len())
        .map(|j| {
            let w = cs.upper[j] - cs.lower[j];
            if w <= 0.0 {
                return 0.0;
            }
            let mut s = pr.scratch::<Dual64>();
            let mut x: Vec<Dual64> = x0.iter().map(|v| Dual64::from(*v)).collect();
            x[m + j] = Dual64::new(x0[m + j], 1.0);
            let mut next = x.clone();
            let mut r = vec![Dual64::from(0.0); nr];
            let mut cost = Dual64::from(0.0);
            for k in 0..n {
                let uk = &mut uf[k * nu..(k + 1) * nu];
                // the policy: feedback on the motion's states
                pr.control_bounds(k, &mut lo, &mut hi);
                let xb = sol.state(k, nx_fixed);
                let gains = &sol.gains[k * nu_fixed * nx_fixed..(k + 1) * nu_fixed * nx_fixed];
                for i in 0..nu_fixed {
                    let mut v = Dual64::from(u[k * nu_fixed + i]);
                    for jx in 0..nx_fixed {
                        v += (x[jx] - xb[jx]) * gains[i * nx_fixed + jx];
                    }
                    uk[i] = if v.re < lo[i] || v.re > hi[i] {
                        Dual64::from(v.re.clamp(lo[i], hi[i]))
                    } else {
                        v
                    };
                }
                pr.dynamics_and_running(&mut s, k, &x, uk, &mut next, &mut r);
                pr.running_weights(k, &mut wr);
                for i in 0..nr {
                    cost += r[i] * r[i] * wr[i];
                }
                std::mem::swap(&mut x, &mut next);
            }
            let mut rt = vec![Dual64::from(0.0); nt];
            pr.terminal(&mut s, &x, &mut rt);
            for i in 0..nt {
                cost += rt[i] * rt[i] * wt[i];
            }
            // d/ds = w d/dp
            cost.eps / w
        })
        .collect()
}
