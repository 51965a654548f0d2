//! The paper study's committed numbers are what its committed metrics give:
//! unpacking docs/results/paper/ as its README says (every `cells-*.tar.gz`
//! in name order, then `unfinished.tar.gz` where there is one) and running
//! `host report` on the result must rebuild docs/results/paper/report.json
//! byte for byte (the report's bootstrap uses a fixed RNG seed), so no
//! figure in docs/study-paper.md or the README can drift from the data.
//!
//! Needs the release build of the workspace and `tar` on the PATH.

#[path = "study_packs_support.rs"]
mod packs_support;
#[path = "train_support.rs"]
mod support;

use std::fs;
use std::path::PathBuf;

use packs_support::{packs, repo_root, restore};

fn results_dir() -> PathBuf {
    repo_root().join("docs/results/paper")
}

#[test]
fn the_committed_paper_report_is_rebuilt_from_the_committed_cells() {
    let results = results_dir();
    assert!(
        !packs(&results).is_empty(),
        "no cells packs in {}",
        results.display()
    );
    let tmp = tempfile::tempdir().expect("temp dir");
    let study = tmp.path().join("paper");
    restore(&results, &study);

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
    let committed =
        fs::read_to_string(results.join("report.json")).expect("docs/results/paper/report.json");
    assert!(
        rebuilt == committed,
        "docs/results/paper/report.json differs from the report rebuilt from the packs \
         ({} vs {} bytes): rebuild it with `host report` on the unpacked study and commit it",
        committed.len(),
        rebuilt.len()
    );
}
