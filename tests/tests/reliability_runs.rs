//! A run directory keeps its results: one writer at a time, no resume that
//! drops episodes, a recorded config that reruns the same run, a damaged
//! checkpoint that falls back to the previous one, lost workers counted.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "reliability_support.rs"]
mod rsupport;
#[path = "train_support.rs"]
mod support;

use std::process::Stdio;

use rsupport::{all_rows_parse, has_update_row, interrupt, wait_for};
use support::{built, host, metrics_without_timing, ok, train, train_cmd};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Case 1: a second `train --out D` (and a `--resume D`) while D trains is
/// refused naming the holder; the first run's files stay intact.
#[test]
fn a_second_writer_of_a_training_run_directory_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut first = train_cmd(&run, &["--set", "episodes=1000000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&mut first, "the first run's first update", || {
        has_update_row(&run)
    });

    let second = train(&run, &["--set", "episodes=5"]);
    let resume = host()
        .args(["train", "--quiet", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    let status = interrupt(&mut first);

    for (what, out) in [("train --out", &second), ("--resume", &resume)] {
        assert!(!out.status.success(), "{what} ran beside the first run");
        let err = stderr(out);
        assert!(
            err.contains("is in use by") && err.contains(&format!("pid {}", first.id())),
            "{what}: {err}"
        );
    }
    assert_eq!(
        status.code(),
        Some(130),
        "the first run was not interrupted cleanly"
    );
    all_rows_parse(&run);
    // The interrupted first run resumes to completion: its state is whole.
    // How far it got before the interrupt landed depends on the machine, so
    // the target is two episodes past what it logged.
    let logged = host::train::resume::guard::logged_episodes(&run).unwrap();
    let target = format!("episodes={}", logged + 2);
    ok(&host()
        .args(["train", "--quiet", "--set", &target, "--resume"])
        .arg(&run)
        .output()
        .unwrap());
}

/// Case 1, studies: `host compare --out S` while S is locked is refused.
#[test]
fn a_second_writer_of_a_study_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study");
    std::fs::create_dir_all(&study).unwrap();
    let _held = host::lock::DirLock::acquire(&study, "study folder", "test").unwrap();
    let out = host()
        .args(["compare", "--objectives"])
        .arg(built("libppo.so"))
        .args(["--seeds", "0..1", "--episodes", "2", "--out"])
        .arg(&study)
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "compare ran in a locked study folder"
    );
    let err = stderr(&out);
    assert!(
        err.contains("study folder") && err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert!(!study.join("cells").exists(), "compare started cells");
}

/// Case 2: `--resume D --set episodes=N` below what D logged is refused and
/// changes nothing; resuming a finished run at its target rewrites nothing.
#[test]
fn a_resume_that_would_drop_episodes_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=12"]));
    let files = ["metrics.jsonl", "metrics.csv", "summary.json"];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(run.join(f)).unwrap())
        .collect();

    let shrink = host()
        .args(["train", "--quiet", "--set", "episodes=6", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(!shrink.status.success(), "a shrinking resume ran");
    let err = stderr(&shrink);
    assert!(
        err.contains("12 episodes logged") && err.contains("episodes = 6"),
        "{err}"
    );

    let again = host()
        .args(["train", "--quiet", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stdout).contains("already finished"));

    for (f, old) in files.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(run.join(f)).unwrap(),
            old,
            "{f} was rewritten"
        );
    }
}

