//! Running a study's cells: at most J training processes at a time, each an
//! ordinary `host train` run of one cell, or with `--group-seeds N` a seed
//! group (`host train --seeds`) of up to N cells that differ only in their
//! seed ([`super::groups`]), each seed in its own cell folder; finished cells
//! (a `summary.json` with `"completed": true`) are skipped, crashed and
//! interrupted cells rerun from their checkpoints, and
//! every attempt is recorded in `study.json`, one per cell.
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

use super::groups::{Job, plan_jobs, run_dir_template};
use super::metrics::{RunState, finished_summary, run_state};
use super::pack::packed_ids;
use super::study::{
    Attempt, AttemptOutcome, CELLS_DIR, Cell, CellStatus, Grid, LOGS_DIR, Session, Study, unix_now,
};

/// Everything a runner needs to train one cell.
pub struct CellJob<'a> {
    pub cell: &'a Cell,
    pub grid: &'a Grid,
    /// The run directory to pass as `--out` (absent when the job starts).
    pub run_dir: PathBuf,
    /// Where the trainer's stderr goes.
    pub stderr_log: PathBuf,
    /// Continue the run's checkpoint (else the run starts afresh).
    pub resume: bool,
}

/// How a cell's process ended (the study decides "finished" from the run
/// directory, not from this).
#[derive(Clone, Debug)]
pub struct CellExit {
    /// e.g. `exit code 0`, `signal 9`.
    pub description: String,
}

/// Everything a runner needs to train a seed group of cells in one process.
pub struct GroupJob<'a> {
    /// The group's cells, in seed order; they differ only in their seed.
    pub cells: Vec<&'a Cell>,
    pub grid: &'a Grid,
    /// Each seed's run directory with its seed as `{seed}`
    /// (`<study>/cells/alr-n15-s{seed}`), as `host train` takes it.
    pub run_dirs: PathBuf,
    /// Each cell's stderr log, in `cells` order: each gets the group's stderr.
    pub stderr_logs: Vec<PathBuf>,
    /// Continue every cell's checkpoint (else every cell starts afresh).
    pub resume: bool,
}

/// Trains one cell. Implementations must write the run into `job.run_dir`
/// and may be called from several threads at once.
pub trait CellRunner: Sync {
    /// The exact command that trains the cell, for the manifest.
    fn command(&self, job: &CellJob) -> Vec<String>;
    /// Trains the cell, blocking until it ends. `Err` only when the process
    /// could not be started at all.
    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit>;
    /// The exact command that trains a seed group, for the manifest.
    fn group_command(&self, job: &GroupJob) -> Vec<String> {
        lossy(group_trainer_args(job))
    }
    /// Trains a seed group, each seed into its cell's run directory,
    /// blocking until it ends. `Err` only when the process could not be
    /// started at all.
    fn run_group(&self, _job: &GroupJob) -> anyhow::Result<CellExit> {
        bail!("this runner trains one cell per process: run the study with --group-seeds 1")
    }
}

fn lossy(args: impl IntoIterator<Item = OsString>) -> Vec<String> {
    args.into_iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect()
}

/// Reserved `--set` keys: the study sets them per cell.
pub const RESERVED_SETS: [&str; 3] = ["seed", "env.n_pistons", "episodes"];

/// The `host train` arguments of a cell (without the executable).
pub fn trainer_args(job: &CellJob) -> Vec<OsString> {
    let mut args = if job.resume {
        resume_args(&job.run_dir, job.cell, job.grid)
    } else {
        let mut args = cell_settings_args(job.cell, job.grid, Some(job.cell.seed));
        args.extend(["--out".into(), job.run_dir.clone().into()]);
        args
    };
    args.push("--quiet".into());
    args
}

/// `train --resume RUN`, with the study's record of the plugin's outputs:
/// a cell begun with another build of the same plugin (another checkout or
/// machine: other file bytes, the same numbers) resumes with this one.
fn resume_args(run: &Path, cell: &Cell, grid: &Grid) -> Vec<OsString> {
    // The study's plugin, not the file the cell's config.toml names: a
    // study moved to another folder or machine continues with its plugins
    // where they are now (the trainer checks they compute the same numbers).
    let mut args: Vec<OsString> = vec![
        "train".into(),
        "--resume".into(),
        run.into(),
        "--objective".into(),
        cell.plugin_path.clone().into(),
    ];
    let outputs = grid
        .objectives
        .iter()
        .find(|p| p.key == cell.objective)
        .and_then(|p| p.behaviour_sha256.clone());
    if let Some(outputs) = outputs {
        args.extend(["--recorded-outputs".into(), outputs.into()]);
    }
    args
}

