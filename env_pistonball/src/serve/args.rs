//! `env-pistonball serve`'s command line: the run and slot to serve, the
//! environment config, the host to watch, and the hidden switches of the
//! transport benchmark and the fault-injection tests.

use std::path::PathBuf;

use abi::wire;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Run name: selects the run's iceoryx2 root folder, file prefix and
    /// service names (the host must use the same one).
    #[arg(long)]
    pub run_name: String,
    /// This worker's slot in the run (0-based).
    #[arg(long, default_value_t = 0)]
    pub worker_id: usize,
    /// Environments this worker holds.
    #[arg(long)]
    pub n_envs: usize,
    /// Environment config file (TOML); without it and `--config-toml`, the defaults.
    #[arg(long, conflicts_with = "config_toml")]
    pub config: Option<PathBuf>,
    /// Environment config as inline TOML (what the pool passes).
    #[arg(long)]
    pub config_toml: Option<String>,
    /// Override one config field, e.g. `--set n_pistons=20` (repeatable).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    pub set: Vec<String>,
    /// Exit when this process is gone (the pool passes its own pid).
    #[arg(long)]
    pub host_pid: Option<u32>,
    /// Exit after this many seconds without any request (0: never).
    #[arg(long, default_value_t = 0)]
    pub idle_exit_s: u64,
    /// Wire protocol version to announce (only for testing the host's check).
    #[arg(long, hide = true, default_value_t = wire::PROTOCOL_VERSION)]
    pub announce_protocol_version: u32,
    /// Serve the same protocol over this Unix socket instead of iceoryx2
    /// (the transport benchmark's baseline).
    #[arg(long, hide = true)]
    pub uds: Option<PathBuf>,
    /// Answer every reset and step without touching the environments (the
    /// payload is left as it is): measures the transport alone.
    #[arg(long, hide = true)]
    pub no_env: bool,
    /// With --no-env: stay busy this many microseconds per reset or step, in
    /// place of the environments' work, so that the transport benchmark can
    /// tell the cost of the host waking after a long wait from the cost of
    /// moving the payload.
    #[arg(long, hide = true, default_value_t = 0, requires = "no_env")]
    pub simulated_work_us: u64,
    /// With --no-env: also write as many bytes as the whole reply payload
    /// each time, inside the measured work: into the payload (as the
    /// environments would) or into this process's private memory (to tell
    /// cache effects from shared-memory effects).
    #[arg(long, hide = true, value_enum, requires = "no_env")]
    pub simulated_write: Option<SimulatedWrite>,
    /// Fault injection for tests: abort (as a crash would) on receiving the
    /// step request after this many answered ones.
    #[arg(long, hide = true)]
    pub crash_after_steps: Option<u64>,
}

/// Where `--simulated-write` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SimulatedWrite {
    Payload,
    Private,
}
