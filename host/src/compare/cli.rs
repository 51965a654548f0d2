//! `host compare` and `host report`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::analysis::ALPHA;
use super::grid_file::read_grid_file;
use super::plugin_info;
use super::power::seed_count_warning;
use super::provenance::current_invocation;
use super::report::{ReportFiles, Scope, build_report, build_runs_report, build_study_report};
use super::runner::{RESERVED_SETS, RunOptions, TrainerProcess, run_study_with};
use super::study::{
    AgentCount, Grid, PISTONS_KEY, ParamSweep, PluginRecord, STUDY_FILE, settings_config,
    trainer_config,
};
use crate::train::config::Preset;

/// Run a study: every objective x applicable parameter value x piston count x
/// seed is trained as its own `host train` run (up to --group-seeds of them
/// in one process); then the report is built.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    host compare --objectives ppo,alr --seeds 0..3 --n-pistons 15 --out study\n  \
    host compare --objectives plugins/libppo.so --param eps=0.1,0.2 --set ppo.minibatch_size=32 --episodes 500 --out eps-study\n  \
    host compare --grid docs/studies/paper.toml --seeds 0..5 --jobs 2 --out runs/paper\n  \
    host compare --objectives plugins/libppo.so --seeds 0..5 --group-seeds 1 --out one-per-process")]
pub struct CompareArgs {
    /// Objective plugins, comma-separated: names looked up on the plugin
    /// search path as `host train --objective` does (`ppo,alr`), or paths
    /// (`plugins/libppo.so,./mine/libx.so`).
    #[arg(long, value_delimiter = ',', required_unless_present = "grid")]
    pub objectives: Vec<PathBuf>,
    /// A grid file listing the study's rows one by one, each with its own
    /// parameters and trainer overrides (docs/studies/paper.toml is the
    /// paper's grid; the format is in host/src/compare/grid_file.rs).
    /// Replaces --objectives and --param.
    #[arg(long, conflicts_with_all = ["objectives", "params"])]
    pub grid: Option<PathBuf>,
    /// Seeds: a range `0..5` (end excluded), `0..=4`, or a list `0,1,7`.
    #[arg(long, default_value = "0..5")]
    pub seeds: String,
    /// Piston counts, comma-separated (default: the grid file's, else 15,20).
    #[arg(long = "n-pistons", visible_alias = "n-agents", value_delimiter = ',')]
    pub n_pistons: Option<Vec<u32>>,
    /// Parameter values to sweep, `name=v1,v2,...`; repeatable. They apply to
    /// the plugins that declare the parameter; the others run their defaults.
    #[arg(long = "param", value_name = "NAME=V1,V2")]
    pub params: Vec<String>,
    /// Episodes per run (default: the trainer's, or the preset's).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Trainer preset passed to every cell (cpu, paper, paper-mlp,
    /// paper-faithful or paper-faithful-mlp).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Preset::ALL.map(Preset::name)))]
    pub preset: Option<String>,
    /// Extra trainer override `key=value` for every cell; repeatable (e.g.
    /// `--set ppo.minibatch_size=32`; `host config keys` lists them). seed,
    /// env.n_pistons and episodes are set by the study itself.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Training processes at a time (default: the number of cores). With
    /// seed groups, J groups train at a time.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Seeds of one cell configuration trained together in one process
    /// (`host train --seeds`, one batched update for all), at most N per
    /// process, each seed in its own cell folder (default: 5, the paper
    /// study's seeds per cell); 1 trains every cell alone. The CNN and
    /// MP-MAPPO (mp.paths > 1) always train alone.
    #[arg(long = "group-seeds", value_name = "N")]
    pub group_seeds: Option<usize>,
    /// Study folder (created, or resumed if it holds this study already).
    #[arg(long)]
    pub out: PathBuf,
    /// Create or grow the study and write OUT/plan.tsv of its unfinished
    /// cells for a cluster scheduler, without training anything (then
    /// `host compare run-cell OUT --index I` on any machine, and
    /// `host compare collect OUT`).
    #[arg(long)]
    pub plan: bool,
}

