//! The problem layer: optimal control problems composed from named terms.
//!
//! A term is a [`Residual`] (a vector function of one knot, generic over the
//! scalar) times an [`Activation`] (quadratic, hinge, box) times weights; a
//! [`CostSum`] stacks named terms and a [`ConstraintManager`] turns the same
//! residuals into inequality constraints. A term reads a [`Knot`]: state,
//! torques, accelerations and the model's scratch, with kinematics and inverse
//! dynamics computed once per knot for every term. Because a knot is the same
//! whether it comes from a shooting problem (DDP: `problems::sts`) or from a
//! B-spline transcription (SQP: `problems::device_sts`), a term written once
//! serves both solvers, and the solvers differentiate it exactly with dual
//! numbers. This is Crocoddyl's `CostModelSum` of residual × activation and its
//! constraint manager, without hand-written `calcDiff`s.
//!
//! The library of terms is [`terms`]; docs/extending.md shows how to add one.
//! Seed 001's 3D chain has its own small library, [`Term3d`] over a [`Knot3d`],
//! stacked by the same [`CostSum`] and [`ConstraintManager`]: a cost is generic
//! over its [`TermLibrary`], the planar [`Term`] by default.

mod activation;
mod cost;
mod knot;
mod knot3d;
mod residual;
pub mod terms;
mod terms3d;

pub use activation::Activation;
pub use cost::{ConstraintManager, CostSum, CostTerm, Stage, parse_cost_term};
pub use knot::Knot;
pub use knot3d::Knot3d;
pub use residual::{AtKnot, Needs, Residual, TermLibrary};
pub use terms::{TERMS, Term};
pub use terms3d::Term3d;
