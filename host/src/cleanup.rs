//! Clean-up of runs whose host died without removing its shared memory
//! (`kill -9`, a crash, a power cut of the process).
//!
//! When a pool starts it writes an owner file next to its iceoryx2 root
//! folder, `<user runtime folder>/<run tag>.owner`, with the run name and
//! the host's pid and process start time (field 22 of `/proc/<pid>/stat`;
//! with the pid it survives pid reuse). A clean shutdown removes the run's
//! files and the owner file. Every pool start, and `host clean`, sweeps the
//! owner files of this user: a run whose owner is gone and whose iceoryx2
//! nodes are all dead loses its `/dev/shm` files and its root folder.
//! The same sweep removes dead runs of the older shared layout
//! (`$TMPDIR/cliplab-iox2`, see [`legacy`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use abi::{runtime_dir, wire};
use anyhow::Context;

pub mod legacy;

const OWNER_SUFFIX: &str = "owner";

/// A process identity that survives pid reuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProcessId {
    pub pid: u32,
    /// Start time in clock ticks after boot (`/proc/<pid>/stat` field 22).
    pub start: u64,
}

impl ProcessId {
    /// This process.
    pub fn current() -> anyhow::Result<ProcessId> {
        let pid = std::process::id();
        let start = start_time(pid).context("cannot read this process's start time in /proc")?;
        Ok(ProcessId { pid, start })
    }

    /// Whether this process still runs (a zombie does not).
    pub fn is_alive(&self) -> bool {
        stat_fields(self.pid).is_some_and(|f| {
            f.first().map(String::as_str) != Some("Z")
                && f.get(19).and_then(|s| s.parse().ok()) == Some(self.start)
        })
    }
}

/// The fields of `/proc/<pid>/stat` after the command name (field 3 on).
fn stat_fields(pid: u32) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name is in parentheses and may itself hold spaces or ')'.
    let rest = &text[text.rfind(')')? + 1..];
    Some(rest.split_whitespace().map(str::to_string).collect())
}

fn start_time(pid: u32) -> Option<u64> {
    stat_fields(pid)?.get(19)?.parse().ok()
}

/// Where a run's owner file lives.
pub fn owner_file(run_name: &str) -> PathBuf {
    wire::run_root(run_name).with_extension(OWNER_SUFFIX)
}

/// Records this process as the owner of `run_name`'s files.
pub fn claim(run_name: &str) -> anyhow::Result<()> {
    runtime_dir::ensure().map_err(anyhow::Error::msg)?;
    let me = ProcessId::current()?;
    let path = owner_file(run_name);
    let text = format!("run {run_name}\npid {}\nstart {}\n", me.pid, me.start);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Removes the owner file (after the run's files are gone).
pub fn release(run_name: &str) {
    let _ = std::fs::remove_file(owner_file(run_name));
}

/// An owner file's content.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Owner {
    run: String,
    process: ProcessId,
}

fn parse_owner(text: &str) -> Option<Owner> {
    let mut run = None;
    let mut pid = None;
    let mut start = None;
    for line in text.lines() {
        match line.split_once(' ') {
            Some(("run", v)) => run = Some(v.trim().to_string()),
            Some(("pid", v)) => pid = v.trim().parse().ok(),
            Some(("start", v)) => start = v.trim().parse().ok(),
            _ => {}
        }
    }
    Some(Owner {
        run: run?,
        process: ProcessId {
            pid: pid?,
            start: start?,
        },
    })
}

/// What a sweep removed for one dead run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Removed {
    pub run: String,
    /// The dead host's pid (unknown for runs of the old layout).
    pub owner_pid: Option<u32>,
    /// The `/dev/shm` files and the root folder, as they were named.
    pub paths: Vec<PathBuf>,
}

