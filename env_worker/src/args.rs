//! A worker's `serve` command line: the run and slot to serve, the
//! environment config, the host to watch, and the hidden switches of the
//! transport benchmark and the fault-injection tests. The same for every
//! environment; the pool passes `--run-name`, `--worker-id`, `--n-envs`,
//! `--config-toml` and `--host-pid`.

use std::path::PathBuf;

use abi::wire;
use anyhow::Context;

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
    /// Override one config field, e.g. `--set n_pistons=20` (repeatable;
    /// the environment applies them).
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
    /// Fault injection for tests: abort on receiving the reset request
    /// after this many answered ones (a crash during a reset round).
    #[arg(long, hide = true)]
    pub crash_after_resets: Option<u64>,
}

/// The config a worker was given: the text of `--config` or `--config-toml`
/// (empty for neither: the environment's defaults), then each `--set`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ConfigInput {
    pub toml: String,
    /// `FIELD=VALUE` overrides, in order.
    pub sets: Vec<String>,
}

impl ServeArgs {
    pub(crate) fn config_input(&self) -> anyhow::Result<ConfigInput> {
        let toml = match (&self.config, &self.config_toml) {
            (Some(path), _) => std::fs::read_to_string(path)
                .with_context(|| format!("cannot read config file {}", path.display()))?,
            (None, Some(text)) => text.clone(),
            (None, None) => String::new(),
        };
        Ok(ConfigInput {
            toml,
            sets: self.set.clone(),
        })
    }
}

/// An environment's settings as a worker takes them: TOML text, named
/// field overrides and a validity check, each with an error that names the
/// problem. [`ConfigInput::load`] applies them in the one order every
/// worker uses.
pub trait EnvConfig: Default + Sized {
    type Error: std::error::Error + Send + Sync + 'static;
    /// Parses TOML (missing fields take the defaults).
    fn from_toml_str(text: &str) -> Result<Self, Self::Error>;
    /// Sets one field from its text, as `--set FIELD=VALUE` gives it.
    fn set(&mut self, field: &str, value: &str) -> Result<(), Self::Error>;
    fn validate(&self) -> Result<(), Self::Error>;
}

impl ConfigInput {
    /// The config this input gives: its TOML (`C`'s defaults if empty),
    /// then each `--set` in order, validated.
    pub fn load<C: EnvConfig>(&self) -> anyhow::Result<C> {
        let mut config = if self.toml.trim().is_empty() {
            C::default()
        } else {
            C::from_toml_str(&self.toml).context("bad environment config")?
        };
        for (key, value) in self.overrides()? {
            config
                .set(key, value)
                .with_context(|| format!("--set {key}={value}"))?;
        }
        config.validate().context("invalid environment config")?;
        Ok(config)
    }

    /// Each `--set` split at its `=`, with an error naming a malformed one.
    pub fn overrides(&self) -> anyhow::Result<Vec<(&str, &str)>> {
        self.sets
            .iter()
            .map(|kv| {
                kv.split_once('=')
                    .with_context(|| format!("--set {kv:?}: expected FIELD=VALUE"))
            })
            .collect()
    }
}

/// Where `--simulated-write` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SimulatedWrite {
    Payload,
    Private,
}
