//! Worker processes: finding the `env-pistonball` binary, spawning it with a
//! parent-death signal, watching it, and keeping the tail of its stderr for
//! error messages.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};

/// Environment variable that overrides where Pistonball's worker binary is
/// (another environment's is named by its config's `worker.exe`).
pub const ENV_EXE_VAR: &str = "CLIPLAB_ENV_EXE";
/// The file name of Pistonball's worker binary.
pub const PISTONBALL_EXE: &str = "env-pistonball";
/// A spawned worker's log filter when the user set no `RUST_LOG`.
const WORKER_DEFAULT_LOG: &str = "warn";
/// Lines of a worker's stderr kept for error messages.
const TAIL_LINES: usize = 12;

/// Finds the worker binary: `explicit`, else (for Pistonball's)
/// `$CLIPLAB_ENV_EXE`, else the
/// file `name` next to the current executable or one folder up (tests run
/// from `target/release/deps/`).
pub fn find_worker_exe(explicit: Option<&Path>, name: &str) -> anyhow::Result<PathBuf> {
    if let Some(path) = explicit {
        if path.is_file() {
            return Ok(path.to_path_buf());
        }
        bail!(
            "worker binary {} does not exist: fix the path (`worker.exe` of the config, or \
             PoolConfig::worker_exe)",
            path.display()
        );
    }
    if let Some(path) = std::env::var_os(ENV_EXE_VAR).filter(|_| name == PISTONBALL_EXE) {
        let path = PathBuf::from(path);
        if path.is_file() {
            return Ok(path);
        }
        bail!(
            "{ENV_EXE_VAR}={} does not name a file: fix or unset it",
            path.display()
        );
    }
    let exe = std::env::current_exe().context("cannot locate the current executable")?;
    let mut tried = Vec::new();
    for dir in exe.ancestors().skip(1).take(2) {
        let candidate = dir.join(name);
        if candidate.is_file() {
            return Ok(candidate);
        }
        tried.push(candidate.display().to_string());
    }
    bail!(
        "cannot find the worker binary {name} (looked at {}): build it \
         (`cargo build --workspace --release`) or set {ENV_EXE_VAR} to its path",
        tried.join(", ")
    )
}

/// A worker's process: spawned by this host, or started by hand and attached.
pub enum WorkerProcess {
    Spawned {
        child: Child,
        stderr_tail: Arc<Mutex<VecDeque<String>>>,
    },
    Attached {
        pid: u32,
    },
}

/// What to start: `exe serve --run-name .. --worker-id .. --n-envs .. --config-toml .. --host-pid ..`.
pub struct SpawnSpec<'a> {
    pub exe: &'a Path,
    pub run_name: &'a str,
    pub worker_id: usize,
    pub n_envs: usize,
    pub config_toml: &'a str,
    pub extra_args: &'a [String],
}

impl WorkerProcess {
    pub fn spawn(spec: &SpawnSpec<'_>) -> anyhow::Result<WorkerProcess> {
        let parent = std::process::id();
        let mut cmd = Command::new(spec.exe);
        cmd.arg("serve")
            .args(["--run-name", spec.run_name])
            .args(["--worker-id", &spec.worker_id.to_string()])
            .args(["--n-envs", &spec.n_envs.to_string()])
            .args(["--config-toml", spec.config_toml])
            .args(["--host-pid", &parent.to_string()])
            .args(spec.extra_args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // A worker's own info lines (ready, shutdown) are per-worker noise
        // in a training's output: warnings and errors only, unless the user
        // chose the level (`RUST_LOG=debug` shows them, as the README says).
        if std::env::var_os("RUST_LOG").is_none() {
            cmd.env("RUST_LOG", WORKER_DEFAULT_LOG);
        }
        // SAFETY: the closure runs in the forked child before exec and only
        // calls async-signal-safe functions (signal, prctl, getppid, _exit).
        unsafe {
            cmd.pre_exec(move || {
                // Ctrl-C in a terminal signals the whole process group: the
                // host saves a checkpoint and shuts its workers down, so they
                // must not die of the same SIGINT first (an ignored signal
                // stays ignored across exec).
                libc::signal(libc::SIGINT, libc::SIG_IGN);
                // The kernel kills the worker when the spawning thread dies,
                // however the host dies (SIGKILL included).
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent may have died before prctl took effect.
                if libc::getppid() as u32 != parent {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().with_context(|| {
            format!(
                "cannot start worker {} ({})",
                spec.worker_id,
                spec.exe.display()
            )
        })?;
        let stderr_tail = Arc::new(Mutex::new(VecDeque::new()));
        if let Some(stderr) = child.stderr.take() {
            let tail = Arc::clone(&stderr_tail);
            let prefix = format!("[worker {} pid {}] ", spec.worker_id, child.id());
            // Forwards the worker's log lines and keeps the last few.
            std::thread::Builder::new()
                .name(format!("worker-{}-stderr", spec.worker_id))
                .spawn(move || {
                    for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                        eprintln!("{prefix}{line}");
                        if let Ok(mut tail) = tail.lock() {
                            if tail.len() == TAIL_LINES {
                                tail.pop_front();
                            }
                            tail.push_back(line);
                        }
                    }
                })
                .context("cannot start a thread for a worker's stderr")?;
        }
        Ok(WorkerProcess::Spawned { child, stderr_tail })
    }

    pub fn pid(&self) -> u32 {
        match self {
            WorkerProcess::Spawned { child, .. } => child.id(),
            WorkerProcess::Attached { pid } => *pid,
        }
    }

    /// `Some(description)` once the process has exited (reaping it).
    pub fn exited(&mut self) -> Option<String> {
        match self {
            WorkerProcess::Spawned { child, .. } => match child.try_wait() {
                Ok(Some(status)) => Some(status.to_string()),
                Ok(None) => None,
                Err(e) => Some(format!("unknown status ({e})")),
            },
            WorkerProcess::Attached { pid } => {
                (!env_worker::process_alive(*pid)).then(|| "gone".to_string())
            }
        }
    }

    /// Kills the process (SIGKILL) and reaps it.
    pub fn kill(&mut self) {
        match self {
            WorkerProcess::Spawned { child, .. } => {
                let _ = child.kill();
                let _ = child.wait();
            }
            WorkerProcess::Attached { pid } => {
                if let Ok(pid) = i32::try_from(*pid) {
                    // SAFETY: plain kill(2) on a pid this run's handshake announced.
                    unsafe { libc::kill(pid, libc::SIGKILL) };
                }
            }
        }
    }

    /// Waits up to `limit` for the process to exit by itself; kills it after.
    pub fn wait_or_kill(&mut self, limit: std::time::Duration) {
        let deadline = std::time::Instant::now() + limit;
        while self.exited().is_none() {
            if std::time::Instant::now() >= deadline {
                self.kill();
                return;
            }
            // A short sleep, not a spin: this only runs at shutdown.
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    /// The last lines the worker wrote to stderr, for error messages.
    pub fn stderr_tail(&self) -> String {
        match self {
            WorkerProcess::Spawned { stderr_tail, .. } => {
                // Give the forwarding thread a moment to read the final lines.
                std::thread::sleep(std::time::Duration::from_millis(20));
                stderr_tail
                    .lock()
                    .map(|t| t.iter().cloned().collect::<Vec<_>>().join("\n"))
                    .unwrap_or_default()
            }
            WorkerProcess::Attached { .. } => String::new(),
        }
    }
}
