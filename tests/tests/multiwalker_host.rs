//! Multiwalker (env_multiwalker, on rapier2d) trains under the host through
//! the worker protocol like Pistonball: named by `[worker]`, its shape taken
//! from the worker's announcement (3 walkers, 31 floats, a box of 4), a run
//! stopped and resumed equals the uninterrupted one, and a worker killed
//! mid-run costs nothing a resume cannot replay. Needs the release build of
//! the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::{built, host, metrics_without_timing, ok, ok_after_a_handled_crash, resume_to};

fn multiwalker_config(dir: &Path) -> PathBuf {
    let path = dir.join("multiwalker.toml");
    let text = format!(
        "[worker]\nexe = {:?}\n[worker.config]\nn_walkers = 3\nmax_cycles = 60\n\
         max_cycles_truncates = true\n",
        built("env-multiwalker").display().to_string()
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// A small continuous run: 4 environments in 2 workers, 32-step rollouts.
fn train(config: &Path, out: &Path, episodes: u32) -> Command {
    let mut cmd = host();
    cmd.arg("train")
        .arg("--objective")
        .arg(built("libppo.so"))
        .arg("--config")
        .arg(config)
        .args(["--set", &format!("episodes={episodes}")])
        .args(["--set", "rollout.n_envs=4", "--set", "rollout.n_workers=2"])
        .args([
            "--set",
            "rollout.steps=32",
            "--set",
            "ppo.minibatch_size=128",
        ])
        .args(["--set", "model.hidden=16", "--set", "checkpoint_every=2"])
        .args(["--set", "seed=3"])
        .arg("--out")
        .arg(out)
        .arg("--quiet");
    cmd
}

#[test]
fn multiwalker_trains_under_the_host_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let config = multiwalker_config(dir.path());
    let run = dir.path().join("run");
    ok(&train(&config, &run, 24).output().unwrap());
    let rows = metrics_without_timing(&run);
    let episodes: Vec<_> = rows.iter().filter(|r| r["type"] == "episode").collect();
    assert_eq!(episodes.len(), 24);
    assert!(
        episodes
            .iter()
            .all(|e| (1..=60).contains(&e["length"].as_u64().unwrap())),
        "an episode outside 1..=max_cycles: {episodes:?}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["n_agents"], 3,
        "the summary's agents are the walkers"
    );
    assert_eq!(summary["environment"], "multiwalker");
    assert!(
        summary.get("n_pistons").is_none(),
        "a multiwalker run has no pistons"
    );
    // A Gaussian over 4 dimensions starts at 4 x 1.419 nats.
    let first_update = rows.iter().find(|r| r["type"] == "update").unwrap();
    let entropy = first_update["entropy"].as_f64().unwrap();
    assert!((entropy - 5.675).abs() < 0.05, "first entropy {entropy}");

    let stopped = dir.path().join("stopped");
    ok(&train(&config, &stopped, 8).output().unwrap());
    ok(&resume_to(&stopped, 24));
    assert_eq!(metrics_without_timing(&stopped), rows);
}

#[test]
fn a_worker_killed_in_a_multiwalker_run_is_replaced_and_replayed_on_resume() {
    let crash = ("CLIPLAB_INJECT_WORKER_CRASH", "1:12");
    let dir = tempfile::tempdir().unwrap();
    let config = multiwalker_config(dir.path());
    let crashed = dir.path().join("crashed");
    let out = train(&config, &crashed, 16)
        .env(crash.0, crash.1)
        .output()
        .unwrap();
    ok_after_a_handled_crash(&out);
    let stopped = dir.path().join("stopped");
    ok(&train(&config, &stopped, 6)
        .env(crash.0, crash.1)
        .output()
        .unwrap());
    ok(&resume_to(&stopped, 16));
    assert_eq!(
        metrics_without_timing(&crashed),
        metrics_without_timing(&stopped),
        "the resumed run differs from the run that lost a worker and went on"
    );
}

/// The README's `env-multiwalker rollout --policy random ... --json`, at 20
/// episodes: random torques make walkers fall, as in the real environment
/// (whose random play falls in 88 to 96% of episodes, docs/measurements/
/// multiwalker-fidelity-2026-12-24.md), and the statistics are consistent.
#[test]
fn the_readme_rollout_prints_random_play_that_falls() {
    let out = Command::new(built("env-multiwalker"))
        .args([
            "rollout",
            "--policy",
            "random",
            "--episodes",
            "20",
            "--json",
        ])
        .output()
        .unwrap();
    ok(&out);
    let stats: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(stats["episodes"], 20);
    assert_eq!(stats["n_walkers"], 3);
    let length = stats["length"]["mean"].as_f64().unwrap();
    assert!((20.0..500.0).contains(&length), "mean length {length}");
    let fell = stats["walker_fell"]["rate"].as_f64().unwrap();
    let package = stats["package_fell"]["rate"].as_f64().unwrap();
    let capped = stats["at_max_cycles"]["rate"].as_f64().unwrap();
    assert!(
        fell >= 0.7,
        "random play fell in only {fell} of its episodes"
    );
    assert!(fell + package + capped <= 1.0 + 1e-9);
    let ret = stats["return_per_walker"]["mean"].as_f64().unwrap();
    assert!(ret < -50.0, "random play returned {ret} a walker");
}
