//! The methods: one per way of solving a scene. Each turns the scenario's scene
//! (subject, chair, device, task) into its problem with the term layer, calls its
//! solver and reports; the strategies they share live in `strategies`, and no
//! method imports another (`scripts/check-layers.py` checks it).
//!
//! | `method =` | module | seed | problem and solver |
//! |---|---|---|---|
//! | `ddp` | [`ddp`] | 003 | shooting problem of stages, box-DDP with augmented Lagrangian |
//! | `direct` | [`direct`] | 000 | B-spline transcription held by a device, SQP |
//! | `controller` | [`controller`] | 002 | CoM-space plan, feedback linearisation, LQR, QP allocation, Monte Carlo |
//! | `simulate` | [`simulate`] | — | forward dynamics under a torque law |
//! | `3d` | [`standing3d`] | 001 | the 11-DOF 3D chain, quintic B-splines, SQP |

pub mod controller;
pub mod ddp;
pub mod direct;
pub mod simulate;
pub mod standing3d;
