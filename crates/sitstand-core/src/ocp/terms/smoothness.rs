//! Smoothness: seed 003's C2 as printed (`|q̈|²`, which the paper calls jerk) and
//! the true jerk.

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Needs, Residual};
use crate::scalar::Scalar;

/// `q̈` (rad/s²).
#[derive(Clone, Debug)]
pub struct Acceleration {
    /// Number of joint coordinates (the residual's length).
    pub nq: usize,
}

impl Residual for Acceleration {
    fn dim(&self) -> usize {
        self.nq
    }
    fn needs(&self) -> Needs {
        Needs {
            acceleration: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        r[..self.nq].copy_from_slice(&knot.qdd[..self.nq]);
    }
}

impl FromArgs for Acceleration {
    fn from_args(_: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(Acceleration { nq: model.nq })
    }
}

/// `(q̈ − q̈₋)/Δt` (rad/s³). At the first knot there is no previous acceleration:
/// a term of this kind should start at knot 1 (`from_knot = 1`, the default).
#[derive(Clone, Debug)]
pub struct Jerk {
    /// Number of joint coordinates (the residual's length).
    pub nq: usize,
}

impl Residual for Jerk {
    fn dim(&self) -> usize {
        self.nq
    }
    fn needs(&self) -> Needs {
        Needs {
            acceleration: true,
            acceleration_memory: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        for j in 0..self.nq {
            r[j] = (knot.qdd[j] - knot.qdd_prev[j]) / knot.dt;
        }
    }
}

impl FromArgs for Jerk {
    fn from_args(_: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(Jerk { nq: model.nq })
    }
}
