//! scripts/import_graph.py, the check CI runs on the host crate's imports
//! and function lengths: the crate passes it, and it fails a tree with a
//! circle, an arrow from a lower room to a higher one, or a function over
//! 100 lines (so a passing check means something).

use std::path::Path;
use std::process::{Command, Output};

mod train_support;
use train_support::repo_root;

/// `import_graph.py --check --long 100` (what CI runs) on the crate source `root`.
fn check(root: &Path) -> Output {
    Command::new("python3")
        .arg(repo_root().join("scripts/import_graph.py"))
        .args(["--check", "--long", "100"])
        .arg("--root")
        .arg(root)
        .output()
        .expect("python3 runs scripts/import_graph.py")
}

/// A crate source tree of `files` (path, text) in a fresh folder.
fn tree(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (path, text) in files {
        let path = dir.path().join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    dir
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_host_crate_has_no_circle_and_no_upward_arrow() {
    let out = check(&repo_root().join("host/src"));
    assert!(out.status.success(), "{}", stdout(&out));
    assert!(stdout(&out).contains("circles: 0"), "{}", stdout(&out));
}

#[test]
fn a_circle_between_two_files_fails_the_check_and_names_its_arrows() {
    let src = tree(&[
        ("lib.rs", "pub mod train;\n"),
        ("train/mod.rs", "pub mod a;\npub mod b;\n"),
        ("train/a.rs", "use super::b::B;\npub struct A;\n"),
        ("train/b.rs", "use super::a::A;\npub struct B;\n"),
    ]);
    let out = check(src.path());
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    let text = stdout(&out);
    assert!(text.contains("circles: 1"), "{text}");
    assert!(text.contains("train::a -> train::b"), "{text}");
    assert!(text.contains("train::b -> train::a"), "{text}");
}

#[test]
fn a_function_over_100_lines_fails_the_check() {
    let body = "    let x = 1;\n".repeat(101);
    let long = format!("pub fn long() {{\n{body}}}\n");
    let short = tree(&[("lib.rs", "pub fn short() {\n    let x = 1;\n}\n")]);
    assert!(
        check(short.path()).status.success(),
        "{}",
        stdout(&check(short.path()))
    );
    let src = tree(&[("lib.rs", long.as_str())]);
    let out = check(src.path());
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    assert!(
        stdout(&out).contains("functions over 100 lines: 1"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn a_lower_room_importing_a_higher_one_fails_the_check() {
    let src = tree(&[
        ("lib.rs", "pub mod rundir;\npub mod train;\n"),
        ("rundir/mod.rs", "use crate::train::State;\n"),
        ("train/mod.rs", "pub struct State;\n"),
    ]);
    let out = check(src.path());
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    assert!(
        stdout(&out).contains("upward arrows: 1"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn test_only_imports_do_not_count() {
    let src = tree(&[
        ("lib.rs", "pub mod rundir;\npub mod train;\n"),
        (
            "rundir/mod.rs",
            "#[cfg(test)]\nmod tests {\n    use crate::train::State;\n}\n",
        ),
        ("train/mod.rs", "use crate::rundir;\npub struct State;\n"),
    ]);
    let out = check(src.path());
    assert!(out.status.success(), "{}", stdout(&out));
}