/// The `host train --seeds` arguments of a seed group (without the
/// executable): a fresh group's settings, or `--resume` of its cells.
pub fn group_trainer_args(job: &GroupJob) -> Vec<OsString> {
    let seeds = job
        .cells
        .iter()
        .map(|c| c.seed.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let mut args: Vec<OsString> = match job.cells.first() {
        Some(first) if !job.resume => {
            let mut args = cell_settings_args(first, job.grid, None);
            args.extend(["--out".into(), job.run_dirs.clone().into()]);
            args
        }
        Some(first) => resume_args(&job.run_dirs, first, job.grid),
        None => vec![
            "train".into(),
            "--resume".into(),
            job.run_dirs.clone().into(),
        ],
    };
    args.extend(["--seeds".into(), seeds.into(), "--quiet".into()]);
    args
}

/// `train` and the settings of `cell`: its plugin, the grid's preset and
/// overrides, its own, its seed (unless None: a group's seeds are its
/// own), agent count, episodes and parameters.
fn cell_settings_args(cell: &Cell, grid: &Grid, seed: Option<u64>) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec![
        "train".into(),
        "--objective".into(),
        cell.plugin_path.clone().into(),
    ];
    if let Some(preset) = &grid.preset {
        args.extend(["--preset".into(), preset.into()]);
    }
    // The grid's overrides, then the cell's row's own (a later --set wins).
    for set in grid.sets.iter().chain(&cell.sets) {
        args.extend(["--set".into(), set.into()]);
    }
    if let Some(seed) = seed {
        args.extend(["--set".into(), format!("seed={seed}").into()]);
    }
    args.extend([
        "--set".into(),
        format!("{}={}", grid.agents_key(), cell.n_pistons).into(),
    ]);
    if let Some(episodes) = grid.episodes {
        args.extend(["--set".into(), format!("episodes={episodes}").into()]);
    }
    for p in &cell.params {
        args.extend(["--param".into(), format!("{}={}", p.name, p.value).into()]);
    }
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
        let status = dies_with_this_process(Command::new(&self.exe).args(trainer_args(job)))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .status()
            .with_context(|| format!("cannot start the trainer {}", self.exe.display()))?;
        Ok(CellExit {
            description: describe_status(status),
        })
    }

    fn group_command(&self, job: &GroupJob) -> Vec<String> {
        lossy(std::iter::once(self.exe.clone().into_os_string()).chain(group_trainer_args(job)))
    }

    fn run_group(&self, job: &GroupJob) -> anyhow::Result<CellExit> {
        let log = group_log(&job.stderr_logs)?;
        let status = dies_with_this_process(Command::new(&self.exe).args(group_trainer_args(job)))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .status()
            .with_context(|| format!("cannot start the trainer {}", self.exe.display()))?;
        Ok(CellExit {
            description: describe_status(status),
        })
    }
}

/// Makes the child get SIGKILL when the thread that started it ends, so a
/// study killed by any means (SIGKILL included) takes its trainers with it:
/// a trainer left running would go on writing a cell that the next study
/// session trains again, two writers on one run. The kernel's parent-death
/// signal fires when the spawning *thread* ends; every trainer is started by
/// a worker thread that waits for it, so that thread outlives it unless the
/// whole study dies. A trainer's own worker processes follow it (the pool
/// sees its host gone). The signal is SIGTERM, which a trainer takes as it
/// takes Ctrl-C: it saves a checkpoint of the updates it has done and exits
/// (130), so a study killed (or Ctrl-C'd at a terminal, where the study
/// dies first) loses nothing its trainers had learnt; SIGKILL would cost
/// every update since their last periodic checkpoint.
fn dies_with_this_process(command: &mut Command) -> &mut Command {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: getpid is async-signal-safe and called before the fork.
        let parent = unsafe { libc::getpid() };
        // SAFETY: the hook runs in the forked child before exec and calls
        // only async-signal-safe functions (prctl, getppid); it allocates
        // nothing (io::Error::from_raw_os_error and last_os_error do not).
        unsafe {
            command.pre_exec(move || {
                if libc::prctl(
                    libc::PR_SET_PDEATHSIG,
                    libc::SIGTERM as libc::c_ulong,
                    0,
                    0,
                    0,
                ) != 0
                {
                    return Err(std::io::Error::last_os_error());
                }
                // The study may have died between the fork and the prctl:
                // the signal would then never come, so do not start at all.
                if libc::getppid() != parent {
                    return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
                }
                Ok(())
            })
        };
    }
    command
}

