//! Everything the training loop holds between two updates: the environments
//! and the collector, the network and its optimiser, and the [`Journal`]
//! (counters, metrics and action logs, progress bar) that the run directory
//! is written from. Opening one starts a run or resumes it at its latest
//! checkpoint; the loop in [`super::trainer`] calls the rest in order.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use burn::module::Module;
use burn::tensor::Device;
use indicatif::ProgressBar;

use super::checkpoint::{self, TrainState};
use super::config::{PpoConfig, RolloutUnit};
use super::error::StepError;
use super::fused;
use super::interrupt::interrupted;
use super::mp::paths::{MpState, MpUpdate, norm_mut, score, update_stream};
use super::mp::record::{MpLog, MpRow, add_to_summary};
use super::objective::ClipObjective;
use super::progress;
use super::request::TrainRequest;
use super::returns::ValueNorm;
use super::rollout::{
    CollectTiming, Collector, Rollout, RolloutArgs, RolloutBuffer, StepOutcome, evaluate,
};
use super::setup::{
    Learner, RNG_ROLLOUT, RNG_UPDATE, env_seeds, fresh_optim, fresh_paths, make_env, obs_len,
    rng_for,
};
use super::update::{Batch, UpdateArgs, UpdateStats, UpdateTiming, update};
use super::value_clip;
use crate::rundir::actions::{ActionCodec, ActionLog};
use crate::rundir::metrics::{self, EpisodeRow, RunLog, UpdateRow};
use crate::vecenv::VecEnv;

/// The environments, the learner and the journal of one run.
pub struct Session {
    /// The run's own environments; None in a seed group whose pool holds
    /// them (each call that steps them is given the seed's part).
    env: Option<Box<dyn VecEnv>>,
    collector: Collector,
    /// MP-MAPPO's policy paths; one in a plain run.
    paths: Vec<Learner>,
    /// `mp.jsonl` (runs with more than one path).
    mp_log: Option<MpLog>,
    /// Episodes done when the current batch began.
    episodes_before: u64,
    /// The training (autodiff) device and its inference view.
    dev: Device,
    idev: Device,
    obs_len: usize,
    /// The run's PPO settings with the value clip its updates use
    /// (`super::value_clip`).
    ppo: PpoConfig,
    pub journal: Journal,
}

/// A rollout under way, with the run's lost-worker totals when it began.
pub(crate) struct SeedRollout {
    rollout: Rollout,
    lost_before: (u64, u64),
}

impl SeedRollout {
    pub(crate) fn is_over(&self) -> bool {
        self.rollout.is_over()
    }
}

/// The environments a call steps: the ones the caller gives (a seed's
/// part of its group's pool), else the run's own.
fn env_of<'a, 'e: 'a>(
    own: &'a mut Option<Box<dyn VecEnv>>,
    shared: Option<&'a mut (dyn VecEnv + 'e)>,
) -> anyhow::Result<&'a mut (dyn VecEnv + 'a)> {
    match (shared, own) {
        (Some(env), _) => Ok(env),
        (None, Some(env)) => Ok(env.as_mut()),
        (None, None) => Err(anyhow::anyhow!(
            "internal: a seed of a group's pool stepped without its part of the pool"
        )),
    }
}

/// What one policy path learns from a batch besides the batch itself.
pub(crate) struct PathBatch {
    pub path: usize,
    /// Its (normalised) values of the batch's states before the update.
    pub values: Vec<f32>,
    /// Its (normalised) value targets.
    pub targets: Vec<f32>,
}

/// The run's counters and what is written from them as it goes.
pub struct Journal {
    dir: PathBuf,
    pub state: TrainState,
    /// The state as of the last update boundary: what a checkpoint saves.
    pub boundary: TrainState,
    log: RunLog,
    actions: ActionLog,
    /// How a step's actions are written into `actions`, and the record
    /// being written.
    codec: ActionCodec,
    record: Vec<u8>,
    bar: ProgressBar,
    target: u64,
    n_envs: u64,
    /// Wall time of the earlier sessions of this run, and this one's start.
    wall_before: f64,
    started: Instant,
}

