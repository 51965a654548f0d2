//! What `host [train]`'s arguments resolve to before anything trains: the
//! settings (preset, `--config`, `--set`), the plugin and its parameters,
//! and the run directory, created and locked for a fresh run or checked for
//! `--resume` (a seed group prepares each seed's the same way).

use std::path::PathBuf;

use anyhow::{Context, bail};

use super::args::TrainArgs;
use super::config::{Preset, TrainConfig, split_assignment, split_assignments};
use super::plugin::PluginObjective;
use super::resume::guard;
use super::resume::plugin::resume_plugin;
use crate::rundir::{self, config_file};

/// The config a fresh run uses: preset, then --config, then --set, in order.
pub fn resolve_config(args: &TrainArgs) -> anyhow::Result<TrainConfig> {
    let preset = args.preset.unwrap_or(Preset::Cpu);
    let mut cfg = preset.config();
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read --config {}", path.display()))?;
        // The parser's own message names the line, column and text of a
        // syntax error; the settings' check keeps only its gist.
        if let Err(e) = text.parse::<toml::Table>() {
            bail!("in --config {}: invalid TOML: {e}", path.display());
        }
        cfg.apply_toml(&text)
            .with_context(|| format!("in --config {}", path.display()))?;
    }
    let assignments = split_assignments(&args.set)?;
    cfg.set_many(&assignments).context("--set")?;
    cfg.announce()?;
    Ok(cfg)
}

/// A run ready to train: its settings, its plugin and its directory.
pub(crate) struct Prepared {
    pub(crate) cfg: TrainConfig,
    pub(crate) plugin: PluginObjective,
    pub(crate) run_dir: PathBuf,
    pub(crate) resume: bool,
    /// One writer per run directory, held until the run ends.
    pub(crate) _lock: crate::lock::DirLock,
}

/// `--resume DIR`: the run's own config.toml, `episodes` alone changeable.
/// None: the run already finished at that target (nothing is rewritten).
pub(crate) fn prepare_resume(
    args: &TrainArgs,
    run: &std::path::Path,
) -> anyhow::Result<Option<Prepared>> {
    if args.config.is_some()
        || !args.param.is_empty()
        || args.preset.is_some()
        || args.out.is_some()
    {
        bail!(
            "--resume continues a run with its own config.toml in its own directory: drop --config, --param, --preset and --out (--objective may point at the run's plugin moved elsewhere)"
        );
    }
    let recorded = config_file::read(run, TrainConfig::from_toml)?;
    if args.verbose {
        eprintln!("{}", recorded.text);
    }
    let mut cfg = recorded.config.clone();
    for assignment in &args.set {
        let (key, value) = split_assignment(assignment).context("--set")?;
        if key != "episodes" {
            bail!(
                "--resume may only change `episodes` (got --set {key}=...): other settings would break reproducibility"
            );
        }
        cfg.set(&key, &value).context("--set")?;
    }
    cfg.announce()?;
    let lock = crate::lock::DirLock::acquire(
        run,
        "run directory",
        "wait for that run to end (or stop it) before resuming it",
    )?;
    let load_plugin = || {
        resume_plugin(
            run,
            &recorded,
            args.objective.as_deref(),
            args.recorded_outputs.as_deref(),
        )
    };
    if !crate::rundir::checkpoint::exists(run) {
        // It died before its first checkpoint: nothing to continue, but its
        // config.toml says exactly what to train, so train that from the
        // start (the same run as a fresh one with this config).
        eprintln!(
            "note: {} has no checkpoint yet (it stopped before its first one): training it from \
             the start with its config.toml",
            run.display()
        );
        let plugin = load_plugin()?;
        // Nothing to delete: a fresh start truncates the metrics and the
        // action journal, and a run without a checkpoint has no summary.
        return Ok(Some(Prepared {
            cfg,
            plugin,
            run_dir: run.to_path_buf(),
            resume: false,
            _lock: lock,
        }));
    }
    if let guard::ResumePlan::AlreadyDone { episodes } = guard::plan_resume(run, cfg.episodes)? {
        println!(
            "{} already finished with {episodes} episodes; nothing to do (give --set episodes=N with N > {episodes} to extend it)",
            run.display()
        );
        return Ok(None);
    }
    let plugin = load_plugin()?;
    Ok(Some(Prepared {
        cfg,
        plugin,
        run_dir: run.to_path_buf(),
        resume: true,
        _lock: lock,
    }))
}

/// A new run: everything is checked (config, then plugin and parameters)
/// before the run directory is created.
pub(crate) fn prepare_fresh(args: &TrainArgs) -> anyhow::Result<Prepared> {
    let (cfg, plugin) = resolve_fresh(args)?;
    let run_dir = args
        .out
        .clone()
        .unwrap_or_else(|| rundir::default_run_dir(plugin.objective.name()));
    let lock = create_run_dir(args, &cfg, &plugin, &run_dir)?;
    Ok(Prepared {
        cfg,
        plugin,
        run_dir,
        resume: false,
        _lock: lock,
    })
}

/// The settings and the loaded plugin of a new run (nothing written yet).
pub(crate) fn resolve_fresh(args: &TrainArgs) -> anyhow::Result<(TrainConfig, PluginObjective)> {
    let cfg = resolve_config(args)?;
    // `--config RUN/config.toml` brings its run's plugin and parameters.
    let recorded = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read --config {}", path.display()))?;
            guard::recorded_objective(path, &text)?
        }
        None => None,
    };
    // A name is looked up first: the config's recorded plugin is compared
    // with the file it names.
    let located = args
        .objective
        .as_deref()
        .map(crate::objective::locate)
        .transpose()?;
    let (path, params) = guard::objective_for_fresh_run(
        args.config.as_deref(),
        recorded.as_ref(),
        located.as_ref().map(|l| l.path.as_path()),
        &args.param,
    )?;
    let mut plugin = PluginObjective::find(&path, &params)?;
    if let Some(located) = located {
        plugin.given = located.given;
    }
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
    Ok((cfg, plugin))
}

/// Creates and locks a new run directory holding the run's `config.toml`.
pub(crate) fn create_run_dir(
    args: &TrainArgs,
    cfg: &TrainConfig,
    plugin: &PluginObjective,
    run_dir: &std::path::Path,
) -> anyhow::Result<crate::lock::DirLock> {
    let preset = args.preset.unwrap_or(Preset::Cpu).name();
    let text = config_file::resolved_toml(
        cfg.to_table()?,
        &plugin.info(),
        preset,
        args.config.as_deref(),
    )?;
    std::fs::create_dir_all(run_dir)
        .with_context(|| format!("cannot create the run directory {}", run_dir.display()))?;
    let lock = crate::lock::DirLock::acquire(
        run_dir,
        "run directory",
        "choose another --out, or wait for that run to end",
    )?;
    if args.force {
        // Under the lock: no live run loses its files.
        rundir::clear_outputs(run_dir)?;
    }
    rundir::create(run_dir, &text)?;
    if args.verbose {
        eprintln!("{text}");
    }
    tracing::info!("run directory {}", run_dir.display());
    Ok(lock)
}
