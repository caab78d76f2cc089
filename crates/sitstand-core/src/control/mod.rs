//! Feedback controllers built from the dynamics and the solvers.

pub mod feedback_linearization;
