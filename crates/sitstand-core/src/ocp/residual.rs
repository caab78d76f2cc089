//! The residual trait every cost and constraint term implements, and what a
//! residual may read from a knot.

use super::knot::Knot;
use crate::scalar::Scalar;

/// What a residual reads beyond `q` and `v`. A transcription that cannot provide
/// one refuses the term when the cost is built, with the term's name, instead of
/// evaluating it on an empty slice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    /// Joint accelerations `q̈` (running knots only).
    pub acceleration: bool,
    /// Joint torques `τ` (running knots only).
    pub torque: bool,
    /// The previous knot's torques (a shooting problem with torque memory).
    pub torque_memory: bool,
    /// The previous knot's accelerations (a shooting problem with jerk memory).
    pub acceleration_memory: bool,
    /// The assistive wrench.
    pub assist: bool,
}

impl Needs {
    pub const STATE: Needs = Needs {
        acceleration: false,
        torque: false,
        torque_memory: false,
        acceleration_memory: false,
        assist: false,
    };
    /// The first need of `self` that `available` lacks, by name.
    pub fn missing(self, available: Needs) -> Option<&'static str> {
        [
            (
                self.acceleration && !available.acceleration,
                "joint accelerations",
            ),
            (self.torque && !available.torque, "joint torques"),
            (
                self.torque_memory && !available.torque_memory,
                "the previous knot's torques",
            ),
            (
                self.acceleration_memory && !available.acceleration_memory,
                "the previous knot's accelerations",
            ),
            (self.assist && !available.assist, "an assistive wrench"),
        ]
        .into_iter()
        .find_map(|(miss, what)| miss.then_some(what))
    }
}

/// A vector function of one knot, generic over the scalar so that the solvers
/// differentiate it exactly with dual numbers (no hand-written Jacobian to keep in
/// step). Crocoddyl's `ResidualModelAbstract`, without `calcDiff`.
pub trait Residual {
    /// Length of the residual.
    fn dim(&self) -> usize;
    fn needs(&self) -> Needs {
        Needs::STATE
    }
    /// Writes the residual at `knot` into `r[..dim()]`.
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]);
}
