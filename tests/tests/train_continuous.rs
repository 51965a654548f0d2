//! Continuous Pistonball (`env.continuous = true`) through the real `host`
//! binary: a Gaussian policy trains, the run directory records the executed
//! (clipped) actions as floats, on every observation mode and both
//! networks (the MLP on `vector` and `local`, the CNN on `pixels64`), a
//! resumed run equals an uninterrupted one (the CNN's too) and a worker
//! crash is replayed on resume, as for discrete runs; the settings that
//! train discrete actions only refuse clearly.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{
    host, metrics_without_timing, ok, ok_after_a_handled_crash, resume_to, train, train_cmd,
};

const CONTINUOUS: [&str; 2] = ["--set", "env.continuous=true"];
/// Fewer pistons than the default, so the CNN's runs take seconds.
const FEW_PISTONS: [&str; 2] = ["--set", "env.n_pistons=5"];

/// 0.5 ln(2 pi e): a unit Gaussian's entropy, the policy's at the start
/// (one action dimension, log standard deviation 0).
const UNIT_GAUSSIAN_ENTROPY: f64 = 1.418_938_533_204_672_7;

fn continuous(out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&str> = CONTINUOUS.to_vec();
    args.extend_from_slice(extra);
    train(out, &args)
}

fn rows_of(rows: &[serde_json::Value], kind: &str) -> Vec<serde_json::Value> {
    rows.iter().filter(|r| r["type"] == kind).cloned().collect()
}

/// The latest checkpoint's `state.json`.
fn latest_state(run: &Path) -> serde_json::Value {
    let checkpoints = run.join("checkpoints");
    let latest = std::fs::read_to_string(checkpoints.join("latest")).unwrap();
    serde_json::from_str(
        &std::fs::read_to_string(checkpoints.join(latest.trim()).join("state.json")).unwrap(),
    )
    .unwrap()
}

/// The executed actions of a run's `checkpoints/actions.bin`: one `f32` per
/// piston per environment per step.
fn recorded_actions(run: &Path) -> Vec<f32> {
    let bytes = std::fs::read(run.join("checkpoints/actions.bin")).unwrap();
    assert_eq!(bytes.len() % 4, 0, "{} bytes", bytes.len());
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn every_observation_mode_and_both_networks_train_a_gaussian_policy() {
    let dir = tempfile::tempdir().unwrap();
    for (mode, network) in [("vector", "mlp"), ("local", "mlp"), ("pixels64", "cnn")] {
        let run = dir.path().join(mode);
        let (obs_mode, kind) = (
            format!("env.obs_mode={mode}"),
            format!("model.kind={network}"),
        );
        ok(&continuous(
            &run,
            &[
                &FEW_PISTONS[..],
                &["--set", &obs_mode, "--set", &kind, "--set", "episodes=2"],
            ]
            .concat(),
        ));
        let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
        assert!(
            config.contains(&format!("obs_mode = \"{mode}\"")),
            "{config}"
        );
        assert!(
            config.contains(&format!("kind = \"{network}\"")),
            "{config}"
        );
        let updates = rows_of(&metrics_without_timing(&run), "update");
        let first = updates[0]["entropy"].as_f64().unwrap();
        assert!(
            (first - UNIT_GAUSSIAN_ENTROPY).abs() < 0.02,
            "{mode}: the first update's entropy {first} is not a unit Gaussian's"
        );
        let actions = recorded_actions(&run);
        assert!(actions.iter().all(|a| (-1.0..=1.0).contains(a)), "{mode}");
        let distinct: std::collections::BTreeSet<u32> =
            actions.iter().map(|a| a.to_bits()).collect();
        assert!(
            distinct.len() > 50,
            "{mode}: {} distinct actions",
            distinct.len()
        );
    }
}

#[test]
fn a_resumed_continuous_cnn_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    let pixels = [&FEW_PISTONS[..], &["--set", "env.obs_mode=pixels64"]].concat();
    ok(&continuous(
        &whole,
        &[&pixels[..], &["--set", "episodes=4"]].concat(),
    ));
    ok(&continuous(
        &cut,
        &[&pixels[..], &["--set", "episodes=2"]].concat(),
    ));
    ok(&resume_to(&cut, 4));
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&cut),
        "the resumed continuous CNN run differs from the uninterrupted one"
    );
}

