//! One writer per run directory or study folder.
//!
//! The lock is an OS advisory lock (`flock`) on `DIR/.lock`, held for the
//! life of the process: the kernel frees it when the holder exits or dies,
//! so a crashed run never blocks the next one. The file keeps the holder's
//! pid and host name, which the refusal of a second writer names.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// The lock file's name inside the locked folder.
pub const LOCK_FILE: &str = ".lock";

/// A held lock; dropping it (or the process ending) releases it.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    path: PathBuf,
}

impl DirLock {
    /// Locks `dir` (which must exist) for writing. `what` names the folder in
    /// messages ("run directory", "study folder"); `hint` says what to do
    /// instead when another process holds it.
    pub fn acquire(dir: &Path, what: &str, hint: &str) -> anyhow::Result<DirLock> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("cannot open the lock file {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // The holder writes its line right after locking; an empty
                // read only means it has not got there yet.
                let _ = file.read_to_string(&mut holder);
                let holder = describe_holder(holder.trim());
                bail!(
                    "the {what} {} is in use by {holder} (lock {}): {hint}",
                    dir.display(),
                    path.display()
                );
            }
            Err(TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock {}", path.display()));
            }
        }
        let line = format!("pid {} host {}\n", std::process::id(), host_name());
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(line.as_bytes()))
            .and_then(|()| file.flush())
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(DirLock { _file: file, path })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `Some(who)` while a live process holds `dir`'s lock (who: as the
/// refusal of [`DirLock::acquire`] names it); `None` when the folder or its
/// lock file is absent or nobody holds it. Takes nothing: the probe's shared
/// lock is released before it returns.
pub fn holder(dir: &Path) -> Option<String> {
    let path = dir.join(LOCK_FILE);
    let mut file = File::open(&path).ok()?;
    match file.try_lock_shared() {
        Ok(()) => None,
        Err(TryLockError::WouldBlock) => {
            let mut line = String::new();
            let _ = file.read_to_string(&mut line);
            Some(describe_holder(line.trim()))
        }
        // A lock that cannot even be tried (e.g. a file system without
        // flock) is not evidence of a writer.
        Err(TryLockError::Error(_)) => None,
    }
}

fn describe_holder(line: &str) -> String {
    let mut words = line.split_whitespace();
    match (words.next(), words.next(), words.next(), words.next()) {
        (Some("pid"), Some(pid), Some("host"), Some(host)) => {
            format!("another cliplab process (pid {pid} on host {host})")
        }
        _ => "another cliplab process".to_string(),
    }
}

/// This machine's host name (the kernel's), or "unknown".
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_lock_is_refused_with_the_holder_and_freed_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let first = DirLock::acquire(dir.path(), "run directory", "wait for it").unwrap();
        // A second open file description conflicts like another process does.
        let err = DirLock::acquire(dir.path(), "run directory", "wait for it")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(&format!("pid {}", std::process::id())) && err.contains("wait for it"),
            "{err}"
        );
        assert!(holder(dir.path()).is_some_and(|h| h.contains(&std::process::id().to_string())));
        drop(first);
        assert_eq!(holder(dir.path()), None);
        DirLock::acquire(dir.path(), "run directory", "wait for it").unwrap();
    }
}
