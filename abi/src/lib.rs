//! cliplab's binary contracts.
//!
//! * [`ffi`]: the clip-objective plugin C ABI, the Rust mirror of
//!   `abi/include/cliplab_objective.h` (the header is normative).
//! * [`clip`]: the closed-form clipped surrogates of the six built-in
//!   objectives (PPO, PPO-RB, PPOS, PPO-ALR, PPO+ALR, PPO-RB+ALR) and the
//!   activated-ratio math, shared by the plugins and by the host's inline
//!   benchmark path so both run the very same formula.
//! * [`sdk`]: the plugin author's SDK: [`export_objective!`] turns a plain
//!   per-sample function and a parameter table into the exported entry point.
//! * [`obs`]: the element type of observation bytes ([`ObsDtype`]).
//! * [`stats`]: mean and variance, intervals, median and quantiles, for
//!   every report of the host and the environment.
//! * `wire` (feature `wire`): shared-memory message layouts.

pub mod clip;
pub mod ffi;
pub mod obs;
#[cfg(feature = "wire")]
pub mod runtime_dir;
pub mod sdk;
pub mod stats;
#[cfg(feature = "wire")]
pub mod wire;

pub use obs::ObsDtype;

/// FNV-1a (64-bit) of `bytes`: a fingerprint that is the same in every
/// process, build and platform (std's hasher is randomly keyed).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &byte in bytes {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// Target triple this crate was built for (lets tests drive the `cc` crate's
/// compiler outside a build script).
pub const BUILD_TARGET: &str = env!("CLIPLAB_BUILD_TARGET");
/// Host triple of the build.
pub const BUILD_HOST: &str = env!("CLIPLAB_BUILD_HOST");
