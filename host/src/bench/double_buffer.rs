//! `host bench double-buffer`: does double buffering speed up rollout
//! collection on this machine?
//!
//! Rollout collection is a loop of inference (the network chooses every
//! agent's action) and stepping (the workers move the environments). In lock
//! step the host waits while the workers step and the workers wait while the
//! host infers. Double buffering splits the workers into two groups: the
//! host chooses group B's actions while group A steps, and A's while B steps
//! (`VecEnv::begin_step` / `finish_step`). Same work, more overlap; it
//! helps only if there are idle cores to overlap on.
//!
//! Both variants are the trainer's own collection (`rollout::Collector`,
//! `rollout.double_buffer` off and on) on a real pool, alternating (lock
//! step, double buffered, lock step, ...) on the same workers; the medians
//! of env steps/s and their ratio are reported.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use burn::tensor::Device;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::pool::{Pool, PoolConfig};
use crate::train::config::{Preset, TrainConfig, split_assignments};
use crate::train::device;
use crate::train::model::ActorCritic;
use crate::train::returns::ValueNorm;
use crate::train::rollout::{CollectArgs, CollectTiming, Collector};
use abi::stats::median;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Presets whose network and observations to use (default: cpu and paper).
    #[arg(long, value_enum)]
    pub preset: Vec<Preset>,
    /// Environments (default: the preset's, at least 2).
    #[arg(long)]
    pub n_envs: Option<usize>,
    /// Worker processes, split into two groups (default: 2).
    #[arg(long, default_value_t = 2)]
    pub n_workers: usize,
    /// Rollout steps per measurement (default: 200 for cpu, 20 for paper).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Measurements per variant; medians are reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Threads of the CPU kernels (rayon); 0 = one per core.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Settings applied to every preset, e.g. `--set model.tanh=libm`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Env steps/s of one rollout of `steps` steps.
fn rollout(
    collector: &mut Collector,
    env: &mut Pool,
    // The network and whether the fused learner's forward pass infers.
    (model, fused): (&ActorCritic, bool),
    steps: usize,
    double_buffer: bool,
    rng: &mut Pcg64,
    dev: &Device,
) -> anyhow::Result<f64> {
    let norm = ValueNorm::identity();
    let mut timing = CollectTiming::default();
    let started = Instant::now();
    let args = CollectArgs {
        model,
        fused,
        norm: &norm,
        dev,
        steps,
        until_episode_end: false,
        double_buffer,
        rng,
        timing: &mut timing,
    };
    collector.collect(env, args, &mut |_, _| Ok(true))?;
    Ok((steps * collector.n_envs) as f64 / started.elapsed().as_secs_f64())
}

fn measure(preset: Preset, args: &BenchArgs) -> anyhow::Result<(TrainConfig, f64, f64)> {
    let mut cfg = preset.config();
    let mut sets = split_assignments(&args.set)?;
    let n_envs = args.n_envs.unwrap_or(cfg.rollout.n_envs.max(2));
    sets.push(("rollout.n_envs".into(), n_envs.to_string()));
    sets.push(("rollout.n_workers".into(), args.n_workers.to_string()));
    cfg.set_many(&sets).context("benchmark settings")?;
    let steps = args.steps.unwrap_or(match preset {
        Preset::Cpu | Preset::PaperMlp | Preset::PaperFaithfulMlp => 200,
        Preset::Paper | Preset::PaperFaithful => 20,
    });
    let dev = cfg.device.train_device()?;
    let idev = dev.clone().inner();
    let obs_len = cfg.env.obs_layout().shape.iter().product();
    let mut rng = Pcg64::seed_from_u64(3);
    let space = cfg.action_space();
    let model = ActorCritic::for_actions(
        cfg.model_kind(),
        &cfg.model,
        obs_len,
        &space,
        &mut rng,
        &dev,
    );
    let seeds: Vec<u64> = (0..cfg.rollout.n_envs as u64).collect();
    let run = format!("bench-db-{}-{}", std::process::id(), preset.name());
    let mut pool = Pool::start(PoolConfig::pistonball(
        run,
        &cfg.env,
        seeds,
        cfg.rollout.n_workers,
    )?)?;
    let mut collector = Collector::start(&mut pool, &space)?;
    let mut go = |double: bool, rng: &mut Pcg64| {
        let fused = cfg.fused_inference();
        rollout(
            &mut collector,
            &mut pool,
            (&model, fused),
            steps,
            double,
            rng,
            &idev,
        )
    };
    // One unmeasured rollout of each, then alternate.
    go(false, &mut rng)?;
    go(true, &mut rng)?;
    let (mut lock, mut double) = (Vec::new(), Vec::new());
    for _ in 0..args.repeats {
        lock.push(go(false, &mut rng)?);
        double.push(go(true, &mut rng)?);
    }
    Ok((cfg, median(&lock), median(&double)))
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if args.n_workers < 2 {
        bail!("--n-workers must be at least 2: double buffering needs two groups of workers");
    }
    // SAFETY: nothing else runs yet: no pool, no logger thread, no tensor work.
    unsafe { device::set_threads(args.threads) };
    let presets = if args.preset.is_empty() {
        vec![Preset::Cpu, Preset::Paper]
    } else {
        args.preset.clone()
    };
    println!(
        "host bench double-buffer: {} workers in two groups, {} host kernel thread(s), medians of {} alternating measurements\n",
        args.n_workers,
        if args.threads == 0 {
            "all".to_string()
        } else {
            args.threads.to_string()
        },
        args.repeats
    );
    println!(
        "| preset | observations, network | E | lock step env-steps/s | double buffered env-steps/s | double / lock |"
    );
    println!("|---|---|---|---|---|---|");
    for preset in presets {
        let (cfg, lock, double) = measure(preset, &args)?;
        println!(
            "| {} | {}, {:?} | {} | {:.0} | {:.0} | {:.2} |",
            preset.name(),
            cfg.env.obs_mode.name(),
            cfg.model_kind(),
            cfg.rollout.n_envs,
            lock,
            double,
            double / lock
        );
    }
    Ok(ExitCode::SUCCESS)
}
