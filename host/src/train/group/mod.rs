//! Training a seed group: S runs of one configuration that differ only in
//! their seed, in one process, with one batched network update per
//! minibatch for all of them ([`update`]).
//!
//! Each seed is a complete run of its own: its [`Session`] (environments,
//! collector, journal, run directory with today's files), its own RNG
//! streams, value normaliser and Adam state. Before each update the seeds'
//! networks and optimisers are stacked into a group (MP-MAPPO: every
//! learning path of every seed, each with its own shuffles and targets,
//! as a single run updates them one after another), and after it written
//! back, so checkpoints are single-seed checkpoints (`--resume` and
//! `host eval` work on any seed's directory). A seed that reaches its
//! episode budget finishes and leaves the group; a seed that meets a
//! non-finite number saves its last good state and stops, and the update
//! is redone for the others without it (the same numbers they would have
//! had: nothing of theirs depends on it). Seeds resumed from different
//! updates train as separate lock-step groups, one after another.
//!
//! The seeds' environments are one pool of worker processes, each seed's
//! part the workers it would have alone, and the seeds collect their
//! rollouts in lock step ([`rollouts`]): the group's step is one round trip.
//!
//! The room: [`cli`] is `host train --seeds`; [`model`] and [`optim`] stack
//! the seeds' networks and Adam states and split them back; [`loss`] and
//! [`update`] are the batched update.

pub mod cli;
pub mod loss;
pub mod model;
pub mod optim;
mod rollouts;
pub mod update;

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, bail};
use burn::module::ParamId;
use burn::optim::ModuleOptimizer;

use super::config::{ModelKind, RolloutUnit, TrainConfig};
use super::error::StepError;
use super::fused;
use super::interrupt::interrupted;
use super::model::ActorCritic;
use super::mp::paths::{MpUpdate, update_stream};
use super::optim_record::param_ids;
use super::request::TrainRequest;
use super::rollout::RolloutBuffer;
use super::session::{PathBatch, Session, UpdateDone};
use super::setup::{Learner, RNG_UPDATE, fresh_optim, rng_for};
use super::trainer::{Outcome, RunTiming, TrainResult, advantages};
use super::update::{Batch, UpdateArgs, UpdateStats, UpdateTiming};
use crate::pool::GroupPool;
use loss::GroupError;
use model::GroupMlp;
use update::{SeedBatch, group_update};

/// How one seed of a group ended.
pub struct MemberOutcome {
    pub seed: u64,
    pub run_dir: PathBuf,
    pub result: anyhow::Result<TrainResult>,
}

/// A group's outcome: each seed's, and where the group's time went.
pub struct GroupResult {
    pub members: Vec<MemberOutcome>,
    pub timing: RunTiming,
}

struct Member<'a> {
    req: TrainRequest<'a>,
    /// The seed's part of the group's pool.
    part: usize,
    /// None once the seed finished or stopped.
    run: Option<Session>,
    result: Option<anyhow::Result<TrainResult>>,
}

/// A rollout of one member, with its advantages and what each of its
/// learning paths learns from it (one in plain MAPPO).
struct Collected {
    member: usize,
    buf: RolloutBuffer,
    adv: Vec<f32>,
    paths: Vec<PathBatch>,
    started: Instant,
    env_steps_before: u64,
}

/// What a group may hold: at least one seed, no seed twice, no run
/// directory twice, and configs equal but for the seed; see [`check_config`].
pub fn check_group(reqs: &[TrainRequest]) -> anyhow::Result<()> {
    let Some(first) = reqs.first() else {
        bail!("an empty seed list: give at least one seed, e.g. --seeds 0..4 or --seeds 0,3,7");
    };
    let mut seeds = BTreeSet::new();
    let mut dirs = BTreeSet::new();
    for r in reqs {
        if !seeds.insert(r.config.seed) {
            bail!(
                "seed {} appears twice in the seed list: each seed trains once per group (drop the repeat)",
                r.config.seed
            );
        }
        if !dirs.insert(r.run_dir.clone()) {
            bail!(
                "two seeds of the group share the run directory {}",
                r.run_dir.display()
            );
        }
        let mut same = r.config.clone();
        same.seed = first.config.seed;
        if same != first.config {
            bail!(
                "the runs of a group must differ only in their seed, but seed {}'s settings differ from seed {}'s: train them as separate groups",
                r.config.seed,
                first.config.seed
            );
        }
    }
    check_config(&first.config)
}