/// Rebuild a study's report from its stored metrics, without training
/// (every cell, those a narrower rerun set aside too), or report finished
/// run folders of `host train` side by side.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    host report runs/paper\n  \
    host report runs/ppo-s0 runs/ppo-s1 runs/alr-s0 runs/alr-s1 --out runs/mine")]
pub struct ReportArgs {
    /// A study folder (the --out of `host compare`), or run folders of
    /// `host train` (one row per objective and parameter values; give --out).
    #[arg(required = true, value_name = "STUDY | RUN...")]
    pub folders: Vec<PathBuf>,
    /// Where a report of run folders is written (a study's goes into its folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Seeds per training process when --group-seeds is not given: a paper
/// study's 5 seeds of a cell in one process (see the README's measurement).
pub const DEFAULT_GROUP_SEEDS: usize = 5;

pub fn run_compare(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let group_seeds = match args.group_seeds {
        Some(0) => bail!(
            "--group-seeds 0 would put no seed in a process; give at least 1 (1 trains every cell alone)"
        ),
        Some(n) => n,
        None => DEFAULT_GROUP_SEEDS,
    };
    let grid = grid_from_args(&args)?;
    // Said before hours of training, not only in the report after them.
    if let Some(w) = seed_count_warning(grid.variants().len(), grid.seeds.len(), ALPHA) {
        eprintln!("warning: {w}");
    }
    if args.plan {
        if args.group_seeds.is_some_and(|n| n > 1) {
            bail!(
                "--plan writes one row per cell (each `run-cell` task trains one cell): drop --group-seeds"
            );
        }
        return super::plan::run_plan(&args.out, grid);
    }
    let jobs = match args.jobs {
        Some(0) => bail!("--jobs 0 would run nothing; give at least 1"),
        Some(j) => j,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let (exe, invocation) = current_invocation()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the study folder {}", args.out.display()))?;
    let _lock = crate::lock::DirLock::acquire(
        &args.out,
        "study folder",
        "wait for that study to end (then rerun the same command to resume it), or choose another --out",
    )?;
    let cells = grid.cells().len();
    eprintln!(
        "study {}: {cells} cells, {jobs} processes at a time, up to {group_seeds} seeds per process",
        args.out.display()
    );
    let options = RunOptions {
        jobs,
        group_seeds,
        log_progress: true,
    };
    let outcome = run_study_with(
        &args.out,
        grid,
        &invocation,
        &TrainerProcess { exe },
        &options,
    )?;
    eprintln!(
        "{} cells trained, {} already finished (skipped), {} crashed",
        outcome.finished,
        outcome.skipped,
        outcome.crashed.len()
    );
    let files = build_report(&args.out)?;
    print_report_files(&files);
    if outcome.crashed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "crashed cells: {}. Their stderr tails are in {}/study.json and logs/; \
             run the same command again to retry them (finished cells are kept).",
            outcome.crashed.join(", "),
            args.out.display()
        );
        Ok(ExitCode::FAILURE)
    }
}

pub fn run_report(args: ReportArgs) -> anyhow::Result<ExitCode> {
    let study = match args.folders.as_slice() {
        [one] if one.join(STUDY_FILE).is_file() => Some(one),
        _ => None,
    };
    let files = match (study, &args.out) {
        (Some(dir), None) => build_study_report(dir, Scope::Everything)?,
        (Some(dir), Some(_)) => bail!(
            "{} is a study folder: its report is written inside it; drop --out",
            dir.display()
        ),
        (None, Some(out)) => build_runs_report(&args.folders, out)?,
        // One folder that is not a run either: the study's own error says what to do.
        (None, None)
            if args.folders.len() == 1 && !args.folders[0].join("config.toml").is_file() =>
        {
            build_report(&args.folders[0])?
        }
        (None, None) => bail!(
            "a report of run folders needs --out DIR (host report RUN1 RUN2 ... --out DIR); \
             a study folder (with {STUDY_FILE}) is reported alone, without --out"
        ),
    };
    print_report_files(&files);
    Ok(ExitCode::SUCCESS)
}

