//! Replacing a lost worker: a new process in its slot (on new seeds after a
//! lost step, on the same ones after a lost reset), and host-side stand-ins
//! for the step it never answered.

use abi::wire::RequestKind;
use anyhow::bail;
use tracing::{info, warn};

use super::{Loss, Pool, PoolEvent, WorkerMode};
use crate::splitmix::splitmix64;
use crate::vecenv::EpisodeEnd;

/// Host-owned stand-ins for the parts of a replaced worker's last step.
pub(super) struct Recovered {
    pub(super) final_obs: Vec<u8>,
    pub(super) rewards: Vec<f32>,
    pub(super) terminated: Vec<u8>,
    pub(super) truncated: Vec<u8>,
}

impl Pool {
    /// Replaces slot `w`'s lost worker with a fresh one, reset on new seeds
    /// when it was lost in a step (`in_step`), on its seeds otherwise.
    pub(super) fn replace(
        &mut self,
        w: usize,
        loss: Loss,
        in_step: bool,
        interrupted: &mut Vec<EpisodeEnd>,
    ) -> anyhow::Result<()> {
        let mut loss = loss;
        loop {
            let slot = &mut self.slots[w];
            let old_pid = slot.pid();
            match &loss {
                Loss::Died(status) => {
                    warn!(worker = w, pid = old_pid, %status, "worker died");
                    self.events.push(PoolEvent::WorkerDied {
                        worker: w,
                        pid: old_pid,
                        status: status.clone(),
                    });
                }
                Loss::Hung => {
                    warn!(worker = w, pid = old_pid, timeout = ?self.cfg.step_timeout, "worker hung; killed it");
                    self.events.push(PoolEvent::WorkerHung {
                        worker: w,
                        pid: old_pid,
                    });
                }
            }
            if self.cfg.mode == WorkerMode::Attach {
                bail!(
                    "attached worker {w} (pid {old_pid}) was lost; restart it by hand and start a new pool"
                );
            }
            let slot = &mut self.slots[w];
            if slot.respawns >= self.cfg.max_respawns {
                bail!(
                    "worker {w} was replaced {} times already; giving up",
                    slot.respawns
                );
            }
            slot.respawns += 1;
            if let Some(process) = slot.process.as_mut() {
                process.kill();
            }
            if in_step {
                stand_in_for_the_lost_step(slot, interrupted);
            }
            slot.link.current = None;
            let cleanup = self.node()?.try_cleanup_dead_nodes();
            info!(
                worker = w,
                cleaned = cleanup.cleanups,
                failed = cleanup.failed_cleanups,
                "removed dead nodes"
            );
            // A worker lost in a step leaves its episodes cut short: the
            // replacement starts new ones on new seeds, reported as restarts.
            // One lost in a reset round leaves nothing played since the
            // reset: the replacement resets on the same seeds, and the run
            // goes on exactly as if no worker had been lost (nothing to
            // record, nothing for a resume to replay).
            let slot = &mut self.slots[w];
            if in_step {
                slot.seeds = respawn_seeds(&slot.seeds);
            }
            self.launch(w)?;
            self.await_hello(w)?;
            let new_pid = self.slots[w].pid();
            let seeds = seed_bytes(&self.slots[w].seeds);
            self.slots[w].link.send(RequestKind::Reset, &seeds)?;
            match self.await_replies(&[w])?.pop() {
                None => {
                    info!(worker = w, old_pid, new_pid, "worker replaced");
                    self.events.push(PoolEvent::WorkerReplaced {
                        worker: w,
                        old_pid,
                        new_pid,
                    });
                    return Ok(());
                }
                Some((_, again)) => loss = again,
            }
        }
    }
}

/// The lost step's episodes end truncated (once per step, however many
/// replacements it takes). Their final observation would be the one the
/// actions were chosen on, but that sample was released when the step was
/// sent: zeros, as the `vecenv` conventions say.
fn stand_in_for_the_lost_step(slot: &mut super::Slot, interrupted: &mut Vec<EpisodeEnd>) {
    if slot.recovered.is_some() {
        return;
    }
    let n = slot.link.n_envs;
    slot.recovered = Some(Recovered {
        final_obs: vec![0; slot.link.layout.obs_len()],
        rewards: vec![0.0; n * slot.link.layout.n_agents],
        terminated: vec![0; n],
        truncated: vec![1; n],
    });
    for (i, status) in slot.statuses.iter().enumerate() {
        interrupted.push(EpisodeEnd {
            env: slot.link.first_env + i,
            length: status.running_length,
            ret: status.running_ret,
            success: false,
            interrupted: true,
        });
    }
}

/// Seeds for a replaced worker's environments, from the seeds they ran on:
/// new episodes, still a pure function of the configured seeds and the
/// number of crashes (a SplitMix64 step of each seed). Reported in
/// `StepView::restarts`, so a resumed run can replay them.
pub(super) fn respawn_seeds(seeds: &[u64]) -> Vec<u64> {
    seeds.iter().map(|&s| splitmix64(s)).collect()
}

pub(super) fn seed_bytes(seeds: &[u64]) -> Vec<u8> {
    seeds.iter().flat_map(|s| s.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    pub(super) fn respawn_seeds_are_new_distinct_and_a_pure_function() {
        let once = respawn_seeds(&[1, 2]);
        assert_ne!(once[0], 1);
        assert_ne!(once[1], 2);
        assert_ne!(once[0], once[1]);
        assert_eq!(once, respawn_seeds(&[1, 2]));
        let twice = respawn_seeds(&once);
        assert!(
            twice
                .iter()
                .all(|s| !once.contains(s) && ![1, 2].contains(s))
        );
    }
}
