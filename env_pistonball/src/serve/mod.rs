//! The environment server process (`env-pistonball serve`).
//!
//! Hosts a batch of environments for one worker slot of a pool run and steps
//! it on request over the iceoryx2 services of `abi::wire`. Observations are
//! written by the batch straight into the loaned shared-memory sample.
//! Waiting is event-driven (an iceoryx2 listener with a timeout), never a spin.
//!
//! Lifetime: the server exits on a `Shutdown` request, or within
//! [`HOST_CHECK`] once the host process that talks to it has gone (the pool
//! also sets a parent-death signal on the workers it spawns).
//!
//! By job: `args.rs` the command line, `config.rs` the environment config it
//! names, `logging.rs` the log, `stepper.rs` the batch stepped into wire
//! buffers (shared by both transports), `server.rs` the iceoryx2 server,
//! `uds.rs` the Unix-socket baseline and `simulated.rs` the `--no-env`
//! stand-in for environment work (the last two for the transport benchmark).

use abi::wire;
use anyhow::bail;

mod args;
mod config;
mod logging;
mod server;
mod simulated;
mod stepper;
mod uds;

pub use args::{ServeArgs, SimulatedWrite};
pub use server::{HOST_CHECK, process_alive};
pub use stepper::step_layout;

/// Serves one worker slot as `args` says, until it is told to stop.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    // Before the first node: iceoryx2 logs at `info` by default and warns
    // on stderr, which the pool forwards into the training log, whenever
    // it reads its global config (`Config::global_config() | No config file
    // was loaded`, once per worker when it cleans up a half-made node). Its
    // errors still come through; IOX2_LOG_LEVEL overrides this.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    logging::init_logging();
    let config = config::load_config(&args)?;
    if args.n_envs == 0 || args.n_envs > wire::MAX_ENVS_PER_WORKER {
        bail!(
            "--n-envs {} is out of range: a worker holds 1 to {} environments",
            args.n_envs,
            wire::MAX_ENVS_PER_WORKER
        );
    }
    if let Some(path) = &args.uds {
        return uds::serve(path, &config, args.n_envs, args.no_env);
    }
    let mut server = server::Server::new(&args, config)?;
    server.serve()
}
