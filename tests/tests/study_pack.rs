//! A study's compact file (`host pack`, host/src/compare/pack.rs) through
//! the real binary: a tiny trained study packed and reported from the pack
//! alone gives the same report files byte for byte, its packed rows being
//! the run directories' as the report reads them (episodes exact, update
//! diagnostics at the stated digits); `host compare` on a
//! folder restored from the pack trains only the cells the pack lacks, and
//! packing again keeps the packed ones, and `host compare collect` counts
//! them finished; packing never drops committed cells; a damaged pack is
//! refused naming the fix.
//!
//! Needs the release build of the workspace (the `host` binary and plugins).

#[path = "compare_support.rs"]
mod support;
#[path = "train_support.rs"]
mod train_support;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use host::compare::metrics::{ENTROPY_PRECISION, RunMetrics, UpdateRow, read_metrics};
use host::compare::pack::read_pack;
use host::compare::study::{CellStatus, Study};
use support::{synthetic_episodes, synthetic_grid, write_run};
use train_support::{host, tiny_study_args};

const EPISODES: &str = "4";

/// The tiny study (ppo and alr at 15 pistons) over `seeds` into `out`.
fn compare(out: &Path, seeds: &str) -> Output {
    let mut args = tiny_study_args(15);
    let at = args
        .iter()
        .position(|a| a == "--seeds")
        .expect("the tiny study names its seeds");
    args[at + 1] = seeds.to_string();
    host()
        .args(args)
        .args(["--episodes", EPISODES, "--jobs", "2", "--out"])
        .arg(out)
        .output()
        .expect("host starts")
}

fn pack(study: &Path, out: Option<&Path>) -> Output {
    let mut cmd = host();
    cmd.arg("pack").arg(study);
    if let Some(out) = out {
        cmd.arg("--out").arg(out);
    }
    cmd.output().expect("host starts")
}

fn report(study: &Path) -> Output {
    host()
        .arg("report")
        .arg(study)
        .output()
        .expect("host starts")
}

/// Panics with the command's output unless it succeeded; returns stdout and stderr.
fn ok(out: Output, what: &str) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed:\n{text}");
    text
}

/// The report's files under `dir`, relative, in name order.
fn report_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = ["report.json", "report.md", "report.html"]
        .map(PathBuf::from)
        .to_vec();
    let figures = fs::read_dir(dir.join("report")).expect("report/ written");
    files.extend(figures.map(|e| Path::new("report").join(e.expect("entry").file_name())));
    files.sort();
    files
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn a_packed_tiny_study_reports_byte_for_byte_and_resumes_only_its_unfinished_cells() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // The same folder name on both sides: the report's title is the folder's.
    let trained = tmp.path().join("trained/tiny");
    let clone = tmp.path().join("clone/tiny");
    ok(compare(&trained, "0..1"), "host compare");

    let said = ok(pack(&trained, Some(&clone)), "host pack");
    assert!(said.contains("packed 2 finished cells"), "{said}");
    assert_eq!(names(&clone), ["packed", "study.json"]);
    assert_eq!(
        names(&clone.join("packed")),
        ["alr-n15-s0.csv.bz2", "ppo-n15-s0.csv.bz2"],
        "one file per cell"
    );
    same_rows_as_the_run(&trained, &clone, "ppo-n15-s0");
    ok(report(&clone), "host report on the pack");
    let files = report_files(&trained);
    assert!(files.len() > 10, "too few report files: {files:?}");
    assert_eq!(files, report_files(&clone));
    for f in &files {
        let (a, b) = (
            fs::read(trained.join(f)).expect("read"),
            fs::read(clone.join(f)).expect("read"),
        );
        assert!(
            a == b,
            "{} differs between the report from run directories and the one from the pack",
            f.display()
        );
    }

    // Resumed with a second seed: only the new seed's cells train.
    let said = ok(
        compare(&clone, "0..2"),
        "host compare on the restored study",
    );
    assert!(
        said.contains("2 cells trained, 2 already finished (skipped)"),
        "{said}"
    );
    assert_eq!(names(&clone.join("cells")), ["alr-n15-s1", "ppo-n15-s1"]);
    let said = ok(pack(&clone, None), "host pack in place");
    assert!(
        said.contains("packed 4 finished cells") && said.contains("2 from run directories, 2 kept"),
        "{said}"
    );
    fs::remove_dir_all(clone.join("cells")).expect("rm cells");
    // Packing the packed cells again gives the same bytes (no change for git).
    let read_all = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        names(dir)
            .into_iter()
            .map(|n| (n.clone(), fs::read(dir.join(&n)).expect("read")))
            .collect()
    };
    let packed = read_all(&clone.join("packed"));
    assert_eq!(packed.len(), 4);
    ok(pack(&clone, None), "host pack of the pack alone");
    assert!(
        packed == read_all(&clone.join("packed")),
        "repacking changed a file"
    );
    ok(report(&clone), "host report on the grown pack");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(clone.join("report.json")).expect("read"))
            .expect("report.json parses");
    let seeds: Vec<usize> = json["pistons"][0]["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| r["seeds"].as_array().map_or(0, Vec::len))
        .collect();
    assert_eq!(seeds, [2, 2], "every row reports both seeds");
}

