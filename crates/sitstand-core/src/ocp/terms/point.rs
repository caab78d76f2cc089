//! A point fixed in a body: where a hand is, against a target or a box (the
//! handles of seed 003's robot, a grab bar).

use super::{Args, FromArgs};
use crate::model::Model;
use crate::ocp::{Knot, Residual};
use crate::scalar::Scalar;

/// World position of `point` (body frame, m) of `body`, minus `target`; both
/// coordinates, or only `axis` (0 = x, 1 = y).
#[derive(Clone, Debug)]
pub struct Point {
    /// The body holding the point (index in the model).
    pub body: usize,
    /// The point in the body's frame (m).
    pub point: [f64; 2],
    /// Where it should be (world x, y; m).
    pub target: [f64; 2],
    /// Only this coordinate (0 = x, 1 = y), or both when `None`.
    pub axis: Option<usize>,
}

impl Residual for Point {
    fn dim(&self) -> usize {
        if self.axis.is_some() { 1 } else { 2 }
    }
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
        let p = knot.point(self.body, self.point);
        match self.axis {
            Some(a) => r[0] = p[a] - self.target[a],
            None => {
                r[0] = p[0] - self.target[0];
                r[1] = p[1] - self.target[1];
            }
        }
    }
}

impl FromArgs for Point {
    fn from_args(args: &mut Args, model: &Model) -> Result<Self, String> {
        let body = args.body("body", model)?;
        let point = args
            .vec_of("point", 2)?
            .unwrap_or(vec![model.bodies[body].length, 0.0]);
        let target = args.vec_of("target", 2)?.unwrap_or(vec![0.0, 0.0]);
        let axis = match args.string("axis")?.as_deref() {
            None => None,
            Some("x") => Some(0),
            Some("y") => Some(1),
            Some(other) => return Err(format!("axis: `{other}`, expected \"x\" or \"y\"")),
        };
        Ok(Point {
            body,
            point: [point[0], point[1]],
            target: [target[0], target[1]],
            axis,
        })
    }
}
