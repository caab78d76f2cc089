//! Problem definitions: costs, constraints and transcriptions of the seeds' methods
//! onto the generic solvers.

pub mod device_sts;
pub mod sts;
