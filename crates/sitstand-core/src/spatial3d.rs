//! The 3D dynamics now live beside the planar core, in
//! [`crate::dynamics::spatial3d`]; this path re-exports them so that code written
//! against it keeps compiling.

pub use crate::dynamics::spatial3d::*;
