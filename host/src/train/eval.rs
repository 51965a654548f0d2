//! `host eval RUN`: runs a trained policy (sampled or greedy) for N
//! episodes in-process and prints length, return and success with 95%
//! confidence intervals.

use std::path::PathBuf;
use std::process::ExitCode;

use abi::stats::{mean_ci95, wilson95};
use anyhow::{Context, bail};
use burn::module::Module;

use super::action::ActionHead;
use super::checkpoint;
use super::config::TrainConfig;
use super::rollout::{ObsRows, infer};
use super::setup::{RNG_ROLLOUT, env_seeds, fresh_paths, obs_len, rng_for};
use crate::pool::local::LocalVecEnv;
use crate::rundir::summary::MetricsDigest;
use crate::rundir::{self, config_file};
use crate::vecenv::VecEnv;

#[derive(clap::Args, Debug, Clone)]
#[command(after_help = "Examples:\n  \
    host eval runs/20261214-101500-alr\n  \
    host eval runs/20261214-101500-alr --greedy --episodes 200 --record alr.gif\n  \
    host eval runs/20261214-101500-mp2 --path all")]
pub struct EvalArgs {
    /// A run directory written by `host train`.
    pub run: PathBuf,
    /// Episodes to evaluate.
    #[arg(long, default_value_t = 100)]
    pub episodes: u64,
    /// Take the most likely action instead of sampling.
    #[arg(long)]
    pub greedy: bool,
    /// Seed of the evaluation environments (distinct from training's by default).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Write an animated GIF of the first evaluated episode.
    #[arg(long, value_name = "OUT.gif")]
    pub record: Option<PathBuf>,
    /// Parallel environments.
    #[arg(long, default_value_t = 8)]
    pub n_envs: usize,
    /// MP-MAPPO: the policy path to evaluate, a number or `all` (every
    /// path on the same episodes, one table row each). Default: the path
    /// the run would have collected with next, its current pick.
    #[arg(long, value_parser = parse_path_choice)]
    pub path: Option<PathChoice>,
}

/// Which policy paths `host eval` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathChoice {
    One(usize),
    All,
}

fn parse_path_choice(text: &str) -> Result<PathChoice, String> {
    if text == "all" {
        return Ok(PathChoice::All);
    }
    text.parse()
        .map(PathChoice::One)
        .map_err(|_| format!("{text:?} is not a path: give a path number (0, 1, ...) or `all`"))
}

/// What an evaluation measured.
struct Figures {
    lengths: Vec<f64>,
    returns: Vec<f64>,
    successes: usize,
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut cfg = config_file::read(&args.run, TrainConfig::from_toml)?.config;
    cfg.announce()?;
    if args.record.is_some() && cfg.worker.is_some() {
        bail!(
            "--record draws Pistonball's frames; a [worker] environment has no renderer in the \
             host: evaluate without --record"
        );
    }
    if let Some(gif) = &args.record {
        // As `--out` does: the folder is made, before any evaluation time
        // is spent, so a path that cannot be written fails at once.
        if let Some(folder) = gif.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(folder).with_context(|| {
                format!(
                    "--record {}: cannot create the folder {}",
                    gif.display(),
                    folder.display()
                )
            })?;
        }
    }
    let dev = cfg.device.train_device()?;
    let dir = rundir::checkpoint::latest(&args.run)?;
    let (paths, state) = checkpoint::load(&dir, fresh_paths(&cfg, obs_len(&cfg), &dev))?;
    let current = state.mp.as_ref().map_or(0, |mp| mp.picker.current);
    let chosen: Vec<usize> = match args.path.unwrap_or(PathChoice::One(current)) {
        PathChoice::All => (0..paths.len()).collect(),
        PathChoice::One(k) if k < paths.len() => vec![k],
        PathChoice::One(k) => bail!(
            "--path {k}: the run has {} policy paths (0..={}), or give --path all",
            paths.len(),
            paths.len() - 1
        ),
    };
    if cfg.mp.paths > 1 && chosen.len() == 1 {
        eprintln!(
            "evaluating policy path {} of {} (current pick: {current})",
            chosen[0], cfg.mp.paths
        );
    }
    let mut results = Vec::new();
    for (k, path) in paths.into_iter().enumerate() {
        if !chosen.contains(&k) {
            continue;
        }
        let model = path.model.valid();
        results.push((k, evaluate(&model, &cfg, &args)?));
        if let Some(gif) = args.record.as_ref().filter(|_| results.len() == 1) {
            let frames = record_episode(
                &model,
                &cfg,
                args.seed,
                args.greedy,
                &dev.clone().inner(),
                gif,
            )?;
            println!(
                "wrote {} ({frames} frames of one episode at 20 fps, path {k})",
                gif.display()
            );
        }
    }
    // The run's own episode count, to say why the checkpoint may be behind it.
    let run_episodes = MetricsDigest::of_run(&args.run).ok().map(|m| m.episodes);
    println!(
        "{} after {} training episodes (update {}, checkpoint {}), {} evaluation episodes, {} policy, seed {}:",
        args.run.display(),
        state.episodes,
        state.update,
        dir.strip_prefix(&args.run).unwrap_or(&dir).display(),
        results[0].1.lengths.len(),
        if args.greedy { "greedy" } else { "sampled" },
        args.seed
    );
    if let Some(note) = behind_the_run(
        state.episodes,
        state.update,
        run_episodes,
        cfg.checkpoint_every,
    ) {
        println!("{note}");
    }
    match results.as_slice() {
        [(_, one)] if args.path != Some(PathChoice::All) => print_figures(one),
        all => print_path_table(all, current),
    }
    Ok(ExitCode::SUCCESS)
}