/// An update just done, as a loop hands it to [`Session::end_update`].
pub struct UpdateDone<'a> {
    pub stats: UpdateStats,
    /// The batch it learnt from, and the batch's advantages.
    pub buf: &'a RolloutBuffer,
    pub adv: &'a [f32],
    /// Environment steps before its rollout, and when the rollout started.
    pub env_steps_before: u64,
    pub rollout_started: Instant,
    pub update_time_s: f64,
}

impl Session {
    /// Builds the environments and a fresh network, then starts a new
    /// record in the run directory, or (`req.resume`) loads the latest
    /// checkpoint and replays the recorded actions up to it.
    pub fn open(req: &TrainRequest) -> anyhow::Result<Session> {
        let cfg = &req.config;
        let started = Instant::now();
        let env = make_env(cfg, env_seeds(cfg.seed, cfg.rollout.n_envs))?;
        Session::open_with(req, started, Some(env), None)
    }

    /// As [`Session::open`], on environments the caller holds (a seed's
    /// part of its group's pool, seeded by `env_seeds` as its own would
    /// be); every later call that steps them is given them again.
    pub(crate) fn open_on(req: &TrainRequest, env: &mut dyn VecEnv) -> anyhow::Result<Session> {
        Session::open_with(req, Instant::now(), None, Some(env))
    }

    fn open_with(
        req: &TrainRequest,
        started: Instant,
        mut own: Option<Box<dyn VecEnv>>,
        shared: Option<&mut dyn VecEnv>,
    ) -> anyhow::Result<Session> {
        let cfg = &req.config;
        let ppo = value_clip::resolve(&cfg.ppo, &req.info.name, &req.info.params)?;
        let dev = cfg.device.train_device()?;
        let idev = dev.clone().inner();
        let obs_len = obs_len(cfg);
        let mut paths = fresh_paths(cfg, obs_len, &dev);
        let env = env_of(&mut own, shared)?;
        let mut collector = Collector::start(env, &cfg.action_space())?;
        let record_bytes = collector.action_record_bytes();
        let (state, log, actions) = if req.resume {
            let (dir, loaded, state) =
                super::resume::fallback::load_newest_intact(&req.run_dir, paths)?;
            paths = loaded;
            let recorded = ActionLog::read(&req.run_dir, record_bytes, state.batch_steps)?;
            collector
                .replay(env, &recorded, &state.restarts)
                .context("replaying to the checkpoint")?;
            let log = RunLog::resume(
                &req.run_dir,
                state.log_offsets,
                state.episode_rows.clone(),
                state.clip_curve.clone(),
            )?;
            let actions = ActionLog::open(&req.run_dir, record_bytes, Some(state.batch_steps))?;
            tracing::info!(
                "resumed {} at update {}, {} episodes, {} env steps",
                dir.display(),
                state.update,
                state.episodes,
                state.env_steps
            );
            (state, log, actions)
        } else {
            let value_norm = if cfg.ppo.value_norm {
                ValueNorm::default()
            } else {
                ValueNorm::identity()
            };
            let log = RunLog::create(&req.run_dir)?;
            let actions = ActionLog::open(&req.run_dir, record_bytes, None)?;
            let state = TrainState {
                mp: MpState::new(&cfg.mp, cfg.ppo.value_norm),
                ..TrainState::new(value_norm)
            };
            (state, log, actions)
        };
        let mp_log = state.mp.as_ref();
        let mp_log = mp_log.map(|mp| MpLog::open(&req.run_dir, mp, req.resume));
        let bar = progress::bar(req.quiet, cfg.episodes, state.episodes);
        let mut journal = Journal {
            dir: req.run_dir.clone(),
            wall_before: state.wall_time_s,
            boundary: state.clone(),
            state,
            log,
            actions,
            codec: collector.action_codec(),
            record: Vec::with_capacity(record_bytes),
            bar,
            target: cfg.episodes,
            n_envs: collector.n_envs as u64,
            started,
        };
        journal.mark_boundary();
        Ok(Session {
            env: own,
            collector,
            paths,
            mp_log: mp_log.transpose()?,
            episodes_before: 0,
            dev,
            idev,
            obs_len,
            ppo,
            journal,
        })
    }

