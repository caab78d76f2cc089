//! Strategies the methods share: ways of reaching an optimum that are not a
//! method of their own. Each takes a built problem and its start and knows
//! nothing of the scenario file or of the method that calls it.
//!
//! | strategy | what it does | used by |
//! |---|---|---|
//! | [`free_time`] | the horizon as a decision variable: a scalar search over the duration, each point a DDP solve, with its exact derivative | `ddp`, co-design |
//! | [`continuation`] | weights far from the template's reached by short steps in `ln w`, each solve warm-started from the last one's sensitivity, with the Newton polish | `ddp`'s fitted presets, the fit |
//! | [`presets`] | the fitted weight presets as data (`data/ioc_presets.toml`) beside Table 2's columns | `ddp`, the fit |
//! | [`legs`] | one lumped leg split into a left and a right leg with their own torque limits | `ddp` |
//!
//! Newton refinement and multi-start live with their solvers
//! (`solvers::sqp` refine, `solvers::ddp`'s Newton polish in
//! `solvers::sensitivity`), since they need nothing but the problem.

pub mod continuation;
pub mod free_time;
pub mod legs;
pub mod presets;

use crate::problems::sts::StsProblem;

/// A built shooting problem and where its solve starts: what every strategy
/// takes (the `ddp` method builds it from a scenario, `methods::ddp::setup`).
pub struct Setup {
    /// The sit-to-stand optimal control problem: model, grid, cost and limits.
    pub problem: StsProblem,
    /// The start state `[q, q̇]` (rad, rad/s), with any design states appended.
    pub x0: Vec<f64>,
    /// The first guess of the controls, knot after knot (gravity compensation
    /// at the start pose held over the horizon).
    pub u0: Vec<f64>,
    /// The start pose (rad): the scenario's `ddp.q0`, else the seated pose on
    /// the compressed seat.
    pub q0: Vec<f64>,
    /// The standing pose (rad) the centre-of-mass target and the `q` regulariser
    /// are taken from.
    pub stand: Vec<f64>,
    /// The subject's weight `m g` (N), which scales the final-state weights.
    pub body_weight: f64,
}
