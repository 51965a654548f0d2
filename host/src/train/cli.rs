//! `host [train]`: the arguments, the config and the plugin they resolve to,
//! the run directory, and the closing report.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::config::{Preset, TrainConfig, split_assignment, split_assignments};
use super::interrupt::install_interrupt_handler;
use super::plugin::PluginObjective;
use super::resume_plugin::resume_plugin;
use super::trainer::{self, Outcome, TrainRequest, TrainResult};
use crate::rundir::{self, config_file, metrics, summary};

#[derive(clap::Args, Debug, Clone, Default)]
#[command(after_help = "Examples:\n  \
    host --objective alr\n  \
    host --objective plugins/libppo.so --param eps=0.1 --set episodes=500 --set env.n_pistons=20\n  \
    host --resume runs/20261214-101500-alr --set episodes=4000\n  \
    host --resume runs/20261214-101500-alr --objective /new/place/libalr.so\n  \
    host --objective plugins/libalr.so --seeds 0..8 --out runs/alr-group\n\
    Every --set key, with its default, range and meaning: host config keys")]
pub struct TrainArgs {
    /// The objective plugin: a name looked up on the plugin search path
    /// (`alr` for libalr.so: CLIPLAB_PLUGIN_PATH, ./plugins, the checkout's
    /// plugins/, the build folder) or a path (anything with a `/` or ending
    /// in .so). Required unless --resume; with --resume, the run's plugin
    /// moved elsewhere (accepted if it computes the same numbers).
    #[arg(long, value_name = "NAME|PATH")]
    pub objective: Option<PathBuf>,
    /// Starting point for every setting.
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// A TOML file of settings applied on top of the preset (a run's own
    /// config.toml works).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// One setting, e.g. `--set episodes=3 --set env.n_pistons=20 --set ppo.lr=3e-4`
    /// (`host config keys` lists them all).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A plugin parameter, e.g. `--param eps=0.05`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// The run directory (default runs/<date>-<time>-<objective>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// With --out: replace the run already in DIR (its metrics,
    /// checkpoints, curves and summary are deleted first).
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// No progress bar; log lines only.
    #[arg(long)]
    pub quiet: bool,
    /// Also print the resolved configuration (the run's config.toml) to stderr.
    #[arg(long, short = 'v')]
    pub verbose: bool,
    /// Continue the run in DIR from its latest checkpoint (`--set episodes=N`
    /// may extend it; nothing else may change).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// With --resume, for a run whose config.toml predates
    /// `objective.outputs_sha256`: the outputs fingerprint (`host objective
    /// check` prints it as `outputs`) of the plugin build that trained it. A
    /// rebuilt plugin file (another sha256) is then accepted if its own
    /// outputs are these; `host compare` passes its study's record.
    #[arg(long, value_name = "SHA256", requires = "resume")]
    pub recorded_outputs: Option<String>,
    /// Train a seed group: these seeds of one configuration in one process
    /// with one batched network update (`0..8` is seeds 0 to 7; `0,3,7` a
    /// list; both combine, `0..4,10`). Each seed gets its own run directory
    /// `<out>/seed-<s>/`; `--resume <out>` continues the whole group.
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
}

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
    let recorded = config_file::read(run)?;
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
    if let crate::run_guard::ResumePlan::AlreadyDone { episodes } =
        crate::run_guard::plan_resume(run, cfg.episodes)?
    {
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
fn prepare_fresh(args: &TrainArgs) -> anyhow::Result<Prepared> {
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
            crate::run_guard::recorded_objective(path, &text)?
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
    let (path, params) = crate::run_guard::objective_for_fresh_run(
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
    let text = config_file::resolved_toml(cfg, &plugin.info(), preset, args.config.as_deref())?;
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

pub fn run_train(args: TrainArgs) -> anyhow::Result<ExitCode> {
    if args.seeds.is_some()
        || args
            .resume
            .as_deref()
            .is_some_and(super::group::cli::is_group_dir)
    {
        // A group's seeds write as a single run does: a full disk gets the
        // same hint (`--resume <out>` continues the whole group).
        let dir = args.resume.clone().or_else(|| args.out.clone());
        return super::group::cli::run_group(args).map_err(|e| match &dir {
            Some(dir) => crate::run_guard::full_disk_hint(e, dir),
            None => e,
        });
    }
    let run = match &args.resume {
        Some(dir) => match prepare_resume(&args, dir)? {
            Some(run) => run,
            None => return Ok(ExitCode::SUCCESS),
        },
        None => prepare_fresh(&args)?,
    };
    // SAFETY: nothing else runs yet: no workers, no pool, no tensor work.
    unsafe { super::device::set_threads(run.cfg.threads) };
    install_interrupt_handler();
    let result = trainer::train(TrainRequest {
        config: run.cfg.clone(),
        objective: &run.plugin,
        info: run.plugin.info(),
        run_dir: run.run_dir.clone(),
        quiet: args.quiet,
        resume: run.resume,
        finish_files: true,
        max_updates: None,
    })
    .map_err(|e| crate::run_guard::full_disk_hint(e, &run.run_dir))?;
    match result.outcome {
        Outcome::Interrupted => Ok(ExitCode::from(130)),
        Outcome::Completed => {
            println!("{}", done_line(&result, &run.run_dir));
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The line a completed run prints.
pub(crate) fn done_line(result: &TrainResult, run_dir: &std::path::Path) -> String {
    let e = &result.state.episode_rows;
    let all = metrics::means(e);
    let last = metrics::means(summary::last_window(e));
    format!(
        "done: {} episodes, {} env steps in {:.0} s; {}: success {:.2}, return {:.1}, length {:.1}; whole run: success {:.2}, return {:.1}; {}",
        e.len(),
        result.state.env_steps,
        result.state.wall_time_s,
        summary::last_window_phrase(e.len()),
        last.success_rate,
        last.return_mean,
        last.length_mean,
        all.success_rate,
        all.return_mean,
        run_dir.display()
    )
}
