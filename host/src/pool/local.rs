//! The in-process batch: `env_pistonball::batch::BatchEnv` behind the
//! `VecEnv` trait. The baseline the pool is tested and benchmarked against.

use anyhow::{Context, bail};
use env_pistonball::batch::{BatchEnv, EpisodeStats, OwnedBuffers};
use env_pistonball::config::Config;

use crate::vecenv::{Chunk, EnvSpec, EpisodeEnd, Restart, StepView, VecEnv};

pub struct LocalVecEnv {
    spec: EnvSpec,
    batch: BatchEnv,
    bufs: OwnedBuffers,
    finished: Vec<EpisodeStats>,
    was_reset: bool,
}

/// A view of a whole batch (`n_envs` environments from 0) held in one set of
/// owned buffers: what [`LocalVecEnv`] returns, and what a test's scripted
/// `VecEnv` can return the same way.
pub fn whole_batch_view(
    bufs: &OwnedBuffers,
    n_envs: usize,
    episodes: Vec<EpisodeEnd>,
) -> StepView<'_> {
    StepView {
        chunks: vec![Chunk {
            first_env: 0,
            n_envs,
            obs: &bufs.obs,
            final_obs: &bufs.final_obs,
            rewards: &bufs.rewards,
            terminated: &bufs.terminated,
            truncated: &bufs.truncated,
        }],
        episodes,
        restarts: Vec::new(),
    }
}

/// The spec of `n_envs` Pistonball environments of `config`: what its
/// workers announce.
pub fn env_spec(config: &Config, n_envs: usize) -> anyhow::Result<EnvSpec> {
    let announcement =
        env_pistonball::serve::announcement(config).context("the Pistonball config")?;
    Ok(EnvSpec::from_announcement(&announcement, n_envs)?)
}

impl LocalVecEnv {
    /// One environment per seed.
    pub fn new(config: &Config, seeds: &[u64]) -> anyhow::Result<LocalVecEnv> {
        let batch = BatchEnv::new(config, seeds).context("cannot build the in-process batch")?;
        let spec = env_spec(config, seeds.len())?;
        Ok(LocalVecEnv {
            bufs: OwnedBuffers::for_batch(&batch),
            spec,
            batch,
            finished: Vec::new(),
            was_reset: false,
        })
    }

    fn view(&self, episodes: Vec<EpisodeEnd>) -> StepView<'_> {
        whole_batch_view(&self.bufs, self.spec.n_envs, episodes)
    }
}

impl VecEnv for LocalVecEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self) -> anyhow::Result<StepView<'_>> {
        self.batch.reset(self.bufs.view());
        self.was_reset = true;
        Ok(self.view(Vec::new()))
    }

    fn step(&mut self, actions: &[f32]) -> anyhow::Result<StepView<'_>> {
        if !self.was_reset {
            bail!("step() before reset(): call reset() first");
        }
        let expected = self.spec.n_envs * self.spec.n_agents * self.spec.action_floats();
        if actions.len() != expected {
            bail!(
                "step() got {} actions, expected {expected} (n_envs x n_agents x the floats of one agent's action)",
                actions.len()
            );
        }
        let mut finished = std::mem::take(&mut self.finished);
        finished.clear();
        self.batch.step(actions, self.bufs.view(), &mut finished);
        let episodes = finished
            .iter()
            .map(|e| EpisodeEnd {
                env: e.env,
                length: e.length,
                ret: e.ret,
                success: e.success,
                interrupted: false,
            })
            .collect();
        self.finished = finished;
        Ok(self.view(episodes))
    }

    fn restart(&mut self, restarts: &[Restart]) -> anyhow::Result<StepView<'_>> {
        let env_bytes = self.spec.n_agents * self.spec.obs_bytes();
        for r in restarts {
            if r.env >= self.spec.n_envs {
                bail!(
                    "restart of environment {}, the batch has {}",
                    r.env,
                    self.spec.n_envs
                );
            }
            let obs = &mut self.bufs.obs[r.env * env_bytes..(r.env + 1) * env_bytes];
            self.batch.reseed(r.env, r.seed, obs);
        }
        Ok(self.view(Vec::new()))
    }
}
