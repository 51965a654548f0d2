//! A tiny real study through the real `host` binary: 2 objectives x 2 seeds x
//! 1 piston count, a few episodes on a small network. Every file must exist
//! and the report's numbers must equal a recomputation from the cells'
//! metrics.jsonl done here.
//!
//! Needs the release build of the workspace (the `host` binary and the
//! plugins next to it): `cargo build --release --workspace` first.

#[path = "compare_support.rs"]
mod support;
#[path = "train_support.rs"]
mod train_support;

use std::path::Path;
use std::process::Command;

use support::{parse_interval, section, table_after};
use train_support::{built, tiny_study_args};

const EPISODES: usize = 6;
const SEEDS: [u64; 2] = [0, 1];
const N_PISTONS: u32 = 15;

fn compare(host: &Path, out: &Path) -> std::process::Output {
    Command::new(host)
        .args(tiny_study_args(N_PISTONS))
        .args(["--episodes", &EPISODES.to_string(), "--jobs", "2", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

/// Picks one number out of an episode.
type Column = fn(&Episode) -> f64;

struct Episode {
    length: f64,
    ret: f64,
    success: bool,
}

/// Reads a cell's episodes with serde_json directly (not the crate's parser).
fn episodes(run_dir: &Path) -> Vec<Episode> {
    let text = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    text.lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["type"] == "episode")
        .map(|v| Episode {
            length: v["length"].as_f64().unwrap(),
            ret: v["return"].as_f64().unwrap(),
            success: v["success"].as_bool().unwrap(),
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn tiny_real_study_runs_end_to_end_and_its_report_matches_the_metrics() {
    let host = built("host");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let run = compare(&host, &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "host compare failed:\n{stderr}");

    for f in [
        "study.json",
        "report.md",
        "report.html",
        "report.json",
        "report/objectives.svg",
        "report/objectives.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for metric in ["clip_fraction", "length", "return", "success"] {
        for ext in ["svg", "png"] {
            assert!(
                out.join(format!("report/curves-{metric}.{ext}")).is_file(),
                "curves-{metric}.{ext} missing"
            );
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let sec = section(&md, &format!("{N_PISTONS} pistons"));
    let last = table_after(sec, "### Last 100 episodes (mean [95% CI] over seeds)");
    let whole = table_after(sec, "### Whole run (mean [95% CI] over seeds)");
    assert_eq!(last.len(), 2);
    for (row, objective) in ["ppo", "alr"].iter().enumerate() {
        let mut per_seed = Vec::new();
        for seed in SEEDS {
            let cell = out.join(format!("cells/{objective}-n{N_PISTONS}-s{seed}"));
            for f in [
                "config.toml",
                "metrics.jsonl",
                "metrics.csv",
                "summary.json",
            ] {
                assert!(cell.join(f).is_file(), "{} missing", cell.join(f).display());
            }
            let eps = episodes(&cell);
            assert_eq!(eps.len(), EPISODES, "{objective} seed {seed}: episode rows");
            per_seed.push(eps);
        }
        assert_eq!(last[row][0], *objective);
        assert_eq!(last[row][1], "2");
        // Fewer than 100 episodes: "last 100" is the whole run, so both tables agree.
        let columns: [(Column, usize); 3] = [
            (|e| e.length, 1),
            (|e| e.ret, 2),
            (|e| f64::from(u8::from(e.success)), 3),
        ];
        for (col, (pick, digits)) in columns.iter().enumerate() {
            let exact = mean(
                &per_seed
                    .iter()
                    .map(|eps| mean(&eps.iter().map(pick).collect::<Vec<_>>()))
                    .collect::<Vec<_>>(),
            );
            for table in [&last, &whole] {
                let (est, lo, hi) = parse_interval(&table[row][2 + col]);
                assert!(
                    (est - exact).abs() <= 0.5 * 10f64.powi(-(*digits as i32)) + 1e-9,
                    "{objective} column {col}: report {est}, recomputed {exact}"
                );
                assert!(lo <= est && est <= hi);
            }
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.matches("<svg").count() >= 5,
        "curves and objective plot inlined"
    );

    // `host report` rebuilds the same report from the stored metrics.
    let report = Command::new(&host)
        .arg("report")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        report.status.success(),
        "{}",
        String::from_utf8_lossy(&report.stderr)
    );
    assert_eq!(md, std::fs::read_to_string(out.join("report.md")).unwrap());

    // Running the same command again trains nothing.
    let again = compare(&host, &out);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{stderr}");
    assert!(
        stderr.contains("0 cells trained, 4 already finished"),
        "{stderr}"
    );
}
