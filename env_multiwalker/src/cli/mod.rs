//! The binary's subcommands but `serve`: the built-in policies, `rollout`
//! and `bench`, `trace`, and `render` and `record`.

pub mod media;
pub mod policy;
pub mod rollout;
pub mod trace;
