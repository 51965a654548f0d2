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

use crate::train::config::{Preset, split_assignments};
use crate::train::device;
use crate::train::plugin::PluginObjective;
use crate::train::trainer::{self, TrainRequest};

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

fn measure(
    preset: Preset,
    updates: u64,
    sets: &[(String, String)],
    plugin: &PluginObjective,
) -> anyhow::Result<Measurement> {
    let mut cfg = preset.config();
    cfg.episodes = u64::MAX / 2;
    cfg.checkpoint_every = 0;
    cfg.set_many(sets).context("--set")?;
    let dir = std::env::temp_dir().join(format!("cliplab-bench-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).context("creating a scratch run directory")?;
    let result = trainer::train(TrainRequest {
        config: cfg.clone(),
        objective: plugin,
        info: plugin.info(),
        run_dir: dir.clone(),
        quiet: true,
        resume: false,
        finish_files: false,
        max_updates: Some(updates),
    });
    let _ = std::fs::remove_dir_all(&dir);
    let result = result?;
    let t = result.timing;
    let total = t.total_s.max(1e-9);
    let known = t.collect.env_s
        + t.collect.inference_s
        + t.update.objective_s
        + t.update.backward_s
        + t.update.forward_s
        + t.update.optimizer_s;
    Ok(Measurement {
        device: cfg.device.name(),
        env_steps: result.state.env_steps,
        samples: result.state.env_steps * cfg.env.n_pistons as u64,
        seconds: total,
        env_steps_per_s: result.state.env_steps as f64 / total,
        env_share: t.collect.env_s / total,
        inference_share: t.collect.inference_s / total,
        objective_share: t.update.objective_s / total,
        backward_share: t.update.backward_s / total,
        update_forward_share: t.update.forward_s / total,
        optimizer_share: t.update.optimizer_s / total,
        other_share: (total - known).max(0.0) / total,
    })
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
    let mut report = Vec::new();
    for preset in presets {
        let (updates, repeats) = match preset {
            Preset::Cpu | Preset::PaperMlp => {
                (args.updates.unwrap_or(10), args.repeats.unwrap_or(3))
            }
            Preset::Paper => (args.updates.unwrap_or(1), args.repeats.unwrap_or(1)),
        };
        let mut runs = Vec::new();
        for _ in 0..repeats.max(1) {
            runs.push(measure(preset, updates.max(1), &sets, &plugin)?);
        }
        runs.sort_by(|a, b| a.env_steps_per_s.total_cmp(&b.env_steps_per_s));
        let median = runs[runs.len() / 2];
        if !args.json {
            println!(
                "{:6} {:>9.2} env steps/s on {} (median of {}, {} updates each, {} env steps in {:.1} s)",
                preset.name(),
                median.env_steps_per_s,
                median.device,
                runs.len(),
                updates,
                median.env_steps,
                median.seconds
            );
            println!(
                "       env {:.1}%  inference {:.1}%  plugin {:.2}%  backward {:.1}%  update forward {:.1}%  optimiser {:.1}%  other {:.1}%",
                100.0 * median.env_share,
                100.0 * median.inference_share,
                100.0 * median.objective_share,
                100.0 * median.backward_share,
                100.0 * median.update_forward_share,
                100.0 * median.optimizer_share,
                100.0 * median.other_share
            );
        }
        report.push(serde_json::json!({
            "preset": preset.name(),
            "updates": updates,
            "repeats": runs.len(),
            "device": median.device,
            "median": median,
            "runs": runs,
        }));
    }
    if args.json {
        println!("{}", serde_json::json!({ "results": report }));
    }
    Ok(ExitCode::SUCCESS)
}