/// Why the evaluated checkpoint holds fewer episodes than the run logged
/// (`None` when it holds them all, or the run's count is unknown): a
/// checkpoint is the policy at an update boundary, and no update learned
/// from the episodes after the last saved one.
pub fn behind_the_run(
    checkpoint_episodes: u64,
    update: u64,
    run_episodes: Option<u64>,
    checkpoint_every: u64,
) -> Option<String> {
    let run = run_episodes.filter(|&n| n > checkpoint_episodes)?;
    Some(format!(
        "(the latest checkpoint: the run logged {run} episodes, {} more than the \
         {checkpoint_episodes} that had ended by update {update}; a checkpoint is saved every \
         {checkpoint_every} updates (checkpoint_every) and after the last update, and no update \
         learned from the later episodes: the run is still training, or they ended in a final \
         rollout cut short at the episode target)",
        run - checkpoint_episodes
    ))
}

/// Pistonball in-process; a `[worker]` environment in its worker processes.
fn evaluation_envs(
    cfg: &super::config::TrainConfig,
    seeds: &[u64],
) -> anyhow::Result<Box<dyn VecEnv>> {
    if cfg.worker.is_none() {
        return Ok(Box::new(LocalVecEnv::new(&cfg.env, seeds)?));
    }
    let mut pool_cfg = super::setup::pool_config(cfg, seeds.to_vec())?;
    pool_cfg.n_workers = pool_cfg.n_workers.min(seeds.len());
    Ok(Box::new(crate::pool::Pool::start(pool_cfg)?))
}

/// Runs `model` for `args.episodes` episodes on environments seeded from
/// `args.seed` (the same episodes for every model).
fn evaluate(
    model: &super::model::ActorCritic,
    cfg: &super::config::TrainConfig,
    args: &EvalArgs,
) -> anyhow::Result<Figures> {
    let idev = cfg.device.train_device()?.inner();
    let n_envs = args.n_envs.clamp(1, args.episodes as usize);
    // Each environment contributes a fixed quota of episodes, so short
    // (successful) episodes are not over-represented by finishing first.
    let quota: Vec<u64> = (0..n_envs as u64)
        .map(|i| args.episodes / n_envs as u64 + u64::from(i < args.episodes % n_envs as u64))
        .collect();
    let mut env = evaluation_envs(cfg, &env_seeds(args.seed, n_envs))
        .context("building the evaluation environments")?;
    let spec = env.spec().clone();
    let len = spec.obs_len();
    let mut obs = ObsRows::new(spec.obs_dtype);
    {
        let view = env.reset()?;
        for c in &view.chunks {
            obs.push_bytes(c.obs);
        }
    }
    let mut done = vec![0u64; n_envs];
    let mut figures = Figures {
        lengths: Vec::new(),
        returns: Vec::new(),
        successes: 0,
    };
    let mut rng = rng_for(args.seed, RNG_ROLLOUT, u64::MAX);
    let head = ActionHead::of(model.log_std(), &cfg.action_space())?;
    let k = head.outputs();
    let mut actions = Vec::new();
    while done.iter().zip(&quota).any(|(d, q)| d < q) {
        let (outputs, _) = infer(model, &obs, len, &idev)?;
        actions.clear();
        for row in outputs.chunks_exact(k) {
            head.choose(row, args.greedy, &mut rng, &mut actions, None);
        }
        let view = env.step(&actions)?;
        for ep in &view.episodes {
            if ep.interrupted || done[ep.env] >= quota[ep.env] {
                continue;
            }
            done[ep.env] += 1;
            figures.lengths.push(f64::from(ep.length));
            figures.returns.push(f64::from(ep.ret));
            figures.successes += usize::from(ep.success);
        }
        obs.clear();
        for c in &view.chunks {
            obs.push_bytes(c.obs);
        }
    }
    Ok(figures)
}

