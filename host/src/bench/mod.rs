//! `host bench ...`: the measurements behind the README's figures. Each
//! prints medians over repeats; none is run by the tests.

pub mod backend;
pub mod double_buffer;
pub mod learner;
pub mod train;
pub mod transport;
