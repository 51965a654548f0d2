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
