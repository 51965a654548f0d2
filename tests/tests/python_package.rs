//! The Python package (`python/`, import names `cliplab_pistonball` and
//! `cliplab_multiwalker`) passes its pytest suite: PettingZoo's own API
//! tests, bad input, determinism, the statistics against `env-pistonball
//! rollout` and `env-multiwalker rollout`, SuperSuit.
//!
//! This test makes or reuses the project venv (`scripts/python-venv.sh`),
//! installs the package into it as the README does (`pip install
//! ./python`: pip builds the wheel with maturin in the workspace's target
//! directory, where only the crates whose features differ when the
//! package's crate is built alone compile again: pyo3 and numpy, which
//! maturin builds with `PYO3_BUILD_EXTENSION_MODULE` set, env_pistonball and
//! env_multiwalker without their default features, abi and a few small ones)
//! and runs pytest.
//! Any failing step fails the test with its output; nothing is skipped.
//! It needs the release build first (`cargo build --workspace --release`),
//! for `env-pistonball` and `env-multiwalker`. A second test checks with
//! `cargo tree` that the package's crate leaves out what only the worker
//! binaries and the CLIs need.

#[path = "train_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::built;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}

/// Runs `command` to completion; panics with its output unless it succeeds.
fn run(what: &str, command: &mut Command) -> String {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start it: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{what} failed ({}):\n--- stdout\n{stdout}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn python_package_passes_its_tests() {
    let root = repo_root();
    let env_pistonball = built("env-pistonball");
    let env_multiwalker = built("env-multiwalker");

    let venv_script = root.join("scripts/python-venv.sh");
    let python = run(
        "scripts/python-venv.sh",
        Command::new("bash").arg(&venv_script).current_dir(&root),
    );
    let python = python.trim().to_string();
    assert!(
        Path::new(&python).is_file(),
        "scripts/python-venv.sh printed `{python}`, not a python"
    );

    // The README's install, `pip install ./python`: pip builds the wheel
    // through the package's build backend (maturin, in the workspace's
    // target directory) and resolves its dependencies, which the venv
    // already holds at the pinned versions. Any earlier install goes first,
    // so the package tested is this checkout's.
    run(
        "pip uninstall cliplab_pistonball",
        Command::new(&python)
            .args(["-m", "pip", "uninstall", "--yes", "--quiet"])
            .arg("cliplab_pistonball")
            .current_dir(&root),
    );
    run(
        "pip install ./python",
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .arg("./python")
            .current_dir(&root),
    );

    // pytest's own output goes to this test's output (its summary line
    // included), and its exit status decides.
    let status = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-q",
            "python/tests",
        ])
        .env("CLIPLAB_ENV_PISTONBALL", &env_pistonball)
        .env("CLIPLAB_ENV_MULTIWALKER", &env_multiwalker)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .current_dir(&root)
        .status()
        .expect("pytest starts");
    assert!(
        status.success(),
        "pytest on python/tests failed ({status}); its output is above"
    );
}

/// What only the `env-pistonball` and `env-multiwalker` binaries and the host
/// need; the package's crate must build without it (env_pistonball and
/// env_multiwalker without default features), so a cold `pip install
/// ./python` compiles neither.
const WORKER_AND_CLI_ONLY: [&str; 6] = [
    "iceoryx2",
    "bindgen",
    "clap",
    "tracing-subscriber",
    "png",
    "gif",
];

#[test]
fn the_package_crate_builds_without_what_only_the_worker_and_the_clis_need() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let tree = run(
        "cargo tree of the package's crate",
        Command::new(cargo)
            .args(["tree", "-p", "cliplab_pistonball", "-e", "normal,build"])
            .args(["--prefix", "none", "--offline"])
            .current_dir(repo_root()),
    );
    let crates: std::collections::BTreeSet<&str> = tree
        .lines()
        .filter_map(|line| line.split_whitespace().next())
        .collect();
    for name in ["pyo3", "numpy", "env_pistonball", "env_multiwalker"] {
        assert!(
            crates.contains(name),
            "{name} missing from the tree:\n{tree}"
        );
    }
    let unwanted: Vec<&str> = WORKER_AND_CLI_ONLY
        .into_iter()
        .filter(|name| crates.contains(name))
        .collect();
    assert!(
        unwanted.is_empty(),
        "the Python package's crate pulls {unwanted:?}: depend on env_pistonball and \
         env_multiwalker with default-features = false and keep these behind their \
         worker/cli/media features"
    );
}
