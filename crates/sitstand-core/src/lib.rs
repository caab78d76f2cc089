//! # sitstand-core
//!
//! The science behind `sitstand`: planar rigid-body dynamics generic over the
//! scalar, human models from anthropometry and the seeds' parameter tables,
//! scenarios, and the pipelines that predict how a person rises from a chair.
//!
//! **Units.** SI everywhere (m, kg, s, N, N·m) and radians for every angle, in
//! the library, the scenario files and every output file.
//!
//! Layers, each readable alone: [`model`] (bodies, joints, anthropometry) →
//! [`dynamics`] (rnea, crba, forward dynamics, constraints, zmp) → [`pipelines`]
//! (one per method) → [`io`] (scenario, CSV, JSON).

pub mod dynamics;
pub mod error;
pub mod integrators;
pub mod io;
pub mod model;
pub mod pipelines;
pub mod scalar;
pub mod spatial;

pub use error::{Error, Result};
pub use scalar::Scalar;
