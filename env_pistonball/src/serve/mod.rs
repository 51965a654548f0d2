//! Pistonball's environment worker (`env-pistonball serve`): a
//! [`BatchEnv`] behind `env_worker`'s [`Environment`], which runs the
//! protocol around it (docs/spec/worker-protocol.md). Observations are
//! written by the batch straight into the loaned shared-memory sample.

use abi::wire::{self, AnnouncedActions, Announcement, StepPartsMut};
use anyhow::Context;
use env_worker::{ConfigInput, Environment, EpisodeEnded};

use crate::batch::{BatchEnv, EpisodeStats, StepBuffers};
use crate::config::Config;

mod config;

pub use env_worker::{HOST_CHECK, ServeArgs, SimulatedWrite, process_alive};

/// Serves one worker slot as `args` says, until it is told to stop.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    env_worker::serve(args, Worker::new)
}

/// What a Pistonball worker announces for `config`.
pub fn announcement(config: &Config) -> Result<Announcement, wire::WireError> {
    let layout = config.obs_layout();
    let actions = if config.continuous {
        AnnouncedActions::Continuous {
            low: vec![-1.0],
            high: vec![1.0],
        }
    } else {
        AnnouncedActions::Discrete {
            n: Config::N_DISCRETE_ACTIONS,
        }
    };
    Announcement::new(
        crate::ENV_NAME,
        config.n_pistons,
        &layout.shape,
        layout.dtype,
        &actions,
        config.max_cycles as usize,
    )
}

/// The wire layout of one reply for `n_envs` environments of `config`
/// (what a worker's [`env_worker::Stepper`] derives from the announcement;
/// the transport benchmark's socket client reads replies with it).
pub fn step_layout(config: &Config, n_envs: usize) -> wire::StepLayout {
    wire::StepLayout {
        n_envs,
        n_agents: config.n_pistons,
        obs_bytes_per_agent: config.obs_layout().bytes_per_agent,
    }
}

/// A worker's batch: built at the first reset, rebuilt when the seeds change.
struct Worker {
    config: Config,
    announcement: Announcement,
    batch: Option<BatchEnv>,
    seeds: Vec<u64>,
    finished: Vec<EpisodeStats>,
}

impl Worker {
    fn new(input: &ConfigInput, _n_envs: usize) -> anyhow::Result<Worker> {
        let config: Config = input.load()?;
        Ok(Worker {
            announcement: announcement(&config)?,
            config,
            batch: None,
            seeds: Vec::new(),
            finished: Vec::new(),
        })
    }
}

impl Environment for Worker {
    fn announcement(&self) -> Announcement {
        self.announcement
    }

    fn config_toml(&self) -> String {
        self.config.to_toml_string()
    }

    fn reset(&mut self, seeds: &[u64], out: StepPartsMut<'_>) -> anyhow::Result<()> {
        if self.batch.is_none() || self.seeds != seeds {
            self.batch =
                Some(BatchEnv::new(&self.config, seeds).context("cannot build the batch")?);
            self.seeds = seeds.to_vec();
        }
        let batch = self.batch.as_mut().context("batch missing after build")?;
        batch.reset(buffers(out));
        Ok(())
    }

    fn step(
        &mut self,
        actions: &[f32],
        out: StepPartsMut<'_>,
        ended: &mut Vec<EpisodeEnded>,
    ) -> anyhow::Result<()> {
        let batch = self.batch.as_mut().context("step before the first reset")?;
        self.finished.clear();
        batch.step(actions, buffers(out), &mut self.finished);
        ended.extend(self.finished.iter().map(|e| EpisodeEnded {
            env: e.env,
            length: e.length,
            ret: e.ret,
            success: e.success,
        }));
        Ok(())
    }
}

/// The batch's view of a reply payload's parts.
fn buffers(parts: StepPartsMut<'_>) -> StepBuffers<'_> {
    StepBuffers {
        obs: parts.obs,
        final_obs: parts.final_obs,
        rewards: parts.rewards,
        terminated: parts.terminated,
        truncated: parts.truncated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_announcement_says_what_the_config_runs_and_the_fingerprints_agree() {
        for continuous in [false, true] {
            let config = Config {
                continuous,
                ..Config::paper()
            };
            let a = announcement(&config).unwrap();
            assert_eq!(a.n_agents as usize, config.n_pistons);
            assert_eq!(a.obs_shape().unwrap(), config.obs_layout().shape);
            assert_eq!(a.actions().unwrap().floats(), 1);
            assert_eq!(a.max_episode_steps, config.max_cycles);
            assert_eq!(
                wire::config_fingerprint(&config.to_toml_string()),
                config.fingerprint()
            );
        }
    }
}
