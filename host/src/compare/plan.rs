//! `host compare ... --plan`: the study is created or grown exactly as
//! `host compare` would, and its unfinished cells are listed in `plan.tsv`
//! for an array scheduler; nothing is trained.
//!
//! `plan.tsv` is the contract between the study and any scheduler: row I
//! (0-based, header excluded) is what `host compare run-cell S --index I`
//! trains. Columns: `index`, `cell` (the cell id), `trainer_args` (the
//! `host train` arguments of a fresh start, for reading; run-cell takes the
//! cell's settings from study.json, not from this column).

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::cell_claim::claim_holder;
use super::metrics::finished_summary;
use super::provenance::current_invocation;
use super::runner::{CellJob, open_study, trainer_args};
use super::study::{CellStatus, Grid, LOGS_DIR, Session, unix_now};

/// The plan's file name inside the study folder.
pub const PLAN_FILE: &str = "plan.tsv";
const HEADER: &str = "index\tcell\ttrainer_args";

/// One row of `plan.tsv`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanRow {
    pub index: usize,
    pub cell_id: String,
}

/// `--plan`: writes the study and its plan; prints how to submit it.
pub fn run_plan(dir: &Path, grid: Grid) -> anyhow::Result<ExitCode> {
    let (_exe, invocation) = current_invocation()?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the study folder {}", dir.display()))?;
    let _lock = crate::lock::DirLock::acquire(
        dir,
        "study folder",
        "wait for that command to end, then plan again",
    )?;
    let mut study = open_study(dir, grid, &invocation, true)?;
    // Re-planning renumbers the rows: not while an array still runs them.
    let busy: Vec<String> = study
        .cells
        .iter()
        .filter_map(|c| claim_holder(dir, &c.id).map(|h| format!("{} ({h})", c.id)))
        .collect();
    if !busy.is_empty() {
        bail!(
            "cells of {} are being trained: {}; plan again when their tasks have ended              (a new plan renumbers the rows a running array reads)",
            dir.display(),
            busy.join(", ")
        );
    }
    let mut pending = Vec::new();
    let packed = super::pack::packed_ids(dir)?;
    for (i, cell) in study.cells.iter_mut().enumerate() {
        if finished_summary(&dir.join(cell.rel_dir())).is_some() || packed.contains(&cell.id) {
            cell.status = CellStatus::Finished;
        } else {
            if cell.status == CellStatus::Finished {
                cell.status = CellStatus::Pending;
            }
            pending.push(i);
        }
    }
    // Seeds outermost, as `host compare` runs them: an array cut short has
    // every objective on the same seeds.
    pending.sort_by_key(|&i| (study.cells[i].seed, study.cells[i].n_pistons, i));

    let mut text = format!("{HEADER}\n");
    for (row, &i) in pending.iter().enumerate() {
        let cell = &study.cells[i];
        let args = trainer_args(&CellJob {
            cell,
            grid: &study.grid,
            run_dir: dir.join(cell.rel_dir()),
            stderr_log: dir.join(LOGS_DIR).join(format!("{}.stderr", cell.id)),
            resume: false,
        });
        let args: Vec<String> = args
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        text.push_str(&format!("{row}\t{}\t{}\n", cell.id, args.join(" ")));
    }
    // The session the cluster's cells belong to: `collect` fills in its
    // wall time and peak parallelism, and run-cell checks its host build.
    study.sessions.push(Session {
        command: invocation.command.clone(),
        cwd: invocation.cwd.clone(),
        started_unix: unix_now(),
        wall_s: None,
        jobs: 0,
        host_sha256: invocation.host_sha256.clone(),
    });
    study.save(dir)?;
    write_atomically(&dir.join(PLAN_FILE), &text)?;

    let finished = study.cells.len() - pending.len();
    eprintln!(
        "study {}: {} cells, {finished} finished, {} to run; plan in {}",
        dir.display(),
        study.cells.len(),
        pending.len(),
        dir.join(PLAN_FILE).display()
    );
    if pending.is_empty() {
        eprintln!(
            "nothing to run: `host compare collect {}` builds the report",
            dir.display()
        );
    } else {
        eprintln!(
            "run rows 0..{} with `host compare run-cell {} --index I`, e.g. \
             `sbatch --array=0-{}%8 contrib/slurm/cells.sbatch {}`",
            pending.len() - 1,
            dir.display(),
            pending.len() - 1,
            dir.display()
        );
    }
    // The row count on stdout, for scripts.
    println!("{}", pending.len());
    Ok(ExitCode::SUCCESS)
}

/// Reads `plan.tsv`, checking that its rows are numbered 0, 1, 2, ...
pub fn read_plan(dir: &Path) -> anyhow::Result<Vec<PlanRow>> {
    let path = dir.join(PLAN_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
            "{} has no {PLAN_FILE}: plan the study first with `host compare ... --out {} --plan`",
            dir.display(),
            dir.display()
        ),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        bail!(
            "{} is not a plan written by `host compare --plan` (its first line is not `{}`)",
            path.display(),
            HEADER.replace('\t', "<tab>")
        );
    }
    let mut rows = Vec::new();
    for (n, line) in lines.enumerate() {
        let mut fields = line.split('\t');
        let index = fields.next().and_then(|f| f.parse::<usize>().ok());
        let cell_id = fields.next().filter(|c| !c.is_empty());
        match (index, cell_id) {
            (Some(index), Some(cell_id)) if index == n => rows.push(PlanRow {
                index,
                cell_id: cell_id.to_string(),
            }),
            _ => bail!(
                "{} line {} is damaged (expected `{n}<tab>cell id<tab>...`): plan again with --plan",
                path.display(),
                n + 2
            ),
        }
    }
    Ok(rows)
}

/// Temporary file, then rename: a reader never sees half a file.
pub fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", path.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
