//! A worker's environments stepped into the wire's reply buffers, with the
//! per-environment statuses every reply carries: the part of a worker that
//! both transports (iceoryx2 and the socket baseline) share.

use abi::wire::{self, AnnouncedActions, Announcement, ReplyHeader, StepLayout};
use anyhow::{Context, bail};

use super::{Environment, EpisodeEnded};

/// The running episode's length and return per environment, which the
/// environment does not report: the host describes an episode a crash
/// interrupts from them.
#[derive(Clone, Copy, Default)]
struct Running {
    length: u32,
    ret_sum: f64,
}

/// An [`Environment`] and what the wire needs around it.
pub struct Stepper<E> {
    env: E,
    n_envs: usize,
    announcement: Announcement,
    /// Floats of one agent's action in a step request.
    action_floats: usize,
    layout: StepLayout,
    fingerprint: u64,
    config_toml: String,
    was_reset: bool,
    running: Vec<Running>,
    ended: Vec<EpisodeEnded>,
}

impl<E: Environment> Stepper<E> {
    /// Checks the environment's announcement once, here, so that a worker
    /// with a malformed one fails at its start with the reason.
    pub fn new(env: E, n_envs: usize) -> anyhow::Result<Self> {
        let announcement = env.announcement();
        let obs_shape = announcement
            .obs_shape()
            .context("the environment's announcement")?;
        let obs_dtype = announcement
            .obs_dtype()
            .context("the environment's announcement")?;
        let actions: AnnouncedActions = announcement
            .actions()
            .context("the environment's announcement")?;
        let n_agents = announcement
            .agents()
            .context("the environment's announcement")?;
        let config_toml = env.config_toml();
        let hello = wire::hello_payload(&announcement, &config_toml).len();
        if hello > wire::MAX_HELLO_BYTES {
            bail!(
                "the hello (announcement and config text) has {hello} bytes, the wire carries {}: \
                 shorten the environment's config",
                wire::MAX_HELLO_BYTES
            );
        }
        Ok(Stepper {
            layout: StepLayout {
                n_envs,
                n_agents,
                obs_bytes_per_agent: obs_shape.iter().product::<usize>() * obs_dtype.size(),
            },
            fingerprint: wire::config_fingerprint(&config_toml),
            config_toml,
            action_floats: actions.floats(),
            announcement,
            env,
            n_envs,
            was_reset: false,
            running: vec![Running::default(); n_envs],
            ended: Vec::new(),
        })
    }

    pub fn layout(&self) -> StepLayout {
        self.layout
    }

    pub fn announcement(&self) -> &Announcement {
        &self.announcement
    }

    pub fn config_toml(&self) -> &str {
        &self.config_toml
    }

    /// Resets every environment on `seeds` into `payload`.
    pub fn reset(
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
        let parts = self.layout.split_mut(payload)?;
        parts.rewards.fill(0.0);
        parts.terminated.fill(0);
        parts.truncated.fill(0);
        self.env.reset(seeds, parts)?;
        self.was_reset = true;
        self.running.fill(Running::default());
        self.ended.clear();
        self.fill_statuses(header);
        Ok(())
    }

    /// Steps every environment with `actions` into `payload`.
    pub fn step(
        &mut self,
        actions: &[f32],
        payload: &mut [u8],
        header: &mut ReplyHeader,
    ) -> anyhow::Result<()> {
        let n_agents = self.layout.n_agents;
        let expected = self.n_envs * n_agents * self.action_floats;
        if actions.len() != expected {
            bail!(
                "step carries {} actions, this worker needs {expected} ({} envs x {n_agents} agents x {} floats)",
                actions.len(),
                self.n_envs,
                self.action_floats
            );
        }
        if !self.was_reset {
            bail!("step before the first reset");
        }
        let parts = self.layout.split_mut(payload)?;
        self.ended.clear();
        // Reborrowed, so that the rewards can be read after the step.
        self.env.step(
            actions,
            wire::StepPartsMut {
                rewards: &mut *parts.rewards,
                terminated: &mut *parts.terminated,
                truncated: &mut *parts.truncated,
                obs: &mut *parts.obs,
                final_obs: &mut *parts.final_obs,
            },
            &mut self.ended,
        )?;
        for (env, running) in self.running.iter_mut().enumerate() {
            let rewards = &parts.rewards[env * n_agents..(env + 1) * n_agents];
            running.length += 1;
            running.ret_sum += rewards.iter().map(|&r| f64::from(r)).sum::<f64>();
        }
        if let Some(e) = self.ended.iter().find(|e| e.env >= self.n_envs) {
            bail!(
                "the environment reports an episode end in environment {} of {}",
                e.env,
                self.n_envs
            );
        }
        for done in &self.ended {
            self.running[done.env] = Running::default();
        }
        self.fill_statuses(header);
        Ok(())
    }

    fn fill_statuses(&self, header: &mut ReplyHeader) {
        let n_agents = self.layout.n_agents as f64;
        for (status, running) in header.envs.iter_mut().zip(&self.running) {
            *status = wire::EnvStatus {
                running_length: running.length,
                running_ret: (running.ret_sum / n_agents) as f32,
                ..Default::default()
            };
        }
        for done in &self.ended {
            let status = &mut header.envs[done.env];
            status.ended = 1;
            status.ended_length = done.length;
            status.ended_ret = done.ret;
            status.ended_success = u32::from(done.success);
        }
    }

    /// Fills the identity fields every reply carries.
    pub fn identity(&self, header: &mut ReplyHeader, worker_id: usize, protocol_version: u32) {
        header.protocol_version = protocol_version;
        header.config_fingerprint = self.fingerprint;
        header.worker_id = worker_id as u32;
        header.pid = std::process::id();
        header.n_envs = self.n_envs as u32;
        header.n_agents = self.layout.n_agents as u32;
        header.obs_dtype = self.announcement.obs_dtype;
        header.obs_bytes_per_agent = self.layout.obs_bytes_per_agent as u32;
    }
}
