//! Multiwalker's environment worker (`env-multiwalker serve`): a
//! [`BatchEnv`] behind `env_worker`'s [`Environment`], which runs the
//! protocol around it (docs/spec/worker-protocol.md, section 7).

use abi::wire::{self, AnnouncedActions, Announcement, StepPartsMut};
use anyhow::Context;
use env_worker::{ConfigInput, Environment, EpisodeEnded};

use crate::batch::{BatchEnv, EpisodeStats, StepBuffers};
use crate::config::Config;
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

/// The config of `input`: its TOML (the defaults if empty), then each `--set`.
fn load_config(input: &ConfigInput) -> anyhow::Result<Config> {
    let mut config = if input.toml.trim().is_empty() {
        Config::default()
    } else {
        Config::from_toml_str(&input.toml).context("bad environment config")?
    };
    for (key, value) in input.overrides()? {
        config
            .set(key, value)
            .with_context(|| format!("--set {key}={value}"))?;
    }
    config.validate().context("invalid environment config")?;
    Ok(config)
}

/// A worker's batch: built at the first reset, rebuilt when the seeds change.
pub struct Worker {
    config: Config,
    announcement: Announcement,
    batch: Option<BatchEnv>,
    seeds: Vec<u64>,
    finished: Vec<EpisodeStats>,
}

impl Worker {
    pub fn new(input: &ConfigInput, _n_envs: usize) -> anyhow::Result<Worker> {
        let config = load_config(input)?;
        Ok(Worker {
            announcement: announcement(&config)?,
            config,
            batch: None,
            seeds: Vec::new(),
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
        self.config.to_toml_string()
    }

    fn reset(&mut self, seeds: &[u64], out: StepPartsMut<'_>) -> anyhow::Result<()> {
        if self.batch.is_none() || self.seeds != seeds {
            self.batch =
                Some(BatchEnv::new(&self.config, seeds).context("cannot build the batch")?);
            self.seeds = seeds.to_vec();
        }
        let batch = self.batch.as_mut().context("batch missing after build")?;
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
}
