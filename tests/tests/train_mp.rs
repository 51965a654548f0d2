//! MP-MAPPO (`mp.*` keys) end to end: one path is plain MAPPO bit for bit;
//! two paths with `mp.pick = fixed` train path 0 as a plain run and never
//! touch path 1; round robin alternates; the run directory records the
//! picks; a two-path resume equals the uninterrupted run; bad settings are
//! refused before training.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::Path;

use support::{host, metrics_without_timing, mp_rows, ok, train};

const EIGHT: [&str; 4] = ["--set", "episodes=8", "--set", "seed=3"];

fn with(extra: &[&'static str]) -> Vec<&'static str> {
    EIGHT.iter().chain(extra).copied().collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn latest_checkpoint(dir: &Path) -> std::path::PathBuf {
    let root = dir.join("checkpoints");
    let name = std::fs::read_to_string(root.join("latest")).unwrap();
    root.join(name.trim())
}

fn resume_to_8(dir: &Path) {
    let out = host()
        .arg("--resume")
        .arg(dir)
        .args(["--set", "episodes=8", "--quiet"])
        .output()
        .unwrap();
    ok(&out);
}

#[test]
fn one_path_is_plain_mappo_bit_for_bit_and_after_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, one, resumed) = (
        dir.path().join("p"),
        dir.path().join("o"),
        dir.path().join("r"),
    );
    ok(&train(&plain, &EIGHT));
    ok(&train(&one, &with(&["--set", "mp.paths=1"])));
    let m = metrics_without_timing(&plain);
    assert_eq!(
        m,
        metrics_without_timing(&one),
        "mp.paths=1 is not a plain run"
    );
    assert!(
        !one.join("mp.jsonl").exists(),
        "a one-path run writes mp.jsonl"
    );
    assert!(summary(&one).get("mp").is_none());
    ok(&train(
        &resumed,
        &[
            "--set",
            "episodes=4",
            "--set",
            "seed=3",
            "--set",
            "mp.paths=1",
        ],
    ));
    resume_to_8(&resumed);
    assert_eq!(m, metrics_without_timing(&resumed));
}

#[test]
fn fixed_pick_trains_path_0_as_a_plain_run_and_never_touches_path_1() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, long, short) = (
        dir.path().join("p"),
        dir.path().join("l"),
        dir.path().join("s"),
    );
    let fixed = [
        "--set",
        "mp.paths=2",
        "--set",
        "mp.pick=fixed",
        "--set",
        "mp.update=picked",
    ];
    ok(&train(&plain, &EIGHT));
    ok(&train(&long, &with(&fixed)));
    assert_eq!(
        metrics_without_timing(&plain),
        metrics_without_timing(&long)
    );
    let rows = mp_rows(&long);
    assert!(rows.len() >= 4);
    assert!(
        rows.iter()
            .all(|r| r["collected"] == 0 && r["next"] == 0 && r["switched"] == false)
    );
    assert_eq!(summary(&long)["mp"]["picks"][1], 0);
    assert_eq!(summary(&long)["mp"]["switches"], 0);
    // Path 1 after 4 episodes and after 8: the same policy (greedy
    // evaluation, same seed), while path 0 moved. (The tensor files carry
    // per-process parameter ids, so they are compared by what they do.)
    let args: Vec<&str> = ["--set", "episodes=4", "--set", "seed=3"]
        .iter()
        .chain(&fixed)
        .copied()
        .collect();
    ok(&train(&short, &args));
    let eval = |run: &Path, path: &str| {
        let out = host()
            .arg("eval")
            .arg(run)
            .args(["--episodes", "4", "--n-envs", "2", "--path", path])
            .output()
            .unwrap();
        ok(&out);
        // The figures (the indented lines), without the heading: the run's
        // name, its length and which checkpoint eval took differ by run.
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        text.lines()
            .filter(|l| l.starts_with("  "))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_ne!(eval(&long, "0"), eval(&short, "0"), "path 0 did not learn");
    assert_eq!(
        eval(&long, "1"),
        eval(&short, "1"),
        "path 1's network changed"
    );
    let (a, b) = (latest_checkpoint(&long), latest_checkpoint(&short));
    assert!(a.join("model-1.bpk").is_file() && b.join("optim-1.bpk").is_file());
}