/// What a group's shared config may be: the MLP, and plain MAPPO or
/// MP-MAPPO whose every path learns from each batch (`mp.update = all`).
/// With `mp.update = picked` a seed's paths take different numbers of Adam
/// steps, and a lock-step update has one step count for all its members.
pub fn check_config(cfg: &TrainConfig) -> anyhow::Result<()> {
    if cfg.mp.paths > 1 && cfg.mp.update != MpUpdate::All {
        bail!(
            "seed groups train MP-MAPPO with mp.update = all only (this config has mp.paths = {} and mp.update = picked, whose paths step different numbers of times): run these seeds one per process (without --seeds)",
            cfg.mp.paths
        );
    }
    if cfg.ppo.anneal_lr || cfg.ppo.target_kl > 0.0 {
        bail!(
            "seed groups do not train with ppo.anneal_lr or ppo.target_kl (a seed's learning rate follows its own episodes and its passes stop on its own KL, and a group updates its seeds in lock step): run these seeds one per process (without --seeds; in host compare, --group-seeds 1)"
        );
    }
    if cfg.action_space().is_continuous() {
        bail!(
            "seed groups train discrete actions only (the batched update has a categorical head; this config's actions are continuous): train these seeds one per process (without --seeds; host compare trains them alone)"
        );
    }
    if cfg.model_kind() == ModelKind::Cnn {
        bail!(
            "seed groups train the MLP only (this config uses the CNN): use env.obs_mode=vector, or train CNN seeds one per process (without --seeds)"
        );
    }
    Ok(())
}

/// Trains every seed of the group to its own end. The run directories must
/// exist and hold `config.toml`. A seed's failure is its own outcome; only
/// a failure of the shared update (a plugin error) stops the whole group.
pub fn train_group(reqs: Vec<TrainRequest>) -> anyhow::Result<GroupResult> {
    check_group(&reqs)?;
    let started = Instant::now();
    let mut pool = rollouts::group_pool(&reqs)?;
    let mut opened = Vec::with_capacity(reqs.len());
    for (part, req) in reqs.into_iter().enumerate() {
        let run = match pool.as_mut() {
            Some(pool) => Session::open_on(&req, &mut pool.seed_env(part))?,
            None => Session::open(&req)?,
        };
        opened.push(Member {
            req,
            part,
            run: Some(run),
            result: None,
        });
    }
    let mut timing = RunTiming::default();
    let mut done = Vec::with_capacity(opened.len());
    for (order, mut members) in lock_step_parts(opened) {
        train_in_lock_step(&mut members, pool.as_mut(), &mut timing)?;
        done.extend(order.into_iter().zip(members));
    }
    done.sort_by_key(|(order, _)| *order);
    timing.total_s = started.elapsed().as_secs_f64();
    Ok(GroupResult {
        members: done
            .into_iter()
            .map(|(_, m)| MemberOutcome {
                seed: m.req.config.seed,
                run_dir: m.req.run_dir,
                result: m
                    .result
                    .unwrap_or_else(|| Err(anyhow!("internal: a seed without an outcome"))),
            })
            .collect(),
        timing,
    })
}

/// The opened seeds split by the update they start from, each part with
/// the seeds' places in the request. A lock-step update uses one update
/// index (the RNG stream of the minibatch shuffles) and one Adam step count
/// for all its seeds, so seeds resumed from different updates (one seed's
/// newest checkpoint was damaged and it fell back to an older one, or the
/// run directories were left at different points) must not share one: each
/// part trains as its own group, one after another, which gives every seed
/// the run it has alone.
///
/// Seeds whose updates have different sample counts cannot share burn's
/// batched update either: with `rollout.unit = episode` each seed's episode
/// ends at its own step, so on the burn learner every seed trains alone,
/// one after another (the fused learner updates each seed on its own
/// batch, whatever its length, so its seeds keep stepping together).
fn lock_step_parts(opened: Vec<Member>) -> Vec<(Vec<usize>, Vec<Member>)> {
    let alone = opened
        .first()
        .is_some_and(|m| unequal_batches(&m.req.config));
    if alone && opened.len() > 1 {
        let msg = "rollout.unit = episode on the burn learner: each seed's episode ends at its own step and burn's batched update needs equal batches, so the seeds train one after another (model.learner = fused keeps them together)";
        eprintln!("warning: {msg}");
        tracing::warn!("{msg}");
    }
    let mut by_update: BTreeMap<(u64, usize), (Vec<usize>, Vec<Member>)> = BTreeMap::new();
    for (order, m) in opened.into_iter().enumerate() {
        let update = m.run.as_ref().map_or(0, |r| r.journal.state.update);
        let part = by_update
            .entry((update, if alone { order } else { 0 }))
            .or_default();
        part.0.push(order);
        part.1.push(m);
    }
    if !alone && by_update.len() > 1 {
        let starts: Vec<String> = by_update
            .iter()
            .map(|((update, _), (_, ms))| {
                let seeds: Vec<String> = ms.iter().map(|m| m.req.config.seed.to_string()).collect();
                format!("seed {} from update {update}", seeds.join(", "))
            })
            .collect();
        let msg = format!(
            "the seeds of the group resume from different updates ({}); seeds at different updates cannot update in lock step, so each set trains as its own group, one after another",
            starts.join("; ")
        );
        eprintln!("warning: {msg}");
        tracing::warn!("{msg}");
    }
    by_update.into_values().collect()
}

