//! The trainer knows no Pistonball: a toy environment of a few lines
//! (tests/src/bin/toy_env.rs, served by `env_worker` like Pistonball is)
//! trains end to end through the worker protocol, resumes exactly, and a
//! worker announcing another environment than the config expects is
//! refused before anything trains, naming both. Needs the release build of
//! the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use env_pistonball::config::{Config, ObsMode};
use host::pool::{Pool, PoolConfig};
use support::{built, host, metrics_without_timing, ok, resume_to};

/// The toy as a `--config` file: 2 agents, 4 cues (Pistonball has 3
/// actions), episodes of 8 steps; discrete actions, or a box of 4
/// dimensions whose largest coordinate is the action taken.
fn toy_config(dir: &Path, continuous: bool) -> std::path::PathBuf {
    let path = dir.join("toy.toml");
    let text = format!(
        "[worker]\nexe = {:?}\n[worker.config]\nn_agents = 2\nn_actions = 4\nlength = 8\n\
         continuous = {continuous}\n",
        built("toy-env").display().to_string()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn train_toy(config: &Path, out: &Path, episodes: u32) -> Output {
    train_toy_with(config, out, episodes, &[])
}

fn train_toy_with(config: &Path, out: &Path, episodes: u32, extra: &[&str]) -> Output {
    host()
        .arg("train")
        .arg("--objective")
        .arg(built("libppo.so"))
        .arg("--config")
        .arg(config)
        .args(["--set", &format!("episodes={episodes}")])
        .args(["--set", "rollout.n_envs=4", "--set", "rollout.n_workers=2"])
        .args([
            "--set",
            "rollout.steps=16",
            "--set",
            "ppo.minibatch_size=64",
        ])
        .args(["--set", "model.hidden=16", "--set", "checkpoint_every=5"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap()
}

/// Seed groups need nothing of Pistonball either: a group of the toy's
/// seeds (one worker pool, the batched update) equals its seeds trained
/// one by one.
#[test]
fn a_seed_group_of_the_toy_equals_its_seeds_trained_alone() {
    let dir = tempfile::tempdir().unwrap();
    let config = toy_config(dir.path(), false);
    let group = dir.path().join("group-s{seed}");
    ok(&train_toy_with(&config, &group, 160, &["--seeds", "0,1"]));
    for seed in [0, 1] {
        let alone = dir.path().join(format!("alone-{seed}"));
        let set = format!("seed={seed}");
        ok(&train_toy_with(&config, &alone, 160, &["--set", &set]));
        let grouped = dir.path().join(format!("group-s{seed}"));
        assert_eq!(
            metrics_without_timing(&grouped),
            metrics_without_timing(&alone),
            "seed {seed}"
        );
    }
}

fn success_rate(episodes: &[&serde_json::Value]) -> f64 {
    let wins = episodes.iter().filter(|e| e["success"] == true).count();
    wins as f64 / episodes.len() as f64
}

#[test]
fn a_toy_environment_trains_end_to_end_and_resumes_exactly() {
    trains_and_resumes(false);
}

/// The same task for a Gaussian policy of 4 dimensions: d floats per agent
/// through the protocol, the box's bounds from the announcement.
#[test]
fn a_continuous_toy_environment_trains_end_to_end_and_resumes_exactly() {
    trains_and_resumes(true);
}

fn trains_and_resumes(continuous: bool) {
    let dir = tempfile::tempdir().unwrap();
    let config = toy_config(dir.path(), continuous);
    let run = dir.path().join("run");
    ok(&train_toy(&config, &run, 480));
    let rows = metrics_without_timing(&run);
    let episodes: Vec<_> = rows.iter().filter(|r| r["type"] == "episode").collect();
    assert_eq!(episodes.len(), 480);
    assert!(episodes.iter().all(|e| e["length"] == 8));
    // A uniform policy meets 6 of 8 cues for both agents in 0.002% of the
    // episodes; a policy that reads the cue meets them nearly always.
    let (first, last) = (
        success_rate(&episodes[..80]),
        success_rate(&episodes[400..]),
    );
    assert!(first < 0.3, "the first 80 episodes already succeed {first}");
    assert!(last > 0.8, "the last 80 episodes succeed only {last}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["n_agents"], 2, "the summary's agents are the toy's");
    assert_eq!(summary["environment"], "toy-cues");
    assert!(
        summary.get("n_pistons").is_none(),
        "a toy run has no pistons"
    );
    let recorded = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        recorded.contains("[worker.config]")
            && recorded.contains(&format!("continuous = {continuous}")),
        "{recorded}"
    );

    // Stopped at 160 episodes, resumed to 480: the same run.
    let stopped = dir.path().join("stopped");
    ok(&train_toy(&config, &stopped, 160));
    ok(&resume_to(&stopped, 480));
    assert_eq!(metrics_without_timing(&stopped), rows);
}

#[test]
fn a_worker_announcing_another_environment_is_refused_naming_both() {
    let config = Config {
        n_pistons: 3,
        obs_mode: ObsMode::Vector,
        ..Config::default()
    };
    let run = format!("t{}-toy-mismatch", std::process::id());
    let mut cfg = PoolConfig::pistonball(&run, &config, vec![1, 2], 1).unwrap();
    cfg.worker_exe = Some(built("toy-env"));
    let err = match Pool::start(cfg) {
        Ok(_) => panic!("a pool of toy workers started for a Pistonball config"),
        Err(e) => format!("{e:#}"),
    };
    assert!(err.contains("announces a different environment"), "{err}");
    assert!(
        err.contains("worker announces: toy-cues: 2 agents")
            && err.contains("the config expects: pistonball: 3 agents"),
        "{err}"
    );
}

#[test]
fn a_worker_config_without_a_binary_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    std::fs::write(&config, "[worker]\nexe = \"/nonexistent/my-env\"\n").unwrap();
    let out = train_toy(&config, &dir.path().join("run"), 8);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("/nonexistent/my-env") && err.contains("does not exist"),
        "{err}"
    );
}
