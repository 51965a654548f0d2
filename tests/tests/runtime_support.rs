//! Running a test in a runtime folder of its own.
//!
//! Every pool start sweeps this user's dead runs from the user's runtime
//! folder (owner files, iceoryx2 roots, their `/dev/shm` files). A test that
//! kills a host and then checks what it left would race any other pool
//! started meanwhile on the machine (a parallel test, another checkout's
//! test suite, a study): their sweep may remove the leftovers first. The
//! runtime folder follows XDG_RUNTIME_DIR and TMPDIR, so a test run again in
//! a child process with both set to a folder of its own has a runtime folder
//! no other process sweeps.

use std::process::Command;

const MARK: &str = "CLIPLAB_TEST_PRIVATE_RUNTIME";

/// True in the child (run the test's body there); in the parent, runs the
/// test `name` again in a child with a private TMPDIR, asserts that it ran
/// and passed, and returns false (the caller returns).
pub fn in_private_runtime_dir(name: &str) -> bool {
    if std::env::var_os(MARK).is_some() {
        return true;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture", "--test-threads", "1"])
        .env(MARK, "1")
        .env("TMPDIR", tmp.path())
        .env("XDG_RUNTIME_DIR", tmp.path())
        .output()
        .unwrap();
    // Where the child's runtime folder was; outside `tmp` when `tmp`'s
    // path is too long for iceoryx2's socket paths (see abi::runtime_dir).
    let runtime = abi::runtime_dir::choose(Some(tmp.path()), tmp.path(), abi::runtime_dir::uid());
    if !runtime.starts_with(tmp.path()) {
        std::fs::remove_dir_all(&runtime).ok();
    }
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{name}, run in a private runtime folder, failed:\n{text}"
    );
    assert!(
        text.contains("1 passed"),
        "{name} did not run in the child (a wrong test name?):\n{text}"
    );
    false
}
