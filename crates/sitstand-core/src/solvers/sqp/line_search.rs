//! The ℓ₁ merit line search with a second-order correction.

use super::subproblem::QpStep;
use super::{NlpProblem, Point, Sqp, SqpState};

impl<P: NlpProblem> Sqp<'_, P> {
    /// The ℓ₁ merit line search (Nocedal & Wright 2006, Sec. 18.3): the full step,
    /// then (Maratos effect) a second-order correction that re-linearises the
    /// constraints at `x + d` (ibid. Sec. 18.3, eq. 18.51), then backtracking by
    /// halves. Raises the merit penalty `ν` above the multipliers first. The
    /// accepted point, or none.
    pub(super) fn line_search(&self, st: &mut SqpState<P>, qp: &QpStep) -> Option<Vec<f64>> {
        let (n, me, mi) = (st.x.len(), st.pt.ce.len(), st.pt.ci.len());
        let d = &qp.d;
        // merit penalty above the multipliers
        let lmax = st
            .lam_e
            .iter()
            .chain(&st.lam_i)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        // (Powell's rule, letting ν follow the multipliers down, was tried: it
        // took the 3D amputee 145 iterations instead of 93)
        st.nu = st.nu.max(1.1 * lmax).max(1e-8);
        let (nu, scale) = (st.nu, st.scale);
        let SqpState {
            x,
            pt,
            b,
            lo,
            hi,
            sf,
            ..
        } = st;
        let (x, pt, lo, hi) = (&*x, &*pt, &*lo, &*hi);
        let merit = |f: f64, ce: &[f64], ci: &[f64]| f + nu * self.l1(ce, ci);
        let m0 = merit(pt.f, &pt.ce, &pt.ci);
        let gd: f64 = (0..n).map(|j| pt.g[j] * d[j]).sum();
        // directional derivative of the ℓ₁ merit along a step that fixes the linearisation
        let dir = gd - nu * self.l1(&pt.ce, &pt.ci) * (1.0 - qp.slack_ratio);
        let mut alpha = 1.0;
        let try_point = |xt: &[f64], sf: &mut P::Scratch<f64>, alpha: f64| {
            let (f, ce, ci) = self.values(sf, xt, scale);
            let mt = merit(f, &ce, &ci);
            (
                mt.is_finite() && mt <= m0 + 1e-4 * alpha * dir.min(0.0),
                ce,
                ci,
            )
        };
        let full: Vec<f64> = (0..n).map(|j| (x[j] + d[j]).clamp(lo[j], hi[j])).collect();
        let (ok, ce_full, ci_full) = try_point(&full, sf, 1.0);
        if ok {
            return Some(full);
        }
        let mut shifted = Point {
            f: pt.f,
            g: pt.g.clone(),
            ce: pt.ce.clone(),
            ci: pt.ci.clone(),
            je: pt.je.clone(),
            ji: pt.ji.clone(),
            r: vec![],
            jr: vec![],
        };
        for k in 0..me {
            shifted.ce[k] = ce_full[k] - (0..n).map(|j| pt.je[k * n + j] * d[j]).sum::<f64>();
        }
        for k in 0..mi {
            shifted.ci[k] = ci_full[k] - (0..n).map(|j| pt.ji[k * n + j] * d[j]).sum::<f64>();
        }
        if let Some(soc) = self.qp(&shifted, b, x, lo, hi, st.rho) {
            let xt: Vec<f64> = (0..n)
                .map(|j| (x[j] + soc.d[j]).clamp(lo[j], hi[j]))
                .collect();
            if try_point(&xt, sf, 1.0).0 {
                return Some(xt);
            }
        }
        alpha *= 0.5;
        while alpha > 1e-10 {
            let xt: Vec<f64> = (0..n)
                .map(|j| (x[j] + alpha * d[j]).clamp(lo[j], hi[j]))
                .collect();
            if try_point(&xt, sf, alpha).0 {
                return Some(xt);
            }
            alpha *= 0.5;
        }
        None
    }
}
