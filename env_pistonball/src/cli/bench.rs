//! `env-pistonball bench`: environment steps per second on one core, random policy.

use std::time::{Duration, Instant};

use clap::Args;
use env_pistonball::batch::{BatchEnv, OwnedBuffers};
use env_pistonball::config::ObsMode;
use env_pistonball::policy::{Policy, PolicyKind};
use serde::Serialize;

use super::ConfigArgs;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Seconds of stepping per measurement.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Measurements per (mode, n_pistons); the median is reported.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Environments in the batch (stepped on this one thread).
    #[arg(long, default_value_t = 4)]
    envs: usize,
    /// Modes to measure (default: all four).
    #[arg(long, value_delimiter = ',', default_values = ["vector", "local", "pixels", "pixels64"])]
    modes: Vec<String>,
    /// Piston counts to measure (default 15,20; `--n-pistons N` alone measures N).
    #[arg(long = "pistons", value_delimiter = ',')]
    pistons: Option<Vec<usize>>,
    #[arg(long)]
    json: bool,
    /// The rest of the config; obs_mode comes from --modes, so `--set obs_mode` is refused.
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Serialize)]
struct BenchResult {
    mode: &'static str,
    n_pistons: usize,
    env_steps_per_s: f64,
    /// Every measurement, for the spread.
    samples: Vec<f64>,
    n_envs: usize,
}

#[derive(Serialize)]
struct BenchReport {
    results: Vec<BenchResult>,
}

fn parse_mode(s: &str) -> anyhow::Result<ObsMode> {
    ObsMode::parse(s).ok_or_else(|| {
        anyhow::anyhow!("--modes: unknown mode `{s}`; use vector, local, pixels, pixels64")
    })
}

/// Env steps per second of one batch stepped for about `seconds`.
fn measure(batch: &mut BatchEnv, seconds: f64) -> f64 {
    let mut buffers = OwnedBuffers::for_batch(batch);
    let mut finished = Vec::new();
    let n = batch.n_agents();
    let mut policy = Policy::new(PolicyKind::Random, 7);
    let mut actions = vec![0.0f32; batch.n_envs() * n];
    batch.reset(buffers.view());
    let budget = Duration::from_secs_f64(seconds);
    let start = Instant::now();
    let mut steps = 0usize;
    while start.elapsed() < budget {
        for env in 0..batch.n_envs() {
            policy.act(batch.game(env), &mut actions[env * n..(env + 1) * n]);
        }
        batch.step(&actions, buffers.view(), &mut finished);
        finished.clear();
        steps += batch.n_envs();
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if !(args.seconds > 0.0 && args.seconds.is_finite()) {
        anyhow::bail!("--seconds {}: give a positive number", args.seconds);
    }
    if args.repeats == 0 || args.envs == 0 {
        anyhow::bail!("--repeats and --envs must be at least 1");
    }
    // Piston counts: --pistons, or the single count of --n-pistons; not both (one would
    // silently win).
    let pistons = match (&args.pistons, args.config.n_pistons) {
        (Some(_), Some(_)) => anyhow::bail!(
            "--pistons and --n-pistons both given: use --pistons for a list, --n-pistons for one count"
        ),
        (Some(list), None) => list.clone(),
        (None, Some(n)) => vec![n],
        (None, None) => vec![15, 20],
    };
    if args
        .config
        .set
        .iter()
        .any(|s| s.split('=').next().map(str::trim) == Some("obs_mode"))
    {
        anyhow::bail!(
            "--set obs_mode: bench measures the modes given by --modes; use --modes instead"
        );
    }
    let base = args.config.build()?;
    let mut results = Vec::new();
    for mode in &args.modes {
        let mode = parse_mode(mode)?;
        for &n in &pistons {
            let mut config = base.clone();
            config.obs_mode = mode;
            config.set("n_pistons", &n.to_string())?;
            let seeds: Vec<u64> = (0..args.envs as u64).collect();
            let mut batch = BatchEnv::new(&config, &seeds)?;
            let mut samples: Vec<f64> = (0..args.repeats)
                .map(|_| measure(&mut batch, args.seconds))
                .collect();
            let unsorted = samples.clone();
            samples.sort_by(f64::total_cmp);
            let median = samples[samples.len() / 2];
            if !args.json {
                println!(
                    "{:9} n_pistons {:2}: {:9.0} env steps/s (median of {}; samples {:?})",
                    mode.name(),
                    n,
                    median,
                    unsorted.len(),
                    unsorted.iter().map(|s| s.round()).collect::<Vec<_>>()
                );
            }
            results.push(BenchResult {
                mode: mode.name(),
                n_pistons: n,
                env_steps_per_s: median,
                samples: unsorted,
                n_envs: args.envs,
            });
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&BenchReport { results })?);
    }
    Ok(())
}
