//! Multiwalker (PettingZoo `sisl/multiwalker_v9`) rebuilt on rapier2d:
//! n bipedal walkers carry a package over rough terrain. The reference and
//! what a port must match: docs/spec/multiwalker-reference.md.
//!
//! Box2D and rapier solve contacts and joints differently, so trajectories
//! are not the reference's; the geometry, terrain, observation layout,
//! motors, rewards and episode rules are.
//!
//! Where this port departs from the reference, and why:
//! - the solver (rapier's soft, sub-stepped one, [`physics::SOLVER_ITERATIONS`]
//!   sub-steps, for Box2D's 180/60 iterations) and its contact events, so
//!   touches, joint-limit give and falls are timed differently;
//! - the observation noise is Box-Muller on the reference's PCG64 stream, not
//!   numpy's ziggurat (same distribution); the terrain and reset push are
//!   the reference's bit for bit;
//! - the protocol has fixed agents: an agent that is done before the episode
//!   ends (only with `terminate_on_fall = false`) receives zero observations
//!   and rewards, and the episode ends when every agent is done;
//! - `max_cycles_truncates` picks v9's termination (default) or v10's
//!   truncation at the cap; `state()` is not ported, and `render_mode` is
//!   replaced by [`render`], a software renderer of the reference's scene
//!   (not its pixels) with PNG and GIF export behind the `media` feature.

pub mod batch;
pub mod config;
pub mod consts;
pub mod gait;
pub mod game;
pub mod lidar;
pub mod observe;
pub mod package;
pub mod physics;
pub mod render;
pub mod rng;
pub mod rules;
pub mod startup;
pub mod terrain;
pub mod walker;

pub use config::{Config, ConfigError};
pub use game::{ActionError, Game, StepStatus};
#[cfg(feature = "worker")]
pub mod serve;
