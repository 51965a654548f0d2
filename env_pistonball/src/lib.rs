//! Pistonball (PettingZoo `pistonball_v6`) on a copy of Chipmunk's step for its one
//! dynamic body, the ball (`ball_space`).

/// The environment's name, as its worker announces it.
pub const ENV_NAME: &str = "pistonball";

pub mod ball_space;
pub mod batch;
pub mod config;
pub mod game;
pub mod local_obs;
pub mod observe;
pub mod policy;
pub mod render;
pub mod replay;
pub mod rollout;
// Only with the `worker` feature (iceoryx2); the Python package goes without.
#[cfg(feature = "worker")]
pub mod serve;
pub mod stats;
pub mod vector_obs;