pub fn print_report_files(files: &ReportFiles) {
    for w in &files.warnings {
        eprintln!("warning: {w}");
    }
    println!("{}", files.markdown.display());
    println!("{}", files.html.display());
}

/// Piston counts of a study when neither --n-pistons nor the grid file names them.
pub const DEFAULT_PISTONS: [u32; 2] = [15, 20];

/// The study's grid from the command line: plugins identified, seeds and
/// parameter values parsed and checked against the plugins.
pub fn grid_from_args(args: &CompareArgs) -> anyhow::Result<Grid> {
    if let Some(path) = &args.grid {
        return grid_from_file(args, path);
    }
    let mut objectives: Vec<PluginRecord> = Vec::new();
    for given in &args.objectives {
        add_plugin(&mut objectives, given)?;
    }
    let seeds = parse_seeds(&args.seeds)?;
    let n_pistons = piston_counts(args.n_pistons.as_deref().unwrap_or(&DEFAULT_PISTONS))?;
    let sweeps = args
        .params
        .iter()
        .map(|p| parse_sweep(p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for (i, s) in sweeps.iter().enumerate() {
        if sweeps[..i].iter().any(|t| t.name == s.name) {
            bail!(
                "--param {} is given twice; list all its values in one --param {}=v1,v2",
                s.name,
                s.name
            );
        }
        if !objectives.iter().any(|o| o.has_param(&s.name)) {
            let known: Vec<String> = objectives
                .iter()
                .map(|o| {
                    format!(
                        "{}: {}",
                        o.key,
                        o.params
                            .iter()
                            .map(|p| p.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })
                .collect();
            bail!(
                "no objective in the study has a parameter {} (parameters: {})",
                s.name,
                known.join("; ")
            );
        }
    }
    check_reserved(&args.sets, "--set", PISTONS_KEY)?;
    check_sets(args.preset.as_deref(), &args.sets, None, &n_pistons)?;
    if args.episodes == Some(0) {
        bail!("--episodes 0 would train nothing");
    }
    let grid = Grid {
        objectives,
        sweeps,
        n_pistons,
        seeds,
        episodes: args.episodes,
        preset: args.preset.clone(),
        sets: args.sets.clone(),
        rows: Vec::new(),
        tables: Vec::new(),
        agents: None,
    };
    for (variant, plugin) in grid.variants() {
        plugin_info::check_params(plugin, &variant.params)
            .with_context(|| format!("--param values for objective {}", plugin.key))?;
    }
    Ok(grid)
}

/// The grid of a `--grid` file. --preset, --episodes and --n-pistons
/// override the file's; --set adds to its `sets`.
fn grid_from_file(args: &CompareArgs, path: &Path) -> anyhow::Result<Grid> {
    if !args.objectives.is_empty() || !args.params.is_empty() {
        bail!(
            "--grid {} lists its rows itself: drop --objectives and --param (or drop --grid)",
            path.display()
        );
    }
    let file = read_grid_file(path)?;
    let mut objectives: Vec<PluginRecord> = Vec::new();
    let mut rows = Vec::new();
    for (mut row, plugin_path) in file.rows {
        row.objective = add_plugin(&mut objectives, &plugin_path)
            .with_context(|| format!("grid file {}, row {}", path.display(), row.name))?;
        rows.push(row);
    }
    let seeds = parse_seeds(&args.seeds)?;
    let counts = args.n_pistons.clone().or(file.n_pistons);
    let n_pistons = piston_counts(counts.as_deref().unwrap_or(&DEFAULT_PISTONS))?;
    let preset = args.preset.clone().or(file.preset);
    let episodes = args.episodes.or(file.episodes);
    if episodes == Some(0) {
        bail!("episodes = 0 would train nothing");
    }
    let mut sets = file.sets;
    sets.extend(args.sets.iter().cloned());
    let agents_key = file.agents.as_ref().map_or(PISTONS_KEY, |a| a.key.as_str());
    check_reserved(&sets, "--set (or the grid file's sets)", agents_key)?;
    for row in &rows {
        let context = || format!("grid file {}, row {}", path.display(), row.name);
        check_reserved(&row.sets, "a row's sets", agents_key).with_context(context)?;
        let plugin = objectives
            .iter()
            .find(|p| p.key == row.objective)
            .context("internal: a row's plugin was not identified")?;
        plugin_info::check_params(plugin, &row.params).with_context(context)?;
        let mut all = sets.clone();
        all.extend(row.sets.iter().cloned());
        check_sets(preset.as_deref(), &all, file.agents.as_ref(), &n_pistons)
            .with_context(context)?;
    }
    Ok(Grid {
        objectives,
        sweeps: Vec::new(),
        n_pistons,
        seeds,
        episodes,
        preset,
        sets,
        rows,
        tables: file.tables,
        agents: file.agents,
    })
}

/// Identifies the plugin at `given` and adds it unless the same file is
/// there already; returns its key. Two files of one name are refused.
fn add_plugin(objectives: &mut Vec<PluginRecord>, given: &Path) -> anyhow::Result<String> {
    let located = crate::objective::locate(given)?;
    // Links resolved: two spellings of one file are one plugin.
    let path = std::fs::canonicalize(&located.path)
        .with_context(|| format!("cannot resolve {}", located.path.display()))?;
    if let Some(known) = objectives.iter().find(|o| o.path == path) {
        return Ok(known.key.clone());
    }
    let record = plugin_info::describe(&path, &located.given)?;
    if let Some(other) = objectives.iter().find(|o| o.key == record.key) {
        bail!(
            "{} and {} both call themselves {}: give each objective once",
            other.given_path,
            record.given_path,
            record.key
        );
    }
    let key = record.key.clone();
    objectives.push(record);
    Ok(key)
}

fn piston_counts(given: &[u32]) -> anyhow::Result<Vec<u32>> {
    if given.is_empty() {
        bail!("--n-pistons is empty; give at least one piston count, e.g. --n-pistons 15,20");
    }
    let mut n_pistons = Vec::new();
    for &n in given {
        if n_pistons.contains(&n) {
            bail!("--n-pistons lists {n} twice");
        }
        n_pistons.push(n);
    }
    Ok(n_pistons)
}

/// Refuses overrides of the keys the study sets per cell: the seed, the
/// episodes and the agent count (`agents_key`).
fn check_reserved(sets: &[String], what: &str, agents_key: &str) -> anyhow::Result<()> {
    for set in sets {
        let Some((key, _)) = set.split_once('=') else {
            bail!("{what}: {set} is not key=value");
        };
        let key = key.trim();
        if RESERVED_SETS.contains(&key) || key == agents_key {
            bail!(
                "{what}: {key}=... is set by the study itself; use --seeds, --n-pistons or --episodes instead"
            );
        }
    }
    Ok(())
}

/// Refuses `--set` values the trainer would refuse, before anything runs:
/// applied to the preset's config, as every cell's trainer will apply them.
/// A study whose sets name a `[worker]` must say which setting its agent
/// count is (`agents`), and one on Pistonball must not.
fn check_sets(
    preset: Option<&str>,
    sets: &[String],
    agents: Option<&AgentCount>,
    n_pistons: &[u32],
) -> anyhow::Result<()> {
    if let Some(name) = preset {
        Preset::from_name(name)?;
    }
    let settings = settings_config(preset, sets).context("--set (see `host config keys`)")?;
    match (&settings.worker, agents) {
        (Some(w), None) => bail!(
            "the cells train the [worker] environment {}, so the study must say which of its \
             settings the agent count is: in the grid file, n_agents = [N] and agents = {{ key \
             = \"worker.config.<its agent-count key>\", noun = \"agents\" }}",
            w.exe
        ),
        (None, Some(a)) => bail!(
            "agents = {{ key = {:?} }} is for a study on a [worker] environment, and these cells \
             train Pistonball (no worker.exe in the sets): drop `agents`, or add \
             \"worker.exe=<binary>\" to the sets",
            a.key
        ),
        _ => {}
    }
    let key = agents.map_or(PISTONS_KEY, |a| a.key.as_str());
    for &n in n_pistons {
        trainer_config(preset, sets, key, n).with_context(|| {
            format!("--set, for an agent count of {n} (see `host config keys`)")
        })?;
    }
    Ok(())
}

/// `0..5`, `0..=4`, `3`, `0,1,7`, or a mix (`0..3,10`), duplicates refused.
pub fn parse_seeds(text: &str) -> anyhow::Result<Vec<u64>> {
    let bad = |part: &str| {
        anyhow::anyhow!(
            "--seeds {text}: cannot read {part:?}; write a range 0..5 (end excluded), 0..=4, or a list 0,1,7"
        )
    };
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        if let Some((a, b)) = part.split_once("..") {
            let (inclusive, b) = match b.strip_prefix('=') {
                Some(b) => (true, b),
                None => (false, b),
            };
            let a: u64 = a.trim().parse().map_err(|_| bad(part))?;
            let b: u64 = b.trim().parse().map_err(|_| bad(part))?;
            let end = if inclusive {
                b.checked_add(1).ok_or_else(|| bad(part))?
            } else {
                b
            };
            if end <= a {
                bail!("--seeds {text}: the range {part} is empty");
            }
            seeds.extend(a..end);
        } else {
            seeds.push(part.parse().map_err(|_| bad(part))?);
        }
    }
    for (i, s) in seeds.iter().enumerate() {
        if seeds[..i].contains(s) {
            bail!("--seeds {text} lists seed {s} twice");
        }
    }
    Ok(seeds)
}

/// `eps=0.05,0.2,0.5`.
pub fn parse_sweep(text: &str) -> anyhow::Result<ParamSweep> {
    let Some((name, values)) = text.split_once('=') else {
        bail!("--param {text} is not name=v1,v2,... (e.g. --param eps=0.05,0.2,0.5)");
    };
    let name = name.trim();
    if name.is_empty() {
        bail!("--param {text} has no parameter name before '='");
    }
    let mut parsed = Vec::new();
    for v in values.split(',').map(str::trim) {
        let value: f64 = v
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .with_context(|| format!("--param {text}: {v:?} is not a finite number"))?;
        if parsed.contains(&value) {
            bail!("--param {text} lists {value} twice");
        }
        parsed.push(value);
    }
    Ok(ParamSweep {
        name: name.to_string(),
        values: parsed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse() {
        assert_eq!(parse_seeds("0..5").unwrap(), vec![0, 1, 2, 3, 4]);
        assert_eq!(parse_seeds("0..=2,7").unwrap(), vec![0, 1, 2, 7]);
        assert_eq!(parse_seeds("3").unwrap(), vec![3]);
        assert!(parse_seeds("5..5").is_err());
        assert!(parse_seeds("0,0").is_err());
        assert!(
            parse_seeds("a..b")
                .unwrap_err()
                .to_string()
                .contains("cannot read")
        );
    }

    #[test]
    fn sweeps_parse() {
        let s = parse_sweep("eps=0.05, 0.2,0.5").unwrap();
        assert_eq!(s.name, "eps");
        assert_eq!(s.values, vec![0.05, 0.2, 0.5]);
        assert!(parse_sweep("eps").is_err());
        assert!(parse_sweep("eps=x").is_err());
        assert!(parse_sweep("eps=inf").is_err());
    }
}
