//! `host train --seeds 0..8`: a seed group's arguments, its run
//! directories (`<out>/seed-<s>/`, each a complete single-seed run
//! directory), `--resume <out>` for the whole group, and the closing report.
//!
//! A `{seed}` in `--out` names each seed's run directory itself
//! (`--out study/cells/alr-n15-s{seed}`): `host compare --group-seeds`
//! trains a group straight into its cells' folders that way, and
//! `--resume 'study/cells/alr-n15-s{seed}' --seeds 0,1` continues them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::{check_config, train_group};
use crate::rundir;
use crate::train::args::TrainArgs;
use crate::train::config::{TrainConfig, split_assignment};
use crate::train::interrupt::install_interrupt_handler;
use crate::train::plugin::PluginObjective;
use crate::train::prepare::{create_run_dir, prepare_resume, resolve_fresh};
use crate::train::request::TrainRequest;
use crate::train::trainer::Outcome;

/// The seeds of `--seeds`: `A..B` (A to B - 1), single numbers, and
/// comma-separated combinations of both, in the order given.
pub fn parse_seeds(spec: &str) -> anyhow::Result<Vec<u64>> {
    let number = |t: &str| -> anyhow::Result<u64> {
        t.trim().parse().with_context(|| {
            format!("--seeds {spec:?}: `{t}` is not a seed (give e.g. 0..8, or 0,3,7)")
        })
    };
    let mut seeds = Vec::new();
    for part in spec.split(',').filter(|p| !p.trim().is_empty()) {
        match part.split_once("..") {
            Some((a, b)) => seeds.extend(number(a)?..number(b)?),
            None => seeds.push(number(part)?),
        }
    }
    if seeds.is_empty() {
        bail!(
            "--seeds {spec:?} is an empty seed list: give at least one seed, e.g. --seeds 0..4 (seeds 0 to 3)"
        );
    }
    let mut seen = BTreeSet::new();
    if let Some(s) = seeds.iter().find(|s| !seen.insert(**s)) {
        bail!("--seeds {spec:?} names seed {s} twice: each seed trains once per group");
    }
    Ok(seeds)
}

/// The placeholder in `--out` (and `--resume` with `--seeds`) that stands
/// for each seed's number.
pub const SEED_PLACEHOLDER: &str = "{seed}";

/// Whether `out` names one run directory per seed through [`SEED_PLACEHOLDER`].
pub fn is_seed_template(out: &Path) -> bool {
    out.to_string_lossy().contains(SEED_PLACEHOLDER)
}

/// Seed s's run directory: `out` with `{seed}` replaced by s if it has one,
/// else `<out>/seed-<s>/` in the group directory `out`.
pub fn seed_dir(out: &Path, seed: u64) -> PathBuf {
    let text = out.to_string_lossy();
    if text.contains(SEED_PLACEHOLDER) {
        PathBuf::from(text.replace(SEED_PLACEHOLDER, &seed.to_string()))
    } else {
        out.join(format!("seed-{seed}"))
    }
}

/// The `seed-<s>/` run directories of a group directory, by seed.
pub fn seed_dirs(group: &Path) -> anyhow::Result<Vec<(u64, PathBuf)>> {
    let entries = std::fs::read_dir(group)
        .with_context(|| format!("cannot read the group directory {}", group.display()))?;
    let mut out = Vec::new();
    for entry in entries {
        let path = entry?.path();
        let seed = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("seed-"))
            .and_then(|s| s.parse::<u64>().ok());
        if let Some(seed) = seed
            && path.join("config.toml").is_file()
        {
            out.push((seed, path));
        }
    }
    out.sort();
    Ok(out)
}

/// A group directory: no `config.toml` of its own, `seed-<s>/` runs inside.
pub fn is_group_dir(dir: &Path) -> bool {
    !dir.join("config.toml").exists() && seed_dirs(dir).is_ok_and(|d| !d.is_empty())
}

/// One seed's run, ready to train.
struct SeedRun {
    cfg: TrainConfig,
    run_dir: PathBuf,
    resume: bool,
    _lock: crate::lock::DirLock,
}

/// A group ready to train: one plugin for all, a run per seed.
struct GroupRun {
    plugin: PluginObjective,
    runs: Vec<SeedRun>,
}

fn prepare_fresh_group(args: &TrainArgs, spec: &str) -> anyhow::Result<GroupRun> {
    let seeds = parse_seeds(spec)?;
    for assignment in &args.set {
        if split_assignment(assignment)?.0 == "seed" {
            bail!("--seeds gives the group's seeds: drop --set seed=...");
        }
    }
    let (cfg, plugin) = resolve_fresh(args)?;
    check_config(&cfg)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| rundir::default_run_dir(plugin.objective.name()));
    let mut runs = Vec::with_capacity(seeds.len());
    for seed in seeds {
        let cfg = TrainConfig {
            seed,
            ..cfg.clone()
        };
        let run_dir = seed_dir(&out, seed);
        let lock = create_run_dir(args, &cfg, &plugin, &run_dir)?;
        runs.push(SeedRun {
            cfg,
            run_dir,
            resume: false,
            _lock: lock,
        });
    }
    Ok(GroupRun { plugin, runs })
}

