//! The training loop: collect a rollout, compute advantages and targets,
//! update, log, checkpoint; until `episodes` episodes have finished.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use burn::optim::{AdamConfig, ModuleOptimizer};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::checkpoint::{self, ActionLog, TrainState};
use super::config::{EnvBackend, TrainConfig};
use super::model::ActorCritic;
use super::objective::ClipObjective;
use super::returns::{Rollout, ValueNorm, gae};
use super::rollout::{CollectTiming, Collector};
use super::runlog::{self, EpisodeRow, RunLog, SummaryObjective, UpdateRow};
use super::update::{Batch, NonFinite, UpdateTiming, update};
use crate::pool::local::LocalVecEnv;
use crate::pool::{Pool, PoolConfig};
use crate::splitmix::splitmix64;
use crate::vecenv::VecEnv;

/// The plugin as the run records it.
#[derive(Clone, Debug)]
pub struct ObjectiveInfo {
    pub name: String,
    pub version: String,
    pub path: String,
    pub sha256: String,
    pub params: Vec<(String, f64)>,
}

/// How a training ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Completed,
    /// Ctrl-C: a checkpoint was saved; `--resume` continues.
    Interrupted,
}

/// Set by SIGINT/SIGTERM; checked after every environment step.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Routes Ctrl-C (and SIGTERM) to a flag so the loop can save and exit.
pub fn install_interrupt_handler() {
    // SAFETY: `on_signal` only stores to an atomic, which is async-signal-safe;
    // `signal` is called with valid signal numbers and a valid handler.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Independent, reproducible RNG streams: (seed, purpose, index) -> Pcg64.
pub fn rng_for(seed: u64, purpose: u64, index: u64) -> Pcg64 {
    Pcg64::seed_from_u64(splitmix64(seed ^ splitmix64((purpose << 56) ^ index)))
}

pub const RNG_INIT: u64 = 1;
pub const RNG_ROLLOUT: u64 = 2;
pub const RNG_UPDATE: u64 = 3;

/// Environment i of a run with seed s is seeded with s * 1000 + i.
pub fn env_seeds(seed: u64, n_envs: usize) -> Vec<u64> {
    (0..n_envs as u64)
        .map(|i| seed.wrapping_mul(1000).wrapping_add(i))
        .collect()
}

/// Builds the configured `VecEnv`.
pub fn make_env(cfg: &TrainConfig, seeds: Vec<u64>) -> anyhow::Result<Box<dyn VecEnv>> {
    Ok(match cfg.rollout.backend {
        EnvBackend::Local => Box::new(LocalVecEnv::new(&cfg.env, &seeds)?),
        EnvBackend::Pool => {
            let run_name = format!("tr{}-{}", std::process::id(), now_millis() % 1_000_000);
            let mut pool_cfg =
                PoolConfig::new(run_name, cfg.env.clone(), seeds, cfg.rollout.n_workers);
            pool_cfg.inject_crash = injected_crash()?;
            pool_cfg.step_timeout = std::time::Duration::from_secs_f64(cfg.rollout.step_timeout_s);
            Box::new(
                Pool::start(pool_cfg)
                    .context("starting the environment workers (use --set rollout.backend=local to run in-process)")?,
            )
        }
    })
}

/// Fault injection for the end-to-end tests (a worker crash at a chosen step
/// of a real training): `CLIPLAB_INJECT_WORKER_CRASH=W:N` makes worker W's
/// first process abort on its step request after N answered ones.
pub const INJECT_CRASH_VAR: &str = "CLIPLAB_INJECT_WORKER_CRASH";

fn injected_crash() -> anyhow::Result<Option<(usize, u64)>> {
    let Ok(text) = std::env::var(INJECT_CRASH_VAR) else {
        return Ok(None);
    };
    let parsed = text
        .split_once(':')
        .and_then(|(w, n)| Some((w.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some(x) => {
            tracing::warn!(
                "{INJECT_CRASH_VAR}={text}: worker {} will crash after {} steps",
                x.0,
                x.1
            );
            Ok(Some(x))
        }
        None => bail!("{INJECT_CRASH_VAR}={text:?}: expected WORKER:STEPS, e.g. 1:20"),
    }
}

fn now_millis() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

/// A new network and optimiser for `cfg`.
pub fn fresh_model(
    cfg: &TrainConfig,
    obs_len: usize,
    dev: &burn::tensor::Device,
) -> (ActorCritic, ModuleOptimizer) {
    let mut rng = rng_for(cfg.seed, RNG_INIT, 0);
    let model = ActorCritic::new(cfg.model_kind(), &cfg.model, obs_len, &mut rng, dev);
    let optim = AdamConfig::new()
        .with_epsilon(cfg.ppo.adam_eps as f32)
        .init();
    (model, optim)
}

/// Observation elements per agent of a config.
pub fn obs_len(cfg: &TrainConfig) -> usize {
    cfg.env.obs_layout().shape.iter().product()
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
    let dev = cfg.device.train_device()?;
    let idev = dev.clone().inner();
    let obs_len = obs_len(cfg);
    let (mut model, mut optim) = fresh_model(cfg, obs_len, &dev);
    let mut env = make_env(cfg, env_seeds(cfg.seed, cfg.rollout.n_envs))?;
    let mut collector = Collector::start(env.as_mut())?;
    let streams = collector.n_envs * collector.n_agents;
    let n_envs = collector.n_envs as u64;

    let (mut state, mut log, mut actions) = if req.resume {
        let (dir, m, o, state) =
            crate::resume_fallback::load_newest_intact(&req.run_dir, model, optim)?;
        model = m;
        optim = o;
        let recorded = ActionLog::read(&req.run_dir, streams, state.batch_steps)?;
        collector
            .replay(env.as_mut(), &recorded, &state.restarts)
            .context("replaying to the checkpoint")?;
        let log = RunLog::resume(
            &req.run_dir,
            state.log_offsets,
            state.episode_rows.clone(),
            state.clip_curve.clone(),
        )?;
        let actions = ActionLog::open(&req.run_dir, streams, Some(state.batch_steps))?;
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
        let state = TrainState {
            update: 0,
            episodes: 0,
            env_steps: 0,
            batch_steps: 0,
            value_norm,
            log_offsets: Default::default(),
            episode_rows: Vec::new(),
            clip_curve: Vec::new(),
            wall_time_s: 0.0,
            restarts: Vec::new(),
            worker_crashes: 0,
            worker_timeouts: 0,
        };
        (
            state,
            RunLog::create(&req.run_dir)?,
            ActionLog::open(&req.run_dir, streams, None)?,
        )
    };
    let wall_before = state.wall_time_s;
    let target = cfg.episodes;
    let bar = progress_bar(req.quiet, target, state.episodes);
    let mut timing = RunTiming::default();
    // The state as of the last update boundary: what a checkpoint saves.
    let mut boundary = snapshot(&state, &log, wall_before + started.elapsed().as_secs_f64());
    let mut outcome = Outcome::Completed;

    while state.episodes < target {
        let t_rollout = Instant::now();
        let steps_before = state.env_steps;
        let lost_before = env.workers_lost();
        let mut rng = rng_for(cfg.seed, RNG_ROLLOUT, state.update);
        let mut on_step =
            |step: &super::rollout::StepOutcome, taken: &[u8]| -> anyhow::Result<bool> {
                actions.push(taken)?;
                state
                    .restarts
                    .extend(step.restarts.iter().map(|r| (state.batch_steps, *r)));
                state.batch_steps += 1;
                state.env_steps += n_envs;
                for ep in &step.episodes {
                    if state.episodes >= target {
                        break;
                    }
                    state.episodes += 1;
                    log.episode(EpisodeRow {
                        episode: state.episodes,
                        env_steps: state.env_steps,
                        length: ep.length,
                        ret: ep.ret,
                        success: ep.success,
                    })?;
                    bar.inc(1);
                }
                if step.interrupted > 0 {
                    tracing::warn!(
                        "{} episodes cut short by a lost worker (not counted)",
                        step.interrupted
                    );
                }
                Ok(state.episodes < target && !interrupted())
            };
        let collected = collector.collect(
            env.as_mut(),
            &model,
            &state.value_norm,
            cfg.rollout.steps,
            cfg.rollout.double_buffer,
            &mut rng,
            &idev,
            &mut timing.collect,
            &mut on_step,
        );
        let (buf, stopped) = match collected {
            Ok(x) => x,
            Err(e) => {
                // The environments failed for good (a worker replaced too
                // often): keep the updates done before giving up.
                log.flush()?;
                actions.flush()?;
                let saved = checkpoint::save(&req.run_dir, &model, &optim, &boundary)?;
                bar.abandon();
                return Err(e.context(format!(
                    "training stopped; updates up to {} are saved in {}; continue with --resume {}",
                    boundary.update,
                    saved.display(),
                    req.run_dir.display()
                )));
            }
        };
        let lost_after = env.workers_lost();
        let crashes = lost_after.0 - lost_before.0;
        let timeouts = lost_after.1 - lost_before.1;
        state.worker_crashes += crashes;
        state.worker_timeouts += timeouts;
        if stopped {
            if interrupted() {
                outcome = Outcome::Interrupted;
            }
            break;
        }

        let t_gae = Instant::now();
        let values: Vec<f32> = buf
            .values_norm
            .iter()
            .map(|&v| state.value_norm.denormalize(v))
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
            cfg.ppo.gamma,
            cfg.ppo.gae_lambda,
        );
        if cfg.ppo.value_norm {
            state.value_norm.update(&returns);
        }
        let targets: Vec<f32> = returns
            .iter()
            .map(|&r| state.value_norm.normalize(r))
            .collect();
        timing.gae_s += t_gae.elapsed().as_secs_f64();

        let obs_rows = &buf.obs;
        let obs_fn = |i: usize, out: &mut Vec<f32>| obs_rows.row_into(i, obs_len, out);
        let batch = Batch {
            obs: &obs_fn,
            obs_len,
            actions: &buf.actions,
            logp: &buf.logp,
            adv: &adv,
            values: &buf.values_norm,
            targets: &targets,
        };
        let last_good = (model.clone(), optim.clone());
        let mut rng = rng_for(cfg.seed, RNG_UPDATE, state.update);
        let t_update = Instant::now();
        let result = update(
            model,
            &mut optim,
            &batch,
            req.objective,
            &cfg.ppo,
            &dev,
            &mut rng,
            state.update + 1,
            &mut timing.update,
        );
        let (new_model, stats) = match result {
            Ok(x) => x,
            Err(e) => {
                let (good_model, good_optim) = last_good;
                if e.downcast_ref::<NonFinite>().is_some() {
                    log.flush()?;
                    actions.flush()?;
                    let saved =
                        checkpoint::save(&req.run_dir, &good_model, &good_optim, &boundary)?;
                    bar.abandon();
                    return Err(e.context(format!(
                        "training stopped; the last good state (update {}) is saved in {}",
                        boundary.update,
                        saved.display()
                    )));
                }
                return Err(e);
            }
        };
        model = new_model;
        let update_time_s = t_update.elapsed().as_secs_f64();
        state.update += 1;
        let steps = state.env_steps - steps_before;
        log.update(&UpdateRow {
            update: state.update,
            episodes: state.episodes,
            env_steps: state.env_steps,
            stats,
            env_steps_per_s: steps as f64 / t_rollout.elapsed().as_secs_f64().max(1e-9),
            update_time_s,
            worker_crashes: crashes,
            worker_timeouts: timeouts,
        })?;
        let recent = runlog::means(&log.episodes[log.episodes.len().saturating_sub(100)..]);
        bar.set_message(format!(
            "success(100) {:.2}  return(100) {:.1}  {:.0} steps/s",
            recent.success_rate,
            recent.return_mean,
            steps as f64 / t_rollout.elapsed().as_secs_f64().max(1e-9)
        ));
        boundary = snapshot(&state, &log, wall_before + started.elapsed().as_secs_f64());
        if cfg.checkpoint_every > 0 && state.update % cfg.checkpoint_every == 0 {
            log.flush()?;
            actions.flush()?;
            checkpoint::save(&req.run_dir, &model, &optim, &boundary)?;
            if req.quiet {
                tracing::info!(
                    "update {}: {} / {} episodes, success(100) {:.2}, return(100) {:.1}",
                    state.update,
                    state.episodes,
                    target,
                    recent.success_rate,
                    recent.return_mean
                );
            }
        }
        if interrupted() {
            outcome = Outcome::Interrupted;
            break;
        }
        if req.max_updates.is_some_and(|m| state.update >= m) {
            break;
        }
    }
    log.flush()?;
    actions.flush()?;
    timing.total_s = started.elapsed().as_secs_f64();
    match outcome {
        Outcome::Interrupted => {
            let saved = checkpoint::save(&req.run_dir, &model, &optim, &boundary)?;
            bar.abandon();
            tracing::info!(
                "interrupted: saved update {} to {}; continue with --resume {}",
                boundary.update,
                saved.display(),
                req.run_dir.display()
            );
            Ok(TrainResult {
                outcome,
                state: boundary,
                timing,
            })
        }
        Outcome::Completed => {
            state.log_offsets = log.offsets();
            state.episode_rows = log.episodes.clone();
            state.clip_curve = log.clip_curve.clone();
            state.wall_time_s = wall_before + timing.total_s;
            // The final checkpoint is the last update boundary too (its model
            // is the final one): `--resume --set episodes=N` then continues
            // exactly as a run to N episodes would have.
            boundary.wall_time_s = state.wall_time_s;
            checkpoint::save(&req.run_dir, &model, &optim, &boundary)?;
            bar.finish();
            if req.finish_files {
                let title = format!(
                    "{} (seed {}, {} pistons)",
                    req.info.name, cfg.seed, cfg.env.n_pistons
                );
                runlog::draw_curves(&req.run_dir, &title, &log.episodes, &log.clip_curve)?;
                runlog::write_summary(
                    &req.run_dir,
                    &SummaryObjective {
                        name: &req.info.name,
                        version: &req.info.version,
                        path: &req.info.path,
                        sha256: &req.info.sha256,
                        params: &req.info.params,
                    },
                    cfg.seed,
                    cfg.env.n_pistons,
                    &log.episodes,
                    state.env_steps,
                    state.wall_time_s,
                    (state.worker_crashes, state.worker_timeouts),
                )?;
            }
            Ok(TrainResult {
                outcome,
                state,
                timing,
            })
        }
    }
}

fn snapshot(state: &TrainState, log: &RunLog, wall_time_s: f64) -> TrainState {
    TrainState {
        log_offsets: log.offsets(),
        episode_rows: log.episodes.clone(),
        clip_curve: log.clip_curve.clone(),
        wall_time_s,
        ..state.clone()
    }
}

fn progress_bar(quiet: bool, target: u64, done: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(target);
    let style =
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_position(done);
    bar
}

/// `runs/<date>-<time>-<objective>/` (UTC).
pub fn default_run_dir(objective_name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    let name: String = objective_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Path::new("runs").join(format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}-{name}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

/// Days since 1970-01-01 to (year, month, day) (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// The git commit of the working directory, if `git rev-parse HEAD` works.
pub fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// The resolved `config.toml`: the training settings, then `[objective]`
/// and `[cliplab]`.
pub fn resolved_config_toml(
    cfg: &TrainConfig,
    info: &ObjectiveInfo,
    preset: &str,
) -> anyhow::Result<String> {
    let mut table = toml::Table::try_from(cfg).context("serialising the config")?;
    let mut obj = toml::Table::new();
    obj.insert("path".into(), info.path.clone().into());
    obj.insert("name".into(), info.name.clone().into());
    obj.insert("version".into(), info.version.clone().into());
    obj.insert("sha256".into(), info.sha256.clone().into());
    let params: toml::Table = info
        .params
        .iter()
        .map(|(n, v)| (n.clone(), toml::Value::Float(*v)))
        .collect();
    obj.insert("params".into(), toml::Value::Table(params));
    table.insert("objective".into(), toml::Value::Table(obj));
    let mut meta = toml::Table::new();
    meta.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    if let Some(commit) = git_commit() {
        meta.insert("git_commit".into(), commit.into());
    }
    meta.insert("preset".into(), preset.into());
    table.insert("cliplab".into(), toml::Value::Table(meta));
    let body = toml::to_string(&table).map_err(|e| anyhow!("serialising config.toml: {e}"))?;
    Ok(format!(
        "# cliplab training run: the resolved configuration (reusable with --config)\n{body}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_801), (2026, 12, 14));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn rng_streams_differ_by_purpose_and_index() {
        use rand::Rng;
        let a: u64 = rng_for(0, RNG_ROLLOUT, 0).random();
        let b: u64 = rng_for(0, RNG_ROLLOUT, 1).random();
        let c: u64 = rng_for(0, RNG_UPDATE, 0).random();
        let d: u64 = rng_for(0, RNG_ROLLOUT, 0).random();
        assert!(a != b && a != c);
        assert_eq!(a, d);
    }
}
