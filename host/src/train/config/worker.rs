//! `[worker]`: training on an environment other than Pistonball, served by
//! its own worker binary (docs/spec/worker-protocol.md). The host knows
//! nothing of the environment but what its worker announces: the trainer
//! takes the agent count, the observation and the action space from the
//! announcement ([`announce`]), and every pool of the run (resume,
//! evaluation, seed groups) must find its workers announcing the same.
//!
//! ```toml
//! [worker]
//! exe = "my-env"           # a file name beside `host`, or a path
//! [worker.config]          # the environment's own settings, passed to it
//! n_agents = 4
//! ```

use std::path::PathBuf;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use crate::pool::{Pool, PoolConfig, WorkerEnv};
use crate::vecenv::{EnvSpec, VecEnv};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerConfig {
    /// The worker binary: a file name looked for beside `host` (as
    /// `env-pistonball` is), or a path (one with a `/`).
    pub exe: String,
    /// The environment's own config, passed to every worker as TOML.
    #[serde(default)]
    pub config: toml::Table,
    /// What the workers announced ([`announce`]); not part of the config
    /// file: learnt again from the worker whenever the config is used. A
    /// round trip through TOML (every `TrainConfig::set`) drops it, so the
    /// settings come first and `TrainConfig::announce` last.
    #[serde(skip)]
    pub announced: Option<EnvSpec>,
}

impl WorkerConfig {
    /// A pool of `n_workers` workers of this environment, one environment
    /// per seed: its binary, its config and, once announced, what its
    /// workers must announce again.
    pub fn pool_config(
        &self,
        run_name: String,
        seeds: Vec<u64>,
        n_workers: usize,
    ) -> anyhow::Result<PoolConfig> {
        let config_toml =
            toml::to_string(&self.config).context("serialising [worker.config] for the worker")?;
        let path = self.exe.contains('/').then(|| PathBuf::from(&self.exe));
        let exe_name = path
            .as_ref()
            .and_then(|p| p.file_name())
            .map_or(self.exe.clone(), |n| n.to_string_lossy().into_owned());
        let env = WorkerEnv {
            exe_name,
            config_toml,
            expect: self.announced.clone(),
        };
        let mut cfg = PoolConfig::new(run_name, env, seeds, n_workers);
        cfg.worker_exe = path;
        Ok(cfg)
    }

    /// The announced environment; an internal error before [`announce`].
    pub fn spec(&self) -> &EnvSpec {
        self.announced
            .as_ref()
            .expect("internal: a [worker] config is used only after `announce` read its hello")
    }
}

/// Starts one worker of `worker` with one environment, reads its hello and
/// stops it: what the trainer needs to know before it builds a network.
/// Does nothing if the announcement is known already.
pub fn announce(worker: &mut WorkerConfig) -> anyhow::Result<()> {
    if worker.announced.is_some() {
        return Ok(());
    }
    if worker.exe.trim().is_empty() {
        bail!("worker.exe is empty: name the environment's worker binary (a file name or a path)");
    }
    let run = format!("probe{}", std::process::id());
    let pool = Pool::start(worker.pool_config(run, vec![0], 1)?).with_context(|| {
        format!(
            "starting the [worker] environment ({}) to read what it announces",
            worker.exe
        )
    })?;
    worker.announced = Some(pool.spec().clone());
    Ok(())
}

/// `--set worker.exe=BIN` and `--set worker.config.KEY=VALUE` where the
/// config has no such key yet: the first creates the `[worker]` table (with
/// an empty `[worker.config]`), the second adds a key to the environment's
/// own settings, its TOML type read from the text (`3` an integer, `0.5` a
/// float, `true` a boolean, anything else a string). So a `[worker]`
/// environment is reachable from the command line alone, as `host compare`
/// needs for its cells. Returns `Ok(false)` for a key outside `worker.`.
pub(super) fn set_new_worker_key(
    table: &mut toml::Table,
    key: &str,
    raw: &str,
) -> anyhow::Result<bool> {
    let Some(rest) = key.strip_prefix("worker.") else {
        return Ok(false);
    };
    let raw = raw.trim();
    if rest == "exe" {
        let mut worker = toml::Table::new();
        worker.insert("exe".into(), toml::Value::String(raw.to_string()));
        worker.insert("config".into(), toml::Value::Table(toml::Table::new()));
        table.insert("worker".into(), toml::Value::Table(worker));
        return Ok(true);
    }
    let Some(name) = rest.strip_prefix("config.") else {
        bail!(
            "unknown config key `{key}`: a [worker] takes `worker.exe` (its binary) and \
             `worker.config.<key>` (the environment's own settings)"
        );
    };
    if name.is_empty() || name.contains('.') {
        bail!(
            "`{key}`: name one key of the environment's own settings, e.g. worker.config.n_agents=4"
        );
    }
    let Some(toml::Value::Table(worker)) = table.get_mut("worker") else {
        bail!(
            "`{key}` sets a [worker] environment's setting, but this config has no [worker]: \
             set worker.exe=<binary> first (or give a --config file with a [worker] table)"
        );
    };
    let config = worker
        .entry("config")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(config) = config else {
        bail!("internal: [worker.config] is not a table");
    };
    config.insert(name.to_string(), toml_value_of(raw));
    Ok(true)
}

/// `raw` read as a TOML value where it is one (`3`, `0.5`, `true`,
/// `"quoted"`), else as a string.
fn toml_value_of(raw: &str) -> toml::Value {
    format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

#[cfg(test)]
mod tests {
    use crate::train::config::TrainConfig;

    #[test]
    fn a_worker_is_made_from_the_command_line_with_typed_settings() {
        let mut cfg = TrainConfig::default();
        let err = format!("{:#}", cfg.set("worker.config.n_agents", "4").unwrap_err());
        assert!(err.contains("set worker.exe=<binary> first"), "{err}");
        let sets = [
            ("worker.exe", "my-env"),
            ("worker.config.n_agents", "4"),
            ("worker.config.scale", "0.5"),
            ("worker.config.hard", "true"),
            ("worker.config.name", "flat"),
        ]
        .map(|(k, v)| (k.to_string(), v.to_string()));
        cfg.set_many(&sets).unwrap();
        let w = cfg.worker.as_ref().unwrap();
        assert_eq!(w.exe, "my-env");
        let c = &w.config;
        assert_eq!(c["n_agents"], toml::Value::Integer(4));
        assert_eq!(c["scale"], toml::Value::Float(0.5));
        assert_eq!(c["hard"], toml::Value::Boolean(true));
        assert_eq!(c["name"], toml::Value::String("flat".into()));
        // An existing key keeps its type.
        let err = format!("{:#}", cfg.set("worker.config.n_agents", "x").unwrap_err());
        assert!(err.contains("not an integer"), "{err}");
        let err = format!("{:#}", cfg.set("worker.flavour", "x").unwrap_err());
        assert!(err.contains("worker.config.<key>"), "{err}");
    }
}