/// The run directories `--resume` continues: `GROUP/seed-<s>/`, or with
/// `--seeds` the seeds' directories of a `{seed}` template.
fn resume_dirs(args: &TrainArgs, group: &Path) -> anyhow::Result<Vec<(u64, PathBuf)>> {
    match (&args.seeds, is_seed_template(group)) {
        (Some(spec), true) => Ok(parse_seeds(spec)?
            .into_iter()
            .map(|s| (s, seed_dir(group, s)))
            .collect()),
        (Some(_), false) => bail!(
            "--resume {} continues the whole group with its own seeds: drop --seeds \
             (--seeds goes with a {SEED_PLACEHOLDER} template, --resume 'cells/run-s{SEED_PLACEHOLDER}')",
            group.display()
        ),
        (None, true) => bail!(
            "--resume {} names one run directory per seed: give the seeds with --seeds",
            group.display()
        ),
        (None, false) => {
            let dirs = seed_dirs(group)?;
            if dirs.is_empty() {
                bail!(
                    "{} holds no seed-<s>/ run directories to resume",
                    group.display()
                );
            }
            Ok(dirs)
        }
    }
}

/// `--resume GROUP`: every seed's run that has not finished yet. None when
/// all have.
fn prepare_group_resume(args: &TrainArgs, group: &Path) -> anyhow::Result<Option<GroupRun>> {
    let dirs = resume_dirs(args, group)?;
    let mut plugin = None;
    let mut runs = Vec::new();
    for (_, dir) in dirs {
        let Some(p) = prepare_resume(args, &dir)? else {
            continue;
        };
        if let Some(first) = &plugin {
            same_objective(first, &p.plugin, &dir)?;
        } else {
            plugin = Some(p.plugin);
        }
        runs.push(SeedRun {
            cfg: p.cfg,
            run_dir: p.run_dir,
            // False for a seed that stopped before its first checkpoint:
            // it trains from the start with its config.toml.
            resume: p.resume,
            _lock: p._lock,
        });
    }
    Ok(plugin.map(|plugin| GroupRun { plugin, runs }))
}

fn same_objective(a: &PluginObjective, b: &PluginObjective, dir: &Path) -> anyhow::Result<()> {
    // The file hashes and values alone: `info()` would also compute each
    // plugin's outputs fingerprint, which this comparison does not need.
    if a.objective.sha256() != b.objective.sha256() || a.named_values() != b.named_values() {
        bail!(
            "{} was trained with another plugin or other parameters than the group's first seed: resume it on its own",
            dir.display()
        );
    }
    Ok(())
}

pub fn run_group(args: TrainArgs) -> anyhow::Result<ExitCode> {
    let group = match (&args.resume, &args.seeds) {
        (Some(dir), _) => match prepare_group_resume(&args, dir)? {
            Some(g) => g,
            None => {
                println!(
                    "{}: every seed already finished; nothing to do",
                    dir.display()
                );
                return Ok(ExitCode::SUCCESS);
            }
        },
        (None, Some(spec)) => prepare_fresh_group(&args, spec)?,
        (None, None) => bail!("internal: a group without --seeds or --resume"),
    };
    // SAFETY: nothing else runs yet: no workers, no pool, no tensor work.
    unsafe { crate::train::device::set_threads(group.runs[0].cfg.threads) };
    install_interrupt_handler();
    let reqs = group
        .runs
        .iter()
        .map(|r| TrainRequest {
            config: r.cfg.clone(),
            objective: &group.plugin,
            info: group.plugin.info(),
            run_dir: r.run_dir.clone(),
            quiet: args.quiet,
            resume: r.resume,
            bench: None,
        })
        .collect();
    let result = train_group(reqs)?;
    let (mut failed, mut stopped) = (0, 0);
    for m in &result.members {
        match &m.result {
            Ok(r) if r.outcome == Outcome::Completed => {
                println!("seed {}: {}", m.seed, r.done_line(&m.run_dir));
            }
            Ok(_) => stopped += 1,
            Err(e) => {
                failed += 1;
                eprintln!("seed {}: error: {e:#}", m.seed);
            }
        }
    }
    Ok(match (failed, stopped) {
        (0, 0) => ExitCode::SUCCESS,
        (0, _) => ExitCode::from(130),
        _ => {
            eprintln!(
                "{failed} of {} seeds failed (the others' runs are complete)",
                result.members.len()
            );
            ExitCode::FAILURE
        }
    })
}

#[cfg(test)]
mod tests {
    use super::{parse_seeds, seed_dir};
    use std::path::{Path, PathBuf};

    #[test]
    fn seed_directories() {
        assert_eq!(
            seed_dir(Path::new("runs/g"), 3),
            PathBuf::from("runs/g/seed-3")
        );
        assert_eq!(
            seed_dir(Path::new("study/cells/alr-n15-s{seed}"), 12),
            PathBuf::from("study/cells/alr-n15-s12")
        );
    }

    #[test]
    fn seed_lists() {
        assert_eq!(parse_seeds("0..4").unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(parse_seeds("0..2,10, 7").unwrap(), vec![0, 1, 10, 7]);
        let empty = parse_seeds("3..3").unwrap_err().to_string();
        assert!(empty.contains("empty seed list"), "{empty}");
        assert!(parse_seeds("").unwrap_err().to_string().contains("empty"));
        let twice = parse_seeds("0..3,2").unwrap_err().to_string();
        assert!(twice.contains("seed 2 twice"), "{twice}");
        assert!(
            parse_seeds("a..3")
                .unwrap_err()
                .to_string()
                .contains("is not a seed")
        );
    }

    #[test]
    fn a_group_refuses_the_per_seed_schedules() {
        for (key, value) in [("ppo.anneal_lr", "true"), ("ppo.target_kl", "0.02")] {
            let mut cfg = crate::train::config::TrainConfig::default();
            cfg.set(key, value).unwrap();
            let err = super::check_config(&cfg).unwrap_err().to_string();
            assert!(err.contains("one per process"), "{key}: {err}");
        }
        super::check_config(&crate::train::config::TrainConfig::default()).unwrap();
    }
}
