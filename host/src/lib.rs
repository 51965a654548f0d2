//! cliplab's host: the MAPPO trainer, the plugin loader and tools, the
//! environment-process pool, and the comparison studies.

pub mod cleanup;
pub mod compare;
pub mod lock;
pub mod logging;
pub mod objective;
pub mod plotting;
pub mod pool;
pub mod pool_faults;
pub mod resume_fallback;
pub mod run_guard;
pub mod splitmix;
pub mod train;
pub mod vecenv;
