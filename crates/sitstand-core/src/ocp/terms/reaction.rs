//! The force a joint transmits: seed 000 bounds the injured knee's reaction; with
//! bounds on the grid this holds between spline knots too.

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Needs, Residual};
use crate::scalar::Scalar;

/// `(f_x, f_y)` (N, world axes) that `body` receives from its parent through its
/// joint, by inverse dynamics with the assist.
#[derive(Clone, Debug)]
pub struct JointReaction {
    /// The body whose joint reaction is taken (index in the model): the reaction at the joint to its parent.
    pub body: usize,
}

impl Residual for JointReaction {
    fn dim(&self) -> usize {
        2
    }
    fn needs(&self) -> Needs {
        Needs {
            acceleration: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let w = knot.joint_reaction(self.body);
        r[0] = w.fx;
        r[1] = w.fy;
    }
}

impl FromArgs for JointReaction {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        Ok(JointReaction {
            body: args.body("body", model)?,
        })
    }
}