/// Whether a config's seeds learn from batches of different sizes, which
/// burn's batched group update cannot take (`rollout.unit = episode`).
fn unequal_batches(cfg: &TrainConfig) -> bool {
    cfg.rollout.unit == RolloutUnit::Episode && !cfg.fused_learner()
}

/// Trains seeds that start from the same update to their ends, one batched
/// update per step for all.
fn train_in_lock_step(
    members: &mut [Member],
    mut pool: Option<&mut GroupPool>,
    timing: &mut RunTiming,
) -> anyhow::Result<()> {
    while members.iter().any(|m| m.run.is_some()) {
        let collected = collect_all(members, pool.as_deref_mut(), timing)?;
        if interrupted() {
            // Ctrl-C during the rollouts: the seeds that had collected
            // their batch stop at the boundary before it too, as the one
            // cut mid-rollout did, so that every seed resumes from one
            // update (one lock-step group again, not two).
            stop_all_interrupted(members);
            break;
        }
        let t_update = Instant::now();
        let stats = update_all(members, &collected, &mut timing.update)?;
        let update_time_s = t_update.elapsed().as_secs_f64();
        for (i, st) in stats {
            let c = &collected[i];
            end_update(&mut members[c.member], c, st, update_time_s)?;
        }
        if interrupted() {
            stop_all_interrupted(members);
        }
    }
    Ok(())
}

/// Every running seed's next rollout, with its advantages; seeds whose
/// rollout ended early (episode budget, Ctrl-C) finish, seeds whose
/// environments failed stop (their updates so far are saved).
fn collect_all(
    members: &mut [Member],
    pool: Option<&mut GroupPool>,
    timing: &mut RunTiming,
) -> anyhow::Result<Vec<Collected>> {
    let mut out = Vec::new();
    for rolled in rollouts::collect_rollouts(members, pool, &mut timing.collect) {
        let i = rolled.member;
        let m = &mut members[i];
        let Some(run) = m.run.as_mut() else { continue };
        match rolled.result {
            Ok(Some(buf)) => {
                let t_gae = Instant::now();
                let (adv, targets) = advantages(&buf, run.collector_norm(), &m.req.config.ppo);
                timing.gae_s += t_gae.elapsed().as_secs_f64();
                let paths = match run.learning_paths(&m.req, &buf, &targets) {
                    Ok(paths) => paths,
                    Err(e) => {
                        m.run = None;
                        m.result = Some(Err(e));
                        continue;
                    }
                };
                out.push(Collected {
                    member: i,
                    buf,
                    adv,
                    paths,
                    started: rolled.started,
                    env_steps_before: rolled.env_steps_before,
                });
            }
            Ok(None) => finish(m, interrupted()),
            Err(e) => {
                m.run = None;
                m.result = Some(Err(e));
            }
        }
    }
    Ok(out)
}

/// The group update of the collected seeds; a seed with a non-finite
/// number is stopped at its last good state and the rest redo the update.
/// Returns (index into `collected`, statistics) of the seeds that updated.
fn update_all(
    members: &mut [Member],
    collected: &[Collected],
    timing: &mut UpdateTiming,
) -> anyhow::Result<Vec<(usize, UpdateStats)>> {
    let mut set: Vec<usize> = (0..collected.len()).collect();
    while !set.is_empty() {
        match try_update(members, collected, &set, timing) {
            Ok(stats) => return Ok(stats),
            Err(GroupError::Seed { member, error }) => {
                let m = &mut members[collected[set[member]].member];
                let mut run = m
                    .run
                    .take()
                    .ok_or_else(|| anyhow!("internal: a stopped seed in the update"))?;
                let e = run.stop_at_last_good(error);
                tracing::warn!("seed {} stopped: {e:#}", m.req.config.seed);
                m.result = Some(Err(e));
                set.remove(member);
            }
            Err(GroupError::Failed(e)) => return Err(e),
        }
    }
    Ok(Vec::new())
}