/// The file a group's trainer writes its stderr to: every cell's log path
/// is a hard link to it, so each cell's log holds the group's whole stderr
/// as it comes. The trainer writes the file itself, not through a pipe of
/// this process: a study killed mid-group (Ctrl-C reaches both) would
/// otherwise leave the trainer writing its checkpoint messages into a
/// closed pipe, and it would fail while saving its seeds.
fn group_log(paths: &[PathBuf]) -> anyhow::Result<File> {
    let (first, rest) = paths
        .split_first()
        .context("internal: a seed group without cells")?;
    let file = File::create(first).with_context(|| format!("cannot create {}", first.display()))?;
    for path in rest {
        match std::fs::remove_file(path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("cannot replace {}", path.display())),
        }
        std::fs::hard_link(first, path)
            .with_context(|| format!("cannot link {} to {}", path.display(), first.display()))?;
    }
    Ok(file)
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

/// Seconds from `started_unix` to the last write of the run's metrics, for an
/// attempt whose end no study process saw; `None` if the run wrote nothing
/// since it started (its metrics are older than the attempt).
fn seconds_to_last_write(run_dir: &Path, started_unix: f64) -> Option<f64> {
    let modified = std::fs::metadata(run_dir.join("metrics.jsonl"))
        .and_then(|m| m.modified())
        .ok()?;
    let unix = modified
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_secs_f64();
    // File times come from the kernel's coarse clock, a few ms behind the
    // clock that stamped the start: a write just after the start may read
    // as just before it.
    (unix + 1.0 >= started_unix).then(|| (unix - started_unix).max(0.0))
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

/// How a study session trains its cells.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Training processes at a time.
    pub jobs: usize,
    /// Seeds of one configuration per process at most (1: every cell alone).
    pub group_seeds: usize,
    /// Progress lines on stderr.
    pub log_progress: bool,
}

/// Creates or resumes the study in `dir` for `grid` and trains every cell
/// that is not finished, `jobs` at a time, each cell in a process of its
/// own. A study may grow or shrink its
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
    let options = RunOptions {
        jobs,
        group_seeds: 1,
        log_progress,
    };
    run_study_with(dir, grid, invocation, runner, &options)
}

/// [`run_study`] with seed groups: cells that differ only in their seed
/// train up to `options.group_seeds` per process.
pub fn run_study_with(
    dir: &Path,
    grid: Grid,
    invocation: &Invocation,
    runner: &dyn CellRunner,
    options: &RunOptions,
) -> anyhow::Result<RunOutcome> {
    let (jobs, log_progress) = (options.jobs, options.log_progress);
    let mut study = open_study(dir, grid, invocation, log_progress)?;

    refuse_live_writers(dir, &study)?;
    let (outcome, mut pending) = settle_cells(dir, &mut study, log_progress)?;
    // Seeds outermost, so a study stopped early has every objective on the same seeds.
    pending.sort_by_key(|&i| {
        let c = &study.cells[i];
        (c.seed, c.n_pistons, i)
    });
    let plan = plan_jobs(&study, dir, &pending, options.group_seeds)?;
    if log_progress {
        for (why, cells) in &plan.ungrouped {
            eprintln!("{cells} cells train one seed per process: {why}");
        }
    }

    let session_start = Instant::now();
    study.sessions.push(Session {
        command: invocation.command.clone(),
        cwd: invocation.cwd.clone(),
        started_unix: unix_now(),
        wall_s: None,
        jobs,
        host_sha256: invocation.host_sha256.clone(),
    });
    study.save(dir)?;

    let total = pending.len();
    let processes = plan.jobs.len();
    let state = Mutex::new(Shared {
        study,
        queue: plan.jobs.into(),
        outcome,
        done: 0,
    });
    let first_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, processes.max(1)) {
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
    }
    shared.study.save(dir)?;
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(shared.outcome)
}

