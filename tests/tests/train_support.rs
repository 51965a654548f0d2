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

/// The repository's root (above tests/).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}

/// The project venv's python (made or reused by scripts/python-venv.sh).
pub fn venv_python() -> String {
    let out = Command::new("bash")
        .arg(repo_root().join("scripts/python-venv.sh"))
        .output()
        .expect("scripts/python-venv.sh starts");
    ok(&out);
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

pub fn host() -> Command {
    Command::new(built("host"))
}

/// The compare tests' tiny study, as `host compare` arguments (add
/// `--episodes` and `--out`): ppo and alr x seeds 0 and 1 x `n_pistons`
/// pistons, on a tiny network with two in-process environments and short
/// rollouts (the minibatch first: each `--set` is validated in turn).
pub fn tiny_study_args(n_pistons: u32) -> Vec<String> {
    let objectives = format!(
        "{},{}",
        built("libppo.so").display(),
        built("libalr.so").display()
    );
    let mut args: Vec<String> = [
        "compare",
        "--objectives",
        &objectives,
        "--seeds",
        "0..2",
        "--n-pistons",
        &n_pistons.to_string(),
        "--preset",
        "cpu",
    ]
    .map(String::from)
    .to_vec();
    for set in TINY_SETS {
        args.extend(["--set".to_string(), set.to_string()]);
    }
    args
}

/// A tiny study's trainer settings: a small MLP, two in-process
/// environments, short rollouts.
pub const TINY_SETS: [&str; 7] = [
    "ppo.minibatch_size=32",
    "ppo.epochs=1",
    "model.hidden=8",
    "model.layers=1",
    "rollout.n_envs=2",
    "rollout.backend=local",
    "rollout.steps=32",
];

/// An attempt's command (study.json) as one line.
pub fn attempt_command(attempt: &serde_json::Value) -> String {
    let words: Vec<&str> = attempt["command"]
        .as_array()
        .expect("an attempt has a command")
        .iter()
        .map(|w| w.as_str().expect("command words are strings"))
        .collect();
    words.join(" ")
}

/// The files of a finished run directory (besides `checkpoints/`).
pub const RUN_FILES: [&str; 7] = [
    "config.toml",
    "metrics.jsonl",
    "metrics.csv",
    "events.out.tfevents.cliplab",
    "summary.json",
    "curves.png",
    "curves.svg",
];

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

/// A run with an injected worker crash succeeded, and its log shows the
/// crash noticed and the worker replaced.
pub fn ok_after_a_handled_crash(out: &Output) {
    ok(out);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(
        log.contains("worker died") && log.contains("worker replaced"),
        "the injected crash did not happen or was not handled:\n{log}"
    );
}

/// `host --resume run --set episodes=N --quiet`, with no worker crash
/// injected (a resume must replay a recorded crash by itself).
pub fn resume_to(run: &Path, episodes: u32) -> Output {
    host()
        .env_remove("CLIPLAB_INJECT_WORKER_CRASH")
        .arg("--resume")
        .arg(run)
        .args(["--set", &format!("episodes={episodes}"), "--quiet"])
        .output()
        .unwrap()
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

/// MP-MAPPO's `mp.jsonl` rows, without their wall-clock column (the only
/// one allowed to differ between identical runs).
pub fn mp_rows(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("mp.jsonl")).unwrap();
    text.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("score_s");
            v
        })
        .collect()
}
