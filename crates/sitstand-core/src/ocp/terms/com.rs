//! The centre of mass: a target (seed 003's final CoM) and a recorded path (for
//! fitting the model to measured people).

use super::{Args, FromArgs, check_len};
use crate::model::Model;
use crate::ocp::{Knot, Residual};
use crate::scalar::Scalar;

/// `p_CoM − target` (m).
#[derive(Clone, Debug)]
pub struct Com {
    /// Where the centre of mass should be (world x, y; m).
    pub target: [f64; 2],
}

impl Residual for Com {
    fn dim(&self) -> usize {
        2
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let c = knot.com();
        r[0] = c[0] - self.target[0];
        r[1] = c[1] - self.target[1];
    }
}

impl FromArgs for Com {
    fn from_args(args: &mut Args, _: &Model) -> Result<Self, String> {
        let t = args
            .vec_of("target", 2)?
            .ok_or("target: missing ([x, y] in m)")?;
        Ok(Com {
            target: [t[0], t[1]],
        })
    }
}

/// `p_CoM − p_rec(t)` (m): the CoM against a path sampled at increasing times
/// (s from the start of the horizon), linear between samples and held beyond
/// them.
#[derive(Clone, Debug)]
pub struct ComPath {
    /// Sample times (s from the start of the horizon), increasing.
    pub time: Vec<f64>,
    /// Recorded CoM x at those times (m).
    pub x: Vec<f64>,
    /// Recorded CoM y at those times (m).
    pub y: Vec<f64>,
}

/// Linear interpolation of `(time, values)` at `t`, held at the ends.
pub(crate) fn interpolate(time: &[f64], values: &[f64], t: f64) -> f64 {
    let n = time.len();
    if t <= time[0] {
        return values[0];
    }
    if t >= time[n - 1] {
        return values[n - 1];
    }
    let i = time.partition_point(|&s| s <= t) - 1;
    let s = (t - time[i]) / (time[i + 1] - time[i]);
    values[i] + s * (values[i + 1] - values[i])
}

/// Times that can be interpolated: at least one, finite, strictly increasing.
pub(crate) fn check_times(time: &[f64]) -> Result<(), String> {
    if time.is_empty() {
        return Err("time: no samples".into());
    }
    if let Some(i) = time.iter().position(|t| !t.is_finite()) {
        return Err(format!("time[{i}]: not finite"));
    }
    match time.windows(2).position(|w| !(w[1] > w[0])) {
        Some(i) => Err(format!("time[{}]: not after time[{i}]", i + 1)),
        None => Ok(()),
    }
}

impl Residual for ComPath {
    fn dim(&self) -> usize {
        2
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let c = knot.com();
        r[0] = c[0] - interpolate(&self.time, &self.x, knot.time);
        r[1] = c[1] - interpolate(&self.time, &self.y, knot.time);
    }
}

impl FromArgs for ComPath {
    fn from_args(args: &mut Args, _: &Model) -> Result<Self, String> {
        let time = args.required_vec("time")?;
        check_times(&time)?;
        let x = args.required_vec("x")?;
        let y = args.required_vec("y")?;
        check_len("x", &x, time.len())?;
        check_len("y", &y, time.len())?;
        Ok(ComPath { time, x, y })
    }
}
