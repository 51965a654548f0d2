//! The committed studies' numbers are what their committed cells give:
//! `host report` on a folder holding only a study's committed `study.json`
//! and `packed/` (docs/results/paper/README.md) must rebuild its
//! committed report.json byte for byte (the report's bootstrap uses a fixed
//! RNG seed), so no figure in docs/study-paper.md or the README can drift
//! from the data.
//!
//! Each committed cell file is also held to its size: under 2 MB, and at
//! most 3 KB plus 4.25 bytes per episode and update row (format 3 packs the
//! paper study's cells in 3.5 to 3.8 bytes a row plus their texts, format 2
//! took 5.3 to 5.6, format 1 about 20), so a change that packs more digits
//! fails here first.
//!
//! Needs the release build of the workspace.

#[path = "train_support.rs"]
mod support;

use std::fs;

use host::compare::pack::read_pack;

/// The most bytes a packed cell of `rows` episode and update rows may take:
/// 3 KB and `quarter_bytes / 4` bytes a row.
fn size_bound(rows: usize, quarter_bytes: u64) -> u64 {
    3_000 + (rows as u64 * quarter_bytes).div_ceil(4)
}

/// 4.25 bytes a row: the Pistonball studies' budget (module docs).
const PISTONBALL_ROW: u64 = 17;

/// 6.5 bytes a row for multiwalker's cells: their rows carry more (episode
/// lengths anywhere from 50 to 500 steps, returns and four-dimensional
/// Gaussian entropies that rarely repeat), which format 3 packs in 4.3 to
/// 5.6 bytes a row; a cell packing more digits still fails.
const MULTIWALKER_ROW: u64 = 26;

/// Restores `docs/results/<name>` into a scratch folder of the same name
/// (the report's title is the folder's), reports it, and compares.
fn rebuilds_its_committed_report(name: &str) {
    rebuilds_its_committed_report_within(name, PISTONBALL_ROW);
}

fn rebuilds_its_committed_report_within(name: &str, quarter_bytes: u64) {
    let committed = support::repo_root().join("docs/results").join(name);
    let tmp = tempfile::tempdir().expect("temp dir");
    let study = tmp.path().join(name);
    fs::create_dir_all(&study).expect("mkdir");
    fs::copy(committed.join("study.json"), study.join("study.json"))
        .unwrap_or_else(|e| panic!("docs/results/{name}/study.json: {e}"));
    let packed = committed.join("packed");
    fs::create_dir_all(study.join("packed")).expect("mkdir");
    for entry in fs::read_dir(&packed).unwrap_or_else(|e| panic!("{}: {e}", packed.display())) {
        let from = entry.expect("a packed cell").path();
        let size = fs::metadata(&from).expect("stat").len();
        // One file per cell keeps each small enough to commit.
        assert!(size < 2_000_000, "{} is {size} bytes", from.display());
        let cells = read_pack(&from).unwrap_or_else(|e| panic!("{e:#}"));
        let rows: usize = cells
            .iter()
            .map(|c| c.rows.episodes.len() + c.rows.updates.len())
            .sum();
        assert!(
            size <= size_bound(rows, quarter_bytes),
            "{} is {size} bytes for {rows} rows, more than the {} the pack's format takes",
            from.display(),
            size_bound(rows, quarter_bytes)
        );
        fs::copy(&from, study.join("packed").join(from.file_name().unwrap())).expect("copy");
    }

    let out = support::host()
        .arg("report")
        .arg(&study)
        .output()
        .expect("host starts");
    assert!(
        out.status.success(),
        "host report failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rebuilt = fs::read_to_string(study.join("report.json")).expect("report.json written");
    let expected =
        fs::read_to_string(committed.join("report.json")).expect("committed report.json");
    assert!(
        rebuilt == expected,
        "docs/results/{name}/report.json differs from the report rebuilt from its packed/ cells \
         ({} vs {} bytes): rebuild it with `host report` on the restored study and commit it",
        expected.len(),
        rebuilt.len()
    );
}

#[test]
fn the_committed_paper_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report("paper");
}

#[test]
fn the_committed_learners_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report("learners");
}

#[test]
fn the_committed_faithful_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report("paper-faithful");
}

#[test]
fn the_committed_entropy_ablation_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report("paper-faithful-entropy");
}

#[test]
fn the_committed_continuous_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report("paper-continuous");
}

/// A study on a [worker] environment reports from its pack as Pistonball's do.
#[test]
fn the_committed_multiwalker_report_is_rebuilt_from_the_committed_cells() {
    rebuilds_its_committed_report_within("multiwalker", MULTIWALKER_ROW);
}

/// docs/study-paper.md's side-by-side tables are the committed reports'
/// numbers: the script that writes them finds the block unchanged.
#[test]
fn the_write_up_s_side_by_side_tables_are_the_committed_reports() {
    let root = support::repo_root();
    let out = std::process::Command::new("python3")
        .arg(root.join("scripts/study_side_by_side.py"))
        .arg("--check")
        .arg(root.join("docs/study-paper.md"))
        .output()
        .expect("python3 starts");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
