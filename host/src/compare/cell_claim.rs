//! A cell's claim: `claims/<cell>/.lock` in the study folder, the advisory
//! lock a `host compare run-cell` task holds while it trains the cell (the
//! kernel frees it when the task dies, so a requeued task can take it
//! again). `run-cell` takes it; `--plan` and `collect` only ask who holds
//! it, so the claim sits below all three.

use std::path::Path;

use anyhow::Context;

use crate::lock::{DirLock, LOCK_FILE};

/// Folder of the cells' claims inside the study folder.
pub const CLAIMS_DIR: &str = "claims";

/// Takes the cell's claim, refused while another task holds it.
pub fn claim(dir: &Path, cell_id: &str) -> anyhow::Result<DirLock> {
    let claim_dir = dir.join(CLAIMS_DIR).join(cell_id);
    std::fs::create_dir_all(&claim_dir)
        .with_context(|| format!("cannot create {}", claim_dir.display()))?;
    DirLock::acquire(
        &claim_dir,
        &format!("claim of cell {cell_id}"),
        "another task is training this cell; two array tasks with the same index, \
         or a re-planned study while its array still runs?",
    )
}

/// `Some(holder line)` while a task holds the cell's claim.
pub fn claim_holder(dir: &Path, cell_id: &str) -> Option<String> {
    let path = dir.join(CLAIMS_DIR).join(cell_id).join(LOCK_FILE);
    let file = std::fs::File::open(&path).ok()?;
    match file.try_lock_shared() {
        Ok(()) => None,
        Err(_) => Some(
            std::fs::read_to_string(&path)
                .map(|s| s.trim().to_string())
                .unwrap_or_default(),
        ),
    }
}
