//! Lost workers cost no finished work: a trainer whose worker keeps dying
//! gives up with a complete checkpoint of every update it finished and
//! says how to resume; a hung worker is killed after
//! `rollout.step_timeout_s`, replaced, and counted as a timeout.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "reliability_support.rs"]
mod rsupport;
#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Stdio;

use rsupport::{children_of, column_sum, update_rows, wait_for};
use support::{host, train_cmd};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The latest checkpoint's state.json.
fn latest_state(run: &Path) -> serde_json::Value {
    let checkpoints = run.join("checkpoints");
    let latest = std::fs::read_to_string(checkpoints.join("latest")).unwrap();
    let text = std::fs::read_to_string(checkpoints.join(latest.trim()).join("state.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Every process of worker 1 crashes after 25 steps, so the pool replaces
/// it `max_respawns` (8) times and then gives up. Periodic checkpoints are
/// off: the only checkpoint is the one taken on giving up.
#[test]
fn giving_up_on_a_worker_saves_every_finished_update_and_says_how_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = train_cmd(
        &run,
        &[
            "--set",
            "episodes=100000",
            "--set",
            "checkpoint_every=100000",
        ],
    )
    .env("CLIPLAB_INJECT_WORKER_CRASH", "1:25:every")
    .output()
    .unwrap();
    assert!(!out.status.success(), "the run went on: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("replaced 8 times already; giving up"), "{err}");
    let resume_hint = format!("continue with --resume {}", run.display());
    assert!(err.contains(&resume_hint), "{err}");

    // The checkpoint holds every update the metrics logged, no fewer.
    let logged = update_rows(&run);
    assert!(
        logged.len() >= 10,
        "only {} updates before giving up",
        logged.len()
    );
    let state = latest_state(&run);
    assert_eq!(state["update"], logged.len(), "{state}");
    assert!(
        err.contains(&format!("updates up to {} are saved in", logged.len())),
        "{err}"
    );
    assert_eq!(column_sum(&logged, "worker_crashes"), 8, "{logged:?}");

    // It loads: the resumed run (healthy workers now) goes on well past
    // what was logged, and finishes.
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let episodes = text.matches("\"type\":\"episode\"").count() + 10;
    let resumed = host()
        .args(["train", "--quiet", "--resume"])
        .arg(&run)
        .args(["--set", &format!("episodes={episodes}")])
        .output()
        .unwrap();
    support::ok(&resumed);
    let err = stderr(&resumed);
    assert!(
        !err.contains("damaged"),
        "the give-up checkpoint was not intact: {err}"
    );
    assert!(update_rows(&run).len() > logged.len());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], episodes, "{summary}");
}

/// A stopped (SIGSTOP) worker never answers: after `rollout.step_timeout_s`
/// the pool kills and replaces it, and the update row and summary.json count
/// one timeout and no crash. The test waits on events (the first update row,
/// the stopped process gone, the run's end), never on a clock.
#[test]
fn a_hung_worker_is_replaced_and_counted_as_a_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    // Long enough (about 600 updates) to be running when the worker stops.
    let mut train = train_cmd(
        &run,
        &["--set", "episodes=400", "--set", "rollout.step_timeout_s=2"],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for(&mut train, "the first update", || {
        (!update_rows(&run).is_empty()).then_some(())
    });
    let workers = children_of(train.id());
    assert_eq!(
        workers.len(),
        2,
        "the workers of {}: {workers:?}",
        train.id()
    );
    let victim = workers[0];
    // SAFETY: kill with the pid of a live child of the host this test started.
    assert_eq!(unsafe { libc::kill(victim as i32, libc::SIGSTOP) }, 0);
    let alive = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
            s.rfind(')')
                .is_some_and(|i| !s[i + 1..].trim_start().starts_with('Z'))
        })
    };
    wait_for(&mut train, "the hung worker to be killed", || {
        (!alive(victim)).then_some(())
    });
    let out = train.wait_with_output().unwrap();
    support::ok(&out);
    let err = stderr(&out);
    assert!(
        err.contains("worker hung; killed it") && err.contains("worker replaced"),
        "{err}"
    );
    let rows = update_rows(&run);
    assert_eq!(column_sum(&rows, "worker_timeouts"), 1, "{rows:?}");
    assert_eq!(column_sum(&rows, "worker_crashes"), 0, "{rows:?}");
    assert!(rows.iter().any(|r| r["worker_timeouts"] == 1));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["worker_timeouts"], 1, "{summary}");
    assert_eq!(summary["worker_crashes"], 0, "{summary}");
}
