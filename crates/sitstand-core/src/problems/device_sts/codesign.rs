//! Co-design: the device's design parameters as bounded, regularised variables
//! of the same NLP as the motion (docs/codesign.md).

use super::*;

/// Bounds and regularisation of a device's design parameters when they are
/// variables of the same NLP as the motion (co-design, docs/codesign.md).
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceDesign {
    /// Bounds of the parameters, in the device's [`crate::devices::Parametric`]
    /// order (SI units; equal bounds hold a parameter).
    pub lower: Vec<f64>,
    /// See `lower`.
    pub upper: Vec<f64>,
    /// The fixed design the regularisation pulls towards.
    pub reference: Vec<f64>,
    /// Weight w of Σ w ((p − p_ref)/(upper − lower))²: where the human's effort
    /// does not depend on the design (the device's reach not binding) it picks
    /// the design nearest the fixed one, and keeps the Hessian definite there.
    pub weight: f64,
    /// Largest change of a parameter in one SQP step (SI units).
    pub max_step: f64,
}

impl DeviceDesign {
    /// The scale of parameter `i` (its box's width; 1 for a held one).
    fn scale(&self, i: usize) -> f64 {
        let w = self.upper[i] - self.lower[i];
        if w > 0.0 { w } else { 1.0 }
    }
}

/// Seed 000's problem with the device's geometry as decision variables: the
/// variables are the motion's ([`DeviceStsProblem`]) followed by the device's
/// parameters, bounded. The parameters enter the device's path inequalities
/// (device D's reach, `l_II ≤ |p − base| ≤ l_I + l_II`), the only place the
/// device's geometry touches the person: the wrench on the hand is a variable
/// (the closure's multiplier), so the human's dynamics do not depend on it.
#[derive(Clone, Debug)]
pub struct DesignedDeviceSts {
    /// The motion's problem, unchanged (its variables first).
    pub motion: DeviceStsProblem,
    /// The device parameters' bounds and regularisation.
    pub design: DeviceDesign,
}

impl DesignedDeviceSts {
    /// Number of the motion's variables (the design's come after them).
    pub fn n_motion(&self) -> usize {
        self.motion.n()
    }
    fn nd(&self) -> usize {
        self.design.lower.len()
    }
    /// The design part of `x`.
    pub fn design_of<'a, T>(&self, x: &'a [T]) -> &'a [T] {
        &x[self.n_motion()..]
    }
    /// A motion's variables `xm` followed by the design `p`.
    pub fn join(&self, xm: &[f64], p: &[f64]) -> Vec<f64> {
        let mut x = xm[..self.n_motion()].to_vec();
        x.extend_from_slice(p);
        x
    }
    /// The regularisation's share of the objective at `x`.
    pub fn design_penalty(&self, x: &[f64]) -> f64 {
        let p = self.design_of(x);
        (0..self.nd())
            .map(|i| {
                let s = (p[i] - self.design.reference[i]) / self.design.scale(i);
                self.design.weight * s * s
            })
            .sum()
    }
    /// The regularisation's residuals √w (p − p_ref)/scale into `r`.
    fn design_residuals<T: Scalar>(&self, x: &[T], r: &mut [T]) {
        let p = self.design_of(x);
        let w = self.design.weight.sqrt();
        for i in 0..self.nd() {
            r[i] = (p[i] - T::c(self.design.reference[i])) * (w / self.design.scale(i));
        }
    }
}

impl NlpProblem for DesignedDeviceSts {
    type Scratch<T: Scalar> = Data<T>;
    fn scratch<T: Scalar>(&self) -> Data<T> {
        Data::new(&self.motion.model)
    }
    fn n(&self) -> usize {
        self.n_motion() + self.nd()
    }
    fn n_eq(&self) -> usize {
        self.motion.n_eq()
    }
    fn n_ineq(&self) -> usize {
        self.motion.n_ineq()
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        let m = self.n_motion();
        self.motion.bounds(&mut lo[..m], &mut hi[..m]);
        lo[m..].copy_from_slice(&self.design.lower);
        hi[m..].copy_from_slice(&self.design.upper);
    }
    fn evaluate<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut r = vec![T::c(0.0); self.n_residuals()];
        self.residuals(data, x, &mut r);
        self.constraints(data, x, ce, ci);
        r.iter().fold(T::c(0.0), |a, v| a + *v * *v)
    }
    fn constraints<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        let d = self.design_of(x);
        self.motion.all_outputs(data, x, d, &mut [], ce, ci);
    }
    fn n_residuals(&self) -> usize {
        self.motion.n_residuals() + self.nd()
    }
    /// The motion's residuals, then the design's regularisation.
    fn residuals<T: Scalar>(&self, data: &mut Data<T>, x: &[T], r: &mut [T]) {
        let nm = self.motion.n_residuals();
        let d = self.design_of(x);
        let (rm, rd) = r.split_at_mut(nm);
        self.motion.all_outputs(data, x, d, rm, &mut [], &mut []);
        self.design_residuals(x, rd);
    }
    fn step_limits(&self, limits: &mut [f64]) {
        let m = self.n_motion();
        self.motion.step_limits(&mut limits[..m]);
        limits[m..]
            .iter_mut()
            .for_each(|v| *v = self.design.max_step);
    }
    /// The motion's local passes with the design's columns of the path rows,
    /// and the regularisation's (linear) rows.
    fn derivatives(&self, x: &[f64]) -> Option<Derivatives> {
        let (nd, nm) = (self.nd(), self.motion.n_residuals());
        let mut out = self.motion.derivatives_with(x, nd, nd)?;
        let n = x.len();
        self.design_residuals(x, &mut out.r[nm..]);
        let w = self.design.weight.sqrt();
        for i in 0..nd {
            out.jr[(nm + i) * n + self.n_motion() + i] = w / self.design.scale(i);
        }
        out.finish_least_squares();
        Some(out)
    }
}
