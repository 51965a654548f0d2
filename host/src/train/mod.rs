//! The MAPPO trainer: one actor-critic shared by every piston, trained with
//! a clipping objective from a plugin. `trainer` is the loop, `session` what
//! it holds between updates; `rollout`, `returns` and `update` its steps;
//! `setup` the environments, networks and RNG streams; `config` the
//! settings; `cli` and `eval` the commands; `gaussian` the policy head for
//! continuous actions (not wired into training yet). The run directory it
//! writes is `crate::rundir`.

pub mod action;
pub mod categorical;
pub mod cli;
pub mod config;
pub mod device;
pub mod error;
pub mod eval;
pub mod fault_injection;
pub mod fused;
pub mod gaussian;
pub mod group;
pub mod interrupt;
pub mod model;
pub mod mp;
pub mod objective;
pub mod optim_record;
pub mod plugin;
pub mod progress;
pub mod resume_plugin;
pub mod returns;
pub mod rollout;
pub mod session;
pub mod setup;
pub mod trainer;
pub mod update;
pub mod value_clip;
