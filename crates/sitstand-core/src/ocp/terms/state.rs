//! The joint state: angles against a reference (posture, limits), against a
//! recorded path, and rates (final rest, speed limits).

use super::com::{check_times, interpolate};
use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Residual};
use crate::scalar::Scalar;

/// `q − reference` (rad). With `reference = 0` and bounds, the joint limits.
#[derive(Clone, Debug)]
pub struct JointAngles {
    /// The reference angle of each coordinate (rad).
    pub reference: Vec<f64>,
}

impl Residual for JointAngles {
    fn dim(&self) -> usize {
        self.reference.len()
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        for (j, &q_ref) in self.reference.iter().enumerate() {
            r[j] = knot.q[j] - q_ref;
        }
    }
}

impl FromArgs for JointAngles {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        let reference = args
            .vec_of("reference", model.nq)?
            .unwrap_or(vec![0.0; model.nq]);
        Ok(JointAngles { reference })
    }
}

/// `q − q_rec(t)` (rad): the joint angles against a recorded path, rows of one
/// angle per coordinate at increasing times (s), linear between them.
#[derive(Clone, Debug)]
pub struct JointPath {
    /// Sample times (s from the start of the horizon), increasing.
    pub time: Vec<f64>,
    /// Per coordinate, the recorded angles.
    pub angles: Vec<Vec<f64>>,
}

impl Residual for JointPath {
    fn dim(&self) -> usize {
        self.angles.len()
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        for (j, a) in self.angles.iter().enumerate() {
            r[j] = knot.q[j] - interpolate(&self.time, a, knot.time);
        }
    }
}

impl FromArgs for JointPath {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        let time = args.required_vec("time")?;
        check_times(&time)?;
        let rows = args.rows("angles", model.nq)?;
        if rows.len() != time.len() {
            return Err(format!(
                "angles: {} rows for {} times",
                rows.len(),
                time.len()
            ));
        }
        let angles = (0..model.nq)
            .map(|j| rows.iter().map(|row| row[j]).collect())
            .collect();
        Ok(JointPath { time, angles })
    }
}

/// `q̇` (rad/s).
#[derive(Clone, Debug)]
pub struct JointSpeeds {
    /// Number of joint coordinates (the residual's length).
    pub nq: usize,
}

impl Residual for JointSpeeds {
    fn dim(&self) -> usize {
        self.nq
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        r[..self.nq].copy_from_slice(&knot.v[..self.nq]);
    }
}

impl FromArgs for JointSpeeds {
    fn from_args(_: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(JointSpeeds { nq: model.nq })
    }
}
