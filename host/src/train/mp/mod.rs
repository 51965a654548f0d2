//! MP-MAPPO (after Pan, Cai and Huang, Multi-Path Policy Optimization,
//! arXiv 1911.04207): `mp.paths` complete actor-critics, each with its own
//! Adam state and value normaliser, initialised from its own stream of the
//! run's seed. One path collects each batch ([`picker`] says which); the
//! picked one, or every one, learns from it through the unchanged update
//! and the loaded objective; [`record`] is what the run directory gains.
//!
//! Nothing here touches a network: the session runs the paths, so the
//! settings (`MpConfig`, part of the trainer's configuration) sit below
//! the trainer and above nothing of it.

pub mod paths;
pub mod picker;
pub mod record;

#[cfg(test)]
mod tests;
