//! `host bench train`: training throughput (environment steps per second,
//! learning included) of the presets on this machine, and where the time
//! goes: environment stepping, inference, the plugin's calls, the backward
//! pass, the rest of the update.
//!
//! Each measurement is a real training (the preset's settings, the pool of
//! worker processes unless `--set rollout.backend=local`) stopped after a
//! fixed number of updates; repeats give a median.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use crate::train::config::{Preset, TrainConfig, split_assignments};
use crate::train::device;
use crate::train::group::{GroupResult, train_group};
use crate::train::plugin::PluginObjective;
use crate::train::request::{BenchStop, TrainRequest};
use crate::train::trainer::{self, RunTiming};

#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Presets to measure (default: cpu and paper).
    #[arg(long, value_enum)]
    pub preset: Vec<Preset>,
    /// Updates per measurement (default: 10 for cpu, 1 for paper).
    #[arg(long)]
    pub updates: Option<u64>,
    /// Measurements per preset; the median is reported (default: 3 for cpu, 1 for paper).
    #[arg(long)]
    pub repeats: Option<usize>,
    /// The objective plugin (default: the built ALR plugin).
    #[arg(long, value_name = "PATH")]
    pub objective: Option<PathBuf>,
    /// Settings applied to every preset, e.g. `--set threads=2`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed-group sizes to measure side by side, e.g. `1,4,8,16`: S seeds
    /// trained as one group (`host train --seeds`); 1 is the plain
    /// single-seed trainer. Env steps/s are the group's total. Default: 1.
    #[arg(long, value_delimiter = ',', value_name = "S,...")]
    pub group_sizes: Vec<usize>,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, Debug, serde::Serialize)]
struct Measurement {
    device: &'static str,
    env_steps: u64,
    samples: u64,
    seconds: f64,
    env_steps_per_s: f64,
    env_share: f64,
    inference_share: f64,
    objective_share: f64,
    backward_share: f64,
    update_forward_share: f64,
    optimizer_share: f64,
    other_share: f64,
}

/// The preset's config for a benchmark run of `updates` updates.
fn bench_config(preset: Preset, sets: &[(String, String)]) -> anyhow::Result<TrainConfig> {
    let mut cfg = preset.config();
    cfg.episodes = u64::MAX / 2;
    cfg.checkpoint_every = 0;
    cfg.set_many(sets).context("--set")?;
    Ok(cfg)
}