    /// Policy path `k` (0 in a plain run): what a seed group stacks.
    pub(crate) fn path(&self, k: usize) -> &Learner {
        &self.paths[k]
    }

    /// Replaces policy path `k` (a seed group's update writes it back).
    pub(crate) fn set_path(&mut self, k: usize, learner: Learner) {
        self.paths[k] = learner;
    }

    /// Observation elements per agent.
    pub(crate) fn obs_len(&self) -> usize {
        self.obs_len
    }

    /// The training (autodiff) device.
    pub(crate) fn device(&self) -> &Device {
        &self.dev
    }

    /// The PPO settings the updates use: the config's, with the value clip
    /// resolved (`super::value_clip`).
    pub(crate) fn ppo(&self) -> &PpoConfig {
        &self.ppo
    }

    /// Collects the next rollout; `None` when it stopped early (the target
    /// was reached, or Ctrl-C).
    pub fn collect(
        &mut self,
        req: &TrainRequest,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<Option<RolloutBuffer>> {
        let mut rollout = self.begin_rollout(req, None, timing)?;
        while !self.advance_rollout(req, &mut rollout, None, timing)? {}
        self.end_rollout(req, rollout, None, timing)
    }

    /// Starts the next rollout: its first actions are sent. `shared`: the
    /// seed's part of its group's pool (None: the run's own environments).
    pub(crate) fn begin_rollout(
        &mut self,
        req: &TrainRequest,
        shared: Option<&mut dyn VecEnv>,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<SeedRollout> {
        let cfg = &req.config;
        let rng = rng_for(cfg.seed, RNG_ROLLOUT, self.journal.state.update);
        let k = self.current();
        let norm = self.collector_norm().clone();
        self.episodes_before = self.journal.state.episodes;
        let Session {
            env: own,
            collector,
            paths,
            idev,
            ..
        } = &mut *self;
        let env = env_of(own, shared)?;
        let lost_before = env.workers_lost();
        let args = RolloutArgs {
            model: &paths[k].model,
            fused: cfg.fused_inference(),
            norm,
            steps: cfg.steps_per_update(),
            until_episode_end: cfg.rollout.unit == RolloutUnit::Episode,
            double_buffer: cfg.rollout.double_buffer,
            rng,
        };
        match collector.begin(env, args, idev, timing) {
            Ok(rollout) => Ok(SeedRollout {
                rollout,
                lost_before,
            }),
            Err(e) => {
                let lost = env.workers_lost();
                Err(self.rollout_failed(req, (lost_before, lost), e))
            }
        }
    }

    /// Takes in the rollout's next step (of one of its environment groups)
    /// and books it; returns whether the rollout is over.
    pub(crate) fn advance_rollout(
        &mut self,
        req: &TrainRequest,
        r: &mut SeedRollout,
        shared: Option<&mut dyn VecEnv>,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<bool> {
        let Session {
            env: own,
            collector,
            journal,
            idev,
            ..
        } = &mut *self;
        let env = env_of(own, shared)?;
        let advanced = collector.advance(env, &mut r.rollout, idev, timing, &mut |step, taken| {
            journal.record_step(step, taken)
        });
        match advanced {
            Ok(over) => Ok(over),
            Err(e) => {
                let lost = env.workers_lost();
                Err(self.rollout_failed(req, (r.lost_before, lost), e))
            }
        }
    }

    /// The rollout's batch; `None` when it stopped early (the target was
    /// reached, or Ctrl-C).
    pub(crate) fn end_rollout(
        &mut self,
        req: &TrainRequest,
        r: SeedRollout,
        shared: Option<&mut dyn VecEnv>,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<Option<RolloutBuffer>> {
        let Session {
            env: own,
            collector,
            idev,
            ..
        } = &mut *self;
        let env = env_of(own, shared)?;
        let lost = env.workers_lost();
        let ended = collector.end(r.rollout, idev, timing);
        match ended {
            Ok((buf, stopped, _)) => {
                self.book_lost((r.lost_before, lost));
                Ok((!stopped).then_some(buf))
            }
            Err(e) => Err(self.rollout_failed(req, (r.lost_before, lost), e)),
        }
    }

    /// Counts the workers lost between `(before, now)` totals.
    fn book_lost(&mut self, (before, now): ((u64, u64), (u64, u64))) {
        let state = &mut self.journal.state;
        state.worker_crashes += now.0 - before.0;
        state.worker_timeouts += now.1 - before.1;
    }

    /// The environments failed for good during a rollout (a worker
    /// replaced too often): books the lost workers and keeps the updates
    /// done before giving up.
    fn rollout_failed(
        &mut self,
        req: &TrainRequest,
        lost: ((u64, u64), (u64, u64)),
        e: anyhow::Error,
    ) -> anyhow::Error {
        self.book_lost(lost);
        self.stop_keeping_updates(e, req)
    }

    /// The path collecting the current batch.
    fn current(&self) -> usize {
        self.journal
            .state
            .mp
            .as_ref()
            .map_or(0, |mp| mp.picker.current)
    }

    /// The value normaliser of the path collecting the current batch.
    pub fn collector_norm(&mut self) -> &mut ValueNorm {
        let k = self.current();
        let state = &mut self.journal.state;
        norm_mut(&mut state.value_norm, &mut state.mp, k)
    }

    /// One PPO update on a rollout with its advantages and (normalised)
    /// value targets, of the path that collected it and (`mp.update = all`)
    /// of every other path. Returns the collecting path's statistics. On a
    /// non-finite number every path stays the one before the update.
    pub fn update(
        &mut self,
        req: &TrainRequest,
        buf: &RolloutBuffer,
        targets: (&[f32], &[f32]),
        timing: &mut UpdateTiming,
    ) -> Result<UpdateStats, StepError> {
        let (adv, value_targets) = targets;
        let learning = self
            .learning_paths(req, buf, value_targets)
            .map_err(StepError::Failed)?;
        let mut updated = Vec::with_capacity(learning.len());
        let mut collector_stats = None;
        for p in &learning {
            let (stats, learner) =
                self.update_path(req, p.path, buf, (adv, &p.values, &p.targets), timing)?;
            collector_stats.get_or_insert(stats);
            updated.push((p.path, learner));
        }
        for (k, learner) in updated {
            self.paths[k] = learner;
        }
        collector_stats
            .ok_or_else(|| StepError::Failed(anyhow::anyhow!("internal: no path learnt")))
    }

    /// The paths that learn from a batch, the collector first, each with
    /// its old values and value targets: the collector's are the batch's;
    /// with `mp.update = all` every other path's are its own (its values
    /// on the batch, the collector's returns in its normaliser, which takes
    /// them in here: call this once per batch).
    pub(crate) fn learning_paths(
        &mut self,
        req: &TrainRequest,
        buf: &RolloutBuffer,
        collector_targets: &[f32],
    ) -> anyhow::Result<Vec<PathBatch>> {
        let c = self.current();
        let mut learning = vec![PathBatch {
            path: c,
            values: buf.values_norm.clone(),
            targets: collector_targets.to_vec(),
        }];
        if req.config.mp.update == MpUpdate::All {
            for k in (0..self.paths.len()).filter(|&k| k != c) {
                let (values, targets) = self.own_targets(req, k, buf, collector_targets)?;
                learning.push(PathBatch {
                    path: k,
                    values,
                    targets,
                });
            }
        }
        Ok(learning)
    }

    /// Path `k`'s update on the batch with (advantages, its old values, its
    /// targets); the paths are left as they were.
    fn update_path(
        &self,
        req: &TrainRequest,
        k: usize,
        buf: &RolloutBuffer,
        (adv, values, targets): (&[f32], &[f32], &[f32]),
        timing: &mut UpdateTiming,
    ) -> Result<(UpdateStats, Learner), StepError> {
        let obs_fn = |i: usize, out: &mut Vec<f32>| buf.obs.row_into(i, self.obs_len, out);
        let batch = Batch {
            obs: &obs_fn,
            obs_len: self.obs_len,
            actions: &buf.actions,
            logp: &buf.logp,
            adv,
            values,
            targets,
        };
        let index = self.journal.state.update;
        let mut rng = rng_for(req.config.seed, RNG_UPDATE, update_stream(k, index));
        super::fault_injection::enter_seed(req.config.seed);
        let args = UpdateArgs {
            objective: req.objective as &dyn ClipObjective,
            cfg: &self.ppo,
            dev: &self.dev,
            index: index + 1,
            lr: self
                .ppo
                .lr_after(self.journal.state.episodes, req.config.episodes),
        };
        let mut optim = self.paths[k].optim.clone();
        let model = self.paths[k].model.clone();
        let (model, stats) = if req.config.fused_learner() {
            let fresh = fresh_optim(&req.config);
            fused::update::update(model, &mut optim, fresh, &batch, &args, &mut rng, timing)?
        } else {
            update(model, &mut optim, &batch, &args, &mut rng, timing)?
        };
        Ok((stats, Learner { model, optim }))
    }

    /// For `mp.update = all`: path `k`'s old values on the batch and its
    /// value targets, the collector's returns (recovered from its targets)
    /// in path k's normaliser, which takes them in first.
    fn own_targets(
        &mut self,
        req: &TrainRequest,
        k: usize,
        buf: &RolloutBuffer,
        collector_targets: &[f32],
    ) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
        let collector = self.collector_norm().clone();
        let returns: Vec<f32> = collector_targets
            .iter()
            .map(|&t| collector.denormalize(t))
            .collect();
        let (_, values) = evaluate(&self.paths[k].model.valid(), buf, &self.idev)?;
        let state = &mut self.journal.state;
        let norm = norm_mut(&mut state.value_norm, &mut state.mp, k);
        if req.config.ppo.value_norm {
            norm.update(&returns);
        }
        Ok((values, returns.iter().map(|&r| norm.normalize(r)).collect()))
    }

    /// After an update (and its row): scores every path on the batch just
    /// learnt from, picks the path that collects the next one and records
    /// both in `mp.jsonl`. Nothing in a one-path run.
    pub fn pick_next(
        &mut self,
        req: &TrainRequest,
        buf: &RolloutBuffer,
        adv: &[f32],
    ) -> anyhow::Result<()> {
        let Some(log) = &self.mp_log else {
            return Ok(());
        };
        let started = Instant::now();
        let scores = self
            .paths
            .iter()
            .map(|p| {
                let (logp, _) = evaluate(&p.model.valid(), buf, &self.idev)?;
                score(&logp, &buf.logp, adv, req.objective)
            })
            .collect::<anyhow::Result<Vec<f64>>>()?;
        let score_s = started.elapsed().as_secs_f64();
        let state = &mut self.journal.state;
        let mp = state
            .mp
            .as_mut()
            .ok_or_else(|| anyhow::anyhow!("internal: a multi-path run without its state"))?;
        let pick = mp.picker.advance(req.config.mp.pick, &scores);
        let row = MpRow {
            update: state.update,
            pick,
            scores: &scores,
            episodes: (self.episodes_before + 1, state.episodes),
            score_s,
        };
        log.write(mp, &row)
    }

    /// Saves the state of the last update boundary; returns its folder.
    /// The end of an update, the same in a single run and a seed group:
    /// the update's row, MP-MAPPO's pick of the next collector, the
    /// boundary a resume starts from, and the checkpoint when one is due.
    /// Returns whether the run reached the benchmark's update limit.
    pub fn end_update(&mut self, req: &TrainRequest, done: UpdateDone) -> anyhow::Result<bool> {
        let cfg = &req.config;
        self.journal.log_update(
            done.stats,
            done.env_steps_before,
            done.rollout_started,
            done.update_time_s,
        )?;
        self.pick_next(req, done.buf, done.adv)?;
        self.journal.mark_boundary();
        if cfg.checkpoint_every > 0
            && self
                .journal
                .state
                .update
                .is_multiple_of(cfg.checkpoint_every)
        {
            self.save_checkpoint()?;
            self.journal.report_checkpoint(req.quiet);
        }
        Ok(req.at_update_limit(self.journal.state.update))
    }

    pub fn save_checkpoint(&mut self) -> anyhow::Result<PathBuf> {
        self.journal.flush()?;
        checkpoint::save(&self.journal.dir, &self.paths, &self.journal.boundary)
    }

    /// After the environments failed: saves the last update boundary and
    /// returns the error that stops the run.
    fn stop_keeping_updates(&mut self, e: anyhow::Error, req: &TrainRequest) -> anyhow::Error {
        let saved = match self.save_checkpoint() {
            Ok(saved) => saved,
            Err(save_error) => return save_error.context(format!("{e:#}")),
        };
        self.journal.bar.abandon();
        e.context(format!(
            "training stopped; updates up to {} are saved in {}; continue with --resume {}",
            self.journal.boundary.update,
            saved.display(),
            req.run_dir.display()
        ))
    }

    /// After a non-finite number: saves the last good state and returns the
    /// error that stops the run.
    pub fn stop_at_last_good(&mut self, e: StepError) -> anyhow::Error {
        let saved = match self.save_checkpoint() {
            Ok(saved) => saved,
            Err(save_error) => return save_error.context(e.to_string()),
        };
        self.journal.bar.abandon();
        anyhow::Error::new(e).context(format!(
            "training stopped; the last good state (update {}) is saved in {}",
            self.journal.boundary.update,
            saved.display()
        ))
    }

    /// Ends a run: the final checkpoint (the last update boundary), then for
    /// a completed run the curves and the summary. Returns the state to report.
    pub fn finish(mut self, req: &TrainRequest, interrupted: bool) -> anyhow::Result<TrainState> {
        self.journal.flush()?;
        if interrupted {
            let saved = self.save_checkpoint()?;
            self.journal.bar.abandon();
            tracing::info!(
                "interrupted: saved update {} to {}; continue with --resume {}",
                self.journal.boundary.update,
                saved.display(),
                req.run_dir.display()
            );
            return Ok(self.journal.boundary);
        }
        let j = &mut self.journal;
        j.state.log_offsets = j.log.offsets();
        j.state.episode_rows = j.log.episodes.clone();
        j.state.clip_curve = j.log.clip_curve.clone();
        j.state.wall_time_s = j.wall_time();
        // The final checkpoint is the last update boundary too (its model
        // is the final one): `--resume --set episodes=N` then continues
        // exactly as a run to N episodes would have.
        j.boundary.wall_time_s = j.state.wall_time_s;
        self.save_checkpoint()?;
        self.journal.bar.finish();
        if req.finish_files() {
            self.journal.write_results(req)?;
        }
        Ok(self.journal.state)
    }
}

impl Journal {
    /// Books one environment step: its actions, restarts and finished
    /// episodes. Returns whether collection goes on.
    fn record_step(&mut self, step: &StepOutcome, taken: &[f32]) -> anyhow::Result<bool> {
        self.record.clear();
        self.codec.encode(taken, &mut self.record);
        self.actions.push(&self.record)?;
        let state = &mut self.state;
        state
            .restarts
            .extend(step.restarts.iter().map(|r| (state.batch_steps, *r)));
        state.batch_steps += 1;
        state.env_steps += self.n_envs;
        for ep in &step.episodes {
            if state.episodes >= self.target {
                break;
            }
            state.episodes += 1;
            self.log.episode(EpisodeRow {
                episode: state.episodes,
                env_steps: state.env_steps,
                length: ep.length,
                ret: ep.ret,
                success: ep.success,
            })?;
            self.bar.inc(1);
        }
        if step.interrupted > 0 {
            tracing::warn!(
                "{} episodes cut short by a lost worker (not counted)",
                step.interrupted
            );
        }
        Ok(state.episodes < self.target && !interrupted())
    }

    /// Logs an update's row (and counts it), and shows recent episodes on
    /// the progress bar. `rollout` is when the update's rollout began.
    pub fn log_update(
        &mut self,
        stats: UpdateStats,
        env_steps_before: u64,
        rollout: Instant,
        update_time_s: f64,
    ) -> anyhow::Result<()> {
        self.state.update += 1;
        let steps = self.state.env_steps - env_steps_before;
        self.log.update(&UpdateRow {
            update: self.state.update,
            episodes: self.state.episodes,
            env_steps: self.state.env_steps,
            stats,
            env_steps_per_s: steps as f64 / rollout.elapsed().as_secs_f64().max(1e-9),
            update_time_s,
            // The boundary holds the totals as of the previous update.
            worker_crashes: self.state.worker_crashes - self.boundary.worker_crashes,
            worker_timeouts: self.state.worker_timeouts - self.boundary.worker_timeouts,
        })?;
        let recent = self.recent();
        self.bar.set_message(format!(
            "success(100) {:.2}  return(100) {:.1}  {:.0} steps/s",
            recent.success_rate,
            recent.return_mean,
            steps as f64 / rollout.elapsed().as_secs_f64().max(1e-9)
        ));
        Ok(())
    }

    /// Means over the last 100 episodes.
    fn recent(&self) -> metrics::EpisodeMeans {
        let e = &self.log.episodes;
        metrics::means(&e[e.len().saturating_sub(100)..])
    }

    /// Makes the current state the one a checkpoint saves.
    pub fn mark_boundary(&mut self) {
        self.boundary = TrainState {
            log_offsets: self.log.offsets(),
            episode_rows: self.log.episodes.clone(),
            clip_curve: self.log.clip_curve.clone(),
            wall_time_s: self.wall_time(),
            ..self.state.clone()
        };
    }

    /// With `--quiet` (no progress bar), a log line at each checkpoint.
    pub fn report_checkpoint(&self, quiet: bool) {
        if quiet {
            let recent = self.recent();
            tracing::info!(
                "update {}: {} / {} episodes, success(100) {:.2}, return(100) {:.1}",
                self.state.update,
                self.state.episodes,
                self.target,
                recent.success_rate,
                recent.return_mean
            );
        }
    }

    fn wall_time(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        self.log.flush()?;
        self.actions.flush()
    }

    /// `curves.png`, `curves.svg` and `summary.json`.
    fn write_results(&self, req: &TrainRequest) -> anyhow::Result<()> {
        let cfg = &req.config;
        let dir: &Path = &self.dir;
        let title = match &cfg.worker {
            None => format!(
                "{} (seed {}, {} pistons)",
                req.info.name, cfg.seed, cfg.env.n_pistons
            ),
            Some(w) => format!("{} (seed {}, {})", req.info.name, cfg.seed, w.spec().name),
        };
        crate::rundir::curves::draw_curves(dir, &title, &self.log.episodes, &self.log.clip_curve)?;
        crate::rundir::summary::write(
            dir,
            &crate::rundir::summary::Summary {
                objective: &req.info,
                seed: cfg.seed,
                environment: cfg.env_name(),
                n_agents: cfg.n_agents(),
                episodes: &self.log.episodes,
                env_steps: self.state.env_steps,
                wall_time_s: self.state.wall_time_s,
                workers_lost: (self.state.worker_crashes, self.state.worker_timeouts),
            },
        )?;
        match &self.state.mp {
            Some(mp) => add_to_summary(dir, mp),
            None => Ok(()),
        }
    }
}