fn print_figures(f: &Figures) {
    let (lm, llo, lhi) = mean_ci95(&f.lengths);
    let (rm, rlo, rhi) = mean_ci95(&f.returns);
    let (sm, slo, shi) = wilson95(f.successes, f.lengths.len());
    println!("  length   {lm:8.2}  95% CI [{llo:.2}, {lhi:.2}]");
    println!("  return   {rm:8.2}  95% CI [{rlo:.2}, {rhi:.2}]");
    println!("  success  {sm:8.3}  95% CI [{slo:.3}, {shi:.3}] (Wilson)");
}

/// One row per policy path, the current pick marked.
fn print_path_table(results: &[(usize, Figures)], current: usize) {
    println!("| path | length (95% CI) | return (95% CI) | success (95% CI, Wilson) |");
    println!("|---|---|---|---|");
    for (k, f) in results {
        let (lm, llo, lhi) = mean_ci95(&f.lengths);
        let (rm, rlo, rhi) = mean_ci95(&f.returns);
        let (sm, slo, shi) = wilson95(f.successes, f.lengths.len());
        let mark = if *k == current { " (current pick)" } else { "" };
        println!(
            "| {k}{mark} | {lm:.2} [{llo:.2}, {lhi:.2}] | {rm:.2} [{rlo:.2}, {rhi:.2}] | {sm:.3} [{slo:.3}, {shi:.3}] |"
        );
    }
}

/// Plays one episode of a single environment (seeded `seed`) with the
/// policy and writes every frame, from the reset to the last step before
/// the episode ends, to an animated GIF. Returns the frame count.
fn record_episode(
    model: &super::model::ActorCritic,
    cfg: &super::config::TrainConfig,
    seed: u64,
    greedy: bool,
    dev: &burn::tensor::Device,
    path: &std::path::Path,
) -> anyhow::Result<usize> {
    use env_pistonball::batch::{BatchEnv, OwnedBuffers};
    use env_pistonball::render::{FRAME_HEIGHT, Frame, GifRecorder};
    let mut batch =
        BatchEnv::new(&cfg.env, &[seed]).context("building the recording environment")?;
    let mut bufs = OwnedBuffers::for_batch(&batch);
    batch.reset(bufs.view());
    let n = cfg.env.n_pistons;
    let mut frame = Frame::new(n);
    frame.draw_reset(&batch.game(0).frame_view());
    let mut gif =
        GifRecorder::new(Frame::width_for(n), FRAME_HEIGHT).context("starting the GIF")?;
    gif.push(&frame).context("encoding a GIF frame")?;
    let dtype = crate::pool::env_spec(&cfg.env, 1)?.obs_dtype;
    let len = obs_len(cfg);
    let mut rng = rng_for(seed, RNG_ROLLOUT, u64::MAX - 1);
    let mut finished = Vec::new();
    let head = ActionHead::of(model.log_std(), &cfg.action_space())?;
    let k = head.outputs();
    let mut actions = Vec::with_capacity(n);
    for _ in 0..cfg.env.max_cycles {
        let mut obs = ObsRows::new(dtype);
        obs.push_bytes(&bufs.obs);
        let (outputs, _) = infer(model, &obs, len, dev)?;
        actions.clear();
        for row in outputs.chunks_exact(k) {
            head.choose(row, greedy, &mut rng, &mut actions, None);
        }
        finished.clear();
        batch.step(&actions, bufs.view(), &mut finished);
        if !finished.is_empty() {
            // The game has already reset for the next episode.
            break;
        }
        frame.draw(&batch.game(0).frame_view());
        gif.push(&frame).context("encoding a GIF frame")?;
    }
    let frames = gif.len();
    gif.finish(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::behind_the_run;

    #[test]
    fn a_checkpoint_behind_the_run_says_why_and_by_how_much() {
        let note = behind_the_run(139, 15, Some(150), 20).expect("11 episodes behind");
        assert!(
            note.contains("logged 150 episodes, 11 more than the 139"),
            "{note}"
        );
        assert!(note.contains("by update 15"), "{note}");
        assert!(note.contains("every 20 updates"), "{note}");
    }

    #[test]
    fn a_checkpoint_at_the_run_end_or_of_an_unknown_run_needs_no_note() {
        assert_eq!(behind_the_run(150, 16, Some(150), 20), None);
        assert_eq!(behind_the_run(139, 15, None, 20), None);
    }
}
