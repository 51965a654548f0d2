//! `host objective new`: a Rust and a C plugin project, generated into a
//! folder outside the repository, build there with their own tools (cargo
//! with the project's lock file, offline; make and cc) and pass `host
//! objective check` and a short training as written.
//! Needs the release build (`cargo build --release --workspace`).

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Command;

use support::{SMALL, host, ok};

fn generate(dir: &Path, lang: &str) {
    let out = host()
        .args(["objective", "new", "softclip", "--lang", lang, "--dir"])
        .arg(dir)
        .output()
        .unwrap();
    ok(&out);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("host objective check"), "{said}");
}

fn checks_and_trains(lib: &Path) {
    assert!(lib.is_file(), "{} was not built", lib.display());
    let check = host()
        .arg("objective")
        .arg("check")
        .arg(lib)
        .output()
        .unwrap();
    ok(&check);
    let report = String::from_utf8_lossy(&check.stdout);
    assert!(report.contains("all 6 checks passed"), "{report}");
    let run = lib.parent().unwrap().join("run");
    ok(&host()
        .arg("train")
        .arg("--objective")
        .arg(lib)
        .args(SMALL)
        .args(["--set", "episodes=2", "--quiet", "--out"])
        .arg(&run)
        .output()
        .unwrap());
    assert!(run.join("summary.json").is_file());
}

#[test]
fn a_rust_project_builds_outside_the_workspace_and_passes_the_checks() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("softclip");
    generate(&project, "rust");
    // Offline: every crate it needs is one the workspace already fetched.
    let build = Command::new(env!("CARGO"))
        .args(["build", "--release", "--offline"])
        .current_dir(&project)
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .unwrap();
    ok(&build);
    checks_and_trains(&project.join("target/release/libsoftclip.so"));
    // The build pruned the workspace's lock to what the plugin uses and kept
    // the versions cliplab is tested with.
    let lock = |path: &Path| -> toml::Value {
        toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let versions = |lock: &toml::Value| -> Vec<(String, String)> {
        lock["package"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p.get("source").is_some())
            .map(|p| {
                let field = |k: &str| p[k].as_str().unwrap().to_string();
                (field("name"), field("version"))
            })
            .collect()
    };
    let plugin = versions(&lock(&project.join("Cargo.lock")));
    let workspace = versions(&lock(&support::repo_root().join("Cargo.lock")));
    assert!(
        plugin.iter().any(|(name, _)| name == "bytemuck"),
        "{plugin:?}"
    );
    for entry in &plugin {
        assert!(
            workspace.contains(entry),
            "{entry:?} is not the workspace's"
        );
    }
}

#[test]
fn a_c_project_builds_with_make_and_passes_the_checks() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("softclip_c");
    generate(&project, "c");
    ok(&Command::new("make").current_dir(&project).output().unwrap());
    checks_and_trains(&project.join("libsoftclip.so"));
}

#[test]
fn a_bad_name_or_a_taken_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = host()
        .args(["objective", "new", "Soft-Clip", "--dir"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("lower-case letters"));
    std::fs::write(dir.path().join("keep"), "mine").unwrap();
    let out = host()
        .args(["objective", "new", "softclip", "--dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not empty"));
}
