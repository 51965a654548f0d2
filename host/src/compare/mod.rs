//! Comparison studies over objectives, parameters, piston counts and seeds.

pub mod cli;
