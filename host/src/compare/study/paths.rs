//! How study.json stores the files a study used, so that a committed study
//! names no machine's folders: the plugins, the `host` binary and the
//! directory `host compare` ran in are written relative to the study
//! folder (`../../plugins/libppo.so` for a study in `<checkout>/runs/x`)
//! and made absolute again when the study is read. A path that shares no
//! folder with the study's but `/` stays absolute, and so do the absolute
//! paths of studies written before this (they read as they always did).
//!
//! In the field `path` of a plugin, `plugin_path` of a cell and `cwd` of a
//! session, a relative path is relative to the study folder. In the
//! attempts' commands (built by `host compare` from absolute paths), where
//! other words are relative to the session's directory, such a word is
//! written `<study>/../../target/release/host`. A session's command is kept
//! as the user typed it.

use std::path::{Component, Path, PathBuf};

use super::Study;

/// What a command word relative to the study folder starts with.
pub const STUDY_PREFIX: &str = "<study>/";

/// `study` as study.json stores it in `dir`.
pub fn stored(study: &Study, dir: &Path) -> Study {
    let base = base_of(dir);
    let mut out = study.clone();
    map_paths(&mut out, |p| {
        relative_to(p, &base).unwrap_or_else(|| p.to_path_buf())
    });
    map_command_words(&mut out, |word| {
        relative_to(Path::new(word), &base).map(|rel| format!("{STUDY_PREFIX}{}", rel.display()))
    });
    out
}

/// Makes the paths of a study read from `dir` absolute again.
pub fn resolve(study: &mut Study, dir: &Path) {
    let base = base_of(dir);
    map_paths(study, |p| {
        if p.is_relative() {
            normalise(&base.join(p))
        } else {
            p.to_path_buf()
        }
    });
    map_command_words(study, |word| {
        word.strip_prefix(STUDY_PREFIX)
            .map(|rel| normalise(&base.join(rel)).display().to_string())
    });
}

/// Replaces each word of the attempts' commands for which `f` gives a
/// replacement. A session's command stays as the user typed it.
fn map_command_words(study: &mut Study, f: impl Fn(&str) -> Option<String>) {
    let attempts = study
        .cells
        .iter_mut()
        .chain(study.set_aside.iter_mut())
        .flat_map(|c| c.attempts.iter_mut().map(|a| &mut a.command));
    for command in attempts {
        for word in command {
            if let Some(new) = f(word) {
                *word = new;
            }
        }
    }
}

/// Applies `f` to the plugin paths, the cells' plugin paths and the
/// sessions' directories.
fn map_paths(study: &mut Study, f: impl Fn(&Path) -> PathBuf) {
    for plugin in &mut study.grid.objectives {
        plugin.path = f(&plugin.path);
    }
    for cell in study.cells.iter_mut().chain(study.set_aside.iter_mut()) {
        cell.plugin_path = f(&cell.plugin_path);
    }
    for session in &mut study.sessions {
        session.cwd = f(Path::new(&session.cwd)).display().to_string();
    }
}

/// The study folder, absolute and with links resolved (the plugins' paths
/// are canonical too, so the two share their folders' spelling).
fn base_of(dir: &Path) -> PathBuf {
    std::fs::canonicalize(dir)
        .or_else(|_| std::path::absolute(dir))
        .unwrap_or_else(|_| dir.to_path_buf())
}

/// `path` relative to `base` when both are absolute and share a folder
/// below the root; None otherwise (nothing to gain: it would climb to `/`).
pub fn relative_to(path: &Path, base: &Path) -> Option<PathBuf> {
    if !path.is_absolute() || !base.is_absolute() {
        return None;
    }
    let (path, base) = (normalise(path), normalise(base));
    let p: Vec<Component> = path.components().collect();
    let b: Vec<Component> = base.components().collect();
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    // Component 0 is the root: sharing only it is sharing nothing.
    if common < 2 {
        return None;
    }
    let mut rel = PathBuf::new();
    for _ in common..b.len() {
        rel.push("..");
    }
    for c in &p[common..] {
        rel.push(c.as_os_str());
    }
    if rel.as_os_str().is_empty() {
        rel.push(".");
    }
    Some(rel)
}

/// `path` with `.` and `..` folded away, by its text alone (the base
/// joined to is canonical, so no link can make `..` mean another folder).
fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_beside_the_study_are_stored_relative_to_it() {
        let base = Path::new("/w/checkout/runs/paper");
        let rel = |p: &str| relative_to(Path::new(p), base).map(|r| r.display().to_string());
        assert_eq!(
            rel("/w/checkout/plugins/libppo.so").as_deref(),
            Some("../../plugins/libppo.so")
        );
        assert_eq!(
            rel("/w/checkout/runs/paper/cells/x").as_deref(),
            Some("cells/x")
        );
        assert_eq!(rel("/w/checkout/runs/paper").as_deref(), Some("."));
        assert_eq!(rel("/tmp/sf/host"), None, "climbs to the root");
        assert_eq!(rel("plugins/libppo.so"), None, "already relative");
    }

    #[test]
    fn stored_paths_resolve_to_the_same_files() {
        let base = Path::new("/w/checkout/runs/paper");
        for p in [
            "/w/checkout/plugins/libppo.so",
            "/w/checkout/runs/paper/cells/x",
            "/w/other/target/release/host",
        ] {
            let rel = relative_to(Path::new(p), base).unwrap();
            assert_eq!(
                normalise(&base.join(&rel)),
                Path::new(p),
                "{}",
                rel.display()
            );
        }
    }
}