#[test]
fn round_robin_alternates_and_surrogate_records_every_score() {
    let dir = tempfile::tempdir().unwrap();
    let rr = dir.path().join("rr");
    ok(&train(
        &rr,
        &with(&["--set", "mp.paths=2", "--set", "mp.pick=round_robin"]),
    ));
    let rows = mp_rows(&rr);
    let collected: Vec<u64> = rows
        .iter()
        .map(|r| r["collected"].as_u64().unwrap())
        .collect();
    let expected: Vec<u64> = (0..collected.len() as u64).map(|u| u % 2).collect();
    assert_eq!(collected, expected);
    let sur = dir.path().join("sur");
    ok(&train(&sur, &with(&["--set", "mp.paths=2"])));
    let rows = mp_rows(&sur);
    let mut switches = 0;
    for (i, r) in rows.iter().enumerate() {
        let scores: Vec<f64> = r["scores"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_f64().unwrap())
            .collect();
        assert_eq!(scores.len(), 2);
        let next = r["next"].as_u64().unwrap() as usize;
        let collected = r["collected"].as_u64().unwrap() as usize;
        let best = if scores[collected] >= scores[1 - collected] {
            collected
        } else {
            1 - collected
        };
        assert_eq!(next, best, "row {i}: {r}");
        assert_eq!(r["switched"], next != collected);
        switches += u64::from(next != collected);
        if let Some(prev) = i.checked_sub(1) {
            assert_eq!(rows[prev]["next"], r["collected"]);
        }
    }
    let s = summary(&sur);
    assert_eq!(s["mp"]["switches"], switches);
    let picks: u64 = s["mp"]["picks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_u64().unwrap())
        .sum();
    assert_eq!(picks as usize, rows.len());
    // The episode ranges follow each other (the episodes that end in the
    // final, partial batch have no update and so no row).
    let mut next_first = 1;
    for r in &rows {
        assert_eq!(r["first_episode"], next_first, "{r}");
        next_first = r["last_episode"].as_u64().unwrap() + 1;
    }
    assert!(next_first <= 9);
}

#[test]
fn two_path_resume_equals_the_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, split) = (dir.path().join("w"), dir.path().join("s"));
    let mp = ["--set", "mp.paths=2", "--set", "mp.update=all"];
    ok(&train(&whole, &with(&mp)));
    let args: Vec<&str> = ["--set", "episodes=4", "--set", "seed=3"]
        .iter()
        .chain(&mp)
        .copied()
        .collect();
    ok(&train(&split, &args));
    resume_to_8(&split);
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&split)
    );
    assert_eq!(mp_rows(&whole), mp_rows(&split));
    assert_eq!(summary(&whole)["mp"], summary(&split)["mp"]);
}

#[test]
fn bad_mp_settings_are_refused_before_training() {
    let dir = tempfile::tempdir().unwrap();
    for (set, needle) in [
        ("mp.paths=0", "mp.paths"),
        ("mp.pick=best", "round_robin"),
        ("mp.update=some", "picked"),
    ] {
        let out_dir = dir.path().join(set.replace(['.', '='], "_"));
        let out = train(&out_dir, &["--set", set]);
        assert!(!out.status.success(), "{set} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{set}: {err}");
        assert!(
            !out_dir.join("metrics.jsonl").exists(),
            "{set}: training started"
        );
    }
    let run = dir.path().join("run");
    ok(&train(
        &run,
        &["--set", "episodes=2", "--set", "mp.paths=2"],
    ));
    let out = host()
        .arg("--resume")
        .arg(&run)
        .args(["--set", "mp.paths=3", "--quiet"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mp.paths"), "{err}");
}
