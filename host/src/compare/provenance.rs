//! Where a study's results came from: the command, working directory, git
//! commit and `host` binary of this process (recorded per session in
//! study.json), and the file hashes that tie a cell's attempt to the binary
//! and plugin builds it ran with. Below the commands that record them
//! (`host compare`, `--plan`, `run-cell`), so each can ask without
//! importing another.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::Context;

use super::runner::Invocation;

/// This process as the study records it, with the path of its executable.
pub fn current_invocation() -> anyhow::Result<(PathBuf, Invocation)> {
    let exe = std::env::current_exe()
        .context("cannot find the host executable to start training runs")?;
    let cwd = std::env::current_dir()
        .map(|d| d.display().to_string())
        .unwrap_or_default();
    let invocation = Invocation {
        command: std::env::args().collect(),
        cwd: cwd.clone(),
        // The checkout the study runs in, else the one the host binary is in.
        git_commit: git_commit(Path::new(&cwd)).or_else(|| exe.parent().and_then(git_commit)),
        host_sha256: file_sha256(&exe),
    };
    Ok((exe, invocation))
}

/// Hex SHA-256 of a file, `None` if unreadable.
pub fn file_sha256(path: &Path) -> Option<String> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).ok()?;
    Some(crate::objective::hex(&Sha256::digest(&bytes)))
}

/// The checkout's commit (with `-dirty` if tracked files changed), if `cwd`
/// is in a git work tree and git is installed.
fn git_commit(cwd: &Path) -> Option<String> {
    let run = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(cwd)
            .stderr(Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["rev-parse", "HEAD"])?;
    let dirty =
        run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    Some(if dirty {
        format!("{commit}-dirty")
    } else {
        commit
    })
}