/// Case 3: `--config RUN/config.toml` reruns RUN exactly, its plugin and
/// parameter values included.
#[test]
fn a_recorded_config_reruns_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original");
    ok(&train(
        &original,
        &[
            "--set",
            "episodes=10",
            "--set",
            "seed=4",
            "--param",
            "eps=0.1",
        ],
    ));
    let again = dir.path().join("again");
    let out = host()
        .args(["train", "--quiet", "--config"])
        .arg(original.join("config.toml"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    ok(&out);
    let config = std::fs::read_to_string(again.join("config.toml")).unwrap();
    assert!(config.contains("eps = 0.1"), "{config}");
    assert_eq!(
        metrics_without_timing(&original),
        metrics_without_timing(&again)
    );

    // Another plugin than the recorded one is refused, not silently mixed.
    let other = host()
        .args(["train", "--quiet", "--objective"])
        .arg(built("libppo.so"))
        .arg("--config")
        .arg(original.join("config.toml"))
        .arg("--out")
        .arg(dir.path().join("other"))
        .output()
        .unwrap();
    assert!(!other.status.success());
    assert!(
        stderr(&other).contains("overrides objective.path"),
        "{}",
        stderr(&other)
    );
}

/// Case 7: a damaged latest checkpoint: the resume says so, goes on from
/// the previous intact one, and ends as an uninterrupted run does.
#[test]
fn a_damaged_latest_checkpoint_falls_back_to_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    ok(&train(&straight, &["--set", "episodes=16"]));

    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=8"]));
    let checkpoints = run.join("checkpoints");
    let latest = std::fs::read_to_string(checkpoints.join("latest")).unwrap();
    let model = checkpoints.join(latest.trim()).join("model.bpk");
    std::fs::write(&model, b"not a burnpack file").unwrap();

    let out = host()
        .args(["train", "--quiet", "--set", "episodes=16", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    ok(&out);
    let err = stderr(&out);
    assert!(
        err.contains("is damaged; resuming from the previous intact one"),
        "{err}"
    );
    assert_eq!(
        metrics_without_timing(&straight),
        metrics_without_timing(&run)
    );
}

/// Case 7: a worker crash is counted in its update's row and in summary.json.
#[test]
fn worker_crashes_are_counted_in_the_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = train_cmd(
        &run,
        &["--set", "episodes=8", "--set", "rollout.step_timeout_s=30"],
    )
    .env("CLIPLAB_INJECT_WORKER_CRASH", "1:12")
    .output()
    .unwrap();
    ok(&out);
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("step_timeout_s = 30"), "{config}");
    let rows = metrics_without_timing(&run);
    let updates: Vec<_> = rows.iter().filter(|r| r["type"] == "update").collect();
    let crashes: u64 = updates
        .iter()
        .map(|r| r["worker_crashes"].as_u64().unwrap())
        .sum();
    let timeouts: u64 = updates
        .iter()
        .map(|r| r["worker_timeouts"].as_u64().unwrap())
        .sum();
    assert_eq!((crashes, timeouts), (1, 0));
    assert!(
        updates.iter().any(|r| r["worker_crashes"] == 1),
        "one update row carries the crash"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["worker_crashes"], 1);
    assert_eq!(summary["worker_timeouts"], 0);
}

/// Issue #34 point 5: a run that died before its first checkpoint (here made
/// by removing a finished run's checkpoints, summary and curves and cutting
/// its metrics) is no dead end: `--resume` trains it from the start with its
/// config.toml and ends with the metrics of the original run.
#[test]
fn a_run_without_a_checkpoint_yet_resumes_from_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=6"]));
    let whole = metrics_without_timing(&run);
    std::fs::remove_dir_all(run.join("checkpoints")).unwrap();
    for f in ["summary.json", "curves.png", "curves.svg"] {
        std::fs::remove_file(run.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let cut: Vec<&str> = text.lines().take(3).collect();
    std::fs::write(run.join("metrics.jsonl"), cut.join("\n") + "\n").unwrap();

    let out = host()
        .args(["train", "--quiet", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    ok(&out);
    assert!(
        stderr(&out).contains("has no checkpoint yet"),
        "{}",
        stderr(&out)
    );
    assert_eq!(metrics_without_timing(&run), whole);
    assert!(run.join("summary.json").is_file());
}

/// Issue #34 point 5: `--out D` of a directory holding a run says how to
/// replace it, and `--out D --force` does: the new run is exactly a fresh
/// one, nothing of the old one left.
#[test]
fn force_replaces_the_run_in_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    let fresh = dir.path().join("fresh");
    ok(&train(&fresh, &["--set", "episodes=6"]));
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=3", "--set", "seed=7"]));

    let refused = train(&run, &["--set", "episodes=6"]);
    assert!(!refused.status.success());
    assert!(stderr(&refused).contains("--force"), "{}", stderr(&refused));

    ok(&train(&run, &["--set", "episodes=6", "--force"]));
    assert_eq!(metrics_without_timing(&run), metrics_without_timing(&fresh));
    let summary = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (replaced, fresh) = (summary(&run), summary(&fresh));
    assert_eq!(replaced["episodes"], 6);
    assert_eq!(replaced["seed"], fresh["seed"], "{replaced}");
}

/// Issue #34 point 7: a `--config` file's TOML syntax error names its line,
/// and a run trained from a `--config` file records that file beside the
/// preset (its settings override the preset's).
#[test]
fn a_config_file_is_named_in_errors_and_in_the_run_record() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "episodes = 3\n\n[ppo\nlr = 1e-3\n").unwrap();
    let out = train(
        &dir.path().join("never"),
        &["--config", bad.to_str().unwrap()],
    );
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("line 3"), "no line in: {err}");

    let first = dir.path().join("first");
    ok(&train(&first, &["--set", "episodes=2"]));
    let config = first.join("config.toml");
    let second = dir.path().join("second");
    ok(&host()
        .args(["train", "--quiet", "--preset", "paper-mlp", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&second)
        .output()
        .unwrap());
    let record = std::fs::read_to_string(second.join("config.toml")).unwrap();
    assert!(record.contains("preset = \"paper-mlp\""), "{record}");
    assert!(
        record.contains(&format!("config_file = \"{}\"", config.display())),
        "{record}"
    );
}
