//! `host compare run-cell S --index I`: trains row I of a planned study's
//! `plan.tsv` on whatever machine runs it, as one task of an array job.
//!
//! Many tasks on many machines share the study folder, so a task writes
//! nothing that another task writes: it reads `study.json` and `plan.tsv`,
//! holds the cell's claim (`claims/<cell>/.lock`, an advisory lock the kernel
//! frees when the task dies, so a requeued task can take it again), trains
//! in the cell's own run directory, and records its attempt in a file of its
//! own (`attempts/<cell>/<host>-<pid>-<start>.json`). `host compare collect`
//! is the only writer of `study.json`.
//!
//! SIGTERM (Slurm's `--signal`, preemption, `scancel --signal=TERM`) makes
//! the trainer save a checkpoint and stop; the task then exits with
//! [`REQUEUE_EXIT`], and the next attempt resumes that checkpoint.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Parser;
use serde::{Deserialize, Serialize};

use super::cell_claim::claim;
use super::metrics::finished_summary;
use super::plan::{PLAN_FILE, read_plan, write_atomically};
use super::plugin_info::is_recorded_objective;
use super::provenance::file_sha256;
use super::runner::{CellJob, trainer_args};
use super::study::{Attempt, AttemptOutcome, Cell, LOGS_DIR, Study, unix_now};
use crate::lock::host_name;
use crate::objective::Objective;
use crate::train::args::TrainArgs;

/// Folder of the attempt records inside the study folder.
pub const ATTEMPTS_DIR: &str = "attempts";
/// The exit status of a task stopped by SIGTERM after saving a checkpoint
/// (EX_TEMPFAIL: "try again"); the array script requeues the task on it.
pub const REQUEUE_EXIT: u8 = 75;
/// What the trainer returns when a signal stopped it.
const TRAINER_INTERRUPTED: u8 = 130;

#[derive(clap::Args, Debug)]
#[command(after_help = "Exit status: 0 the cell is finished (now or before), \
    75 stopped by SIGTERM with a checkpoint saved (requeue the task: it resumes), \
    1 the cell failed or cannot run here.")]
pub struct RunCellArgs {
    /// The study folder, planned with `host compare ... --out S --plan` and
    /// shared by every machine that runs cells.
    pub study: PathBuf,
    /// The row of S/plan.tsv to train (0-based; Slurm: $SLURM_ARRAY_TASK_ID).
    #[arg(long)]
    pub index: usize,
}

/// One attempt at a cell by `run-cell`, in its own file: the attempt as
/// study.json will hold it (`collect` folds it in) and the task's own facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptRecord {
    pub cell: String,
    pub index: usize,
    pub pid: u32,
    #[serde(default)]
    pub ended_unix: Option<f64>,
    /// The checkpoint this attempt resumed, if any.
    #[serde(default)]
    pub resumed_from: Option<String>,
    /// The scheduler's id of this task (Slurm `JOBID_TASKID`), if any.
    #[serde(default)]
    pub scheduler_task: Option<String>,
    /// Its start, time, outcome, exit and trainer arguments, and the
    /// machine (`host`, `cpu_model`: always set by `run-cell`).
    #[serde(flatten)]
    pub attempt: Attempt,
}

impl AttemptRecord {
    /// The machine the task ran on.
    pub fn host(&self) -> &str {
        self.attempt.host.as_deref().unwrap_or_default()
    }
}

