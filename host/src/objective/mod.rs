//! Clip-objective plugins: loading and validation, calling them, and the
//! plugin author's tools (`host objective check|eval|plot`,
//! `host install-plugins`, `host bench objective`).
//!
//! The ABI itself is `abi/include/cliplab_objective.h` (mirrored in
//! `abi::ffi`).

pub mod bench;
pub mod check;
pub mod cli;
mod eval;
mod fingerprint;
pub mod install;
mod loader;
pub mod locate;
pub mod new;
mod params;
mod plot;
mod probe;
pub mod search;

pub use eval::{EvalError, EvalOutput, RawOutcome, UNWRITTEN_F32_BITS, UNWRITTEN_FLAG};
pub use fingerprint::behaviour_sha256;
pub use loader::{LoadError, Objective, hex};
pub use params::{ParamError, ParamSpec, parse_override, table_text};
pub use plot::plot_objectives;
pub use probe::refuse_non_finite_on_probe;
pub use search::{Located, PluginNotFound, locate};
