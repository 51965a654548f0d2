//! A round of requests: sending resets and steps to worker slots, waiting
//! for their replies (noticing deaths and hangs), and the step's view over
//! the workers' shared-memory replies.

use std::ops::Range;
use std::time::Instant;

use abi::wire::RequestKind;
use anyhow::{Context, bail};

use super::link::Reply;
use super::recovery::seed_bytes;
use super::{Loss, Pool};
use crate::vecenv::{Chunk, EpisodeEnd, Restart, StepView, VecEnv};

impl Pool {
    /// Waits until every slot in `which` has answered its awaited request.
    /// Returns the slots lost on the way (dead or hung, already killed).
    pub(super) fn await_replies(&mut self, which: &[usize]) -> anyhow::Result<Vec<(usize, Loss)>> {
        let started = Instant::now();
        let mut pending = which.to_vec();
        let mut lost = Vec::new();
        loop {
            let mut still = Vec::with_capacity(pending.len());
            for &w in &pending {
                match self.slots[w].link.poll()? {
                    Some(Reply::Step) => self.take_statuses(w),
                    Some(Reply::Error(msg)) => {
                        bail!("worker {w} (pid {}) failed: {msg}", self.slots[w].pid())
                    }
                    Some(Reply::Hello(..)) | None => still.push(w),
                }
            }
            pending = still;
            if pending.is_empty() {
                return Ok(lost);
            }
            let timed_out = started.elapsed() > self.cfg.step_timeout;
            let mut still = Vec::with_capacity(pending.len());
            for &w in &pending {
                let slot = &mut self.slots[w];
                let Some(process) = slot.process.as_mut() else {
                    still.push(w);
                    continue;
                };
                if let Some(status) = process.exited() {
                    lost.push((w, Loss::Died(status)));
                } else if timed_out {
                    process.kill();
                    lost.push((w, Loss::Hung));
                } else {
                    still.push(w);
                }
            }
            pending = still;
            if pending.is_empty() {
                return Ok(lost);
            }
            self.wait_for_wakeup()?;
        }
    }

    pub(super) fn take_statuses(&mut self, w: usize) {
        let slot = &mut self.slots[w];
        if let Some((header, _)) = slot.link.current_parts() {
            let n = slot.link.n_envs;
            slot.statuses.copy_from_slice(&header.envs[..n]);
            slot.env_ns = header.env_ns;
        }
    }

    /// Resets the slots `which` on their seeds and waits; a lost worker is
    /// replaced by one reset on new seeds.
    pub(super) fn reset_workers(&mut self, which: &[usize]) -> anyhow::Result<()> {
        for &w in which {
            let slot = &mut self.slots[w];
            slot.recovered = None;
            slot.link
                .send(RequestKind::Reset, &seed_bytes(&slot.seeds))?;
        }
        self.finish_round(which, RequestKind::Reset, &mut Vec::new())
    }

    /// Sends step requests to the slots `group`; `actions` covers exactly
    /// their environments.
    pub(super) fn send_steps(
        &mut self,
        group: Range<usize>,
        actions: &[f32],
    ) -> anyhow::Result<()> {
        // Floats per environment: each agent's action.
        let per_env = self.spec_known().n_agents * self.spec_known().action_floats();
        let base = self.slots[group.start].link.first_env * per_env;
        for slot in &mut self.slots[group] {
            slot.recovered = None;
            let first = slot.link.first_env * per_env - base;
            let part = &actions[first..first + slot.link.n_envs * per_env];
            slot.link
                .send(RequestKind::Step, bytemuck::cast_slice(part))?;
            slot.in_flight = true;
        }
        Ok(())
    }

    /// Waits for the slots `which` to answer their `kind` request, replacing
    /// the lost ones (a lost step's episodes go to `interrupted`).
    pub(super) fn finish_round(
        &mut self,
        which: &[usize],
        kind: RequestKind,
        interrupted: &mut Vec<EpisodeEnd>,
    ) -> anyhow::Result<()> {
        for (w, loss) in self.await_replies(which)? {
            self.replace(w, loss, kind == RequestKind::Step, interrupted)?;
        }
        for &w in which {
            self.slots[w].in_flight = false;
        }
        Ok(())
    }