/// Removes the files of every run of this user whose owner is gone, in the
/// runtime folder and in the old layout's folder.
/// Runs whose owner lives, or whose workers still live, are left alone.
pub fn sweep_dead_runs() -> anyhow::Result<Vec<Removed>> {
    let mut removed = sweep_owned_runs()?;
    removed.extend(legacy::sweep_legacy_runs(&legacy::legacy_dir())?);
    Ok(removed)
}

fn sweep_owned_runs() -> anyhow::Result<Vec<Removed>> {
    let dir = runtime_dir::user_dir();
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot list {}", dir.display())),
    };
    let mut removed = Vec::new();
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some(OWNER_SUFFIX) {
            continue;
        }
        let Some(owner) = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| parse_owner(&t))
        else {
            tracing::warn!("{} is not an owner file; left alone", path.display());
            continue;
        };
        if owner.process.is_alive() {
            continue;
        }
        if let Some(r) = remove_dead_run(&owner, &path)? {
            removed.push(r);
        }
    }
    Ok(removed)
}

fn remove_dead_run(owner: &Owner, owner_path: &Path) -> anyhow::Result<Option<Removed>> {
    let run = &owner.run;
    if wire::validate_run_name(run).is_err() {
        tracing::warn!(
            "{} names a bad run {run:?}; left alone",
            owner_path.display()
        );
        return Ok(None);
    }
    let alive = wire::alive_nodes_of_run(run).map_err(|e| anyhow::anyhow!("{e}"))?;
    if !alive.is_empty() {
        // Workers exit within 2 s of their host; the next sweep gets them.
        tracing::info!(
            run,
            ?alive,
            "dead host's workers still run; not cleaned yet"
        );
        return Ok(None);
    }
    let mut paths = wire::run_shm_files(run);
    let root = wire::run_root(run);
    if root.exists() {
        paths.push(root);
    }
    wire::remove_run_files(run).map_err(|e| anyhow::anyhow!("{e}"))?;
    std::fs::remove_file(owner_path)
        .with_context(|| format!("cannot remove {}", owner_path.display()))?;
    // Every path removed is reported, the owner file too.
    paths.push(owner_path.to_path_buf());
    Ok(Some(Removed {
        run: run.clone(),
        owner_pid: Some(owner.process.pid),
        paths,
    }))
}

/// The sweep at pool start: problems are logged, never fatal.
pub fn sweep_quietly() {
    match sweep_dead_runs() {
        Ok(removed) => {
            for r in removed {
                tracing::warn!(
                    run = %r.run,
                    pid = ?r.owner_pid,
                    files = r.paths.len(),
                    "removed the shared memory of a dead run"
                );
            }
        }
        Err(e) => tracing::warn!("cannot clean up dead runs: {e:#}"),
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct CleanArgs {}

/// `host clean`: removes what dead runs of this user left, and says what.
pub fn run_clean(_args: CleanArgs) -> anyhow::Result<ExitCode> {
    let removed = sweep_dead_runs()?;
    if removed.is_empty() {
        println!(
            "nothing to clean: no dead run of uid {} in {}",
            runtime_dir::uid(),
            runtime_dir::user_dir().display()
        );
    }
    for r in &removed {
        let owner = r.owner_pid.map_or("no live process".to_string(), |pid| {
            format!("host pid {pid}, gone")
        });
        println!("removed run {} ({owner}): {} entries", r.run, r.paths.len());
        for p in &r.paths {
            println!("  {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_a_changed_start_time_is_not() {
        let me = ProcessId::current().unwrap();
        assert!(me.is_alive());
        let reused = ProcessId {
            start: me.start + 1,
            ..me
        };
        assert!(!reused.is_alive());
    }

    #[test]
    fn owner_files_round_trip() {
        let o = parse_owner("run tr1-2\npid 12\nstart 345\n").unwrap();
        assert_eq!(o.run, "tr1-2");
        assert_eq!(
            o.process,
            ProcessId {
                pid: 12,
                start: 345
            }
        );
        assert_eq!(parse_owner("run x\npid 1\n"), None);
    }
}
