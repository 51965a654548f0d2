//! Checkpoint folders, written atomically and checked on load; what goes
//! in them (the networks, the optimisers and the trainer's state) is the
//! trainer's (`crate::train::checkpoint`).
//!
//! Layout under `RUN/checkpoints/`:
//! - `update-NNNNNN/` with `model.bpk`, `optim.bpk` (burnpack), `state.json`
//!   and `checksums.json` (the SHA-256 of each other file, checked on load
//!   and before retention counts the checkpoint as good); written into a
//!   temporary folder and renamed into place;
//! - `latest`: the name of the newest complete checkpoint (temp file + rename);
//! - `.replaced-update-NNNNNN/`: only while a checkpoint of the same update
//!   is being written again (an interrupted run saves the boundary its
//!   periodic checkpoint already holds): the old folder is moved aside, not
//!   deleted, until the new one is in place, so a kill in between still
//!   leaves `latest` a complete folder to resume;
//! - `actions.bin` (see [`super::actions`]): the actions a resume replays. A
//!   worker crash restarts its environments on new seeds; `state.json`
//!   records those restarts with their step, and the replay repeats them.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

use super::write_atomic;
use super::write_error::Writing;

pub const CHECKPOINTS: &str = "checkpoints";
const LATEST: &str = "latest";
/// Verified-good checkpoints kept (older ones are deleted; a damaged one
/// does not count, so it never pushes out the last good one).
const KEEP: usize = 2;
/// A checkpoint's record of its files' SHA-256.
pub const CHECKSUMS: &str = "checksums.json";

/// The error of a burn record operation `what` on `path`.
pub fn burn_err(what: &str, path: &Path) -> impl FnOnce(burn::store::RecordError) -> anyhow::Error {
    let msg = format!("{what} {}", path.display());
    move |e| anyhow!("{msg}: {e:?}")
}

/// Writes a burnpack container `bytes` (burn makes the bytes, this writes
/// them: burn's own file writer keeps only the text of an I/O error, and
/// leaves a scratch file of its own beside `path` when the disk fills).
pub fn write_record(
    path: &Path,
    bytes: Result<burn::tensor::Bytes, burn::store::RecordError>,
    what: &str,
) -> anyhow::Result<()> {
    let bytes = bytes.map_err(burn_err(what, path))?;
    Ok(std::fs::write(path, &bytes[..]).writing("write", path)?)
}

/// Saves the checkpoint of update `update` and makes it the latest:
/// `write` fills a fresh folder with its files, then their checksums are
/// recorded and the folder is renamed into place. On failure nothing
/// half-written stays behind (the temporary folder is removed) and the
/// error names the file that could not be written.
pub fn save(
    run_dir: &Path,
    update: u64,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<PathBuf> {
    let root = run_dir.join(CHECKPOINTS);
    std::fs::create_dir_all(&root).writing("create", &root)?;
    heal_replaced(&root)?;
    let name = format!("update-{update:06}");
    let tmp = root.join(format!(".tmp-{name}"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).writing("remove the leftover", &tmp)?;
    }
    if let Err(e) = write_files(&tmp, write) {
        // A full disk would otherwise keep a partial folder that holds
        // the space a retry needs.
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let dest = root.join(&name);
    let aside = replaced(&root, &name);
    if dest.exists() {
        std::fs::rename(&dest, &aside).writing("move aside", &aside)?;
    }
    std::fs::rename(&tmp, &dest).writing("rename into place", &dest)?;
    write_atomic(&root.join(LATEST), name.as_bytes())?;
    if aside.exists() {
        std::fs::remove_dir_all(&aside).writing("remove the replaced", &aside)?;
    }
    prune(&root, &name)?;
    Ok(dest)
}

const REPLACED: &str = ".replaced-";

/// Where checkpoint `name` waits while a new one of the same update is
/// renamed into its place.
fn replaced(root: &Path, name: &str) -> PathBuf {
    root.join(format!("{REPLACED}{name}"))
}

/// Puts back every folder a kill left moved aside (its replacement never
/// arrived), or removes it where the replacement did: only the writer calls
/// this, so no reader is between the renames.
fn heal_replaced(root: &Path) -> anyhow::Result<()> {
    let entries =
        std::fs::read_dir(root).with_context(|| format!("cannot list {}", root.display()))?;
    for name in entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().into_string().ok())
    {
        let Some(original) = name.strip_prefix(REPLACED) else {
            continue;
        };
        let (aside, dest) = (root.join(&name), root.join(original));
        if dest.exists() {
            std::fs::remove_dir_all(&aside).writing("remove the replaced", &aside)?;
        } else {
            std::fs::rename(&aside, &dest).writing("put back", &dest)?;
        }
    }
    Ok(())
}

/// The update name (`update-NNNNNN`) of a checkpoint folder, also of one
/// moved aside while it is replaced.
pub fn update_name(dir: &Path) -> Option<String> {
    let name = dir.file_name()?.to_str()?;
    Some(name.strip_prefix(REPLACED).unwrap_or(name).to_owned())
}

/// A checkpoint's files (`write`), and last their checksums, into `dir`.
fn write_files(dir: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).writing("create", dir)?;
    write(dir)?;
    write_checksums(dir)
}

