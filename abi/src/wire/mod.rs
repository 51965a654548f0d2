//! The shared-memory wire contract between the host's environment pool
//! (`host::pool`) and the environment workers (`env_worker`'s server loop,
//! which `env-pistonball serve` and every other environment's worker run).
//!
//! Both binaries build every iceoryx2 object through the functions here, so
//! they agree on service names, limits, header types and payload layouts.
//!
//! # Services of a run (all names start with `cliplab/<run>/`)
//! - `w<id>/request`: publish-subscribe, host to worker `id`. Payload `[u8]`
//!   with header [`RequestHeader`]; see [`RequestKind`] for each payload.
//! - `w<id>/reply`: publish-subscribe, worker `id` to host. Payload `[u8]` with
//!   header [`ReplyHeader`]; a step reply's payload is laid out by
//!   [`StepLayout`], a hello's payload is the worker's [`Announcement`] and
//!   its config as TOML ([`hello_payload`]), an
//!   error's payload is the message as UTF-8.
//! - `w<id>/wake`: event, host to worker: "a request is waiting".
//! - `wake-host`: event, every worker to the host: "a reply is waiting"
//!   (event id = worker id).
//!
//! # Isolation
//! Every run has its own iceoryx2 root folder ([`run_root`]) and file prefix
//! ([`shm_prefix`]): two runs never open each other's services, and a run's
//! files can be removed as a whole ([`remove_run_files`]). Root folders sit
//! in a per-user folder of mode 0700 ([`crate::runtime_dir`]), and every
//! segment in `/dev/shm` is owner-only, so other users cannot attach either.
//!
//! # Modules
//! - [`layout`]: the limits, the header types and the step payload layout:
//!   the bytes both sides read and write.
//! - [`announce`]: what a hello tells the host about the environments (agents,
//!   observation, action space, episode limit).
//! - [`names`]: the rules for run names, and the run's root folder and file
//!   prefix derived from them.
//! - [`services`]: the iceoryx2 node, services and ports of a run.
//! - [`cleanup`]: removing a run's files from `/dev/shm` and its root folder.
//!
//! Every item is re-exported here: `abi::wire::StepLayout`,
//! `abi::wire::create_node`, ...

pub mod announce;
pub mod cleanup;
mod error;
pub mod layout;
pub mod names;
pub mod services;

pub use announce::*;
pub use cleanup::*;
pub use error::WireError;
pub use layout::*;
pub use names::*;
pub use services::*;