    /// The episodes of the slots `group` that ended in their last step, after
    /// the interrupted ones, in environment order.
    pub(super) fn ended_episodes(
        &self,
        group: Range<usize>,
        interrupted: Vec<EpisodeEnd>,
    ) -> Vec<EpisodeEnd> {
        let mut episodes = interrupted;
        for slot in &self.slots[group] {
            if slot.recovered.is_some() {
                continue;
            }
            for (i, s) in slot
                .statuses
                .iter()
                .enumerate()
                .filter(|(_, s)| s.ended != 0)
            {
                episodes.push(EpisodeEnd {
                    env: slot.link.first_env + i,
                    length: s.ended_length,
                    ret: s.ended_ret,
                    success: s.ended_success != 0,
                    interrupted: false,
                });
            }
        }
        episodes.sort_by_key(|e| e.env);
        episodes
    }

    /// Checks a step request for the slots `group`.
    pub(super) fn check_step(&self, group: &Range<usize>, actions: &[f32]) -> anyhow::Result<()> {
        if !self.was_reset {
            bail!("step() before reset(): call reset() first");
        }
        self.ensure_idle(group.clone(), "sending another")?;
        let n_envs: usize = self.slots[group.clone()]
            .iter()
            .map(|s| s.link.n_envs)
            .sum();
        let spec = self.spec_known();
        let expected = n_envs * spec.n_agents * spec.action_floats();
        if actions.len() != expected {
            bail!(
                "step got {} actions for workers {group:?}, expected {expected} \
                 (their environments x n_agents x the floats of one agent's action)",
                actions.len()
            );
        }
        Ok(())
    }

    /// The environments that the slots `group` (not empty) hold.
    pub(super) fn worker_envs(&self, group: Range<usize>) -> Range<usize> {
        self.slots[group.start].envs().start..self.slots[group.end - 1].envs().end
    }

    /// An error unless no slot of `group` has a step in flight.
    pub(super) fn ensure_idle(&self, group: Range<usize>, before: &str) -> anyhow::Result<()> {
        match group.into_iter().find(|&w| self.slots[w].in_flight) {
            Some(w) => bail!("worker {w} is still stepping: finish its step before {before}"),
            None => Ok(()),
        }
    }

    /// The worker slots of double-buffering group `group`: the first half of
    /// the workers, or the second (all of them in a one-group pool).
    pub(super) fn group_workers(&self, group: usize) -> anyhow::Result<Range<usize>> {
        let w = self.slots.len();
        match (self.n_groups(), group) {
            (1, 0) => Ok(0..w),
            (2, 0) => Ok(0..w / 2),
            (2, 1) => Ok(w / 2..w),
            (n, g) => bail!("worker group {g} does not exist: this pool has {n} group(s)"),
        }
    }

    /// Waits for the workers `group` sent to by `begin_step` (replacing lost
    /// ones, as `step` does) and returns their data.
    pub(super) fn finish_workers(&mut self, group: Range<usize>) -> anyhow::Result<StepView<'_>> {
        if let Some(w) = group.clone().find(|&w| !self.slots[w].in_flight) {
            bail!("worker {w} has no step in flight: call begin_step first");
        }
        let mut interrupted = Vec::new();
        let which: Vec<usize> = group.clone().collect();
        self.finish_round(&which, RequestKind::Step, &mut interrupted)?;
        let episodes = self.ended_episodes(group.clone(), interrupted);
        self.view(group, episodes)
    }

    pub(super) fn view(
        &self,
        group: Range<usize>,
        episodes: Vec<EpisodeEnd>,
    ) -> anyhow::Result<StepView<'_>> {
        let mut chunks = Vec::with_capacity(group.len());
        let mut restarts = Vec::new();
        for w in group {
            let slot = &self.slots[w];
            if slot.recovered.is_some() {
                restarts.extend(slot.seeds.iter().enumerate().map(|(i, &seed)| Restart {
                    env: slot.link.first_env + i,
                    seed,
                }));
            }
            let (_, parts) = slot
                .link
                .current_parts()
                .with_context(|| format!("worker {w} has no step data"))?;
            let chunk = match &slot.recovered {
                Some(rec) => Chunk {
                    first_env: slot.link.first_env,
                    n_envs: slot.link.n_envs,
                    obs: parts.obs,
                    final_obs: &rec.final_obs,
                    rewards: &rec.rewards,
                    terminated: &rec.terminated,
                    truncated: &rec.truncated,
                },
                None => Chunk {
                    first_env: slot.link.first_env,
                    n_envs: slot.link.n_envs,
                    obs: parts.obs,
                    final_obs: parts.final_obs,
                    rewards: parts.rewards,
                    terminated: parts.terminated,
                    truncated: parts.truncated,
                },
            };
            chunks.push(chunk);
        }
        Ok(StepView {
            chunks,
            episodes,
            restarts,
        })
    }
}
