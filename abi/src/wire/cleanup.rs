//! Removing a run's files: its `/dev/shm` segments and its root folder.

use std::path::PathBuf;

use super::error::WireError;
use super::names::{run_root, shm_prefix, validate_run_name};

/// The folder where iceoryx2 puts shared-memory segments on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// Files of the run in `/dev/shm` (names starting with [`shm_prefix`]).
pub fn run_shm_files(run_name: &str) -> Vec<PathBuf> {
    let prefix = shm_prefix(run_name);
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect()
}

/// Removes every file of the run: its root folder and its `/dev/shm` files.
/// Only call it when no process of the run is alive (see
/// [`super::services::alive_nodes_of_run`]); the prefix is unique to the run, so nothing of
/// another run is touched. Returns the number of entries removed.
pub fn remove_run_files(run_name: &str) -> Result<usize, WireError> {
    validate_run_name(run_name)?;
    let mut removed = 0;
    for path in run_shm_files(run_name) {
        match std::fs::remove_file(&path) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(WireError(format!("cannot remove {}: {e}", path.display()))),
        }
    }
    let root = run_root(run_name);
    match std::fs::remove_dir_all(&root) {
        Ok(()) => removed += 1,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(WireError(format!("cannot remove {}: {e}", root.display()))),
    }
    Ok(removed)
}
