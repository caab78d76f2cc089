//! Problem definitions: costs, constraints and transcriptions of the seeds' methods
//! onto the generic solvers.

pub mod device_sts;
pub mod standing3d;
pub mod sts;
pub mod two_legs;
