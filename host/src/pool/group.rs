//! One pool for a seed group: every seed's environments on workers of the
//! one pool, and each seed's part of it seen as a batch of its own
//! ([`SeedEnv`]), numbered from 0 as the seed's own pool would number it.
//!
//! Seed k's part is the workers its own pool would have (its
//! `rollout.n_workers`, its environments split among them the same way),
//! so stepping the part is stepping the seed's own pool: the same
//! requests to the same environments, the same double-buffering halves,
//! and a lost worker replaced and its environments restarted exactly as in
//! the seed's own pool (on new seeds that are a function of its own), with
//! no other seed's environment touched. A part steps only when its seed
//! asks: a seed whose rollout ended waits with its environments as they
//! are. What the one pool buys is the round trip: every seed's step is
//! sent before any is waited for, one wake-up of the host for the group's
//! replies, the workers stepping while the host chooses other seeds' actions.

use std::ops::Range;

use anyhow::bail;

use super::config::split_envs;
use super::{Pool, PoolConfig, PoolEvent};
use crate::vecenv::{EnvSpec, Restart, StepView, VecEnv};

/// The pool of a seed group and its seeds' parts.
pub struct GroupPool {
    pool: Pool,
    parts: Vec<Part>,
}

/// One seed's workers and environments (numbered in the whole pool).
struct Part {
    workers: Range<usize>,
    envs: Range<usize>,
    spec: EnvSpec,
}

impl GroupPool {
    /// Starts one pool for seeds whose environments are seeded by
    /// `per_seed[k]` (each seed's own list), each seed on `cfg.n_workers`
    /// workers of its own. `cfg.seeds`, `cfg.n_workers` and
    /// `cfg.env_split` are set here.
    pub fn start(mut cfg: PoolConfig, per_seed: &[Vec<u64>]) -> anyhow::Result<GroupPool> {
        let workers_each = cfg.n_workers;
        let mut ranges = Vec::with_capacity(per_seed.len());
        let (mut seeds, mut split) = (Vec::new(), Vec::new());
        for envs in per_seed {
            if envs.is_empty() || workers_each == 0 || workers_each > envs.len() {
                bail!(
                    "a seed group's pool needs 1 to {} workers per seed, not {workers_each}",
                    envs.len()
                );
            }
            ranges.push((
                split.len()..split.len() + workers_each,
                seeds.len()..seeds.len() + envs.len(),
            ));
            split.extend(split_envs(envs.len(), workers_each));
            seeds.extend_from_slice(envs);
        }
        cfg.n_workers = split.len();
        cfg.env_split = split;
        cfg.seeds = seeds;
        let pool = Pool::start(cfg)?;
        // Each seed's part is a batch of the environment the workers
        // announced, of the seed's own size.
        let parts = ranges
            .into_iter()
            .map(|(workers, envs)| Part {
                spec: pool.spec().n_envs(envs.len()),
                workers,
                envs,
            })
            .collect();
        Ok(GroupPool { pool, parts })
    }

    /// Seeds in the group.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// Seed `k`'s part of the pool, as a batch of its own.
    pub fn seed_env(&mut self, k: usize) -> SeedEnv<'_> {
        SeedEnv {
            pool: &mut self.pool,
            part: &self.parts[k],
        }
    }

    /// The whole pool (its worker processes, its events).
    pub fn pool(&self) -> &Pool {
        &self.pool
    }

    /// Seed `k`'s worker slots in the whole pool.
    pub fn seed_workers(&self, k: usize) -> Range<usize> {
        self.parts[k].workers.clone()
    }
}

/// One seed's part of a [`GroupPool`]: its environments numbered from 0,
/// its workers' halves as its double-buffering groups.
pub struct SeedEnv<'a> {
    pool: &'a mut Pool,
    part: &'a Part,
}

impl SeedEnv<'_> {
    /// The worker slots of the part's group `group` (as `Pool` halves its
    /// workers).
    fn group_workers(&self, group: usize) -> anyhow::Result<Range<usize>> {
        let w = self.part.workers.clone();
        let half = w.start + w.len() / 2;
        match (self.n_groups(), group) {
            (1, 0) => Ok(w),
            (2, 0) => Ok(w.start..half),
            (2, 1) => Ok(half..w.end),
            (n, g) => bail!("worker group {g} does not exist: this seed has {n} group(s)"),
        }
    }
}

impl VecEnv for SeedEnv<'_> {
    fn spec(&self) -> &EnvSpec {
        &self.part.spec
    }

    fn reset(&mut self) -> anyhow::Result<StepView<'_>> {
        let workers = self.part.workers.clone();
        self.pool.reset_range(workers.clone())?;
        let view = self.pool.view(workers, Vec::new())?;
        Ok(renumber(self.part, view))
    }

    fn step(&mut self, actions: &[f32]) -> anyhow::Result<StepView<'_>> {
        let workers = self.part.workers.clone();
        self.pool.check_step(&workers, actions)?;
        self.pool.send_steps(workers.clone(), actions)?;
        let view = self.pool.finish_workers(workers)?;
        Ok(renumber(self.part, view))
    }

    fn restart(&mut self, restarts: &[Restart]) -> anyhow::Result<StepView<'_>> {
        let first = self.part.envs.start;
        let global: Vec<Restart> = restarts
            .iter()
            .map(|r| Restart {
                env: r.env + first,
                seed: r.seed,
            })
            .collect();
        let workers = self.part.workers.clone();
        self.pool.restart_workers(workers.clone(), &global)?;
        let view = self.pool.view(workers, Vec::new())?;
        Ok(renumber(self.part, view))
    }

    fn n_groups(&self) -> usize {
        if self.part.workers.len() >= 2 { 2 } else { 1 }
    }

    fn group_envs(&self, group: usize) -> Range<usize> {
        let first = self.part.envs.start;
        self.group_workers(group).map_or(0..0, |workers| {
            let envs = self.pool.worker_envs(workers);
            envs.start - first..envs.end - first
        })
    }

    fn steps_in_background(&self) -> bool {
        true
    }

    fn begin_step(&mut self, group: usize, actions: &[f32]) -> anyhow::Result<()> {
        let workers = self.group_workers(group)?;
        self.pool.check_step(&workers, actions)?;
        self.pool.send_steps(workers, actions)
    }

    fn finish_step(&mut self, group: usize) -> anyhow::Result<StepView<'_>> {
        let workers = self.group_workers(group)?;
        let view = self.pool.finish_workers(workers)?;
        Ok(renumber(self.part, view))
    }

    fn workers_lost(&self) -> (u64, u64) {
        let own: Vec<PoolEvent> = self
            .pool
            .events()
            .iter()
            .filter(|e| match e {
                PoolEvent::WorkerDied { worker, .. }
                | PoolEvent::WorkerHung { worker, .. }
                | PoolEvent::WorkerReplaced { worker, .. } => self.part.workers.contains(worker),
            })
            .cloned()
            .collect();
        super::faults::count(&own)
    }
}

/// A view of the pool's data, renumbered to `part`'s environments.
fn renumber<'v>(part: &Part, mut view: StepView<'v>) -> StepView<'v> {
    let first = part.envs.start;
    for c in &mut view.chunks {
        c.first_env -= first;
    }
    for e in &mut view.episodes {
        e.env -= first;
    }
    for r in &mut view.restarts {
        r.env -= first;
    }
    view
}
