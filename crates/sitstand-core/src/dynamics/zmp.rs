//! Ground reaction and zero-moment point of a model whose roots rest on the ground
//! (Vukobratović & Borovac 2004; seed 003 eq. 4, `p_zmp = T / F`).

use super::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::Force;

/// The total wrench the world applies to the model through its root joints, world
/// axes, moment about the world origin. Needs `rnea_with_fext` (with every external
/// force, e.g. an assistive wrench, passed to it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundReaction<T> {
    /// Horizontal force on the model (N).
    pub fx: T,
    /// Vertical force on the model (N), positive upward (pushing the feet up).
    pub fy: T,
    /// Moment about the world origin (N m, counter-clockwise).
    pub n: T,
}

/// The ground reaction: the sum of the wrenches the roots receive through their
/// joints, from `data` after `rnea_with_fext`.
pub fn ground_reaction<T: Scalar>(model: &Model, data: &Data<T>) -> GroundReaction<T> {
    let mut f = Force::zero();
    for (i, b) in model.bodies.iter().enumerate() {
        if b.parent.is_none() {
            f += data.f[i];
        }
    }
    GroundReaction {
        fx: f.fx,
        fy: f.fy,
        n: f.n,
    }
}

/// x coordinate of the zero-moment point on the ground line `y = ground_y`: the
/// point about which the ground reaction has no moment. If the roots are hinges
/// (an ankle joint without a foot body) this treats the foot as massless.
/// Errors when the vertical ground force is not positive (the feet would lift).
pub fn zmp<T: Scalar>(model: &Model, data: &Data<T>, ground_y: f64) -> Result<T> {
    let g = ground_reaction(model, data);
    if !(g.fy.val() > 1e-9) {
        return Err(Error::Singular(format!(
            "vertical ground reaction is {:.3e} N: no ZMP (the feet would leave the ground)",
            g.fy.val()
        )));
    }
    // moment about (p, ground_y): n - (p fy - ground_y fx) = 0
    Ok((g.n + g.fx * ground_y) / g.fy)
}
