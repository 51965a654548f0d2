//! Multiwalker (PettingZoo `sisl/multiwalker_v9`) rebuilt on rapier2d:
//! n bipedal walkers carry a package over rough terrain. The reference and
//! what a port must match: docs/spec/multiwalker-reference.md.
//!
//! Box2D and rapier solve contacts and joints differently, so trajectories
//! are not the reference's; the geometry, terrain, observation layout,
//! motors, rewards and episode rules are.

pub mod config;
pub mod consts;
pub mod game;
pub mod lidar;
pub mod observe;
pub mod package;
pub mod physics;
pub mod rng;
pub mod rules;
pub mod terrain;
pub mod walker;

pub use config::{Config, ConfigError};
pub use game::{ActionError, Game, StepStatus};