/// Sets each cell's status from its run directory before a session trains:
/// finished (in its folder or the study's pack) cells are skipped, a damaged
/// run is cleared, an attempt the stopped study left running gets the
/// outcome it really had. Returns the skipped count and the cells to train.
fn settle_cells(
    dir: &Path,
    study: &mut Study,
    log_progress: bool,
) -> anyhow::Result<(RunOutcome, Vec<usize>)> {
    let mut outcome = RunOutcome::default();
    let mut pending = Vec::new();
    let packed = packed_ids(dir)?;
    for (index, cell) in study.cells.iter_mut().enumerate() {
        let run_dir = dir.join(cell.rel_dir());
        match run_state(&run_dir) {
            RunState::Finished(summary) => {
                if cell.status == CellStatus::Running
                    && let Some(last) = cell.attempts.last_mut()
                    && last.outcome == AttemptOutcome::Running
                {
                    // A trainer the stopped study left running finished
                    // the cell: its attempt did finish, its end unseen.
                    last.outcome = AttemptOutcome::Finished;
                    last.exit = Some("finished after its study process stopped".to_string());
                    last.wall_s = last
                        .wall_s
                        .or_else(|| seconds_to_last_write(&run_dir, last.started_unix))
                        .or(summary.wall_time_s);
                }
                cell.status = CellStatus::Finished;
                outcome.skipped += 1;
                continue;
            }
            // Committed in the study's pack (a study resumed from the
            // repository): finished, though no run directory holds it.
            _ if packed.contains(&cell.id) => {
                cell.status = CellStatus::Finished;
                outcome.skipped += 1;
                continue;
            }
            RunState::Damaged(why) => {
                // Its metrics are not what its summary says: no part of the
                // run can be trusted, so it trains again from the start.
                if log_progress {
                    eprintln!("{}: {why}; training it again from the start", cell.id);
                }
                clear_run(&run_dir)?;
            }
            RunState::Unfinished => {}
        }
        if cell.status == CellStatus::Running {
            // The study process stopped while this cell trained.
            if let Some(last) = cell.attempts.last_mut() {
                last.outcome = AttemptOutcome::Interrupted;
                last.stderr_tail =
                    log_tail(&dir.join(LOGS_DIR).join(format!("{}.stderr", cell.id)), 20);
                // Nobody saw it end: its time is until its last metrics write.
                last.wall_s = last
                    .wall_s
                    .or_else(|| seconds_to_last_write(&run_dir, last.started_unix));
            }
        }
        cell.status = CellStatus::Pending;
        pending.push(index);
    }
    Ok((outcome, pending))
}

/// Refuses to start while any live process holds the lock of one of the
/// study's cell runs: a trainer of an earlier study session (one started by
/// an older build that did not stop its trainers, or by hand) would go on
/// writing the cell this session trains, and the two runs would mix.
fn refuse_live_writers(dir: &Path, study: &Study) -> anyhow::Result<()> {
    let busy: Vec<String> = study
        .cells
        .iter()
        .filter_map(|c| {
            let run_dir = dir.join(c.rel_dir());
            crate::lock::holder(&run_dir).map(|who| format!("{} ({who})", run_dir.display()))
        })
        .collect();
    if busy.is_empty() {
        return Ok(());
    }
    bail!(
        "{} cell runs of the study {} are being written by another process: {}. \
         Probably trainers of an earlier `host compare` on this folder that was killed; \
         wait for them to end or stop them (kill PID), then rerun this command: \
         it resumes every cell they leave",
        busy.len(),
        dir.display(),
        busy.join("; ")
    )
}

