//! The seeds' printed tables, as data.
//!
//! Each module holds one paper's tables exactly as printed (units converted to SI
//! where the paper used others, and said so), with no model or cost built from
//! them: problems and pipelines read them from here and never define their own.

pub mod geravand2016;
pub mod kuzelicki2005;
