//! Stepping a batch of environments into the wire's reply buffers and
//! statuses: the part of a worker that both transports (iceoryx2 and the
//! socket baseline) share.

use abi::wire::{self, ReplyHeader, StepLayout, StepPartsMut};
use anyhow::{Context, bail};

use crate::batch::{BatchEnv, EpisodeStats, StepBuffers};
use crate::config::{Config, ObsDtype};

/// The wire layout of one reply for `n_envs` environments of `config`.
pub fn step_layout(config: &Config, n_envs: usize) -> StepLayout {
    StepLayout {
        n_envs,
        n_agents: config.n_pistons,
        obs_bytes_per_agent: config.obs_layout().bytes_per_agent,
    }
}

/// Per-environment bookkeeping the batch does not expose: the running
/// episode's length and return, reported so the host can describe an episode
/// a crash interrupts.
#[derive(Clone, Copy, Default)]
struct Running {
    length: u32,
    ret_sum: f64,
}

/// Steps a batch into caller-provided wire buffers and fills the statuses;
/// shared by the iceoryx2 server and the socket baseline.
pub(crate) struct Stepper {
    config: Config,
    n_envs: usize,
    batch: Option<BatchEnv>,
    seeds: Vec<u64>,
    running: Vec<Running>,
    finished: Vec<EpisodeStats>,
}

impl Stepper {
    pub(crate) fn new(config: Config, n_envs: usize) -> Self {
        Stepper {
            config,
            n_envs,
            batch: None,
            seeds: Vec::new(),
            running: vec![Running::default(); n_envs],
            finished: Vec::new(),
        }
    }

    pub(crate) fn layout(&self) -> StepLayout {
        step_layout(&self.config, self.n_envs)
    }

    /// Resets with `seeds`, rebuilding the batch when they changed.
    pub(crate) fn reset(
        &mut self,
        seeds: &[u64],
        payload: &mut [u8],
        header: &mut ReplyHeader,
    ) -> anyhow::Result<()> {
        if seeds.len() != self.n_envs {
            bail!(
                "reset carries {} seeds, this worker holds {} environments",
                seeds.len(),
                self.n_envs
            );
        }
        if self.batch.is_none() || self.seeds != seeds {
            self.batch =
                Some(BatchEnv::new(&self.config, seeds).context("cannot build the batch")?);
            self.seeds = seeds.to_vec();
        }
        let layout = self.layout();
        let mut parts = layout.split_mut(payload)?;
        let batch = self.batch.as_mut().context("batch missing after build")?;
        batch.reset(buffers(&mut parts));
        self.running.fill(Running::default());
        self.fill_statuses(header, &[]);
        Ok(())
    }

    pub(crate) fn step(
        &mut self,
        actions: &[f32],
        payload: &mut [u8],
        header: &mut ReplyHeader,
    ) -> anyhow::Result<()> {
        let n_agents = self.config.n_pistons;
        if actions.len() != self.n_envs * n_agents {
            bail!(
                "step carries {} actions, this worker needs {} ({} envs x {} agents)",
                actions.len(),
                self.n_envs * n_agents,
                self.n_envs,
                n_agents
            );
        }
        let Some(batch) = self.batch.as_mut() else {
            bail!("step before the first reset");
        };
        let layout = step_layout(&self.config, self.n_envs);
        let mut parts = layout.split_mut(payload)?;
        self.finished.clear();
        batch.step(actions, buffers(&mut parts), &mut self.finished);
        for env in 0..self.n_envs {
            let rewards = &parts.rewards[env * n_agents..(env + 1) * n_agents];
            let running = &mut self.running[env];
            running.length += 1;
            running.ret_sum += rewards.iter().map(|&r| f64::from(r)).sum::<f64>();
        }
        let finished = std::mem::take(&mut self.finished);
        for done in &finished {
            self.running[done.env] = Running::default();
        }
        self.fill_statuses(header, &finished);
        self.finished = finished;
        Ok(())
    }

    fn fill_statuses(&self, header: &mut ReplyHeader, finished: &[EpisodeStats]) {
        let n_agents = self.config.n_pistons as f64;
        for (status, running) in header.envs.iter_mut().zip(&self.running) {
            *status = wire::EnvStatus {
                running_length: running.length,
                running_ret: (running.ret_sum / n_agents) as f32,
                ..Default::default()
            };
        }
        for done in finished {
            let status = &mut header.envs[done.env];
            status.ended = 1;
            status.ended_length = done.length;
            status.ended_ret = done.ret;
            status.ended_success = u32::from(done.success);
        }
    }
}

/// The batch's view of a reply payload's parts, borrowed for one call.
fn buffers<'b>(parts: &'b mut StepPartsMut<'_>) -> StepBuffers<'b> {
    StepBuffers {
        obs: parts.obs,
        final_obs: parts.final_obs,
        rewards: parts.rewards,
        terminated: parts.terminated,
        truncated: parts.truncated,
    }
}

/// Fills the identity fields every reply carries.
pub(crate) fn identity(
    header: &mut ReplyHeader,
    config: &Config,
    n_envs: usize,
    worker_id: usize,
    protocol_version: u32,
) {
    let layout = config.obs_layout();
    header.protocol_version = protocol_version;
    header.config_fingerprint = config.fingerprint();
    header.worker_id = worker_id as u32;
    header.pid = std::process::id();
    header.n_envs = n_envs as u32;
    header.n_agents = config.n_pistons as u32;
    header.obs_dtype = match layout.dtype {
        ObsDtype::U8 => wire::OBS_DTYPE_U8,
        ObsDtype::F32 => wire::OBS_DTYPE_F32,
    };
    header.obs_bytes_per_agent = layout.bytes_per_agent as u32;
}
