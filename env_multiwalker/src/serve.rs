//! Multiwalker's environment worker (`env-multiwalker serve`): a
//! [`BatchEnv`] behind `env_worker`'s [`Environment`], which runs the
//! protocol around it (docs/spec/worker-protocol.md, section 7).

use abi::wire::{self, AnnouncedActions, Announcement, StepPartsMut};
use anyhow::Context;
use env_worker::{ConfigInput, EnvConfig, Environment, EpisodeEnded};

use crate::batch::{BatchEnv, EpisodeStats, StepBuffers};
use crate::config::{Config, ConfigError};
use crate::consts::{ACT_DIM, OBS_DIM};

/// What a Multiwalker worker announces for `config`: n walkers, each a
/// [31] f32 observation and a 4-dimensional box action in [-1, 1].
pub fn announcement(config: &Config) -> Result<Announcement, wire::WireError> {
    Announcement::new(
        "multiwalker",
        config.n_walkers,
        &[OBS_DIM],
        abi::ObsDtype::F32,
        &AnnouncedActions::Continuous {
            low: vec![-1.0; ACT_DIM],
            high: vec![1.0; ACT_DIM],
        },
        config.max_cycles as usize,
    )
}

impl EnvConfig for Config {
    type Error = ConfigError;
    fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(text)
    }
    fn set(&mut self, field: &str, value: &str) -> Result<(), ConfigError> {
        Config::set(self, field, value)
    }
    fn validate(&self) -> Result<(), ConfigError> {
        Config::validate(self)
    }
}

/// A worker's batch: built anew at every reset, so each environment's
/// episodes are a function of its seed alone (the protocol's promise, which
/// crash replacement and exact resume rely on).
pub struct Worker {
    config: Config,
    /// The text the hello echoes. The host compares its fingerprint with
    /// that of the `[worker.config]` text it passed, so a config given as
    /// TOML alone goes back as given; with `--set`s (a worker started by
    /// hand) the canonical form of the result.
    config_text: String,
    announcement: Announcement,
    batch: Option<BatchEnv>,
    finished: Vec<EpisodeStats>,
}

impl Worker {
    pub fn new(input: &ConfigInput, _n_envs: usize) -> anyhow::Result<Worker> {
        let config: Config = input.load()?;
        let config_text = if input.sets.is_empty() && !input.toml.trim().is_empty() {
            input.toml.clone()
        } else {
            config.to_toml_string()
        };
        Ok(Worker {
            announcement: announcement(&config)?,
            config,
            config_text,
            batch: None,
            finished: Vec::new(),
        })
    }
}

fn buffers(parts: StepPartsMut<'_>) -> StepBuffers<'_> {
    StepBuffers {
        obs: parts.obs,
        final_obs: parts.final_obs,
        rewards: parts.rewards,
        terminated: parts.terminated,
        truncated: parts.truncated,
    }
}

impl Environment for Worker {
    fn announcement(&self) -> Announcement {
        self.announcement
    }

    fn config_toml(&self) -> String {
        self.config_text.clone()
    }

    fn reset(&mut self, seeds: &[u64], out: StepPartsMut<'_>) -> anyhow::Result<()> {
        let batch = self
            .batch
            .insert(BatchEnv::new(&self.config, seeds).context("cannot build the batch")?);
        batch.reset(buffers(out))?;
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
        batch.step(actions, buffers(out), &mut self.finished)?;
        ended.extend(self.finished.iter().map(|e| EpisodeEnded {
            env: e.env,
            length: e.length,
            ret: e.ret,
            success: e.success,
        }));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_announcement_is_a_box_of_four_and_31_floats_per_walker() {
        let config = Config {
            n_walkers: 4,
            max_cycles: 123,
            ..Config::default()
        };
        let a = announcement(&config).unwrap();
        assert_eq!(a.n_agents, 4);
        assert_eq!(a.obs_shape().unwrap(), vec![OBS_DIM]);
        assert_eq!(a.actions().unwrap().floats(), ACT_DIM);
        assert_eq!(a.max_episode_steps, 123);
    }

    /// The host checks the hello's config against the text it passed.
    #[test]
    fn the_hello_echoes_a_given_config_and_canonicalises_sets() {
        let given = "n_walkers = 2\nmax_cycles = 50\n";
        let input = |sets: &[&str]| ConfigInput {
            toml: given.to_string(),
            sets: sets.iter().map(|s| s.to_string()).collect(),
        };
        assert_eq!(Worker::new(&input(&[]), 1).unwrap().config_toml(), given);
        let set = Worker::new(&input(&["n_walkers=4"]), 1).unwrap();
        assert_eq!(set.announcement().n_agents, 4);
        let back = Config::from_toml_str(&set.config_toml()).unwrap();
        assert_eq!((back.n_walkers, back.max_cycles), (4, 50));
    }

    /// Resets on seeds 5 and 6, steps `steps` times, returns the observations.
    fn reset_and_step(worker: &mut Worker, steps: usize) -> Vec<u8> {
        let n = 2 * worker.announcement().n_agents as usize;
        let mut obs = vec![0u8; n * OBS_DIM * 4];
        let mut final_obs = obs.clone();
        let mut rewards = vec![0f32; n];
        // Episode flags are one per environment.
        let (mut terminated, mut truncated) = (vec![0u8; 2], vec![0u8; 2]);
        macro_rules! parts {
            () => {
                StepPartsMut {
                    rewards: &mut rewards,
                    terminated: &mut terminated,
                    truncated: &mut truncated,
                    obs: &mut obs,
                    final_obs: &mut final_obs,
                }
            };
        }
        worker.reset(&[5, 6], parts!()).unwrap();
        let actions = vec![0.3f32; n * ACT_DIM];
        let mut ended = Vec::new();
        for _ in 0..steps {
            worker.step(&actions, parts!(), &mut ended).unwrap();
        }
        obs
    }

    /// A second reset on the same seeds starts the same episodes again.
    #[test]
    fn a_reset_on_the_same_seeds_repeats_the_first_observations() {
        let input = ConfigInput {
            toml: String::new(),
            sets: Vec::new(),
        };
        let mut worker = Worker::new(&input, 2).unwrap();
        let first = reset_and_step(&mut worker, 7);
        assert_eq!(reset_and_step(&mut worker, 7), first);
    }
}
