//! The MAPPO trainer.

pub mod bench;
pub mod cli;
