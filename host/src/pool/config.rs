//! What a pool is asked to run, and what it reports having handled.

use std::path::PathBuf;
use std::time::Duration;

use abi::wire;
use anyhow::bail;
use env_pistonball::config::Config;

use crate::vecenv::EnvSpec;

#[cfg(doc)]
use super::find_worker_exe;

/// Who starts the workers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WorkerMode {
    /// The pool starts them and replaces any that fail (the default).
    Spawn,
    /// They were started by hand (`<worker> serve --run-name <run>
    /// --worker-id <w> --n-envs <n> ...`); the pool attaches to them. A
    /// failed attached worker is an error (it cannot be restarted from here).
    Attach,
}

#[derive(Clone, Debug)]
pub struct PoolConfig {
    /// Names the run's iceoryx2 root folder, file prefix and services; two
    /// pools with different names never see each other.
    pub run_name: String,
    /// What the workers run.
    pub env: WorkerEnv,
    /// One per environment; environment i is seeded by `seeds[i]` alone.
    pub seeds: Vec<u64>,
    pub n_workers: usize,
    /// Environments per worker, in worker order (`n_workers` entries
    /// summing to the environments); empty: as even as possible
    /// ([`split_envs`]). A seed group's pool gives each seed's workers the
    /// split the seed's own pool would have.
    pub env_split: Vec<usize>,
    /// The worker binary; default: [`find_worker_exe`] of `env.exe_name`.
    pub worker_exe: Option<PathBuf>,
    pub mode: WorkerMode,
    /// A worker that takes longer than this for one request is declared
    /// hung, killed and replaced.
    pub step_timeout: Duration,
    /// How long a new worker may take to send its hello.
    pub start_timeout: Duration,
    /// Replacements per worker slot before the pool gives up.
    pub max_respawns: usize,
    /// Extra arguments for the worker's `serve` (e.g. `--set k=v`).
    pub extra_worker_args: Vec<String>,
    /// Fault injection for tests (see [`InjectedCrash`]).
    pub inject_crash: Option<InjectedCrash>,
}

/// A test's injected worker crash: a process of slot `worker` aborts on the
/// step request after `after_steps` answered ones (on the reset request
/// after that many answered resets, if `at_reset`). Only the slot's first
/// process crashes, unless `every_process` (then every replacement crashes
/// too, until the pool gives up after [`PoolConfig::max_respawns`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InjectedCrash {
    pub worker: usize,
    pub after_steps: u64,
    pub every_process: bool,
    pub at_reset: bool,
}

impl InjectedCrash {
    /// Parses `WORKER:STEPS` (the first process crashes at a step),
    /// `WORKER:STEPS:every` (every process of the slot crashes) or
    /// `WORKER:RESETS:reset` (the first process crashes at a reset).
    pub fn parse(text: &str) -> Option<InjectedCrash> {
        let mut parts = text.split(':').map(str::trim);
        let worker = parts.next()?.parse().ok()?;
        let after_steps = parts.next()?.parse().ok()?;
        let (every_process, at_reset) = match parts.next() {
            None => (false, false),
            Some("every") => (true, false),
            Some("reset") => (false, true),
            Some(_) => return None,
        };
        parts.next().is_none().then_some(InjectedCrash {
            worker,
            after_steps,
            every_process,
            at_reset,
        })
    }

    /// The worker's command-line switch that makes it crash.
    pub fn worker_arg(&self) -> String {
        if self.at_reset {
            format!("--crash-after-resets={}", self.after_steps)
        } else {
            format!("--crash-after-steps={}", self.after_steps)
        }
    }

    /// Whether the process started for this slot after `respawns`
    /// replacements is to crash.
    pub fn hits(&self, worker: usize, respawns: usize) -> bool {
        self.worker == worker && (respawns == 0 || self.every_process)
    }
}

/// The environment a pool's workers run: the binary, the config it is
/// given, and what the host's config says it must announce.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkerEnv {
    /// The worker binary's file name, looked for beside the host
    /// ([`find_worker_exe`]) unless [`PoolConfig::worker_exe`] (or, for
    /// Pistonball's, `$CLIPLAB_ENV_EXE`) names the binary.
    pub exe_name: String,
    /// Passed to every worker as `--config-toml`; their hellos must carry
    /// its fingerprint ([`wire::config_fingerprint`]).
    pub config_toml: String,
    /// What the workers must announce (its `n_envs` aside), when the host
    /// knows it: from Pistonball's config, or from a `[worker]`'s first
    /// announcement; `None`: the host takes what they announce.
    pub expect: Option<EnvSpec>,
}

impl WorkerEnv {
    /// Pistonball's worker (`env-pistonball serve`) running `config`;
    /// refuses a config the worker would refuse.
    pub fn pistonball(config: &Config) -> anyhow::Result<WorkerEnv> {
        config
            .validate()
            .map_err(|e| anyhow::anyhow!("invalid environment config: {e}"))?;
        Ok(WorkerEnv {
            exe_name: super::process::PISTONBALL_EXE.to_string(),
            config_toml: config.to_toml_string(),
            expect: Some(super::local::env_spec(config, 1)?),
        })
    }
}

