//! Running a study's cells: at most J training processes at a time, each an
//! ordinary `host train` run; finished cells (a `summary.json` with
//! `"completed": true`) are skipped, crashed and interrupted cells rerun, and
//! every attempt is recorded in `study.json`.
//!
//! The process that trains a cell sits behind [`CellRunner`], so resuming can
//! be tested without real training.

use std::collections::VecDeque;
use std::ffi::OsString;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, bail};

use super::metrics::finished_summary;
use super::study::{
    Attempt, CELLS_DIR, Cell, CellStatus, Grid, LOGS_DIR, Session, Study, unix_now,
};

/// Everything a runner needs to train one cell.
pub struct CellJob<'a> {
    pub cell: &'a Cell,
    pub grid: &'a Grid,
    /// The run directory to pass as `--out` (absent when the job starts).
    pub run_dir: PathBuf,
    /// Where the trainer's stderr goes.
    pub stderr_log: PathBuf,
}

/// How a cell's process ended (the study decides "finished" from the run
/// directory, not from this).
#[derive(Clone, Debug)]
pub struct CellExit {
    /// e.g. `exit code 0`, `signal 9`.
    pub description: String,
}

/// Trains one cell. Implementations must write the run into `job.run_dir`
/// and may be called from several threads at once.
pub trait CellRunner: Sync {
    /// The exact command that trains the cell, for the manifest.
    fn command(&self, job: &CellJob) -> Vec<String>;
    /// Trains the cell, blocking until it ends. `Err` only when the process
    /// could not be started at all.
    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit>;
}

/// Reserved `--set` keys: the study sets them per cell.
pub const RESERVED_SETS: [&str; 3] = ["seed", "env.n_pistons", "episodes"];

/// The `host train` arguments of a cell (without the executable).
pub fn trainer_args(job: &CellJob) -> Vec<OsString> {
    let cell = job.cell;
    let mut args: Vec<OsString> = vec![
        "train".into(),
        "--objective".into(),
        cell.plugin_path.clone().into(),
    ];
    if let Some(preset) = &job.grid.preset {
        args.extend(["--preset".into(), preset.into()]);
    }
    // The grid's overrides, then the cell's row's own (a later --set wins).
    for set in job.grid.sets.iter().chain(&cell.sets) {
        args.extend(["--set".into(), set.into()]);
    }
    args.extend(["--set".into(), format!("seed={}", cell.seed).into()]);
    args.extend([
        "--set".into(),
        format!("env.n_pistons={}", cell.n_pistons).into(),
    ]);
    if let Some(episodes) = job.grid.episodes {
        args.extend(["--set".into(), format!("episodes={episodes}").into()]);
    }
    for p in &cell.params {
        args.extend(["--param".into(), format!("{}={}", p.name, p.value).into()]);
    }
    args.extend(["--out".into(), job.run_dir.clone().into(), "--quiet".into()]);
    args
}

/// Runs cells as `<exe> train ...` child processes.
pub struct TrainerProcess {
    pub exe: PathBuf,
}

impl CellRunner for TrainerProcess {
    fn command(&self, job: &CellJob) -> Vec<String> {
        std::iter::once(self.exe.clone().into_os_string())
            .chain(trainer_args(job))
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit> {
        let stderr = File::create(&job.stderr_log)
            .with_context(|| format!("cannot create {}", job.stderr_log.display()))?;
        let status = Command::new(&self.exe)
            .args(trainer_args(job))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .status()
            .with_context(|| format!("cannot start the trainer {}", self.exe.display()))?;
        Ok(CellExit {
            description: describe_status(status),
        })
    }
}

fn describe_status(status: std::process::ExitStatus) -> String {
    if let Some(code) = status.code() {
        return format!("exit code {code}");
    }
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            return format!("killed by signal {signal}");
        }
    }
    "ended without an exit code".to_string()
}

/// The last `max_lines` lines (at most 4 KiB) of a log file; empty if unreadable.
pub fn log_tail(path: &Path, max_lines: usize) -> String {
    const MAX_BYTES: u64 = 4096;
    let Ok(mut file) = File::open(path) else {
        return String::new();
    };
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if file
        .seek(SeekFrom::Start(len.saturating_sub(MAX_BYTES)))
        .is_err()
    {
        return String::new();
    }
    let mut bytes = Vec::new();
    if file.read_to_end(&mut bytes).is_err() {
        return String::new();
    }
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(max_lines)..].join("\n")
}

/// What a call of [`run_study`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunOutcome {
    /// Cells already finished before this call (skipped).
    pub skipped: usize,
    /// Cells trained and finished in this call.
    pub finished: usize,
    /// Cells that crashed in this call.
    pub crashed: Vec<String>,
}

/// Who started this study session.
#[derive(Clone, Debug)]
pub struct Invocation {
    pub command: Vec<String>,
    pub cwd: String,
    pub git_commit: Option<String>,
    /// SHA-256 of the trainer executable.
    pub host_sha256: Option<String>,
}

