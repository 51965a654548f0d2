//! Leftovers of the layout before per-user runtime folders: every run had
//! `$TMPDIR/cliplab-iox2/<run tag>/` (iceoryx2's root folder) and
//! `/dev/shm/clp_<run tag>_*`, and no owner file. A host killed then left
//! both for good. With no owner file, a run counts as dead when iceoryx2
//! lists no live node in its folder (a node's liveness is its process's
//! lock on the node's monitor file, so this holds whatever the pid).

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use abi::{runtime_dir, wire};
use anyhow::Context;
use iceoryx2::prelude::{
    CallbackProgression, Config, FileName, Node, NodeState, SemanticString, ipc,
};

use super::Removed;

/// The old layout's folder of run folders.
pub const LEGACY_DIR_NAME: &str = "cliplab-iox2";

/// Where a build before per-user folders put its runs.
pub fn legacy_dir() -> PathBuf {
    std::env::temp_dir().join(LEGACY_DIR_NAME)
}

/// Removes the run folders under `legacy` (and their `/dev/shm` files) that
/// belong to this user and have no live iceoryx2 node; then `legacy` itself
/// once it is empty. Folders of other users, links, and anything not named
/// like a run tag are left alone.
pub fn sweep_legacy_runs(legacy: &Path) -> anyhow::Result<Vec<Removed>> {
    if !std::fs::symlink_metadata(legacy).is_ok_and(|m| m.is_dir()) {
        return Ok(Vec::new());
    }
    let entries = match std::fs::read_dir(legacy) {
        Ok(e) => e,
        // Another user's old folder (0750): nothing of ours can be in it.
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot list {}", legacy.display())),
    };
    let me = runtime_dir::uid();
    let mut removed = Vec::new();
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        let Some(tag) = path
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| is_tag(n))
        else {
            continue;
        };
        let ours = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir() && m.uid() == me);
        if !ours || has_live_node(&path, tag)? {
            continue;
        }
        removed.push(remove_run(&path, tag)?);
    }
    // Empty now (or only others' runs left, then this fails): fine either way.
    let _ = std::fs::remove_dir(legacy);
    Ok(removed)
}

/// The old run tag: 16 lowercase hex digits (FNV-1a of the run name).
fn is_tag(name: &str) -> bool {
    name.len() == 16
        && name
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// The old layout's file prefix of a run.
pub fn legacy_prefix(tag: &str) -> String {
    format!("clp_{tag}_")
}

/// The iceoryx2 config the old layout used for the run in `root`.
pub fn legacy_config(root: &Path, tag: &str) -> anyhow::Result<Config> {
    let mut text = root
        .to_str()
        .with_context(|| format!("{} is not UTF-8", root.display()))?
        .to_string();
    text.push('/');
    let mut cfg = Config::default();
    let path = iceoryx2::prelude::Path::new(text.as_bytes())
        .map_err(|e| anyhow::anyhow!("iceoryx2 rejects {text:?}: {e:?}"))?;
    cfg.global.set_root_path(&path);
    cfg.global.prefix = FileName::new(legacy_prefix(tag).as_bytes())
        .map_err(|e| anyhow::anyhow!("iceoryx2 rejects the prefix of {tag}: {e:?}"))?;
    Ok(cfg)
}

fn has_live_node(root: &Path, tag: &str) -> anyhow::Result<bool> {
    let cfg = legacy_config(root, tag)?;
    let mut alive = false;
    Node::<ipc::Service>::list(&cfg, |state| {
        alive |= matches!(state, NodeState::Alive(_));
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list the nodes in {}: {e:?}", root.display()))?;
    Ok(alive)
}

fn remove_run(root: &Path, tag: &str) -> anyhow::Result<Removed> {
    let prefix = legacy_prefix(tag);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(wire::SHM_DIR)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    for file in &paths {
        match std::fs::remove_file(file) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("cannot remove {}", file.display())),
        }
    }
    std::fs::remove_dir_all(root).with_context(|| format!("cannot remove {}", root.display()))?;
    paths.push(root.to_path_buf());
    Ok(Removed {
        run: format!("{tag} (old layout)"),
        owner_pid: None,
        paths,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::{NodeBuilder, SignalHandlingMode};

    /// A tag no real run of this test machine has.
    fn fresh_tag(salt: u64) -> String {
        format!(
            "{:016x}",
            (u64::from(std::process::id()) << 20) ^ salt ^ 0xdead_0000_0000
        )
    }

    fn shm_file(tag: &str) -> PathBuf {
        Path::new(wire::SHM_DIR).join(format!("{}test", legacy_prefix(tag)))
    }

    #[test]
    fn old_layout_runs_are_removed_when_dead_and_kept_while_alive() {
        let tmp = tempfile::tempdir().unwrap();
        let legacy = tmp.path().join(LEGACY_DIR_NAME);
        // A dead run: its folder and a /dev/shm file, no live node.
        let dead = fresh_tag(1);
        std::fs::create_dir_all(legacy.join(&dead).join("nodes")).unwrap();
        std::fs::write(shm_file(&dead), b"x").unwrap();
        // A live run: a real node of this process in the old layout.
        let live = fresh_tag(2);
        std::fs::create_dir_all(legacy.join(&live)).unwrap();
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .config(&legacy_config(&legacy.join(&live), &live).unwrap())
            .create::<ipc::Service>()
            .unwrap();
        std::fs::write(shm_file(&live), b"x").unwrap();
        // Not a run folder: left alone.
        std::fs::create_dir_all(legacy.join("notes")).unwrap();

        let removed = sweep_legacy_runs(&legacy).unwrap();
        assert_eq!(removed.len(), 1, "{removed:?}");
        assert!(removed[0].run.starts_with(&dead), "{removed:?}");
        assert!(!legacy.join(&dead).exists() && !shm_file(&dead).exists());
        assert!(removed[0].paths.contains(&shm_file(&dead)));
        assert!(legacy.join(&live).is_dir() && shm_file(&live).exists());
        assert!(legacy.join("notes").is_dir());

        // Once the live run's process is gone (its node dropped), it goes too.
        drop(node);
        std::fs::remove_dir(legacy.join("notes")).unwrap();
        let removed = sweep_legacy_runs(&legacy).unwrap();
        assert_eq!(removed.len(), 1, "{removed:?}");
        assert!(!shm_file(&live).exists());
        assert!(!legacy.exists(), "the emptied old folder stays");
    }

    #[test]
    fn old_layout_runs_of_other_users_are_left_alone() {
        if runtime_dir::uid() != 0 {
            eprintln!("SKIPPED: needs root to give a folder to another uid");
            return;
        }
        let tmp = tempfile::tempdir().unwrap();
        let legacy = tmp.path().join(LEGACY_DIR_NAME);
        let theirs = legacy.join(fresh_tag(3));
        std::fs::create_dir_all(&theirs).unwrap();
        std::os::unix::fs::chown(&theirs, Some(54_321), Some(54_321)).unwrap();
        assert!(sweep_legacy_runs(&legacy).unwrap().is_empty());
        assert!(theirs.is_dir());
    }
}