fn sha256_file(path: &Path) -> anyhow::Result<String> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(crate::objective::hex(&Sha256::digest(&bytes)))
}

/// Records the SHA-256 of every file in `dir` (read back from disk, so the
/// record is of what was written) in `dir/checksums.json`.
fn write_checksums(dir: &Path) -> anyhow::Result<()> {
    let mut sums = std::collections::BTreeMap::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let entry = entry.with_context(|| format!("cannot list {}", dir.display()))?;
        let Ok(name) = entry.file_name().into_string() else {
            continue;
        };
        if name != CHECKSUMS && entry.path().is_file() {
            sums.insert(name, sha256_file(&entry.path())?);
        }
    }
    let path = dir.join(CHECKSUMS);
    Ok(std::fs::write(&path, serde_json::to_vec_pretty(&sums)?).writing("write", &path)?)
}

/// Whether the checkpoint in `dir` is the one that was written: `Ok(true)`
/// when every file matches `checksums.json`, `Ok(false)` for a checkpoint
/// older than checksums (nothing to check), `Err` naming the damaged or
/// missing file.
pub fn verify(dir: &Path) -> anyhow::Result<bool> {
    let path = dir.join(CHECKSUMS);
    let text = match std::fs::read(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // A checkpoint written before checksums has no record, but one
            // without its state is no checkpoint at all.
            if !dir.join("state.json").is_file() {
                bail!("{} has neither {CHECKSUMS} nor state.json", dir.display());
            }
            return Ok(false);
        }
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let sums: std::collections::BTreeMap<String, String> = serde_json::from_slice(&text)
        .with_context(|| format!("{} is damaged (not a checksum record)", path.display()))?;
    if sums.is_empty() {
        bail!("{} records no files", path.display());
    }
    for (name, recorded) in &sums {
        let file = dir.join(name);
        let now = sha256_file(&file)?;
        if now != *recorded {
            bail!(
                "{} is damaged: its sha256 is {} but {CHECKSUMS} records {}",
                file.display(),
                &now[..16],
                &recorded[..recorded.len().min(16)]
            );
        }
    }
    Ok(true)
}

/// Deletes checkpoints older than the newest `KEEP` good ones (up to and
/// including `newest`): a damaged checkpoint is not counted, so a damaged
/// newer one never costs the last one a resume can use. Newer checkpoints
/// than `newest` (left by a run that resumed an older one) are not touched.
fn prune(root: &Path, newest: &str) -> anyhow::Result<()> {
    let mut names: Vec<String> = std::fs::read_dir(root)
        .with_context(|| format!("cannot list {}", root.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| n.starts_with("update-") && n.as_str() <= newest)
        .collect();
    names.sort();
    let mut good = 0;
    for n in names.iter().rev() {
        let dir = root.join(n);
        if good >= KEEP {
            let _ = std::fs::remove_dir_all(&dir);
        } else if verify(&dir).is_ok() {
            good += 1;
        }
    }
    Ok(())
}

/// Whether the run has any checkpoint to continue (a `latest` record or a
/// checkpoint folder); false for a run that died before its first one.
pub fn exists(run_dir: &Path) -> bool {
    let root = run_dir.join(CHECKPOINTS);
    root.join(LATEST).is_file()
        || std::fs::read_dir(&root).is_ok_and(|entries| {
            entries.filter_map(Result::ok).any(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| n.starts_with("update-"))
            })
        })
}

/// The newest complete checkpoint's folder.
pub fn latest(run_dir: &Path) -> anyhow::Result<PathBuf> {
    let root = run_dir.join(CHECKPOINTS);
    let latest = root.join(LATEST);
    let name = std::fs::read_to_string(&latest).with_context(|| {
        format!(
            "{} has no checkpoint yet ({} is missing); start a new run instead",
            run_dir.display(),
            latest.display()
        )
    })?;
    let dir = root.join(name.trim());
    // Killed while replacing it: the old folder, complete, is moved aside.
    let aside = replaced(&root, name.trim());
    if !dir.is_dir() && aside.is_dir() {
        return Ok(aside);
    }
    if !dir.is_dir() {
        bail!(
            "{} names {}, which does not exist; the run directory is damaged",
            latest.display(),
            dir.display()
        );
    }
    Ok(dir)
}