/// Creates or resumes the study in `dir` for `grid` and trains every cell
/// that is not finished, `jobs` at a time. A study may grow or shrink its
/// objectives, parameter values, piston counts and seeds between sessions,
/// but a study trained with other settings or plugin builds is refused (its
/// finished cells would not be comparable).
pub fn run_study(
    dir: &Path,
    grid: Grid,
    invocation: &Invocation,
    runner: &dyn CellRunner,
    jobs: usize,
    log_progress: bool,
) -> anyhow::Result<RunOutcome> {
    let mut study = open_study(dir, grid, invocation, log_progress)?;

    let mut outcome = RunOutcome::default();
    let mut queue = VecDeque::new();
    for (index, cell) in study.cells.iter_mut().enumerate() {
        let run_dir = dir.join(cell.rel_dir());
        if finished_summary(&run_dir).is_some() {
            cell.status = CellStatus::Finished;
            outcome.skipped += 1;
            continue;
        }
        if cell.status == CellStatus::Running {
            // The study process stopped while this cell trained.
            if let Some(last) = cell.attempts.last_mut() {
                last.outcome = "interrupted".to_string();
                last.stderr_tail =
                    log_tail(&dir.join(LOGS_DIR).join(format!("{}.stderr", cell.id)), 20);
            }
        }
        cell.status = CellStatus::Pending;
        queue.push_back(index);
    }
    // Seeds outermost, so a study stopped early has every objective on the same seeds.
    queue.make_contiguous().sort_by_key(|&i| {
        let c = &study.cells[i];
        (c.seed, c.n_pistons, i)
    });

    let session_start = Instant::now();
    study.sessions.push(Session {
        command: invocation.command.clone(),
        cwd: invocation.cwd.clone(),
        started_unix: unix_now(),
        wall_s: None,
        jobs,
        cells_run: 0,
        host_sha256: invocation.host_sha256.clone(),
    });
    study.save(dir)?;

    let total = queue.len();
    let state = Mutex::new(Shared {
        study,
        queue,
        outcome,
        done: 0,
    });
    let first_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, total.max(1)) {
            scope.spawn(|| {
                if let Err(e) = worker(dir, &state, runner, total, log_progress) {
                    let mut slot = first_error.lock().unwrap_or_else(|p| p.into_inner());
                    slot.get_or_insert(e);
                }
            });
        }
    });
    let mut shared = state.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(session) = shared.study.sessions.last_mut() {
        session.wall_s = Some(session_start.elapsed().as_secs_f64());
        session.cells_run = shared.done;
    }
    shared.study.save(dir)?;
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(shared.outcome)
}

/// Creates the study in `dir` for `grid`, or loads the one there and grows
/// it to `grid` (refused if its training settings or plugin builds differ).
/// Nothing is saved yet.
pub fn open_study(
    dir: &Path,
    grid: Grid,
    invocation: &Invocation,
    log_progress: bool,
) -> anyhow::Result<Study> {
    std::fs::create_dir_all(dir.join(CELLS_DIR))
        .and_then(|_| std::fs::create_dir_all(dir.join(LOGS_DIR)))
        .with_context(|| format!("cannot create the study folder {}", dir.display()))?;
    Ok(match Study::load(dir)? {
        Some(mut existing) => {
            check_compatible(&existing.grid, &grid, dir)?;
            if existing.grid != grid {
                let dropped = adopt_grid(&mut existing, grid);
                if log_progress && dropped > 0 {
                    eprintln!(
                        "{dropped} cells of the study's earlier grid are not in this one: \
                         left out of the report, their runs kept in {CELLS_DIR}/"
                    );
                }
            }
            existing
        }
        None => Study::new(grid, invocation.git_commit.clone()),
    })
}

struct Shared {
    study: Study,
    queue: VecDeque<usize>,
    outcome: RunOutcome,
    done: usize,
}

