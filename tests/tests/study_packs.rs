//! `scripts/pack_study_cells.py`, the tool that commits a long study's cells
//! as they finish (docs/results/paper/README.md): unpacking its packs in the
//! documented order (every `cells-*.tar.gz` by name, then
//! `unfinished.tar.gz`) must give each cell's newest state and the newest
//! `study.json`, also after a cell packed mid-run has finished, with an
//! MP-MAPPO cell's `mp.jsonl`.

#[path = "study_packs_support.rs"]
mod packs_support;

use std::fs;
use std::path::Path;
use std::process::Command;

use packs_support::{packs, repo_root, restore};

fn write(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().expect("a file path has a parent")).expect("mkdir");
    fs::write(path, text).expect("write");
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs the pack script; returns its stdout, panicking unless it succeeds.
fn pack(study: &Path, dest: &Path, unfinished: bool) -> String {
    let mut cmd = Command::new("python3");
    cmd.arg(repo_root().join("scripts/pack_study_cells.py"));
    if unfinished {
        cmd.arg("--unfinished");
    }
    let out = cmd.arg(study).arg(dest).output().expect("python3 starts");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "pack_study_cells.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// A cell mid-run: its metrics so far and a checkpoint at `update`.
fn unfinished_cell(study: &Path, name: &str, update: u32) {
    let cell = study.join("cells").join(name);
    write(&cell.join("config.toml"), &format!("# {name}\n"));
    write(&cell.join("metrics.jsonl"), &format!("{name}@{update}\n"));
    write(&cell.join("checkpoints/latest"), &format!("u{update}\n"));
    write(&cell.join("checkpoints/actions.bin"), name);
    write(
        &cell.join(format!("checkpoints/u{update}/state.bin")),
        &format!("{name}@{update}"),
    );
}

fn finish_cell(study: &Path, name: &str) {
    let cell = study.join("cells").join(name);
    write(&cell.join("metrics.jsonl"), &format!("{name}@done\n"));
    write(&cell.join("summary.json"), r#"{"completed": true}"#);
}

#[test]
fn restoring_the_packs_gives_every_cells_newest_state() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let study = tmp.path().join("study");
    let dest = tmp.path().join("packs");
    fs::create_dir_all(&dest).expect("mkdir");

    // A study stopped with cells a and b mid-run; c has not saved a checkpoint yet.
    write(&study.join("study.json"), "v1");
    unfinished_cell(&study, "a", 10);
    unfinished_cell(&study, "b", 20);
    write(&study.join("cells/c/metrics.jsonl"), "c@1\n");
    let said = pack(&study, &dest, true);
    assert!(said.contains("2 unfinished cells (a, b)"), "{said}");

    // Resumed: a finishes, so a cells pack holds it and study.json moved on.
    finish_cell(&study, "a");
    write(&study.join("study.json"), "v2");
    let said = pack(&study, &dest, false);
    assert!(said.contains("1 cells (a)"), "{said}");
    assert!(said.contains("now 1 unfinished cells (b)"), "{said}");
    // Give the pack an earlier sitting's name, so that the next pack, made
    // within the same minute, does not wait for a name of its own.
    let first = packs(&dest).pop().expect("one cells pack");
    fs::rename(&first, dest.join("cells-2000-01-01T0000.tar.gz")).expect("rename");

    let r1 = tmp.path().join("restore1");
    restore(&dest, &r1);
    assert_eq!(
        read(&r1.join("study.json")),
        "v2",
        "study.json went back to an older state"
    );
    assert_eq!(
        read(&r1.join("cells/a/metrics.jsonl")),
        "a@done\n",
        "the unfinished pack overwrote a finished cell"
    );
    assert_eq!(read(&r1.join("cells/b/checkpoints/u20/state.bin")), "b@20");
    assert_eq!(read(&r1.join("cells/b/checkpoints/latest")), "u20\n");
    assert!(
        !r1.join("cells/c").exists(),
        "a cell without checkpoint was packed"
    );

    // b finishes too (an MP-MAPPO cell: it keeps its path log): the
    // unfinished pack has nothing left and goes.
    finish_cell(&study, "b");
    write(&study.join("cells/b/mp.jsonl"), "b-paths\n");
    write(&study.join("study.json"), "v3");
    let said = pack(&study, &dest, false);
    assert!(said.contains("1 cells (b)"), "{said}");
    assert!(said.contains("removed"), "{said}");
    assert!(!dest.join("unfinished.tar.gz").exists());
    assert_eq!(packs(&dest).len(), 2);

    let r2 = tmp.path().join("restore2");
    restore(&dest, &r2);
    assert_eq!(read(&r2.join("study.json")), "v3");
    assert_eq!(read(&r2.join("cells/a/metrics.jsonl")), "a@done\n");
    assert_eq!(read(&r2.join("cells/b/metrics.jsonl")), "b@done\n");
    assert_eq!(read(&r2.join("cells/b/mp.jsonl")), "b-paths\n");
    assert!(!r2.join("cells/a/mp.jsonl").exists());

    // Nothing new: no pack is written.
    let said = pack(&study, &dest, false);
    assert!(said.contains("no newly finished cells"), "{said}");
    assert_eq!(packs(&dest).len(), 2);
}
