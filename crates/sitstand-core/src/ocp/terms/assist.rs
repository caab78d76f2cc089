//! The assistive wrench itself: seed 003's C6, how much the robot must give.

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Needs, Residual};
use crate::scalar::Scalar;

/// `(F_x, F_y, M_z)` of the assist (N, N, N·m).
#[derive(Clone, Debug)]
pub struct AssistWrench;

impl Residual for AssistWrench {
    fn dim(&self) -> usize {
        3
    }
    fn needs(&self) -> Needs {
        Needs {
            assist: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        // a cost refuses this term where there is no assist (Needs::assist)
        let (fx, fy, mz) = match &knot.assist {
            Some(f) => (f.force[0], f.force[1], f.moment),
            None => (T::c(0.0), T::c(0.0), T::c(0.0)),
        };
        r[0] = fx;
        r[1] = fy;
        r[2] = mz;
    }
}

impl FromArgs for AssistWrench {
    fn from_args(_: &mut Args, _: &Model) -> Result<Self, String> {
        Ok(AssistWrench)
    }
}
