//! A seed group's rollouts in lock step: each seed's environments are its
//! part of one pool ([`GroupPool`]), and the seeds' rollouts advance in
//! turn, one environment group's step each, so that while the host
//! chooses one seed's actions the other seeds' workers step. Each seed's
//! rollout is the one it collects alone (its own environments, action
//! RNG, policy and episode count, the same requests to its workers); a
//! seed whose rollout is over (its episode, its episode budget) waits, its
//! environments untouched, until the others' are over too.

use std::time::Instant;

use anyhow::Context;

use super::Member;
use crate::pool::GroupPool;
use crate::train::config::{EnvBackend, TrainConfig};
use crate::train::request::TrainRequest;
use crate::train::rollout::{CollectTiming, RolloutBuffer};
use crate::train::session::SeedRollout;
use crate::train::setup::{env_seeds, pool_config};
use crate::vecenv::VecEnv;

/// The group's pool, when its environments are worker processes and the
/// group's workers fit one pool; None: each seed runs its own environments
/// (in-process ones, or a group too large for one pool).
pub(super) fn group_pool(reqs: &[TrainRequest]) -> anyhow::Result<Option<GroupPool>> {
    let Some(first) = reqs.first() else {
        return Ok(None);
    };
    let cfg: &TrainConfig = &first.config;
    if cfg.rollout.backend != EnvBackend::Pool {
        return Ok(None);
    }
    let workers = reqs.len() * cfg.rollout.n_workers;
    if workers > abi::wire::MAX_WORKERS {
        let msg = format!(
            "{} seeds x {} workers is more than one pool's {} workers: each seed runs its own pool",
            reqs.len(),
            cfg.rollout.n_workers,
            abi::wire::MAX_WORKERS
        );
        eprintln!("warning: {msg}");
        tracing::warn!("{msg}");
        return Ok(None);
    }
    let per_seed: Vec<Vec<u64>> = reqs
        .iter()
        .map(|r| env_seeds(r.config.seed, r.config.rollout.n_envs))
        .collect();
    let pool = GroupPool::start(pool_config(cfg, Vec::new())?, &per_seed).context(
        "starting the seed group's environment workers (use --set rollout.backend=local to run in-process)",
    )?;
    Ok(Some(pool))
}

/// One seed's rollout: its place among the members, its batch (None:
/// stopped early, at its episode budget or Ctrl-C), when it began and the
/// seed's env steps then.
pub(super) struct Rolled {
    pub member: usize,
    pub result: anyhow::Result<Option<RolloutBuffer>>,
    pub started: Instant,
    pub env_steps_before: u64,
}

/// A rollout under way and what it is reported with.
struct Running {
    member: usize,
    rollout: SeedRollout,
    started: Instant,
    env_steps_before: u64,
    /// The seed's environments failed for good (its run is stopped).
    failed: Option<anyhow::Error>,
}

/// Every running seed's next rollout, collected in lock step (see the
/// module docs); in member order.
pub(super) fn collect_rollouts(
    members: &mut [Member],
    mut pool: Option<&mut GroupPool>,
    timing: &mut CollectTiming,
) -> Vec<Rolled> {
    let mut out = Vec::new();
    let mut running = Vec::new();
    for (i, m) in members.iter_mut().enumerate() {
        let Some(run) = m.run.as_mut() else { continue };
        crate::train::fault_injection::interrupt_before_collect(
            m.req.config.seed,
            run.journal.state.update + 1,
        );
        let started = Instant::now();
        let env_steps_before = run.journal.state.env_steps;
        let mut part = pool.as_deref_mut().map(|p| p.seed_env(m.part));
        let shared = part.as_mut().map(|e| e as &mut dyn VecEnv);
        match run.begin_rollout(&m.req, shared, timing) {
            Ok(rollout) => running.push(Running {
                member: i,
                rollout,
                started,
                env_steps_before,
                failed: None,
            }),
            Err(e) => out.push(Rolled {
                member: i,
                result: Err(e),
                started,
                env_steps_before,
            }),
        }
    }
    let going = |r: &Running| r.failed.is_none() && !r.rollout.is_over();
    while running.iter().any(going) {
        for r in running.iter_mut().filter(|r| going(r)) {
            let m = &mut members[r.member];
            let Some(run) = m.run.as_mut() else { continue };
            let mut part = pool.as_deref_mut().map(|p| p.seed_env(m.part));
            let shared = part.as_mut().map(|e| e as &mut dyn VecEnv);
            if let Err(e) = run.advance_rollout(&m.req, &mut r.rollout, shared, timing) {
                r.failed = Some(e);
            }
        }
    }
    for r in running {
        let m = &mut members[r.member];
        let result = match (r.failed, m.run.as_mut()) {
            (Some(e), _) => Err(e),
            (None, Some(run)) => {
                let mut part = pool.as_deref_mut().map(|p| p.seed_env(m.part));
                let shared = part.as_mut().map(|e| e as &mut dyn VecEnv);
                run.end_rollout(&m.req, r.rollout, shared, timing)
            }
            (None, None) => Err(anyhow::anyhow!("internal: a stopped seed's rollout")),
        };
        out.push(Rolled {
            member: r.member,
            result,
            started: r.started,
            env_steps_before: r.env_steps_before,
        });
    }
    out.sort_by_key(|r| r.member);
    out
}
