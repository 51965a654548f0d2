//! A worker crash in the middle of a real training costs neither the run nor
//! its reproducibility: training goes on with a replacement worker, and a run
//! resumed from a checkpoint taken after the crash gives the same metrics as
//! the run that went on, because the resume replays the crash's restarts
//! along with the recorded actions.
//!
//! The crash is injected at a fixed step (`CLIPLAB_INJECT_WORKER_CRASH`), so
//! both runs crash at the same point. Needs the release build of the
//! workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{metrics_without_timing, ok, ok_after_a_handled_crash, resume_to, train, train_cmd};

const CRASH: (&str, &str) = ("CLIPLAB_INJECT_WORKER_CRASH", "1:12");

fn train_with_crash(out: &Path, episodes: u32) -> Output {
    let episodes = format!("episodes={episodes}");
    train_cmd(out, &["--set", &episodes, "--set", "seed=5"])
        .env(CRASH.0, CRASH.1)
        .output()
        .unwrap()
}

/// The restarts recorded in the run's latest checkpoint.
fn recorded_restarts(run: &Path) -> Vec<serde_json::Value> {
    let checkpoints = run.join("checkpoints");
    let latest = std::fs::read_to_string(checkpoints.join("latest")).unwrap();
    let state: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(checkpoints.join(latest.trim()).join("state.json")).unwrap(),
    )
    .unwrap();
    state["restarts"].as_array().cloned().unwrap_or_default()
}

#[test]
fn resume_after_a_worker_crash_matches_the_run_that_crashed() {
    let dir = tempfile::tempdir().unwrap();
    let crashed = dir.path().join("crashed");
    let out = train_with_crash(&crashed, 8);
    ok_after_a_handled_crash(&out);
    // Worker 1 holds environment 1 (2 environments, 2 workers).
    let restarts = recorded_restarts(&crashed);
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    assert_eq!(restarts[0][0], 12, "the crash came on batch step 12");
    assert_eq!(restarts[0][1]["env"], 1);

    // The same crash, the run stopped at 4 episodes (after the crash), then
    // resumed to 8 without any crash: the replay must repeat it.
    let stopped = dir.path().join("stopped");
    ok(&train_with_crash(&stopped, 4));
    assert_eq!(recorded_restarts(&stopped), restarts);
    let resumed = resume_to(&stopped, 8);
    ok(&resumed);
    assert_eq!(
        metrics_without_timing(&crashed),
        metrics_without_timing(&stopped),
        "the resumed run differs from the run that crashed and went on"
    );

    // Without a crash the run differs (so the comparison above can fail).
    let clean = dir.path().join("clean");
    ok(&train(&clean, &["--set", "episodes=8", "--set", "seed=5"]));
    assert_ne!(
        metrics_without_timing(&clean),
        metrics_without_timing(&crashed)
    );
}

/// Update rows without their worker-crash count, which is the one thing a
/// run that lost a worker at its first reset records differently.
fn updates_without_crash_counts(run: &Path) -> Vec<serde_json::Value> {
    metrics_without_timing(run)
        .into_iter()
        .map(|mut row| {
            if let Some(o) = row.as_object_mut() {
                o.remove("worker_crashes");
            }
            row
        })
        .collect()
}

#[test]
fn a_worker_lost_at_the_first_reset_leaves_the_run_as_it_would_have_been() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--set", "episodes=4", "--set", "seed=5"];
    let crashed = dir.path().join("crashed");
    let out = train_cmd(&crashed, &args)
        .env(CRASH.0, "1:0:reset")
        .output()
        .unwrap();
    ok_after_a_handled_crash(&out);
    assert!(recorded_restarts(&crashed).is_empty());
    let clean = dir.path().join("clean");
    ok(&train_cmd(&clean, &args)
        .env_remove(CRASH.0)
        .output()
        .unwrap());
    assert_eq!(
        updates_without_crash_counts(&crashed),
        updates_without_crash_counts(&clean)
    );
}
