//! The training loop, in the order of the algorithm: build the environments
//! and the networks, then per update collect a rollout, compute advantages
//! and value targets (GAE), update on the clipped objective, log, and
//! checkpoint; until `episodes` episodes have finished. What the loop holds
//! between updates, and the run directory it writes, is [`Session`]'s.

use std::path::Path;
use std::time::Instant;

use super::checkpoint::TrainState;
use super::config::PpoConfig;
use super::error::StepError;
use super::interrupt::interrupted;
use super::request::TrainRequest;
use super::returns::{Rollout, ValueNorm, gae};
use super::rollout::{CollectTiming, RolloutBuffer};
use super::session::{Session, UpdateDone};
use super::update::UpdateTiming;
use crate::rundir::{metrics, summary};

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

pub struct TrainResult {
    pub outcome: Outcome,
    pub state: TrainState,
    pub timing: RunTiming,
}

impl TrainResult {
    /// The line a completed run prints.
    pub fn done_line(&self, run_dir: &Path) -> String {
        let e = &self.state.episode_rows;
        let all = metrics::means(e);
        let last = metrics::means(summary::last_window(e));
        format!(
            "done: {} episodes, {} env steps in {:.0} s; {}: success {:.2}, return {:.1}, length {:.1}; whole run: success {:.2}, return {:.1}; {}",
            e.len(),
            self.state.env_steps,
            self.state.wall_time_s,
            summary::last_window_phrase(e.len()),
            last.success_rate,
            last.return_mean,
            last.length_mean,
            all.success_rate,
            all.return_mean,
            run_dir.display()
        )
    }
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
        // Logging, MP-MAPPO's pick of the next collector, checkpoint.
        let done = UpdateDone {
            stats,
            buf: &buf,
            adv: &adv,
            env_steps_before,
            rollout_started: t_rollout,
            update_time_s: t_update.elapsed().as_secs_f64(),
        };
        let at_update_limit = run.end_update(&req, done)?;
        if interrupted() {
            outcome = Outcome::Interrupted;
            break;
        }
        if at_update_limit {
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