/// Path 0's tensors are `model.bpk` and `optim.bpk` (a one-path run's
/// checkpoint is the plain one); path k's `model-k.bpk`, `optim-k.bpk`.
pub fn tensor_file(what: &str, path: usize) -> String {
    if path == 0 {
        format!("{what}.bpk")
    } else {
        format!("{what}-{path}.bpk")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint folder as `save` leaves it, without tensors.
    fn fake_checkpoint(root: &Path, update: u64) -> PathBuf {
        let dir = root.join(format!("update-{update:06}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("state.json"), format!("{{\"update\":{update}}}")).unwrap();
        std::fs::write(dir.join("model.bpk"), [update as u8; 64]).unwrap();
        write_checksums(&dir).unwrap();
        dir
    }

    #[test]
    fn verify_names_the_damaged_file_and_passes_an_intact_or_older_checkpoint() {
        let root = tempfile::tempdir().unwrap();
        let dir = fake_checkpoint(root.path(), 3);
        assert!(verify(&dir).unwrap());
        // Four bytes overwritten inside the model: still a plausible file.
        let mut bytes = std::fs::read(dir.join("model.bpk")).unwrap();
        bytes[20..24].copy_from_slice(&[1, 2, 3, 4]);
        std::fs::write(dir.join("model.bpk"), &bytes).unwrap();
        let err = format!("{:#}", verify(&dir).unwrap_err());
        assert!(err.contains("model.bpk is damaged"), "{err}");
        // A checkpoint from before checksums: nothing to check.
        std::fs::remove_file(dir.join(CHECKSUMS)).unwrap();
        assert!(!verify(&dir).unwrap());
    }

    #[test]
    fn a_save_killed_while_it_replaces_the_latest_leaves_it_resumable() {
        let run = tempfile::tempdir().unwrap();
        let write = |marker: u8| {
            move |dir: &Path| {
                std::fs::write(dir.join("state.json"), "{\"update\":5}")?;
                Ok(std::fs::write(dir.join("model.bpk"), [marker; 64])?)
            }
        };
        let first = save(run.path(), 5, write(1)).unwrap();
        // The state a kill between the two renames of a second save of
        // update 5 leaves: the old folder aside, the new not yet in place.
        let root = run.path().join(CHECKPOINTS);
        let aside = replaced(&root, "update-000005");
        std::fs::rename(&first, &aside).unwrap();
        let found = latest(run.path()).unwrap();
        assert_eq!(found, aside, "latest names the folder moved aside");
        assert_eq!(update_name(&found).as_deref(), Some("update-000005"));
        assert!(verify(&found).unwrap(), "and it is complete");
        // The next save puts it back, then replaces it with its own.
        let again = save(run.path(), 5, write(2)).unwrap();
        assert_eq!(again, first);
        assert_eq!(std::fs::read(again.join("model.bpk")).unwrap(), [2; 64]);
        assert!(!aside.exists(), "nothing left aside");
        assert_eq!(latest(run.path()).unwrap(), first);
    }

    #[test]
    fn a_stale_aside_goes_back_into_place_before_the_next_save() {
        let run = tempfile::tempdir().unwrap();
        let write = |dir: &Path| Ok(std::fs::write(dir.join("state.json"), "{}")?);
        let five = save(run.path(), 5, write).unwrap();
        let root = run.path().join(CHECKPOINTS);
        std::fs::rename(&five, replaced(&root, "update-000005")).unwrap();
        save(run.path(), 6, write).unwrap();
        assert!(five.is_dir(), "update 5 kept as the fallback");
        assert!(!replaced(&root, "update-000005").exists());
    }

    #[test]
    fn retention_keeps_the_last_good_checkpoint_beside_a_damaged_newer_one() {
        let root = tempfile::tempdir().unwrap();
        let old = fake_checkpoint(root.path(), 10);
        let good = fake_checkpoint(root.path(), 20);
        let damaged = fake_checkpoint(root.path(), 29);
        std::fs::write(damaged.join("state.json"), "{\"upd").unwrap();
        let newest = fake_checkpoint(root.path(), 33);
        prune(root.path(), "update-000033").unwrap();
        assert!(newest.is_dir() && good.is_dir(), "two good ones kept");
        assert!(!old.exists(), "older than the two good ones: deleted");
        // A newer good one pushes out the damaged one and 20.
        let next = fake_checkpoint(root.path(), 40);
        prune(root.path(), "update-000040").unwrap();
        assert!(next.is_dir() && newest.is_dir());
        assert!(!damaged.exists() && !good.exists());
    }
}
