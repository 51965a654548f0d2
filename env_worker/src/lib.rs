//! The environment side of the worker protocol (docs/spec/worker-protocol.md).
//!
//! An environment worker is a binary with a `serve` subcommand that the
//! host's pool spawns, once per worker slot. Everything a worker does apart
//! from its environments is here: the command line ([`ServeArgs`]), the
//! iceoryx2 services and the request loop (`server.rs`), the hello with its
//! [`Announcement`], the episode bookkeeping every reply carries
//! (`stepper.rs`), the host-liveness check, the log, and the transport
//! benchmark's switches (`--no-env`, `--uds`). A new environment implements
//! [`Environment`] for its batch and calls [`serve`]:
//!
//! ```ignore
//! fn main() -> std::process::ExitCode {
//!     env_worker::main(|config, n_envs| MyBatch::new(config, n_envs))
//! }
//! ```
//!
//! Lifetime: the server exits on a `Shutdown` request, or within
//! [`HOST_CHECK`] once the host process that talks to it has gone (the pool
//! also sets a parent-death signal on the workers it spawns).

use abi::wire::{self, Announcement, StepPartsMut};
use anyhow::bail;

mod args;
mod logging;
mod server;
mod simulated;
mod stepper;
mod uds;

pub use args::{ConfigInput, EnvConfig, ServeArgs, SimulatedWrite};
pub use server::{HOST_CHECK, process_alive};
pub use stepper::Stepper;

/// An episode that ended in a step (before the environment's auto-reset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeEnded {
    pub env: usize,
    /// Steps in the episode.
    pub length: u32,
    /// Mean over agents of the undiscounted sum of rewards.
    pub ret: f32,
    /// The episode reached its goal (terminated as a success).
    pub success: bool,
}

/// A batch of `n_envs` environments of one config, stepped in lock step:
/// what a worker serves. Arrays are env-major (`env * n_agents + agent`);
/// observations are `n_agents * B` bytes per environment, `B` the bytes of
/// one agent's observation as announced.
pub trait Environment {
    /// What the hello tells the host (agents, observation, action space,
    /// episode limit); constant for the worker's life.
    fn announcement(&self) -> Announcement;
    /// The config this batch runs, as TOML. The hello carries it and its
    /// fingerprint ([`wire::config_fingerprint`]), which the host compares
    /// with the fingerprint of the config it passed: so this must be the
    /// text the worker was given when that text is already canonical.
    fn config_toml(&self) -> String;
    /// Resets every environment, environment i on `seeds[i]` (the stream of
    /// its episodes is a function of that seed alone), and writes the first
    /// observations into `out.obs`. Rewards and flags must be zero.
    fn reset(&mut self, seeds: &[u64], out: StepPartsMut<'_>) -> anyhow::Result<()>;
    /// Steps every environment with `actions` (`n_envs * n_agents * F`
    /// floats; `F` as announced: 1 for a discrete index, the box's
    /// dimension otherwise; the environment clips a continuous action to
    /// its box). Writes rewards, flags and observations; an environment
    /// whose episode ended auto-resets: its `obs` is the next episode's
    /// first observation, its `final_obs` the ended one's last, and it is
    /// listed in `ended`.
    fn step(
        &mut self,
        actions: &[f32],
        out: StepPartsMut<'_>,
        ended: &mut Vec<EpisodeEnded>,
    ) -> anyhow::Result<()>;
}

/// Serves one worker slot as `args` says, until it is told to stop; the
/// batch is built by `build` from the config the host passed.
pub fn serve<E: Environment>(
    args: ServeArgs,
    build: impl FnOnce(&ConfigInput, usize) -> anyhow::Result<E>,
) -> anyhow::Result<()> {
    // Before the first node: iceoryx2 logs at `info` by default and warns
    // on stderr, which the pool forwards into the training log, whenever
    // it reads its global config (`Config::global_config() | No config file
    // was loaded`, once per worker when it cleans up a half-made node). Its
    // errors still come through; IOX2_LOG_LEVEL overrides this.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    logging::init_logging();
    if args.n_envs == 0 || args.n_envs > wire::MAX_ENVS_PER_WORKER {
        bail!(
            "--n-envs {} is out of range: a worker holds 1 to {} environments",
            args.n_envs,
            wire::MAX_ENVS_PER_WORKER
        );
    }
    let input = args.config_input()?;
    let stepper = Stepper::new(build(&input, args.n_envs)?, args.n_envs)?;
    if let Some(path) = &args.uds {
        return uds::serve(path, stepper, args.no_env);
    }
    let mut server = server::Server::new(&args, stepper)?;
    server.serve()
}

/// A worker binary's `main`: parses `<binary> serve <ServeArgs>` and serves;
/// prints an error (and exits with 1) if that fails.
pub fn main<E: Environment>(
    build: impl FnOnce(&ConfigInput, usize) -> anyhow::Result<E>,
) -> std::process::ExitCode {
    use clap::Parser;

    #[derive(clap::Parser)]
    enum Command {
        /// Serve one worker slot of a host's run.
        Serve(ServeArgs),
    }
    let Command::Serve(args) = Command::parse();
    match serve(args, build) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