#[test]
fn a_gaussian_policy_trains_and_the_run_records_its_clipped_actions_as_floats() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&continuous(&run, &["--set", "episodes=6"]));
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("continuous = true"), "{config}");
    // burn's learner (auto picks it: the fused one is categorical only).
    assert!(config.contains("learner = \"auto\""), "{config}");

    let rows = metrics_without_timing(&run);
    let updates = rows_of(&rows, "update");
    assert!(!updates.is_empty());
    // The entropy bonus is the Gaussian's: near a unit Gaussian's at the
    // start (the log std has moved by a few Adam steps only), far from a
    // three-way softmax's ln 3 = 1.0986.
    let first = updates[0]["entropy"].as_f64().unwrap();
    assert!(
        (first - UNIT_GAUSSIAN_ENTROPY).abs() < 0.02,
        "first update's entropy {first}"
    );
    assert!(
        updates
            .iter()
            .all(|u| u["ratio_max"].as_f64().unwrap() > 1.0)
    );

    // actions.bin: one f32 per piston per environment per step, every one
    // inside [-1, 1] (the draws are clipped before they are sent), some of
    // them on the bounds (draws of a unit Gaussian fall outside often).
    let bytes = std::fs::read(run.join("checkpoints/actions.bin")).unwrap();
    let state = latest_state(&run);
    let steps = state["batch_steps"].as_u64().unwrap() as usize;
    let n_pistons: usize = config
        .lines()
        .find_map(|l| l.strip_prefix("n_pistons = "))
        .and_then(|v| v.trim().parse().ok())
        .expect("config.toml names env.n_pistons");
    let streams = 2 * n_pistons; // rollout.n_envs = 2
    assert!(bytes.len() >= steps * streams * 4, "{} bytes", bytes.len());
    assert_eq!(bytes.len() % (streams * 4), 0, "{} bytes", bytes.len());
    let actions: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert!(actions.iter().all(|a| (-1.0..=1.0).contains(a)));
    let on_bounds = actions.iter().filter(|a| a.abs() == 1.0).count();
    let inside = actions.iter().filter(|a| a.abs() < 1.0).count();
    assert!(
        on_bounds > 0 && inside > on_bounds,
        "{on_bounds} on the bounds, {inside} inside"
    );
    let distinct: std::collections::BTreeSet<u32> = actions.iter().map(|a| a.to_bits()).collect();
    assert!(
        distinct.len() > 100,
        "not continuous: {} distinct values",
        distinct.len()
    );

    // host eval plays the checkpoint's Gaussian (its mean, greedily).
    let eval = host()
        .arg("eval")
        .arg(&run)
        .args(["--episodes", "2", "--greedy"])
        .output()
        .unwrap();
    ok(&eval);
    assert!(String::from_utf8_lossy(&eval.stdout).contains("success"));
}

#[test]
fn a_resumed_continuous_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    ok(&continuous(&whole, &["--set", "episodes=8"]));
    ok(&continuous(&cut, &["--set", "episodes=4"]));
    let resumed = resume_to(&cut, 8);
    ok(&resumed);
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&cut),
        "the resumed continuous run differs from the uninterrupted one"
    );
    // And it is not the discrete run (so the comparison can fail).
    let discrete = dir.path().join("discrete");
    ok(&train(&discrete, &["--set", "episodes=8"]));
    assert_ne!(
        metrics_without_timing(&whole),
        metrics_without_timing(&discrete)
    );
}

#[test]
fn a_worker_crash_in_a_continuous_run_is_replayed_on_resume() {
    let crash = ("CLIPLAB_INJECT_WORKER_CRASH", "1:12");
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &Path, episodes: &str| {
        let mut cmd = train_cmd(out, &CONTINUOUS);
        cmd.args(["--set", episodes, "--set", "seed=5"])
            .env(crash.0, crash.1)
            .output()
            .unwrap()
    };
    let crashed = dir.path().join("crashed");
    let out = run(&crashed, "episodes=8");
    ok_after_a_handled_crash(&out);
    let stopped = dir.path().join("stopped");
    ok(&run(&stopped, "episodes=4"));
    let resumed = resume_to(&stopped, 8);
    ok(&resumed);
    assert_eq!(
        metrics_without_timing(&crashed),
        metrics_without_timing(&stopped),
        "the resumed run differs from the continuous run that crashed and went on"
    );
}

#[test]
fn settings_that_train_discrete_actions_only_refuse_continuous_ones_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, says) in [
        (vec!["--set", "model.learner=fused"], "model.learner=burn"),
        (vec!["--set", "mp.paths=2"], "mp.paths=1"),
    ] {
        let out = continuous(&dir.path().join("refused"), &extra);
        assert!(!out.status.success(), "{extra:?} trained");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    let group = host()
        .arg("train")
        .arg("--objective")
        .arg(support::built("libppo.so"))
        .args(CONTINUOUS)
        .args(["--seeds", "0..2", "--out"])
        .arg(dir.path().join("group"))
        .output()
        .unwrap();
    assert!(!group.status.success());
    let err = String::from_utf8_lossy(&group.stderr);
    assert!(
        err.contains("seed groups train discrete actions only"),
        "{err}"
    );
}
