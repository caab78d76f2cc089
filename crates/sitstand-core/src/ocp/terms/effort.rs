//! Effort and its rate of change.

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Needs, Residual};
use crate::scalar::Scalar;

/// `τ`: the joint torques (N·m).
#[derive(Clone, Debug)]
pub struct Effort {
    /// Number of joint coordinates (the residual's length).
    pub nq: usize,
}

impl Residual for Effort {
    fn dim(&self) -> usize {
        self.nq
    }
    fn needs(&self) -> Needs {
        Needs {
            torque: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        r[..self.nq].copy_from_slice(&knot.tau[..self.nq]);
    }
}

impl FromArgs for Effort {
    fn from_args(_: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(Effort { nq: model.nq })
    }
}

/// `(τ − τ₋)/Δt`: how fast the torques change between knots (N·m/s). Needs the
/// previous knot's torques, which seed 003's shooting problem keeps in its state.
#[derive(Clone, Debug)]
pub struct TorqueChange {
    /// Number of joint coordinates (the residual's length).
    pub nq: usize,
}

impl Residual for TorqueChange {
    fn dim(&self) -> usize {
        self.nq
    }
    fn needs(&self) -> Needs {
        Needs {
            torque: true,
            torque_memory: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        for j in 0..self.nq {
            r[j] = (knot.tau[j] - knot.tau_prev[j]) / knot.dt;
        }
    }
}

impl FromArgs for TorqueChange {
    fn from_args(_: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(TorqueChange { nq: model.nq })
    }
}
