//! Plugins: an unresolved symbol is a load error (eager binding), not a
//! process killed by the dynamic linker at the first call; `objective eval`
//! refuses non-finite input rows itself instead of blaming the plugin.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "bad_plugin_support.rs"]
mod bad_plugin;
#[path = "train_support.rs"]
mod support;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

use support::{built, host};

/// A correct PPO-style plugin whose eval calls a function nothing defines.
const UNRESOLVED_C: &str = r#"
#include "cliplab_objective.h"

extern double my_missing_fn(double);

static const cliplab_param_desc PARAMS[1] = {
    {"eps", "clip range", 0.2, 0.0, 1.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
};

static cliplab_status eval(const cliplab_eval_args *a) {
    double e = my_missing_fn(a->params[0]);
    for (size_t i = 0; i < a->n; i++) {
        a->loss[i] = (float)(a->advantage[i] * e);
        a->dloss_dratio[i] = (float)a->advantage[i];
        if (a->active_clip) a->active_clip[i] = 0;
    }
    return CLIPLAB_STATUS_OK;
}

static const cliplab_objective DESCRIPTOR = {
    CLIPLAB_ABI_MAJOR, CLIPLAB_ABI_MINOR, sizeof(cliplab_objective), sizeof(cliplab_param_desc),
    "unresolved", "0.0.1", "calls a missing function", PARAMS, 1, eval,
};

CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
"#;

fn build_unresolved(dir: &Path) -> PathBuf {
    // Linked with libm, as every test plugin: that does not define the missing function.
    bad_plugin::build_source(dir, "unresolved", UNRESOLVED_C, &[])
}

/// `host train --quiet --objective lib --out run`.
fn train_into(lib: &Path, run: &Path) -> Output {
    host()
        .args(["train", "--quiet", "--objective"])
        .arg(lib)
        .arg("--out")
        .arg(run)
        .output()
        .unwrap()
}

/// `host objective check lib`.
fn objective_check(lib: &Path) -> Output {
    host()
        .args(["objective", "check"])
        .arg(lib)
        .output()
        .unwrap()
}

/// Case 5: `objective check` and `train` refuse the plugin with exit code 1
/// and a message naming it and the symbol; train creates no run directory.
#[test]
fn a_plugin_with_an_unresolved_symbol_is_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build_unresolved(dir.path());

    let check = objective_check(&lib);
    let run = dir.path().join("run");
    let train = train_into(&lib, &run);
    for (what, out) in [("objective check", &check), ("train", &train)] {
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{what}: {}\n{err}", out.status);
        assert!(
            err.contains("my_missing_fn") && err.contains(&lib.display().to_string()),
            "{what}: {err}"
        );
    }
    assert!(!run.exists(), "train created {}", run.display());
}

/// Case 7: a NaN or inf in `objective eval`'s own input is refused naming
/// the line, before the plugin is called.
#[test]
fn objective_eval_refuses_non_finite_input_rows() {
    for (row, line) in [("nan,1", 3), ("1,inf", 3), ("1e39,1", 3)] {
        let mut child = host()
            .args(["objective", "eval"])
            .arg(built("libppo.so"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let input = format!("r,A\n1.0,0.5\n{row}\n");
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{row}: accepted");
        assert!(
            err.contains(&format!("stdin line {line}")) && err.contains("not finite"),
            "{row}: {err}"
        );
    }
}

/// #34 point 7: a plugin that writes NaN on the load probe is refused by
/// `train` before a run directory exists, naming the plugin, the input that
/// gave the NaN and the fix; `objective check` still reports it itself.
#[test]
fn a_plugin_that_writes_nan_is_refused_before_a_run_directory_exists() {
    let dir = tempfile::tempdir().unwrap();
    // MODE=1: a correct PPO except that loss[3] is NaN in every call.
    let lib = bad_plugin::build(dir.path(), "alwaysnan", &["MODE=1"]);
    let run = dir.path().join("run");
    let train = train_into(&lib, &run);
    let err = String::from_utf8_lossy(&train.stderr);
    assert_eq!(
        train.status.code(),
        Some(1),
        "train: {}\n{err}",
        train.status
    );
    for needle in [
        "plugin bad (",
        "non-finite loss[3] = NaN",
        // The probe's fourth sample: ratio 0.04 (0 is left out), A = -2.5.
        "(r = 0.04, A = -2.5)",
        "with eps = 0.2",
        "before training",
        &lib.display().to_string(),
        "host objective check",
    ] {
        assert!(err.contains(needle), "missing {needle:?} in:\n{err}");
    }
    assert!(!run.exists(), "train created {}", run.display());

    let check = objective_check(&lib);
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    assert!(
        !check.status.success(),
        "objective check passed it:\n{report}"
    );
    assert!(report.contains("NaN"), "objective check:\n{report}");
}