/// One measurement: the plain trainer for `seeds = 1`, a seed group of
/// `seeds` (seeds 0..S) otherwise.
fn measure(
    preset: Preset,
    updates: u64,
    seeds: usize,
    sets: &[(String, String)],
    plugin: &PluginObjective,
) -> anyhow::Result<Measurement> {
    let cfg = bench_config(preset, sets)?;
    let dir = std::env::temp_dir().join(format!("cliplab-bench-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).context("creating a scratch run directory")?;
    let request = |seed: u64, run_dir: PathBuf| TrainRequest {
        config: TrainConfig {
            seed,
            ..cfg.clone()
        },
        objective: plugin,
        info: plugin.info(),
        run_dir,
        quiet: true,
        resume: false,
        bench: Some(BenchStop {
            max_updates: updates,
        }),
    };
    let result = if seeds <= 1 {
        trainer::train(request(cfg.seed, dir.clone())).map(|r| (r.state.env_steps, r.timing))
    } else {
        let mut reqs = Vec::with_capacity(seeds);
        for s in 0..seeds as u64 {
            let run_dir = dir.join(format!("seed-{s}"));
            std::fs::create_dir_all(&run_dir).context("creating a scratch run directory")?;
            reqs.push(request(s, run_dir));
        }
        group_steps(train_group(reqs))
    };
    let _ = std::fs::remove_dir_all(&dir);
    let (env_steps, t) = result?;
    Ok(shares(&cfg, env_steps, &t))
}

/// A group's total env steps (every seed must have completed).
fn group_steps(result: anyhow::Result<GroupResult>) -> anyhow::Result<(u64, RunTiming)> {
    let group = result?;
    let mut steps = 0;
    for m in group.members {
        steps += m
            .result
            .with_context(|| format!("seed {} of the benchmark group", m.seed))?
            .state
            .env_steps;
    }
    Ok((steps, group.timing))
}

fn shares(cfg: &TrainConfig, env_steps: u64, t: &RunTiming) -> Measurement {
    let total = t.total_s.max(1e-9);
    let known = t.collect.env_s
        + t.collect.inference_s
        + t.update.objective_s
        + t.update.backward_s
        + t.update.forward_s
        + t.update.optimizer_s;
    Measurement {
        device: cfg.device.name(),
        env_steps,
        samples: env_steps * cfg.env.n_pistons as u64,
        seconds: total,
        env_steps_per_s: env_steps as f64 / total,
        env_share: t.collect.env_s / total,
        inference_share: t.collect.inference_s / total,
        objective_share: t.update.objective_s / total,
        backward_share: t.update.backward_s / total,
        update_forward_share: t.update.forward_s / total,
        optimizer_share: t.update.optimizer_s / total,
        other_share: (total - known).max(0.0) / total,
    }
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let presets = if args.preset.is_empty() {
        vec![Preset::Cpu, Preset::Paper]
    } else {
        args.preset.clone()
    };
    let path = match &args.objective {
        Some(p) => p.clone(),
        None => crate::objective::locate::built_plugin("alr")?,
    };
    let plugin = PluginObjective::load(&path, &[])?;
    let sets = split_assignments(&args.set)?;
    if let Some((_, v)) = sets.iter().rev().find(|(k, _)| k == "threads") {
        let threads: usize = v.parse().context("--set threads")?;
        // SAFETY: nothing else runs yet: no pool, no tensor work.
        unsafe { device::set_threads(threads) };
    } else {
        // SAFETY: as above.
        unsafe { device::set_threads(Preset::Cpu.config().threads) };
    }
    let sizes = if args.group_sizes.is_empty() {
        vec![1]
    } else {
        args.group_sizes.clone()
    };
    if sizes.contains(&0) {
        anyhow::bail!("--group-sizes: a group has at least one seed");
    }
    let mut report = Vec::new();
    for preset in presets {
        let (updates, repeats) = match preset {
            Preset::Cpu | Preset::PaperMlp | Preset::PaperFaithfulMlp => {
                (args.updates.unwrap_or(10), args.repeats.unwrap_or(3))
            }
            Preset::Paper | Preset::PaperFaithful => {
                (args.updates.unwrap_or(1), args.repeats.unwrap_or(1))
            }
        };
        // Repeats interleave the sizes, so drift in the machine's load
        // touches every size alike.
        let mut runs: Vec<Vec<Measurement>> = vec![Vec::new(); sizes.len()];
        for _ in 0..repeats.max(1) {
            for (i, &s) in sizes.iter().enumerate() {
                runs[i].push(measure(preset, updates.max(1), s, &sets, &plugin)?);
            }
        }
        let mut base = None;
        for (&s, mut runs) in sizes.iter().zip(runs) {
            runs.sort_by(|a, b| a.env_steps_per_s.total_cmp(&b.env_steps_per_s));
            let median = runs[runs.len() / 2];
            let base_rate = *base.get_or_insert(median.env_steps_per_s);
            if !args.json {
                print_row(preset, s, updates, runs.len(), &median, base_rate);
            }
            report.push(serde_json::json!({
                "preset": preset.name(),
                "seeds": s,
                "updates": updates,
                "repeats": runs.len(),
                "device": median.device,
                "median": median,
                "ratio_to_first_size": median.env_steps_per_s / base_rate,
                "runs": runs,
            }));
        }
    }
    if args.json {
        println!("{}", serde_json::json!({ "results": report }));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_row(
    preset: Preset,
    seeds: usize,
    updates: u64,
    repeats: usize,
    m: &Measurement,
    base: f64,
) {
    println!(
        "{:6} S={:<3} {:>9.2} env steps/s ({:.2}x the first size) on {} (median of {}, {} updates each, {} env steps in {:.1} s)",
        preset.name(),
        seeds,
        m.env_steps_per_s,
        m.env_steps_per_s / base,
        m.device,
        repeats,
        updates,
        m.env_steps,
        m.seconds
    );
    println!(
        "       env {:.1}%  inference {:.1}%  plugin {:.2}%  backward {:.1}%  update forward {:.1}%  optimiser {:.1}%  other {:.1}%",
        100.0 * m.env_share,
        100.0 * m.inference_share,
        100.0 * m.objective_share,
        100.0 * m.backward_share,
        100.0 * m.update_forward_share,
        100.0 * m.optimizer_share,
        100.0 * m.other_share
    );
}
