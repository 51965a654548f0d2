//! Every non-finite check of the update stops training with an error naming
//! the quantity and the update, after saving the last good state as a
//! complete checkpoint that `--resume` continues to exactly the metrics of a
//! run that never failed.
//!
//! A healthy model never produces the non-finite numbers, so the checks are
//! reached through the trainer's test-only hook (`CLIPLAB_INJECT_NONFINITE`,
//! `host/src/train/fault_injection.rs`), which replaces the checked quantity
//! right before its check. The plugin's own non-finite output is reached for
//! real, with a C plugin that writes NaN.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "bad_plugin_support.rs"]
mod bad_plugin;
#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;
use std::sync::OnceLock;

use support::{SMALL, host, metrics_without_timing, ok, train_cmd};

/// The runs: 8 episodes of the tiny training (at least 4 updates), in
/// process, one checkpoint every 2 updates.
const RUN: [&str; 6] = [
    "--set",
    "episodes=8",
    "--set",
    "seed=7",
    "--set",
    "rollout.backend=local",
];

/// The metrics of the same run without a fault, made once per test binary.
fn clean_metrics() -> &'static Vec<serde_json::Value> {
    static CLEAN: OnceLock<Vec<serde_json::Value>> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("clean");
        ok(&train_cmd(&run, &RUN).output().unwrap());
        let metrics = metrics_without_timing(&run);
        assert!(
            metrics.iter().filter(|r| r["type"] == "update").count() >= 4,
            "the clean run must reach update 4"
        );
        metrics
    })
}

/// The checkpoint `checkpoints/latest` names is update `update`, has its
/// three files, and no half-written checkpoint is left beside it.
fn assert_complete_checkpoint(run: &Path, update: u64) {
    let root = run.join("checkpoints");
    let latest = std::fs::read_to_string(root.join("latest")).expect("checkpoints/latest");
    assert_eq!(latest.trim(), format!("update-{update:06}"), "latest");
    let dir = root.join(latest.trim());
    for file in ["model.bpk", "optim.bpk", "state.json"] {
        let len = std::fs::metadata(dir.join(file))
            .unwrap_or_else(|e| panic!("{}/{file}: {e}", dir.display()))
            .len();
        assert!(len > 0, "{}/{file} is empty", dir.display());
    }
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["update"], update, "state.json of {}", dir.display());
    for entry in std::fs::read_dir(&root).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.starts_with(".tmp"), "half-written {name} left");
    }
}

/// Resuming the stopped run (without the fault) ends with the clean run's metrics.
fn assert_resumes_to_the_clean_run(run: &Path) {
    let resumed = host()
        .arg("--resume")
        .arg(run)
        .arg("--quiet")
        .output()
        .unwrap();
    ok(&resumed);
    assert!(
        metrics_without_timing(run) == *clean_metrics(),
        "the run resumed from the last good checkpoint of {} differs from the clean run",
        run.display()
    );
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Injects `value` at `point` in update `update`; checks the message names
/// `what` and the update, and that the last good state is saved and resumes.
fn stops_at(point: &str, what: &str, update: u64) {
    for value in ["nan", "inf", "-inf"] {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let spec = format!("{point}@{update}:{value}");
        let out = train_cmd(&run, &RUN)
            .env("CLIPLAB_INJECT_NONFINITE", &spec)
            .output()
            .unwrap();
        let stderr = stderr_of(&out);
        assert!(!out.status.success(), "{spec}: training went on:\n{stderr}");
        let good = update - 1;
        for needle in [
            format!("non-finite value in {what}"),
            format!("during update {update}"),
            format!("the last good state (update {good}) is saved"),
        ] {
            assert!(
                stderr.contains(&needle),
                "{spec}: missing {needle:?} in:\n{stderr}"
            );
        }
        assert!(
            !run.join("summary.json").exists(),
            "{spec}: a stopped run must not look completed"
        );
        assert_complete_checkpoint(&run, good);
        assert_resumes_to_the_clean_run(&run);
    }
}

// The ratio is printed with its value: f32's Display of nan, inf, -inf is
// NaN, inf, -inf, so `(sample 0` is the common part.
#[test]
fn nonfinite_ratio_in_the_first_update() {
    stops_at("ratio", "ratio (sample 0 of the minibatch", 1);
}

#[test]
fn nonfinite_ratio_after_good_updates() {
    stops_at("ratio", "ratio (sample 0 of the minibatch", 3);
}

#[test]
fn nonfinite_objective_output_in_the_first_update() {
    stops_at("objective", "objective output (sample 0)", 1);
}

#[test]
fn nonfinite_objective_output_after_good_updates() {
    stops_at("objective", "objective output (sample 0)", 3);
}

#[test]
fn nonfinite_value_loss_in_the_first_update() {
    stops_at("value_loss", "value loss during", 1);
}

#[test]
fn nonfinite_value_loss_after_good_updates() {
    stops_at("value_loss", "value loss during", 3);
}

#[test]
fn nonfinite_entropy_in_the_first_update() {
    stops_at("entropy", "entropy during", 1);
}

#[test]
fn nonfinite_entropy_after_good_updates() {
    stops_at("entropy", "entropy during", 3);
}

#[test]
fn nonfinite_loss_in_the_first_update() {
    stops_at("loss", "loss during", 1);
}

#[test]
fn nonfinite_loss_after_good_updates() {
    stops_at("loss", "loss during", 3);
}

#[test]
fn nonfinite_gradient_in_the_first_update() {
    stops_at("gradient", "gradient during", 1);
}

#[test]
fn nonfinite_gradient_after_good_updates() {
    stops_at("gradient", "gradient during", 3);
}

/// The value printed for a ratio is the injected one.
#[test]
fn the_ratio_message_shows_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = train_cmd(&run, &RUN)
        .env("CLIPLAB_INJECT_NONFINITE", "ratio@2:-inf")
        .output()
        .unwrap();
    let stderr = stderr_of(&out);
    assert!(
        stderr.contains("ratio (sample 0 of the minibatch: -inf)"),
        "{stderr}"
    );
}

/// A misspelt hook is an error, not a run with nothing injected.
#[test]
fn a_misspelt_injection_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = train_cmd(&dir.path().join("run"), &RUN)
        .env("CLIPLAB_INJECT_NONFINITE", "gradeint@1")
        .output()
        .unwrap();
    let stderr = stderr_of(&out);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("unknown point `gradeint`"), "{stderr}");
}

/// For real, without the hook: a C plugin that writes NaN. The plugin
/// wrapper's own check names the plugin's output and sample.
#[test]
fn a_plugin_nan_stops_training_and_keeps_the_last_good_state() {
    let dir = tempfile::tempdir().unwrap();
    // MODE=7: a correct PPO except that loss[3] is NaN whenever its
    // advantage is off the load probe's quarter grid: it loads, and its
    // first update's first minibatch (normalised advantages) meets the NaN.
    let plugin = bad_plugin::build(dir.path(), "nanloss", &["MODE=7"]);
    let run = dir.path().join("run");
    let out = host()
        .arg("train")
        .arg("--objective")
        .arg(&plugin)
        .args(SMALL)
        .args(["--set", "episodes=50"])
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = stderr_of(&out);
    assert!(!out.status.success(), "training must stop:\n{stderr}");
    for needle in [
        "non-finite value in",
        "during update 1",
        "wrote a non-finite loss[3]",
        "the last good state (update 0) is saved",
    ] {
        assert!(stderr.contains(needle), "missing {needle:?} in:\n{stderr}");
    }
    assert_complete_checkpoint(&run, 0);
}
