//! Checkpoints that keep a good one (issue #34, point 3): damage that still
//! parses (four bytes overwritten inside `model.bpk`) is caught by the
//! checkpoint's checksums, a checkpoint holding non-finite weights is not
//! resumed, and in both cases the resume goes on from the previous intact
//! checkpoint and ends exactly as an uninterrupted run does.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::{Path, PathBuf};

use support::{host, metrics_without_timing, ok, train};

fn latest_model(run: &Path) -> PathBuf {
    let checkpoints = run.join("checkpoints");
    let latest = std::fs::read_to_string(checkpoints.join("latest")).unwrap();
    checkpoints.join(latest.trim()).join("model.bpk")
}

/// Overwrites `bytes.len()` bytes of `path` ending `from_end` bytes before
/// its end (inside the tensor data, after the header).
fn overwrite(path: &Path, from_end: usize, bytes: &[u8]) {
    let mut data = std::fs::read(path).unwrap();
    let start = data.len() - from_end;
    data[start..start + bytes.len()].copy_from_slice(bytes);
    std::fs::write(path, data).unwrap();
}

/// A run to 8 episodes damaged by `damage`, resumed to 16: it must say it
/// fell back and end with the metrics of a straight run to 16.
fn resumes_past(damage: impl FnOnce(&Path)) -> String {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    ok(&train(&straight, &["--set", "episodes=16"]));
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=8"]));
    damage(&run);
    let out = host()
        .args(["train", "--quiet", "--set", "episodes=16", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.contains("resuming from the previous intact one"),
        "{err}"
    );
    assert_eq!(
        metrics_without_timing(&straight),
        metrics_without_timing(&run),
        "the resumed run differs from a straight one"
    );
    err
}

#[test]
fn four_overwritten_bytes_in_the_model_are_caught_and_the_resume_falls_back() {
    let err = resumes_past(|run| overwrite(&latest_model(run), 100, &[1, 2, 3, 4]));
    assert!(err.contains("model.bpk is damaged"), "{err}");
}

#[test]
fn a_checkpoint_with_non_finite_weights_is_not_resumed() {
    let err = resumes_past(|run| {
        let model = latest_model(run);
        // As a checkpoint from before checksums, or one saved from weights
        // that had already diverged: only the values can tell.
        std::fs::remove_file(model.with_file_name("checksums.json")).unwrap();
        overwrite(&model, 1000, &[0xff; 900]);
    });
    assert!(err.contains("non-finite weights"), "{err}");
}

#[test]
fn a_truncated_model_falls_back_too() {
    resumes_past(|run| {
        let model = latest_model(run);
        let len = std::fs::metadata(&model).unwrap().len();
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&model)
            .unwrap();
        file.set_len(len / 2).unwrap();
    });
}