/// The packed cell `id` of `clone` holds the rows the report reads from its
/// run directory in `trained`, bit for bit: the episodes exact, the
/// updates at the rounding every reader applies.
fn same_rows_as_the_run(trained: &Path, clone: &Path, id: &str) {
    let run = read_metrics(&trained.join("cells").join(id)).expect("the run's metrics");
    let file = clone.join("packed").join(format!("{id}.csv.bz2"));
    let packed = read_pack(&file).unwrap_or_else(|e| panic!("{e:#}"));
    let rows = &packed[0].rows;
    let episodes = |m: &RunMetrics| -> Vec<(u64, u64, bool)> {
        m.episodes
            .iter()
            .map(|e| (e.length.to_bits(), e.ret.to_bits(), e.success))
            .collect()
    };
    assert_eq!(episodes(&run), episodes(rows), "{id}: episode rows");
    let updates = |m: &RunMetrics| -> Vec<[Option<u64>; 8]> {
        m.updates.iter().map(UpdateRow::bits).collect()
    };
    assert_eq!(updates(&run), updates(rows), "{id}: update rows");
    // The trainer's entropy is a mean with a full f64's digits; packed, it
    // is a decimal of the stated places.
    let entropy = rows.updates[0]
        .entropy
        .expect("the trainer logs the entropy");
    assert_eq!(
        ENTROPY_PRECISION.round(entropy).to_bits(),
        entropy.to_bits(),
        "{id}: the packed entropy {entropy:e} is not at {ENTROPY_PRECISION:?}"
    );
    let text = format!("{entropy}");
    let places = text.split('.').nth(1).map_or(0, str::len);
    assert!(
        places <= 3,
        "{id}: the packed entropy {text} has more than 3 decimals"
    );
}

/// A synthetic study with every cell finished, in `dir`.
fn synthetic_study(dir: &Path) -> Study {
    let mut study = Study::new(synthetic_grid(&[15], &[0, 1], 30), None);
    for cell in &mut study.cells {
        let eps = synthetic_episodes(cell.seed, 30, 0.5);
        // The plugin record's sha256 (compare_support::plugin).
        let sha = format!("{:0>64}", cell.objective);
        write_run(&dir.join(cell.rel_dir()), &eps, &sha, true);
        cell.status = CellStatus::Finished;
    }
    study.save(dir).expect("save");
    study
}

#[test]
fn packing_never_drops_a_committed_cell_and_a_damaged_pack_is_refused() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (study_dir, committed) = (tmp.path().join("s"), tmp.path().join("committed"));
    let study = synthetic_study(&study_dir);
    ok(pack(&study_dir, Some(&committed)), "host pack");

    // The cluster's collector counts packed cells as finished too.
    let collect = host()
        .args(["compare", "collect"])
        .arg(&committed)
        .output()
        .expect("host starts");
    let said = ok(collect, "host compare collect on the pack");
    let n = study.cells.len();
    assert!(
        said.contains(&format!("{n} of {n} cells finished")),
        "{said}"
    );

    // The same study with one cell gone (say, a folder not restored from
    // the committed pack): packing into the committed folder is refused.
    let gone = &study.cells[0].id;
    fs::remove_dir_all(study_dir.join(study.cells[0].rel_dir())).expect("rm cell");
    let out = pack(&study_dir, Some(&committed));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("packing would drop them")
            && err.contains(gone.as_str())
            && err.contains("cp "),
        "{err}"
    );

    // Cut short, the pack is refused by the report, naming the file and the fix.
    let first = names(&committed.join("packed")).remove(0);
    let path = committed.join("packed").join(&first);
    let bytes = fs::read(&path).expect("read");
    fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
    let out = report(&committed);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains(&format!("{first} is damaged or cut short")) && err.contains("host pack"),
        "{err}"
    );
}
