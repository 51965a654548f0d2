//! The fused learner (`model.learner = "fused"`, the default for the MLP):
//! the MLP's forward and backward passes, the loss's gradient and Adam
//! written out over flat arrays and the `gemm` kernels, one call per
//! minibatch step instead of a few hundred framework operations.
//!
//! At the paper's sizes (two 64-wide tanh layers per tower, minibatches of
//! 32) burn's autodiff spends most of a step building and walking its tape;
//! the arithmetic itself is about 2 MFLOP. The burn learner
//! ([`super::update`]) stays the reference: tests hold the fused loss, every
//! gradient and the parameters after an update to it, and both keep their
//! state in burn's network and optimiser between updates, so checkpoints,
//! `--resume`, `host eval` and a seed group's records are the same files
//! whichever learner wrote them.

pub mod adam;
pub mod kernels;
pub mod net;
pub mod update;

#[cfg(test)]
mod tests;