impl PoolConfig {
    /// A pool of `n_workers` workers of `env` (a [`WorkerEnv`], or a
    /// Pistonball [`Config`]: see [`PoolConfig::pistonball`]), one
    /// environment per seed.
    pub fn new(
        run_name: impl Into<String>,
        env: WorkerEnv,
        seeds: Vec<u64>,
        n_workers: usize,
    ) -> PoolConfig {
        PoolConfig {
            run_name: run_name.into(),
            env,
            seeds,
            n_workers,
            env_split: Vec::new(),
            worker_exe: None,
            mode: WorkerMode::Spawn,
            step_timeout: Duration::from_secs(10),
            start_timeout: Duration::from_secs(10),
            max_respawns: 8,
            extra_worker_args: Vec::new(),
            inject_crash: None,
        }
    }

    /// A pool of Pistonball workers running `config`.
    pub fn pistonball(
        run_name: impl Into<String>,
        config: &Config,
        seeds: Vec<u64>,
        n_workers: usize,
    ) -> anyhow::Result<PoolConfig> {
        Ok(PoolConfig::new(
            run_name,
            WorkerEnv::pistonball(config)?,
            seeds,
            n_workers,
        ))
    }
}

/// Something the pool noticed and handled (also logged).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoolEvent {
    WorkerDied {
        worker: usize,
        pid: u32,
        status: String,
    },
    WorkerHung {
        worker: usize,
        pid: u32,
    },
    WorkerReplaced {
        worker: usize,
        old_pid: u32,
        new_pid: u32,
    },
}

pub(super) fn check_config(cfg: &PoolConfig) -> anyhow::Result<()> {
    wire::validate_run_name(&cfg.run_name)?;
    let n_envs = cfg.seeds.len();
    if n_envs == 0 {
        bail!("no seeds: give one seed per environment");
    }
    if cfg.n_workers == 0 || cfg.n_workers > wire::MAX_WORKERS.min(n_envs) {
        bail!(
            "{} workers for {n_envs} environments: use 1 to {} workers",
            cfg.n_workers,
            wire::MAX_WORKERS.min(n_envs)
        );
    }
    if !cfg.env_split.is_empty()
        && (cfg.env_split.len() != cfg.n_workers
            || cfg.env_split.contains(&0)
            || cfg.env_split.iter().sum::<usize>() != n_envs)
    {
        bail!(
            "the environment split {:?} does not give each of {} workers at least one of {n_envs} environments",
            cfg.env_split,
            cfg.n_workers
        );
    }
    if worker_envs(cfg).into_iter().max().unwrap_or(0) > wire::MAX_ENVS_PER_WORKER {
        bail!(
            "{n_envs} environments on {} workers is more than {} per worker: use more workers",
            cfg.n_workers,
            wire::MAX_ENVS_PER_WORKER
        );
    }
    Ok(())
}

/// Environments per worker: the configured split, or an even one.
pub(super) fn worker_envs(cfg: &PoolConfig) -> Vec<usize> {
    if cfg.env_split.is_empty() {
        split_envs(cfg.seeds.len(), cfg.n_workers)
    } else {
        cfg.env_split.clone()
    }
}

/// Environments per worker: as even as possible, the first ones get the rest.
pub(super) fn split_envs(n_envs: usize, n_workers: usize) -> Vec<usize> {
    (0..n_workers)
        .map(|w| n_envs / n_workers + usize::from(w < n_envs % n_workers))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn envs_split_evenly_and_cover_all() {
        assert_eq!(split_envs(8, 2), vec![4, 4]);
        assert_eq!(split_envs(7, 3), vec![3, 2, 2]);
        assert_eq!(split_envs(5, 5), vec![1; 5]);
    }

    #[test]
    fn injected_crashes_parse_and_hit_the_first_or_every_process() {
        let once = InjectedCrash::parse("1:12").unwrap();
        assert!(!once.every_process && once.after_steps == 12);
        assert!(once.hits(1, 0) && !once.hits(1, 1) && !once.hits(0, 0));
        let every = InjectedCrash::parse(" 1 : 12 : every").unwrap();
        assert!(every.hits(1, 0) && every.hits(1, 5) && !every.hits(0, 5));
        let reset = InjectedCrash::parse("0:1:reset").unwrap();
        assert!(reset.at_reset && !reset.every_process && reset.hits(0, 0));
        assert_eq!(reset.worker_arg(), "--crash-after-resets=1");
        assert_eq!(once.worker_arg(), "--crash-after-steps=12");
        for bad in ["", "1", "1:x", "1:2:always", "1:2:every:3"] {
            assert_eq!(InjectedCrash::parse(bad), None, "{bad:?}");
        }
    }
}
