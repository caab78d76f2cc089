//! Motion planning pieces shared by the pipelines.

pub mod com_space;
