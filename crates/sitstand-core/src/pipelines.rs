//! The entry point: run a scenario file's question with its method
//! (`studies::run`), as the command line and the Python package do.

pub use crate::studies::run::{check, run, run_with_progress};