/// Deletes an unfinished or damaged cell run under its lock, so that no
/// writer still holding it loses its files unseen (refused while one does).
pub(crate) fn clear_run(run_dir: &Path) -> anyhow::Result<()> {
    if !run_dir.exists() {
        return Ok(());
    }
    let _lock = crate::lock::DirLock::acquire(
        run_dir,
        "cell run",
        "a trainer is still writing this cell: wait for it to end or stop it, then rerun",
    )?;
    std::fs::remove_dir_all(run_dir)
        .with_context(|| format!("cannot clear the unfinished run {}", run_dir.display()))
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
            check_set_aside(&existing, &grid, dir)?;
            let grid = with_build_history(&existing.grid, grid);
            if existing.grid != grid {
                let dropped = adopt_grid(&mut existing, grid);
                if log_progress && dropped > 0 {
                    eprintln!(
                        "{dropped} cells of the study's earlier grid are not in this one: \
                         left out of this report; their runs stay in {CELLS_DIR}/ and their \
                         records in study.json, and a command that names them again brings \
                         them back"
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
    queue: VecDeque<Job>,
    outcome: RunOutcome,
    /// Cells whose process ended.
    done: usize,
}

/// A job claimed by a worker: its cells (copies) and where they write.
struct Claimed {
    job: Job,
    indices: Vec<usize>,
    cells: Vec<Cell>,
    run_dirs: Vec<PathBuf>,
    stderr_logs: Vec<PathBuf>,
    grid: Grid,
}

impl Claimed {
    fn cell_job(&self) -> CellJob<'_> {
        CellJob {
            cell: &self.cells[0],
            grid: &self.grid,
            run_dir: self.run_dirs[0].clone(),
            stderr_log: self.stderr_logs[0].clone(),
            resume: self.job.resumes(),
        }
    }

    /// The group job of a claimed group; None for a single cell.
    fn group_job(&self, dir: &Path) -> Option<GroupJob<'_>> {
        let Job::Group { resume, .. } = self.job else {
            return None;
        };
        Some(GroupJob {
            cells: self.cells.iter().collect(),
            grid: &self.grid,
            run_dirs: dir.join(run_dir_template(&self.cells[0])),
            stderr_logs: self.stderr_logs.clone(),
            resume,
        })
    }

    fn command(&self, dir: &Path, runner: &dyn CellRunner) -> Vec<String> {
        match self.group_job(dir) {
            Some(group) => runner.group_command(&group),
            None => runner.command(&self.cell_job()),
        }
    }

    fn run(&self, dir: &Path, runner: &dyn CellRunner) -> anyhow::Result<CellExit> {
        match self.group_job(dir) {
            Some(group) => runner.run_group(&group),
            None => runner.run(&self.cell_job()),
        }
    }
}

fn worker(
    dir: &Path,
    state: &Mutex<Shared>,
    runner: &dyn CellRunner,
    total: usize,
    log_progress: bool,
) -> anyhow::Result<()> {
    while let Some(claimed) = claim(dir, state, runner)? {
        let started = Instant::now();
        let exit = claimed.run(dir, runner);
        let wall_s = started.elapsed().as_secs_f64();
        let exit_text = match &exit {
            Ok(e) => e.description.clone(),
            Err(e) => format!("could not start: {e:#}"),
        };
        let lines = record_end(dir, state, &claimed, wall_s, &exit_text, total)?;
        if log_progress {
            lines.iter().for_each(|l| eprintln!("{l}"));
        }
        // The trainer cannot be started at all: every other cell would fail the same way.
        exit?;
    }
    Ok(())
}

/// Takes the next job off the queue, clears the unfinished runs it starts
/// afresh and records an attempt for each of its cells before it starts.
fn claim(
    dir: &Path,
    state: &Mutex<Shared>,
    runner: &dyn CellRunner,
) -> anyhow::Result<Option<Claimed>> {
    let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
    let Some(job) = s.queue.pop_front() else {
        return Ok(None);
    };
    let indices = job.cells();
    let cells: Vec<Cell> = indices.iter().map(|&i| s.study.cells[i].clone()).collect();
    let run_dirs: Vec<PathBuf> = cells.iter().map(|c| dir.join(c.rel_dir())).collect();
    let stderr_logs = cells
        .iter()
        .map(|c| dir.join(LOGS_DIR).join(format!("{}.stderr", c.id)))
        .collect();
    let resume = job.resumes();
    for run_dir in run_dirs.iter().filter(|_| !resume) {
        // Whatever is there is an unfinished run; the trainer starts afresh.
        clear_run(run_dir)?;
    }
    let claimed = Claimed {
        job,
        indices,
        cells,
        run_dirs,
        stderr_logs,
        grid: s.study.grid.clone(),
    };
    let command = claimed.command(dir, runner);
    for &i in &claimed.indices {
        let c = &mut s.study.cells[i];
        c.status = CellStatus::Running;
        c.attempts.push(Attempt {
            started_unix: unix_now(),
            wall_s: None,
            outcome: AttemptOutcome::Running,
            exit: None,
            stderr_tail: String::new(),
            command: command.clone(),
            host: None,
            cpu_model: None,
        });
    }
    s.study.save(dir)?;
    Ok(Some(claimed))
}

/// Records how each cell of an ended job came out (finished: its run
/// directory says so); returns the progress lines.
fn record_end(
    dir: &Path,
    state: &Mutex<Shared>,
    claimed: &Claimed,
    wall_s: f64,
    exit_text: &str,
    total: usize,
) -> anyhow::Result<Vec<String>> {
    let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
    let mut lines = Vec::new();
    for ((&index, cell), (run_dir, stderr_log)) in claimed
        .indices
        .iter()
        .zip(&claimed.cells)
        .zip(claimed.run_dirs.iter().zip(&claimed.stderr_logs))
    {
        let finished = finished_summary(run_dir).is_some();
        s.done += 1;
        let done = s.done;
        let c = &mut s.study.cells[index];
        c.status = if finished {
            CellStatus::Finished
        } else {
            CellStatus::Crashed
        };
        if let Some(a) = c.attempts.last_mut() {
            a.wall_s = Some(wall_s);
            a.exit = Some(exit_text.to_string());
            a.outcome = if finished {
                AttemptOutcome::Finished
            } else {
                AttemptOutcome::Crashed
            };
            if !finished {
                a.stderr_tail = log_tail(stderr_log, 20);
            }
        }
        if finished {
            s.outcome.finished += 1;
            lines.push(format!(
                "[{done}/{total}] finished {} in {wall_s:.0} s",
                cell.id
            ));
        } else {
            s.outcome.crashed.push(cell.id.clone());
            lines.push(format!(
                "[{done}/{total}] CRASHED {} after {wall_s:.0} s ({exit_text}); log: {}",
                cell.id,
                stderr_log.display()
            ));
        }
    }
    s.study.save(dir)?;
    Ok(lines)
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

/// A cell an earlier grid set aside comes back only with the settings it
/// was trained with (as [`check_compatible`] requires of current cells).
fn check_set_aside(study: &Study, requested: &Grid, dir: &Path) -> anyhow::Result<()> {
    for new in requested.cells() {
        if let Some(old) = study.set_aside.iter().find(|c| c.id == new.id)
            && old.settings() != new.settings()
        {
            bail!(
                "{} holds a cell {} trained as {:?}, and this command names it as {:?} \
                 (objective, parameters, row --sets): its run would not be comparable. \
                 Give the cell its original settings (see study.json) or choose a new --out",
                dir.display(),
                new.id,
                old.settings(),
                new.settings()
            );
        }
    }
    Ok(())
}

/// The study continued as `grid`: cells both grids share keep their status
/// and attempts, new cells start pending. Returns how many earlier cells are
/// no longer in the grid (their runs stay in cells/ and count again if a
/// later grid includes them).
/// `requested` with each plugin's earlier builds from `existing` (already
/// checked to be the same objectives), so the cells they trained stay
/// this objective's in the report.
fn with_build_history(existing: &Grid, mut requested: Grid) -> Grid {
    for new in &mut requested.objectives {
        if let Some(old) = existing.objectives.iter().find(|p| p.key == new.key) {
            new.remember_builds_of(old);
        }
    }
    requested
}

fn adopt_grid(study: &mut Study, grid: Grid) -> usize {
    // Cells set aside by an earlier, narrower grid come back with their
    // records, as do the current ones.
    let mut old: Vec<Cell> = std::mem::take(&mut study.cells);
    old.append(&mut study.set_aside);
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
    let left_out = old.len();
    old.sort_by(|a, b| a.id.cmp(&b.id));
    study.set_aside = old;
    left_out
}
