//! What a training prints when its stderr is a file or a pipe (`2>&1 | cat`,
//! CI logs, a study's `logs/*.stderr`): plain text, no resolved config
//! (that takes `--verbose`), no per-worker info lines; warnings stay.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use support::{built, host, ok};

/// A tiny training without `--quiet`, logs at their default level.
fn noisy_train(out: &std::path::Path, crash: Option<&str>) -> (std::process::Output, String) {
    let mut cmd = host();
    cmd.arg("train")
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(support::SMALL)
        .args(["--set", "episodes=4", "--out"])
        .arg(out)
        .env_remove("RUST_LOG")
        .env_remove("NO_COLOR");
    if let Some(crash) = crash {
        cmd.env("CLIPLAB_INJECT_WORKER_CRASH", crash);
    }
    let output = cmd.output().unwrap();
    ok(&output);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    (output, stderr)
}

#[test]
fn a_piped_training_log_is_plain_short_and_free_of_worker_chatter() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = noisy_train(&dir.path().join("run"), None);
    let all = format!("{}{log}", String::from_utf8_lossy(&out.stdout));
    assert!(!all.contains('\u{1b}'), "escape codes in:\n{all}");
    assert!(
        !all.contains("resolved configuration") && !all.contains("[cliplab]"),
        "config dump in:\n{all}"
    );
    assert!(!log.contains("[worker "), "worker lines in:\n{log}");
    for chatter in ["worker started", "worker said hello", "server ready"] {
        assert!(!log.contains(chatter), "{chatter:?} in:\n{log}");
    }
    assert!(
        log.contains("pool ready"),
        "the run's own info lines went too:\n{log}"
    );

    // A worker's warning (here: the injected crash) is still forwarded,
    // and the host's own warning about the lost worker is shown.
    let (_, log) = noisy_train(&dir.path().join("crash"), Some("1:12"));
    assert!(
        log.contains("[worker 1 pid ") && log.contains("--crash-after-steps"),
        "the worker's warning was dropped:\n{log}"
    );
    assert!(log.contains("worker died"), "{log}");
}
