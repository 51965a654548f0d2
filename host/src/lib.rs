//! cliplab's host: the MAPPO trainer and the run directory it writes, the
//! plugin loader and tools, the environment-process pool, the comparison
//! studies, and the benchmarks.

pub mod bench;
pub mod cleanup;
pub mod clock;
pub mod compare;
pub mod lock;
pub mod logging;
pub mod objective;
pub mod plotting;
pub mod pool;
pub mod rundir;
pub mod splitmix;
pub mod train;
pub mod vecenv;