pub fn run_cell(args: RunCellArgs) -> anyhow::Result<ExitCode> {
    // A SIGTERM from here on saves and stops instead of killing the task.
    crate::train::interrupt::install_interrupt_handler();
    let dir = &args.study;
    let study = Study::load_existing(dir)?;
    let cell = planned_cell(&study, dir, args.index)?;
    check_builds(&study, cell)?;
    let run_dir = dir.join(cell.rel_dir());
    if finished_summary(&run_dir).is_some() || super::pack::packed_ids(dir)?.contains(&cell.id) {
        println!("{} is already finished; nothing to do", cell.id);
        return Ok(ExitCode::SUCCESS);
    }
    let _claim = claim(dir, &cell.id)?;
    // Another task may have finished it between the check and the claim.
    if finished_summary(&run_dir).is_some() {
        println!("{} is already finished; nothing to do", cell.id);
        return Ok(ExitCode::SUCCESS);
    }
    if let super::metrics::RunState::Damaged(why) = super::metrics::run_state(&run_dir) {
        // Its metrics are not what its summary says: no part of it can be
        // trusted (a checkpoint may be the other writer's).
        eprintln!("{}: {why}; training it again from the start", cell.id);
        super::runner::clear_run(&run_dir)?;
    }
    // Shared memory of runs that died on this node (a killed earlier task).
    crate::cleanup::sweep_quietly();

    let resumed_from = crate::rundir::checkpoint::latest(&run_dir).ok();
    let argv = cell_argv(&study, cell, dir, resumed_from.is_some())?;
    let mut record = AttemptRecord {
        cell: cell.id.clone(),
        index: args.index,
        pid: std::process::id(),
        ended_unix: None,
        resumed_from: resumed_from.as_ref().map(|p| p.display().to_string()),
        scheduler_task: scheduler_task(),
        attempt: Attempt {
            started_unix: unix_now(),
            wall_s: None,
            outcome: AttemptOutcome::Running,
            exit: None,
            stderr_tail: String::new(),
            command: argv
                .iter()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            host: Some(host_name()),
            cpu_model: Some(cpu_model()),
        },
    };
    let record_path = record_path(dir, &record);
    write_record(&record_path, &record)?;
    eprintln!(
        "{} (row {}) on {}: {}",
        cell.id,
        args.index,
        record.host(),
        match &record.resumed_from {
            Some(c) => format!("resuming {c}"),
            None => "starting".into(),
        }
    );

    let started = Instant::now();
    let result = train_in_process(argv);
    record.attempt.wall_s = Some(started.elapsed().as_secs_f64());
    record.ended_unix = Some(unix_now());
    let (outcome, exit, code) = outcome_of(&result, finished_summary(&run_dir).is_some());
    record.attempt.outcome = outcome;
    record.attempt.exit = Some(exit);
    write_record(&record_path, &record)?;
    eprintln!(
        "{} {outcome} after {:.0} s",
        cell.id,
        started.elapsed().as_secs_f64()
    );
    result?;
    Ok(code)
}

/// The trainer arguments of this attempt: resume the cell's checkpoint, or
/// start afresh (clearing a run killed before its first checkpoint).
fn cell_argv(
    study: &Study,
    cell: &Cell,
    dir: &Path,
    resume: bool,
) -> anyhow::Result<Vec<OsString>> {
    let run_dir = dir.join(cell.rel_dir());
    if !resume {
        // Under the run's own lock: a trainer still writing it is refused,
        // never deleted under.
        super::runner::clear_run(&run_dir)?;
    }
    Ok(trainer_args(&CellJob {
        cell,
        grid: &study.grid,
        run_dir,
        stderr_log: dir.join(LOGS_DIR).join(format!("{}.stderr", cell.id)),
        resume,
    }))
}

/// The attempt's outcome, its exit in words, and the task's exit status.
fn outcome_of(
    result: &anyhow::Result<ExitCode>,
    finished: bool,
) -> (AttemptOutcome, String, ExitCode) {
    match result {
        _ if finished => (
            AttemptOutcome::Finished,
            "exit code 0".to_string(),
            ExitCode::SUCCESS,
        ),
        Ok(c) if *c == ExitCode::from(TRAINER_INTERRUPTED) => (
            AttemptOutcome::Interrupted,
            format!("stopped by a signal, checkpoint saved: exit code {REQUEUE_EXIT}"),
            ExitCode::from(REQUEUE_EXIT),
        ),
        Ok(_) => (
            AttemptOutcome::Crashed,
            "the trainer ended without finishing".to_string(),
            ExitCode::FAILURE,
        ),
        Err(e) => (
            AttemptOutcome::Crashed,
            format!("error: {e:#}"),
            ExitCode::FAILURE,
        ),
    }
}

/// The cell of plan row `index`, refused if the row or the cell is missing.
fn planned_cell<'a>(study: &'a Study, dir: &Path, index: usize) -> anyhow::Result<&'a Cell> {
    let plan = read_plan(dir)?;
    let Some(row) = plan.get(index) else {
        bail!(
            "--index {index} is not a row of {}: it has {} (rows 0..{}); \
             give an index in that range (an array of --array=0-{})",
            dir.join(PLAN_FILE).display(),
            plan.len(),
            plan.len().saturating_sub(1),
            plan.len().saturating_sub(1)
        );
    };
    study.cells.iter().find(|c| c.id == row.cell_id).with_context(|| {
        format!(
            "{} row {index} names cell {}, which the study's grid no longer has: plan again with --plan",
            dir.join(PLAN_FILE).display(),
            row.cell_id
        )
    })
}

