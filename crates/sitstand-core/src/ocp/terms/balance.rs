//! Balance: the zero-moment point (seed 003 eq. 4) and the share of the body's
//! weight the floor carries.

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Needs, Residual};
use crate::scalar::Scalar;

/// The ZMP's x (m) on the floor `y = ground_y`: `(n + f_x y_g) / f_y` from the
/// ground reaction of the whole body (foot welded to the floor), with the
/// assistive wrench. When the floor barely carries the body (a lift), the quotient
/// takes `min_vertical_force` (N) instead of `f_y`, so that the residual stays
/// finite and smooth where the ZMP is meaningless anyway.
#[derive(Clone, Debug)]
pub struct Zmp {
    /// Floor height y (m): the ZMP is taken on this line.
    pub ground_y: f64,
    /// Smallest vertical force (N) the quotient divides by.
    pub min_vertical_force: f64,
}

impl Residual for Zmp {
    fn dim(&self) -> usize {
        1
    }
    fn needs(&self) -> Needs {
        Needs {
            acceleration: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let g = knot.ground_reaction();
        let fy = if g.fy.val() < self.min_vertical_force {
            T::c(self.min_vertical_force)
        } else {
            g.fy
        };
        r[0] = (g.n + g.fx * self.ground_y) / fy;
    }
}

impl FromArgs for Zmp {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        let ground_y = args.f64("ground_y")?.unwrap_or(0.0);
        let min_vertical_force = args
            .f64("min_vertical_force")?
            .unwrap_or(0.05 * model.total_mass() * model.gravity);
        Ok(Zmp {
            ground_y,
            min_vertical_force,
        })
    }
}

/// `f_y / (m g) − share`: the floor's vertical force as a share of body weight,
/// against the share wanted (seed 001 fixes each leg's share at the ends; with an
/// assist, how much of the weight the person still carries).
#[derive(Clone, Debug)]
pub struct GroundForce {
    /// The share of body weight wanted (dimensionless, 1 = all of it).
    pub share: f64,
    /// Body weight m g (N) the force is divided by.
    pub body_weight: f64,
}

impl Residual for GroundForce {
    fn dim(&self) -> usize {
        1
    }
    fn needs(&self) -> Needs {
        Needs {
            acceleration: true,
            ..Needs::STATE
        }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let g = knot.ground_reaction();
        r[0] = g.fy / self.body_weight - self.share;
    }
}

impl FromArgs for GroundForce {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        let share = args.f64("share")?.unwrap_or(1.0);
        let body_weight = model.total_mass() * model.gravity;
        if !(body_weight > 0.0) {
            return Err("the model has no weight".into());
        }
        Ok(GroundForce { share, body_weight })
    }
}
