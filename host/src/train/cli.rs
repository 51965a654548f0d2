//! `host [train]` and `host eval`: argument parsing, setting up the run
//! directory, and reporting.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::config::{Preset, TrainConfig, split_assignment};
use super::plugin::PluginObjective;
use super::trainer::{self, ObjectiveInfo, Outcome, TrainRequest};

#[derive(clap::Args, Debug, Clone, Default)]
pub struct TrainArgs {
    /// The objective plugin, e.g. plugins/libalr.so (required unless --resume).
    #[arg(long, value_name = "PATH")]
    pub objective: Option<PathBuf>,
    /// Starting point for every setting.
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// A TOML file of settings applied on top of the preset (a run's own
    /// config.toml works).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// One setting, e.g. `--set episodes=3 --set env.n_pistons=20 --set ppo.lr=3e-4`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A plugin parameter, e.g. `--param eps=0.05`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// The run directory (default runs/<date>-<time>-<objective>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar; log lines only.
    #[arg(long)]
    pub quiet: bool,
    /// Continue the run in DIR from its latest checkpoint (`--set episodes=N`
    /// may extend it; nothing else may change).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
}

#[derive(clap::Args, Debug, Clone)]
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
}

/// The config a fresh run uses: preset, then --config, then --set, in order.
pub fn resolve_config(args: &TrainArgs) -> anyhow::Result<TrainConfig> {
    let preset = args.preset.unwrap_or(Preset::Cpu);
    let mut cfg = preset.config();
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read --config {}", path.display()))?;
        cfg.apply_toml(&text)
            .with_context(|| format!("in --config {}", path.display()))?;
    }
    let assignments = args
        .set
        .iter()
        .map(|a| split_assignment(a))
        .collect::<anyhow::Result<Vec<_>>>()
        .context("--set")?;
    cfg.set_many(&assignments).context("--set")?;
    Ok(cfg)
}

fn info_of(plugin: &PluginObjective) -> ObjectiveInfo {
    ObjectiveInfo {
        name: plugin.objective.name().to_string(),
        version: plugin.objective.version().to_string(),
        path: plugin.objective.path().display().to_string(),
        sha256: plugin.objective.sha256(),
        params: plugin.named_values(),
    }
}

/// Reads a run's `config.toml`: the settings, the plugin path and its parameter values.
pub fn read_run_config(
    run: &Path,
) -> anyhow::Result<(TrainConfig, PathBuf, Vec<String>, String, String)> {
    let path = run.join("config.toml");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {}: is {} a run directory?",
            path.display(),
            run.display()
        )
    })?;
    let mut cfg = TrainConfig::default();
    cfg.apply_toml(&text)
        .with_context(|| format!("in {}", path.display()))?;
    let table: toml::Table = text
        .parse()
        .with_context(|| format!("in {}", path.display()))?;
    let obj = table
        .get("objective")
        .and_then(|v| v.as_table())
        .with_context(|| format!("{} has no [objective] section", path.display()))?;
    let plugin = obj
        .get("path")
        .and_then(|v| v.as_str())
        .with_context(|| format!("{} has no objective.path", path.display()))?;
    let params = obj
        .get("params")
        .and_then(|v| v.as_table())
        .map(|t| {
            t.iter()
                .filter_map(|(k, v)| v.as_float().map(|f| format!("{k}={f}")))
                .collect()
        })
        .unwrap_or_default();
    let sha = obj
        .get("sha256")
        .and_then(|v| v.as_str())
        .unwrap_or_default()
        .to_string();
    let preset = table
        .get("cliplab")
        .and_then(|v| v.get("preset"))
        .and_then(|v| v.as_str())
        .unwrap_or("cpu")
        .to_string();
    Ok((cfg, PathBuf::from(plugin), params, sha, preset))
}

