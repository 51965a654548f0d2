//! The MAPPO trainer: one actor-critic shared by every piston, trained with
//! a clipping objective from a plugin. `trainer` is the loop; `rollout`,
//! `returns` and `update` its steps; `runlog` and `checkpoint` the run
//! directory; `config` the settings.

pub mod backend_bench;
pub mod bench;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod device;
pub mod double_buffer_bench;
pub mod eval;
pub mod fault_injection;
pub mod model;
pub mod objective;
pub mod plugin;
pub mod returns;
pub mod rollout;
pub mod runlog;
pub mod trainer;
pub mod update;