/// One group update of the seeds `set` (indices into `collected`): every
/// learning path of every seed is one member of the stacked network. On
/// success the new networks and optimisers are written back and each
/// seed's collecting path's statistics returned; a non-finite number is
/// reported against the seed's place in `set`.
fn try_update(
    members: &mut [Member],
    collected: &[Collected],
    set: &[usize],
    timing: &mut UpdateTiming,
) -> Result<Vec<(usize, UpdateStats)>, GroupError> {
    // (place in `set`, path) of each member of the stacked network.
    let owners: Vec<(usize, usize)> = set
        .iter()
        .enumerate()
        .flat_map(|(place, &i)| collected[i].paths.iter().map(move |p| (place, p.path)))
        .collect();
    let (learners, stats) = {
        let runs = set
            .iter()
            .map(|&i| {
                let m = &members[collected[i].member];
                m.run
                    .as_ref()
                    .map(|r| (m, r, &collected[i]))
                    .ok_or_else(|| anyhow!("internal: a stopped seed in the update"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let (first, first_run, _) = runs[0];
        let cfg = &first.req.config;
        let dev = first_run.device().clone();
        let learners: Vec<&Learner> = owners
            .iter()
            .map(|&(place, k)| runs[place].1.path(k))
            .collect();
        let obs_fns: Vec<_> = runs
            .iter()
            .map(|(_, r, c)| {
                let (buf, obs_len) = (&c.buf, r.obs_len());
                move |i: usize, out: &mut Vec<f32>| buf.obs.row_into(i, obs_len, out)
            })
            .collect();
        let index = first_run.journal.state.update;
        let mut batches: Vec<SeedBatch> = runs
            .iter()
            .zip(&obs_fns)
            .flat_map(|((m, r, c), obs)| {
                c.paths.iter().map(move |p| SeedBatch {
                    batch: Batch {
                        obs,
                        obs_len: r.obs_len(),
                        actions: &c.buf.actions,
                        logp: &c.buf.logp,
                        adv: &c.adv,
                        values: &p.values,
                        targets: &p.targets,
                    },
                    rng: rng_for(m.req.config.seed, RNG_UPDATE, update_stream(p.path, index)),
                    seed: m.req.config.seed,
                })
            })
            .collect();
        let args = UpdateArgs {
            objective: first.req.objective,
            cfg: first_run.ppo(),
            dev: &dev,
            index: index + 1,
            lr: first_run.ppo().base_lr(),
        };
        if cfg.fused_learner() {
            fused_updates(&learners, &mut batches, &args, cfg, timing).map_err(|e| match e {
                GroupError::Seed { member, error } => GroupError::Seed {
                    member: owners[member].0,
                    error,
                },
                failed => failed,
            })?
        } else {
            let (group, mut optim, ids) = stack_learners(&learners, cfg)?;
            let (group, stats) = group_update(group, &mut optim, &mut batches, &args, timing)
                .map_err(|e| match e {
                    GroupError::Seed { member, error } => GroupError::Seed {
                        member: owners[member].0,
                        error,
                    },
                    failed => failed,
                })?;
            (split_learners(&group, &optim, &ids, &learners, cfg)?, stats)
        }
    };
    let mut collector_stats = Vec::with_capacity(set.len());
    for ((&(place, k), learner), st) in owners.iter().zip(learners).zip(stats) {
        let i = set[place];
        if let Some(run) = members[collected[i].member].run.as_mut() {
            run.set_path(k, learner);
        }
        // A seed's first member is the path that collected its batch.
        if collector_stats.last().is_none_or(|&(j, _)| j != i) {
            collector_stats.push((i, st));
        }
    }
    Ok(collector_stats)
}

/// The fused learner's group update: each member's own update, one after
/// another. The fused step has no per-operation overhead to share, so
/// stacking the seeds would buy nothing; each member's numbers are those
/// of its single run, bit for bit. A member's non-finite number is
/// [`GroupError::Seed`] with its place in `learners`.
fn fused_updates(
    learners: &[&Learner],
    batches: &mut [SeedBatch],
    args: &UpdateArgs,
    cfg: &TrainConfig,
    timing: &mut UpdateTiming,
) -> Result<(Vec<Learner>, Vec<UpdateStats>), GroupError> {
    let mut updated = Vec::with_capacity(learners.len());
    let mut stats = Vec::with_capacity(learners.len());
    for (member, (learner, sb)) in learners.iter().zip(batches.iter_mut()).enumerate() {
        super::fault_injection::enter_seed(sb.seed);
        let mut optim = learner.optim.clone();
        let model = learner.model.clone();
        let fresh = fresh_optim(cfg);
        match fused::update::update(
            model,
            &mut optim,
            fresh,
            &sb.batch,
            args,
            &mut sb.rng,
            timing,
        ) {
            Ok((model, st)) => {
                updated.push(Learner { model, optim });
                stats.push(st);
            }
            Err(error @ StepError::NonFinite { .. }) => {
                return Err(GroupError::Seed { member, error });
            }
            Err(StepError::Failed(e)) => return Err(GroupError::Failed(e)),
        }
    }
    Ok((updated, stats))
}

/// Parameter ids of the group's network and of each seed's, in one order.
struct Ids {
    group: Vec<(ParamId, Vec<usize>)>,
    seeds: Vec<Vec<(ParamId, Vec<usize>)>>,
}

/// The members' networks and Adam states stacked into the group's.
fn stack_learners(
    learners: &[&Learner],
    cfg: &TrainConfig,
) -> anyhow::Result<(GroupMlp, ModuleOptimizer, Ids)> {
    let models: Vec<&ActorCritic> = learners.iter().map(|l| &l.model).collect();
    let group = model::stack(&models)?;
    let ids = Ids {
        group: param_ids(&group),
        seeds: models.iter().map(|m| param_ids(*m)).collect(),
    };
    let optims: Vec<_> = learners
        .iter()
        .zip(&ids.seeds)
        .map(|(l, i)| (&l.optim, i.as_slice()))
        .collect();
    let optim = optim::stack(&optims, &ids.group, fresh_optim(cfg))?;
    Ok((group, optim, ids))
}

/// Each seed's network and Adam state from the group's, under the seed's
/// own parameter ids (`own`, seed order).
fn split_learners(
    group: &GroupMlp,
    optim: &ModuleOptimizer,
    ids: &Ids,
    own: &[&Learner],
    cfg: &TrainConfig,
) -> anyhow::Result<Vec<Learner>> {
    let models: Vec<&ActorCritic> = own.iter().map(|l| &l.model).collect();
    let new_models = model::unstack(group, &models)?;
    let mut learners = Vec::with_capacity(own.len());
    for (s, (model, seed_ids)) in new_models.into_iter().zip(&ids.seeds).enumerate() {
        let optim = optim::unstack(optim, &ids.group, s, seed_ids, fresh_optim(cfg))?;
        learners.push(Learner { model, optim });
    }
    Ok(learners)
}

/// After a seed's update: the loop's common end ([`Session::end_update`]),
/// and the seed's end if it reached the benchmark's update limit.
fn end_update(
    m: &mut Member,
    c: &Collected,
    stats: UpdateStats,
    update_time_s: f64,
) -> anyhow::Result<()> {
    let Some(run) = m.run.as_mut() else {
        return Ok(());
    };
    let done = UpdateDone {
        stats,
        buf: &c.buf,
        adv: &c.adv,
        env_steps_before: c.env_steps_before,
        rollout_started: c.started,
        update_time_s,
    };
    if run.end_update(&m.req, done)? {
        finish(m, false);
    }
    Ok(())
}

/// Ctrl-C: every running seed saves its last update boundary and stops.
fn stop_all_interrupted(members: &mut [Member]) {
    for m in members.iter_mut().filter(|m| m.run.is_some()) {
        finish(m, true);
    }
}

/// Ends a seed's run (final checkpoint, and for a completed run its summary).
fn finish(m: &mut Member, interrupted: bool) {
    let Some(run) = m.run.take() else { return };
    let outcome = if interrupted {
        Outcome::Interrupted
    } else {
        Outcome::Completed
    };
    m.result = Some(run.finish(&m.req, interrupted).map(|state| TrainResult {
        outcome,
        state,
        timing: RunTiming::default(),
    }));
}