pub fn run_train(args: TrainArgs) -> anyhow::Result<ExitCode> {
    let (cfg, plugin, run_dir, preset, resume, lock) = if let Some(run) = &args.resume {
        if args.objective.is_some()
            || args.config.is_some()
            || !args.param.is_empty()
            || args.preset.is_some()
        {
            bail!(
                "--resume continues a run with its own config.toml: drop --objective, --config, --param and --preset"
            );
        }
        let (mut cfg, plugin_path, params, sha, preset) = read_run_config(run)?;
        for assignment in &args.set {
            let (key, value) = split_assignment(assignment).context("--set")?;
            if key != "episodes" {
                bail!(
                    "--resume may only change `episodes` (got --set {key}=...): other settings would break reproducibility"
                );
            }
            cfg.set(&key, &value).context("--set")?;
        }
        let lock = crate::lock::DirLock::acquire(
            run,
            "run directory",
            "wait for that run to end (or stop it) before resuming it",
        )?;
        if let crate::run_guard::ResumePlan::AlreadyDone { episodes } =
            crate::run_guard::plan_resume(run, cfg.episodes)?
        {
            println!(
                "{} already finished with {episodes} episodes; nothing to do (give --set episodes=N with N > {episodes} to extend it)",
                run.display()
            );
            return Ok(ExitCode::SUCCESS);
        }
        let plugin = PluginObjective::load(&plugin_path, &params)?;
        if !sha.is_empty() && plugin.objective.sha256() != sha {
            bail!(
                "the plugin {} changed since the run started (sha256 {} now, {sha} then): restore it or start a new run",
                plugin_path.display(),
                plugin.objective.sha256()
            );
        }
        (cfg, plugin, run.clone(), preset, true, Some(lock))
    } else {
        // Everything is checked before anything starts: config, then plugin and parameters.
        let cfg = resolve_config(&args)?;
        let recorded = match &args.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read --config {}", path.display()))?;
                crate::run_guard::recorded_objective(path, &text)?
            }
            None => None,
        };
        let (path, params) = crate::run_guard::objective_for_fresh_run(
            args.config.as_deref(),
            recorded.as_ref(),
            args.objective.as_deref(),
            &args.param,
        )?;
        let plugin = PluginObjective::load(&path, &params)?;
        if let Some(rec) = &recorded
            && !rec.sha256.is_empty()
            && rec.sha256 != plugin.objective.sha256()
        {
            tracing::warn!(
                "{} differs from the plugin the config was recorded with (sha256 {} now, {} then): the run may not reproduce it",
                path.display(),
                plugin.objective.sha256(),
                rec.sha256
            );
        }
        let dir = args
            .out
            .clone()
            .unwrap_or_else(|| trainer::default_run_dir(plugin.objective.name()));
        let preset = args.preset.unwrap_or(Preset::Cpu).name().to_string();
        (cfg, plugin, dir, preset, false, None)
    };
    let info = info_of(&plugin);
    // SAFETY: nothing else runs yet: no workers, no pool, no tensor work.
    unsafe { super::device::set_threads(cfg.threads) };
    // Held until the run ends: one writer per run directory.
    let mut fresh_lock = None;
    if !resume {
        std::fs::create_dir_all(&run_dir)
            .with_context(|| format!("cannot create the run directory {}", run_dir.display()))?;
        fresh_lock = Some(crate::lock::DirLock::acquire(
            &run_dir,
            "run directory",
            "choose another --out, or wait for that run to end",
        )?);
        if run_dir.join(super::runlog::METRICS_JSONL).exists() {
            bail!(
                "{} already holds a run; choose another --out, or continue it with --resume {}",
                run_dir.display(),
                run_dir.display()
            );
        }
        let text = trainer::resolved_config_toml(&cfg, &info, &preset)?;
        std::fs::write(run_dir.join("config.toml"), &text)?;
        if !args.quiet {
            eprintln!("{text}");
        }
        tracing::info!("run directory {}", run_dir.display());
    }
    trainer::install_interrupt_handler();
    let result = trainer::train(TrainRequest {
        config: cfg.clone(),
        objective: &plugin,
        info,
        run_dir: run_dir.clone(),
        quiet: args.quiet,
        resume,
        finish_files: true,
        max_updates: None,
    })
    .map_err(|e| crate::run_guard::full_disk_hint(e, &run_dir))?;
    drop((lock, fresh_lock));
    match result.outcome {
        Outcome::Interrupted => Ok(ExitCode::from(130)),
        Outcome::Completed => {
            let e = &result.state.episode_rows;
            let all = super::runlog::means(e);
            let last = super::runlog::means(&e[e.len().saturating_sub(100)..]);
            println!(
                "done: {} episodes, {} env steps in {:.0} s; last 100 episodes: success {:.2}, return {:.1}, length {:.1}; whole run: success {:.2}, return {:.1}; {}",
                e.len(),
                result.state.env_steps,
                result.state.wall_time_s,
                last.success_rate,
                last.return_mean,
                last.length_mean,
                all.success_rate,
                all.return_mean,
                run_dir.display()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

pub fn run_eval(args: EvalArgs) -> anyhow::Result<ExitCode> {
    super::eval::run(args)
}
