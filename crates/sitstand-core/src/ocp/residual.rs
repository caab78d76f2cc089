//! The residual trait every cost and constraint term implements, what a
//! residual may read from a knot, and [`TermLibrary`], what a cost sum needs of
//! the terms it stacks (so that one [`CostSum`](super::CostSum) serves the planar
//! library over a [`Knot`] and seed 001's 3D chain over a
//! [`Knot3d`](super::Knot3d)).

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
    /// Nothing beyond the state `(q, q̇)`: what every knot provides.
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
    /// What the residual reads beyond `q` and `q̇`; a problem that lacks it
    /// refuses the term by name.
    fn needs(&self) -> Needs {
        Needs::STATE
    }
    /// Writes the residual at `knot` into `r[..dim()]`.
    fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]);
}

/// Where a knot sits on the horizon: the index a term's `from_knot` compares with.
pub trait AtKnot {
    /// Index of the knot (grid point) from the start of the horizon.
    fn knot_index(&self) -> usize;
}

impl<T> AtKnot for Knot<'_, T> {
    #[inline]
    fn knot_index(&self) -> usize {
        self.k
    }
}

/// A closed set of residuals over one kind of knot: what a
/// [`CostSum`](super::CostSum) and a [`ConstraintManager`](super::ConstraintManager)
/// stack. The planar library [`Term`](super::Term) reads a [`Knot`] (seeds 000 and
/// 003); [`Term3d`](super::Term3d) reads a [`Knot3d`](super::Knot3d), seed 001's 3D
/// chain with the left ankle's wrench. The cost layer (names, weights,
/// activations, stacking) is the same for both; only the knot differs, so the knot
/// is the associated type rather than a generic parameter of every term.
pub trait TermLibrary: Clone + std::fmt::Debug {
    /// What a term of this library reads at one point of a trajectory.
    type Knot<'a, T: 'a>: AtKnot;
    /// Length of the residual.
    fn dim(&self) -> usize;
    /// What the residual reads beyond the state.
    fn needs(&self) -> Needs;
    /// The term's name in its library (`term = "..."` for the planar one).
    fn kind(&self) -> &'static str;
    /// Writes the residual at `knot` into `r[..dim()]`.
    fn eval<T: Scalar>(&self, knot: &mut Self::Knot<'_, T>, r: &mut [T]);
}
