//! The MAPPO trainer: one actor-critic shared by every piston, trained with
//! a clipping objective from a plugin.
//!
//! - The loop: `trainer` (one run) and `session` (what it holds between
//!   updates), asked by a `request`; its steps `rollout`, `returns` and
//!   `update` (with `fused`, the fused learner, and `finite`, the
//!   non-finite checks); `checkpoint` what it saves; `setup` the
//!   environments, networks and RNG streams; `device` the burn backend;
//!   `error` a step's errors; `progress` the bar; `interrupt` the Ctrl-C
//!   flag.
//! - The policy: `model`, `action` with its heads `categorical` and
//!   `gaussian`, `objective` and `plugin` (the clipping objective),
//!   `value_clip`, `optim_record` (burn's Adam state, read and written).
//! - Rooms: `config` (the settings and their keys), `mp` (MP-MAPPO's
//!   paths), `group` (a seed group in one process), `resume` (continuing
//!   a run).
//! - The commands: `cli` with `args` and `prepare`, and `eval`;
//!   `fault_injection` is the tests' hook.
//!
//! The run directory it writes is `crate::rundir`.

pub mod action;
pub mod args;
pub mod categorical;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod device;
pub mod error;
pub mod eval;
pub mod fault_injection;
pub mod finite;
pub mod fused;
pub mod gaussian;
pub mod group;
pub mod interrupt;
pub mod model;
pub mod mp;
pub mod objective;
pub mod optim_record;
pub mod plugin;
pub mod prepare;
pub mod progress;
pub mod request;
pub mod resume;
pub mod returns;
pub mod rollout;
pub mod session;
pub mod setup;
pub mod trainer;
pub mod update;
pub mod value_clip;
