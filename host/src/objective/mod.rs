//! Clip-objective plugins: loading and validation, and the plugin author's tools.

pub mod bench;
pub mod cli;
pub mod install;
