//! A plugin that writes NaN stops training with an error naming where and in
//! which update, after the last good state has been saved.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "bad_plugin_support.rs"]
mod bad_plugin;
#[path = "train_support.rs"]
mod support;

use support::{SMALL, host};

#[test]
fn a_plugin_nan_stops_training_and_keeps_the_last_good_state() {
    let dir = tempfile::tempdir().unwrap();
    // MODE=1: a correct PPO except that loss[3] is NaN in every call.
    let plugin = bad_plugin::build(dir.path(), "nanloss", &["MODE=1"]);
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
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "training must stop:\n{stderr}");
    for needle in [
        "non-finite value in",
        "during update 1",
        "wrote a non-finite loss[3]",
        "the last good state (update 0) is saved",
    ] {
        assert!(stderr.contains(needle), "missing {needle:?} in:\n{stderr}");
    }
    let saved = std::fs::read_dir(run.join("checkpoints")).unwrap().count();
    assert!(saved > 0, "no checkpoint was saved");
}
