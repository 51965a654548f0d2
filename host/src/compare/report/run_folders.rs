//! `host report RUN... --out DIR`: finished `host train` run folders as
//! the cells of a study made for the report alone (never saved), one row
//! per objective and parameter values, so the study report's tables,
//! statistics and figures apply to runs trained by hand.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::Deserialize;

use crate::compare::metrics::{RunState, run_state};
use crate::compare::study::{
    Cell, CellStatus, Grid, ParamValue, PluginRecord, Row, RowName, Study, file_safe,
};

/// What `summary.json` says of the run's objective and setting.
#[derive(Deserialize)]
struct RunIdentity {
    seed: u64,
    n_pistons: u32,
    objective: ObjectiveIdentity,
}

#[derive(Deserialize)]
struct ObjectiveIdentity {
    name: String,
    #[serde(default)]
    version: String,
    #[serde(default)]
    path: String,
    #[serde(default)]
    sha256: String,
    /// Values as written (a non-finite one is `null`).
    #[serde(default)]
    params: BTreeMap<String, Option<f64>>,
}

/// The report's study of `runs` and each cell's run folder (by cell id).
pub fn study_of_runs(runs: &[PathBuf]) -> anyhow::Result<(Study, HashMap<String, PathBuf>)> {
    if runs.is_empty() {
        bail!("give at least one run folder (host report RUN1 RUN2 ... --out DIR)");
    }
    let mut objectives: Vec<PluginRecord> = Vec::new();
    let mut rows: Vec<Row> = Vec::new();
    let mut cells = Vec::new();
    let mut folders = HashMap::new();
    for run in runs {
        let identity = identity(run)?;
        let o = &identity.objective;
        let key = file_safe(&o.name);
        if !objectives.iter().any(|p| p.key == key) {
            objectives.push(PluginRecord {
                key: key.clone(),
                name: o.name.clone(),
                version: o.version.clone(),
                given_path: o.path.clone(),
                path: PathBuf::from(&o.path),
                sha256: o.sha256.clone(),
                behaviour_sha256: None,
                earlier_builds_sha256: Vec::new(),
                params: Vec::new(),
            });
        }
        let params: Vec<ParamValue> = o
            .params
            .iter()
            .map(|(name, value)| ParamValue {
                name: name.clone(),
                value: value.unwrap_or(f64::NAN),
            })
            .collect();
        let row = match rows
            .iter()
            .find(|r| r.objective == key && same_values(&r.params, &params))
        {
            Some(row) => row.clone(),
            None => {
                let row = new_row(&key, params, rows.len());
                rows.push(row.clone());
                row
            }
        };
        let id = unique_id(run, &folders);
        cells.push(Cell {
            id: id.clone(),
            objective: key,
            plugin_path: PathBuf::from(&o.path),
            params: row.params.clone(),
            row: Some(RowName {
                name: row.name.clone(),
                label: row.label.clone(),
            }),
            sets: Vec::new(),
            n_pistons: identity.n_pistons,
            seed: identity.seed,
            status: CellStatus::Finished,
            attempts: Vec::new(),
        });
        folders.insert(id, run.clone());
    }
    let mut n_pistons: Vec<u32> = cells.iter().map(|c| c.n_pistons).collect();
    n_pistons.sort_unstable();
    n_pistons.dedup();
    let mut seeds: Vec<u64> = cells.iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let grid = Grid {
        objectives,
        sweeps: Vec::new(),
        n_pistons,
        seeds,
        episodes: None,
        preset: None,
        sets: Vec::new(),
        rows,
        tables: Vec::new(),
        agents: None,
    };
    let mut study = Study::new(grid, None);
    study.cells = cells;
    Ok((study, folders))
}

/// Reads a finished run folder's identity, or says why `dir` is not one.
fn identity(dir: &Path) -> anyhow::Result<RunIdentity> {
    if dir.join(crate::compare::study::STUDY_FILE).is_file() {
        bail!(
            "{} is a study folder: report it alone (host report {})",
            dir.display(),
            dir.display()
        );
    }
    if !dir.join("config.toml").is_file() || !dir.join("metrics.jsonl").is_file() {
        bail!(
            "{} is neither a run folder (config.toml and metrics.jsonl of host train) nor a study \
             folder (study.json of host compare): give the --out folder of one of them",
            dir.display()
        );
    }
    match run_state(dir) {
        RunState::Finished(_) => {}
        RunState::Damaged(why) => bail!("{} cannot be reported: {why}", dir.display()),
        RunState::Unfinished => bail!(
            "{} has not finished (no summary.json with completed = true): finish it with \
             host train --resume {}, or leave it out of the report",
            dir.display(),
            dir.display()
        ),
    }
    let path = dir.join(crate::rundir::summary::SUMMARY_JSON);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{} lacks the run's seed, n_pistons or objective name: it is not a host train summary",
            path.display()
        )
    })
}

/// The same parameter values, NaN equal to NaN (a value written as `null`).
fn same_values(a: &[ParamValue], b: &[ParamValue]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.name == y.name && (x.value == y.value || (x.value.is_nan() && y.value.is_nan()))
        })
}

/// The row of `key` with `params`, labelled as a study labels it.
fn new_row(key: &str, params: Vec<ParamValue>, index: usize) -> Row {
    let variant = crate::compare::study::Variant {
        objective: key.to_string(),
        params: params.clone(),
        row: None,
    };
    Row {
        // Unique even if two parameter sets give one slug.
        name: format!("{}-r{index}", variant.slug()),
        label: variant.label(),
        objective: key.to_string(),
        params,
        sets: Vec::new(),
        paper: Vec::new(),
    }
}

/// The folder's name as the cell's id, numbered when two folders share it.
fn unique_id(run: &Path, taken: &HashMap<String, PathBuf>) -> String {
    let base = run
        .file_name()
        .map(|n| file_safe(&n.to_string_lossy()))
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "run".into());
    let mut id = base.clone();
    let mut n = 2;
    while taken.contains_key(&id) {
        id = format!("{base}-{n}");
        n += 1;
    }
    id
}
