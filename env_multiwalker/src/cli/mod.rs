//! The binary's own modules: the built-in policies and the `render` and
//! `record` subcommands (the others are in main.rs).

pub mod media;
pub mod policy;