/// Refuses a host binary or plugin other than the ones the study was
/// planned with: its cells would not be comparable.
fn check_builds(study: &Study, cell: &Cell) -> anyhow::Result<()> {
    let planned = study
        .sessions
        .iter()
        .rev()
        .find_map(|s| s.host_sha256.clone());
    let exe = std::env::current_exe().context("cannot find this host executable")?;
    let mine = file_sha256(&exe);
    if let Some(planned) = &planned
        && mine.as_ref() != Some(planned)
    {
        bail!(
            "this host binary {} (sha256 {}) is not the build that planned the study (sha256 {}): \
             run the same build on every machine (e.g. from the shared folder), or plan the study \
             again with this build",
            exe.display(),
            short(mine.as_deref().unwrap_or("unreadable")),
            short(planned)
        );
    }
    let Some(plugin) = study
        .grid
        .objectives
        .iter()
        .find(|o| o.key == cell.objective)
    else {
        bail!(
            "the study has no objective {} for cell {}",
            cell.objective,
            cell.id
        );
    };
    match file_sha256(&plugin.path) {
        Some(sha) if sha == plugin.sha256 => Ok(()),
        Some(sha) => {
            let rebuilt_same = Objective::load(&plugin.path)
                .is_ok_and(|objective| is_recorded_objective(&objective, plugin));
            if rebuilt_same {
                return Ok(());
            }
            bail!(
                "the plugin {} (sha256 {}) is not the build the study was planned with (sha256 {}), \
                 and its outputs differ from that build's: restore that build on this machine or plan a new study",
                plugin.path.display(),
                short(&sha),
                short(&plugin.sha256)
            )
        }
        None => bail!(
            "cannot read the plugin {} on {}: every machine needs it at that path (a shared folder)",
            plugin.path.display(),
            host_name()
        ),
    }
}

fn short(sha: &str) -> &str {
    &sha[..sha.len().min(16)]
}

fn record_path(dir: &Path, record: &AttemptRecord) -> PathBuf {
    dir.join(ATTEMPTS_DIR).join(&record.cell).join(format!(
        "{}-{}-{}.json",
        super::study::file_safe(record.host()),
        record.pid,
        (record.attempt.started_unix * 1000.0) as u64
    ))
}

fn write_record(path: &Path, record: &AttemptRecord) -> anyhow::Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    write_atomically(path, &serde_json::to_string_pretty(record)?)
}

/// Every attempt record of the study, unreadable files named in the error.
pub fn read_records(dir: &Path) -> anyhow::Result<Vec<AttemptRecord>> {
    let root = dir.join(ATTEMPTS_DIR);
    let mut records = Vec::new();
    let Ok(cells) = std::fs::read_dir(&root) else {
        return Ok(records);
    };
    for cell in cells.filter_map(Result::ok) {
        let Ok(files) = std::fs::read_dir(cell.path()) else {
            continue;
        };
        for file in files.filter_map(Result::ok) {
            let path = file.path();
            if path.extension().and_then(|e| e.to_str()) != Some("json") {
                continue;
            }
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let record: AttemptRecord = serde_json::from_str(&text).with_context(|| {
                format!("{} is not an attempt record of run-cell", path.display())
            })?;
            records.push(record);
        }
    }
    records.sort_by(|a, b| a.attempt.started_unix.total_cmp(&b.attempt.started_unix));
    Ok(records)
}

/// Trains in this process, as `host train ARGS` would: SIGTERM reaches the
/// trainer's own handler, and a killed task leaves no orphan trainer.
fn train_in_process(argv: Vec<OsString>) -> anyhow::Result<ExitCode> {
    #[derive(Parser)]
    #[command(name = "host")]
    struct Host {
        #[command(subcommand)]
        command: Train,
    }
    #[derive(clap::Subcommand)]
    enum Train {
        Train(TrainArgs),
    }
    let parsed = Host::try_parse_from(std::iter::once(OsString::from("host")).chain(argv))
        .context("the cell's trainer arguments")?;
    let Train::Train(args) = parsed.command;
    crate::train::cli::run_train(args)
}

/// The CPU's model name (`/proc/cpuinfo`), or `unknown`.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string())
}

/// Slurm's `JOBID_TASKID` (or the plain job id), when run by Slurm.
fn scheduler_task() -> Option<String> {
    let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    match (var("SLURM_ARRAY_JOB_ID"), var("SLURM_ARRAY_TASK_ID")) {
        (Some(job), Some(task)) => Some(format!("slurm {job}_{task}")),
        _ => var("SLURM_JOB_ID").map(|j| format!("slurm {j}")),
    }
}
