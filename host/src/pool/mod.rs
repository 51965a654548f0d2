//! The environment-process pool over iceoryx2 shared memory.

pub mod bench;
