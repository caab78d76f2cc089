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
//! [`dynamics`] (rnea, crba, forward dynamics, constraints, zmp; [`spatial3d`] in
//! 3D) → [`problems`] (the seeds' costs, constraints, transcriptions, with
//! [`splines`]) → [`solvers`] (QP, Riccati, DDP, SQP: they know nothing of people)
//! → [`devices`] and [`problems`] → [`strategies`] (free time, continuation, two
//! legs) → [`methods`] (one per way of solving) → [`studies`] (a run, co-design,
//! fit, validation, sweeps) → [`pipelines`] (the entry point); [`io`] (scenario,
//! CSV, OpenSim) sits low and [`report`] (HTML, figures, OpenSim) on top.
//!
//! ```
//! use sitstand_core::dynamics::{self, Data};
//! use sitstand_core::model::presets;
//!
//! // seed 002's three-link model at the STS 1 start pose
//! let human = presets::by_name("narvaez2017").unwrap();
//! let model = &human.model;
//! let mut data = Data::new(model);
//! let q = [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2];
//! // torques that hold the pose: RNEA at rest
//! let tau = dynamics::rnea(model, &mut data, &q, &[0.0; 3], &[0.0; 3]).to_vec();
//! // the hip holds the trunk's weight on its vertical axis: no torque needed there
//! assert!(tau[2].abs() < 1e-12);
//! // and the centre of mass is the one the seed's Table 1 gives
//! let com = dynamics::center_of_mass(model, &data);
//! assert!((com[0] - 0.3120).abs() < 1e-4 && (com[1] - 0.6650).abs() < 1e-4);
//! ```

#![warn(missing_docs)]

pub mod analysis;
pub mod control;
pub mod devices;
pub mod dynamics;
pub mod error;
pub mod fuzz;
pub mod integrators;
pub mod io;
pub mod methods;
pub mod model;
pub mod ocp;
pub mod outcome;
pub mod output;
pub mod papers;
pub mod pipelines;
pub mod planning;
pub mod problems;
pub mod report;
pub mod sampling;
pub mod scalar;
pub mod solvers;
pub mod spatial;
pub mod spatial3d;
pub mod splines;
pub mod strategies;
pub mod studies;

pub use error::{Error, Result};
pub use scalar::Scalar;
