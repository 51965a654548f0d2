//! Helpers shared by the train_* tests (included with `#[path]`): locating
//! the release binaries and plugins, running `host`, reading metrics.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// target/release, the folder above this test's deps/.
pub fn release_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

pub fn built(name: &str) -> PathBuf {
    let path = release_dir().join(name);
    assert!(
        path.is_file(),
        "{} is missing: run `cargo build --release --workspace` first",
        path.display()
    );
    path
}

pub fn host() -> Command {
    Command::new(built("host"))
}

/// A tiny, fast training: 2 environments, short episodes, a small network.
pub const SMALL: [&str; 12] = [
    "--set",
    "env.max_cycles=30",
    "--set",
    "rollout.n_envs=2",
    "--set",
    "rollout.steps=10",
    "--set",
    "ppo.minibatch_size=100",
    "--set",
    "model.hidden=16",
    "--set",
    "checkpoint_every=2",
];

/// The command of a tiny ALR training into `out` (not started).
pub fn train_cmd(out: &Path, extra: &[&str]) -> Command {
    let mut cmd = host();
    cmd.arg("train")
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(SMALL)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra);
    cmd
}

pub fn train(out: &Path, extra: &[&str]) -> Output {
    train_cmd(out, extra).output().unwrap()
}

pub fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "host failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// metrics.jsonl rows, with the wall-clock columns removed (they are the
/// only ones allowed to differ between identical runs).
pub fn metrics_without_timing(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("metrics.jsonl")).unwrap();
    text.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            if let Some(o) = v.as_object_mut() {
                o.remove("env_steps_per_s");
                o.remove("update_time_s");
            }
            v
        })
        .collect()
}
