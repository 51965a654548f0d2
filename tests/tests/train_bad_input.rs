//! Bad input to `host train` gets a clear error before any training starts:
//! missing plugin, a file that is not a plugin, an unknown config key, an
//! out-of-range value, an unknown plugin parameter.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;

use support::{built, host};

/// Runs `host train ... --out DIR` and returns stderr; asserts it failed
/// and that no training started (no metrics file).
fn refused(objective: &Path, extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = host()
        .arg("train")
        .arg("--objective")
        .arg(objective)
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "expected a refusal, got success:\n{stderr}"
    );
    assert!(
        !run.join("metrics.jsonl").exists(),
        "training started despite bad input"
    );
    stderr
}

#[test]
fn missing_plugin() {
    let err = refused(Path::new("/nonexistent/libnothing.so"), &[]);
    assert!(err.contains("/nonexistent/libnothing.so"), "{err}");
}

#[test]
fn a_file_that_is_not_a_plugin() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("libfake.so");
    std::fs::write(&fake, b"this is not a shared library").unwrap();
    let err = refused(&fake, &[]);
    assert!(err.contains("libfake.so"), "{err}");
}

#[test]
fn unknown_config_key_lists_the_valid_ones() {
    let err = refused(&built("libalr.so"), &["--set", "ppo.learning_rate=0.1"]);
    assert!(
        err.contains("unknown config key `ppo.learning_rate`"),
        "{err}"
    );
    assert!(
        err.contains("ppo.lr") && err.contains("env.n_pistons") && err.contains("episodes"),
        "{err}"
    );
}

#[test]
fn out_of_range_values_name_the_key() {
    let err = refused(&built("libalr.so"), &["--set", "ppo.gamma=2"]);
    assert!(err.contains("ppo.gamma") && err.contains("[0, 1]"), "{err}");
    let err = refused(&built("libalr.so"), &["--set", "env.n_pistons=1"]);
    assert!(err.contains("n_pistons"), "{err}");
    let err = refused(&built("libalr.so"), &["--set", "episodes=0"]);
    assert!(err.contains("episodes"), "{err}");
}

#[test]
fn unknown_or_out_of_range_plugin_parameter_shows_the_plugins_table() {
    let err = refused(&built("libalr.so"), &["--param", "epsilon=0.1"]);
    assert!(
        err.contains("epsilon") && err.contains("eps") && err.contains("alpha"),
        "{err}"
    );
    let err = refused(&built("libalr.so"), &["--param", "eps=1.5"]);
    assert!(err.contains("eps") && err.contains("1.5"), "{err}");
}

#[test]
fn a_config_file_with_an_unknown_key() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, "episodes = 5\n[model]\nwidth = 3\n").unwrap();
    let err = refused(&built("libalr.so"), &["--config", file.to_str().unwrap()]);
    assert!(
        err.contains("unknown config key `model.width`") && err.contains("model.hidden"),
        "{err}"
    );
}
