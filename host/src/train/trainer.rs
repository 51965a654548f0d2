//! The training loop, in the order of the algorithm: build the environments
//! and the networks, then per update collect a rollout, compute advantages
//! and value targets (GAE), update on the clipped objective, log, and
//! checkpoint; until `episodes` episodes have finished. What the loop holds
//! between updates, and the run directory it writes, is [`Session`]'s.

use std::path::PathBuf;
use std::time::Instant;

use super::config::{PpoConfig, TrainConfig};
use super::error::StepError;
use super::interrupt::interrupted;
use super::objective::ClipObjective;
use super::returns::{Rollout, ValueNorm, gae};
use super::rollout::{CollectTiming, RolloutBuffer};
use super::session::Session;
use super::update::UpdateTiming;
use crate::rundir::checkpoint::TrainState;
use crate::rundir::config_file::ObjectiveInfo;

/// How a training ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Completed,
    /// Ctrl-C: a checkpoint was saved; `--resume` continues.
    Interrupted,
}

/// Where the time of a run went (the training benchmark reads this).
#[derive(Clone, Copy, Debug, Default)]
pub struct RunTiming {
    pub collect: CollectTiming,
    pub update: UpdateTiming,
    pub gae_s: f64,
    pub total_s: f64,
}

pub struct TrainRequest<'a> {
    pub config: TrainConfig,
    pub objective: &'a dyn ClipObjective,
    pub info: ObjectiveInfo,
    pub run_dir: PathBuf,
    pub quiet: bool,
    /// Continue from the run directory's latest checkpoint.
    pub resume: bool,
    /// Write summary and curves at the end (the benchmark turns this off).
    pub finish_files: bool,
    /// Stop after this many updates (the benchmark); None: run to `episodes`.
    pub max_updates: Option<u64>,
}

pub struct TrainResult {
    pub outcome: Outcome,
    pub state: TrainState,
    pub timing: RunTiming,
}

/// Trains; the run directory must exist and hold `config.toml` already.
pub fn train(req: TrainRequest) -> anyhow::Result<TrainResult> {
    let cfg = &req.config;
    let started = Instant::now();
    // Environments, networks, and the run's record (new, or resumed).
    let mut run = Session::open(&req)?;
    let mut timing = RunTiming::default();
    let mut outcome = Outcome::Completed;
    while run.journal.state.episodes < cfg.episodes {
        // Rollout: `rollout.steps` steps of every environment.
        let t_rollout = Instant::now();
        let env_steps_before = run.journal.state.env_steps;
        let Some(buf) = run.collect(&req, &mut timing.collect)? else {
            if interrupted() {
                outcome = Outcome::Interrupted;
            }
            break;
        };
        // Advantages and value targets (GAE, value normalisation).
        let t_gae = Instant::now();
        let (adv, targets) = advantages(&buf, run.collector_norm(), &cfg.ppo);
        timing.gae_s += t_gae.elapsed().as_secs_f64();
        // Update: epochs of minibatch gradient steps on the clipped objective.
        let t_update = Instant::now();
        let stats = match run.update(&req, &buf, (&adv, &targets), &mut timing.update) {
            Ok(stats) => stats,
            Err(e @ StepError::NonFinite { .. }) => return Err(run.stop_at_last_good(e)),
            Err(StepError::Failed(e)) => return Err(e),
        };
        // Logging.
        let update_time_s = t_update.elapsed().as_secs_f64();
        run.journal
            .log_update(stats, env_steps_before, t_rollout, update_time_s)?;
        // MP-MAPPO: score the paths, pick the next collector.
        run.pick_next(&req, &buf, &adv)?;
        run.journal.mark_boundary();
        // Checkpoint.
        if cfg.checkpoint_every > 0 && run.journal.state.update % cfg.checkpoint_every == 0 {
            run.save_checkpoint()?;
            run.journal.report_checkpoint(req.quiet);
        }
        if interrupted() {
            outcome = Outcome::Interrupted;
            break;
        }
        if req
            .max_updates
            .is_some_and(|m| run.journal.state.update >= m)
        {
            break;
        }
    }
    timing.total_s = started.elapsed().as_secs_f64();
    let state = run.finish(&req, outcome == Outcome::Interrupted)?;
    Ok(TrainResult {
        outcome,
        state,
        timing,
    })
}

/// GAE advantages and the value targets, normalised by `norm` after it has
/// taken in this rollout's returns (when `ppo.value_norm` is on).
pub fn advantages(
    buf: &RolloutBuffer,
    norm: &mut ValueNorm,
    ppo: &PpoConfig,
) -> (Vec<f32>, Vec<f32>) {
    let values: Vec<f32> = buf
        .values_norm
        .iter()
        .map(|&v| norm.denormalize(v))
        .collect();
    let (adv, returns) = gae(
        &Rollout {
            streams: buf.streams,
            rewards: &buf.rewards,
            values: &values,
            terminated: &buf.terminated,
            truncated: &buf.truncated,
            truncated_values: &buf.truncated_values,
            last_values: &buf.last_values,
        },
        ppo.gamma,
        ppo.gae_lambda,
    );
    if ppo.value_norm {
        norm.update(&returns);
    }
    let targets = returns.iter().map(|&r| norm.normalize(r)).collect();
    (adv, targets)
}
