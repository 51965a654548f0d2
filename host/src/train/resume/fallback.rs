//! Resuming from the newest checkpoint that loads.
//!
//! A damaged newest checkpoint (a disk error, a truncated file) would
//! otherwise stop `--resume` although the previous one, kept on purpose, is
//! intact. Checkpoints are tried newest first; the one used is said.

use std::path::{Path, PathBuf};

use anyhow::bail;

use crate::rundir::checkpoint::{CHECKPOINTS, latest, update_name};
use crate::train::checkpoint::{TrainState, load};
use crate::train::setup::Learner;

/// Complete checkpoint folders (`update-NNNNNN`), newest first.
fn candidates(run_dir: &Path) -> Vec<PathBuf> {
    let root = run_dir.join(CHECKPOINTS);
    let mut names: Vec<String> = std::fs::read_dir(&root)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter(|e| e.path().is_dir())
                .filter_map(|e| e.file_name().into_string().ok())
                .filter(|n| n.starts_with("update-"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names.into_iter().rev().map(|n| root.join(n)).collect()
}

/// Loads the newest intact checkpoint into `paths` (every policy path's
/// network and optimiser); returns its folder too. Says on stderr when it had
/// to skip a damaged one.
pub fn load_newest_intact(
    run_dir: &Path,
    paths: Vec<Learner>,
) -> anyhow::Result<(PathBuf, Vec<Learner>, TrainState)> {
    let named = latest(run_dir);
    let mut order = candidates(run_dir);
    if let Ok(dir) = &named {
        // `latest` first (it may be a folder moved aside while it was
        // being replaced); only older ones after it.
        order.retain(|d| update_name(d) < update_name(dir));
        order.insert(0, dir.clone());
    }
    if order.is_empty() {
        // No checkpoint at all: `latest`'s own message says so.
        named?;
        bail!("{} has no checkpoint to resume from", run_dir.display());
    }
    let mut damaged = Vec::new();
    for dir in order {
        let fresh = paths
            .iter()
            .map(|p| Learner {
                model: p.model.clone(),
                optim: p.optim.clone(),
            })
            .collect();
        match load(&dir, fresh) {
            Ok((loaded, state)) => {
                if !damaged.is_empty() {
                    let msg = format!(
                        "checkpoint {} is damaged; resuming from the previous intact one, {} (update {})",
                        damaged.join("; "),
                        dir.display(),
                        state.update
                    );
                    eprintln!("warning: {msg}");
                    tracing::warn!("{msg}");
                }
                return Ok((dir, loaded, state));
            }
            Err(e) => damaged.push(format!("{} ({e:#})", dir.display())),
        }
    }
    bail!(
        "no checkpoint of {} loads: {}; the run cannot be resumed, start a new one",
        run_dir.display(),
        damaged.join("; ")
    )
}