fn worker(
    dir: &Path,
    state: &Mutex<Shared>,
    runner: &dyn CellRunner,
    total: usize,
    log_progress: bool,
) -> anyhow::Result<()> {
    loop {
        // Claim a cell and record the attempt before starting it.
        let (index, cell, grid, job_paths) = {
            let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
            let Some(index) = s.queue.pop_front() else {
                return Ok(());
            };
            let cell = s.study.cells[index].clone();
            let run_dir = dir.join(cell.rel_dir());
            let stderr_log = dir.join(LOGS_DIR).join(format!("{}.stderr", cell.id));
            // Whatever is there is an unfinished run; the trainer starts afresh.
            if run_dir.exists() {
                std::fs::remove_dir_all(&run_dir).with_context(|| {
                    format!("cannot clear the unfinished run {}", run_dir.display())
                })?;
            }
            let grid = s.study.grid.clone();
            let command = runner.command(&CellJob {
                cell: &cell,
                grid: &grid,
                run_dir: run_dir.clone(),
                stderr_log: stderr_log.clone(),
            });
            let c = &mut s.study.cells[index];
            c.status = CellStatus::Running;
            c.attempts.push(Attempt {
                started_unix: unix_now(),
                wall_s: None,
                outcome: "running".to_string(),
                exit: None,
                stderr_tail: String::new(),
                command,
                host: None,
                cpu_model: None,
            });
            s.study.save(dir)?;
            (index, cell, grid, (run_dir, stderr_log))
        };

        let (run_dir, stderr_log) = job_paths;
        let job = CellJob {
            cell: &cell,
            grid: &grid,
            run_dir: run_dir.clone(),
            stderr_log: stderr_log.clone(),
        };
        let started = Instant::now();
        let exit = runner.run(&job);
        let wall_s = started.elapsed().as_secs_f64();
        let finished = finished_summary(&run_dir).is_some();

        let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
        s.done += 1;
        let done = s.done;
        let exit_text = match &exit {
            Ok(e) => e.description.clone(),
            Err(e) => format!("could not start: {e:#}"),
        };
        let c = &mut s.study.cells[index];
        c.status = if finished {
            CellStatus::Finished
        } else {
            CellStatus::Crashed
        };
        if let Some(a) = c.attempts.last_mut() {
            a.wall_s = Some(wall_s);
            a.exit = Some(exit_text.clone());
            a.outcome = if finished { "finished" } else { "crashed" }.to_string();
            if !finished {
                a.stderr_tail = log_tail(&stderr_log, 20);
            }
        }
        if finished {
            s.outcome.finished += 1;
        } else {
            s.outcome.crashed.push(cell.id.clone());
        }
        s.study.save(dir)?;
        drop(s);
        if log_progress {
            if finished {
                eprintln!("[{done}/{total}] finished {} in {wall_s:.0} s", cell.id);
            } else {
                eprintln!(
                    "[{done}/{total}] CRASHED {} after {wall_s:.0} s ({exit_text}); log: {}",
                    cell.id,
                    stderr_log.display()
                );
            }
        }
        // The trainer cannot be started at all: every other cell would fail the same way.
        exit?;
    }
}

/// Whether a study made for `existing` can continue as `requested`: the same
/// training settings (episodes, preset, `--set` overrides) and the same
/// objective for every plugin both name (the same file, or a rebuild with
/// the same outputs: [`PluginRecord::same_objective`]). Objectives, parameter values, piston counts and
/// seeds may change: a study grows by adding seeds, say, without retraining.
fn check_compatible(existing: &Grid, requested: &Grid, dir: &Path) -> anyhow::Result<()> {
    let mut diffs = Vec::new();
    for old in &existing.objectives {
        if let Some(new) = requested.objectives.iter().find(|p| p.key == old.key)
            && !old.same_objective(new)
        {
            let why = if old.behaviour_sha256.is_some() {
                "its outputs on the probe differ"
            } else {
                "the study predates output fingerprints, so only the file could be compared"
            };
            diffs.push(format!(
                "plugin {} changed since the study began (file sha256 {} then, {} now; {why})",
                old.key,
                &old.sha256[..old.sha256.len().min(16)],
                &new.sha256[..new.sha256.len().min(16)]
            ));
        }
    }
    if existing.episodes != requested.episodes {
        diffs.push(format!(
            "--episodes {:?} instead of {:?}",
            requested.episodes, existing.episodes
        ));
    }
    if existing.preset != requested.preset {
        diffs.push(format!(
            "--preset {:?} instead of {:?}",
            requested.preset, existing.preset
        ));
    }
    if existing.sets != requested.sets {
        diffs.push(format!(
            "--set {:?} instead of {:?}",
            requested.sets, existing.sets
        ));
    }
    // A cell id both grids have must mean the same training (a grid-file
    // row renamed onto another's settings, or its --set changed, would
    // otherwise reuse runs of other settings).
    let old_cells = existing.cells();
    for new in requested.cells() {
        if let Some(old) = old_cells.iter().find(|c| c.id == new.id)
            && old.settings() != new.settings()
        {
            diffs.push(format!(
                "cell {} was {:?}, now {:?} (objective, parameters, row --sets)",
                new.id,
                old.settings(),
                new.settings()
            ));
            break;
        }
    }
    if diffs.is_empty() {
        return Ok(());
    }
    bail!(
        "{} holds a study trained with other settings ({}); its finished cells would not be \
         comparable. Resume it with its original settings (see its study.json; objectives, \
         --param values, piston counts and seeds may change) or choose a new --out",
        dir.display(),
        diffs.join("; ")
    )
}

/// The study continued as `grid`: cells both grids share keep their status
/// and attempts, new cells start pending. Returns how many earlier cells are
/// no longer in the grid (their runs stay in cells/ and count again if a
/// later grid includes them).
fn adopt_grid(study: &mut Study, grid: Grid) -> usize {
    let mut old: Vec<Cell> = std::mem::take(&mut study.cells);
    study.cells = grid
        .cells()
        .into_iter()
        .map(|new| match old.iter().position(|c| c.id == new.id) {
            Some(i) => Cell {
                plugin_path: new.plugin_path,
                row: new.row,
                ..old.swap_remove(i)
            },
            None => new,
        })
        .collect();
    study.grid = grid;
    old.len()
}
