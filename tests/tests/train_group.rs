//! Seed groups (`host train --seeds`): S seeds trained in one process with
//! one batched update give each seed the run it gets alone, in a run
//! directory of its own; one seed's data or failure touches no other seed;
//! a group reruns and resumes to the same metrics, MP-MAPPO's paths
//! included; bad seed lists are refused.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{RUN_FILES, host, metrics_without_timing, mp_rows, ok, train, train_cmd};

const EPISODES: &str = "episodes=8";

fn group(out: &Path, seeds: &str, extra: &[&str]) -> Output {
    train_cmd(out, &["--seeds", seeds, "--set", EPISODES])
        .args(extra)
        .output()
        .unwrap()
}

/// `host --resume DIR` to EPISODES episodes (DIR: a group's or a seed's folder).
fn resume_to_eight(dir: &Path) -> Output {
    host()
        .arg("--resume")
        .arg(dir)
        .args(["--set", EPISODES, "--quiet"])
        .output()
        .unwrap()
}

fn updates(rows: &[serde_json::Value]) -> Vec<&serde_json::Value> {
    rows.iter().filter(|r| r["type"] == "update").collect()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_group_gives_every_seed_its_single_seed_run() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("group");
    ok(&group(&g, "0..3", &[]));
    for seed in 0..3u64 {
        let single = dir.path().join(format!("single-{seed}"));
        let s = seed.to_string();
        ok(&train(
            &single,
            &["--set", EPISODES, "--set", &format!("seed={s}")],
        ));
        let run = g.join(format!("seed-{seed}"));
        // Today's files, each seed's own.
        for file in RUN_FILES {
            assert!(run.join(file).is_file(), "seed {seed}: no {file}");
        }
        let (a, b) = (
            metrics_without_timing(&run),
            metrics_without_timing(&single),
        );
        let (ua, ub) = (updates(&a), updates(&b));
        assert!(ua.len() >= 3, "seed {seed}: {} updates", ua.len());
        // The first update's losses and gradient norm agree to float tolerance...
        for key in [
            "policy_objective",
            "value_loss",
            "entropy",
            "grad_norm",
            "approx_kl",
        ] {
            let (x, y) = (ua[0][key].as_f64().unwrap(), ub[0][key].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-6 * y.abs().max(1e-3),
                "seed {seed}, first update, {key}: group {x} vs single {y}"
            );
        }
        // ...and on flex with one thread every row is bit-identical (the
        // weights too: every later row depends on them).
        assert_eq!(
            a, b,
            "seed {seed}: the group's metrics differ from the single run's"
        );
    }
    // The seeds differ from each other (the comparisons above can fail).
    assert_ne!(
        metrics_without_timing(&g.join("seed-0")),
        metrics_without_timing(&g.join("seed-1"))
    );
}

/// MP-MAPPO with two paths that both learn from each batch (the default
/// `mp.update = all`) and the surrogate pick.
const MP: [&str; 2] = ["--set", "mp.paths=2"];

#[test]
fn an_mp_mappo_group_gives_every_seed_its_single_seed_run() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("group");
    ok(&group(&g, "0..2", &MP));
    for seed in 0..2u64 {
        let single = dir.path().join(format!("single-{seed}"));
        ok(&train(
            &single,
            &[
                "--set",
                EPISODES,
                "--set",
                "mp.paths=2",
                "--set",
                &format!("seed={seed}"),
            ],
        ));
        let run = g.join(format!("seed-{seed}"));
        assert!(
            updates(&metrics_without_timing(&run)).len() >= 3,
            "seed {seed}: too few updates to compare"
        );
        assert_eq!(
            metrics_without_timing(&run),
            metrics_without_timing(&single),
            "seed {seed}: the group's metrics differ from the single run's"
        );
        // Which path collected each batch, and every path's score on it
        // after the update: each path's policy, the one that did not
        // collect too.
        let rows = mp_rows(&run);
        assert_eq!(
            rows,
            mp_rows(&single),
            "seed {seed}: the group's path picks or scores differ"
        );
        // Both paths collect, so the metrics rows (the collector's
        // statistics) cover each path's values and losses; and they score
        // differently, so a path mixed up in the group shows.
        for path in [0, 1] {
            assert!(
                rows.iter().any(|r| r["collected"] == path),
                "seed {seed}: path {path} never collected: {rows:?}"
            );
        }
        assert!(
            rows.iter().any(|r| r["scores"][0] != r["scores"][1]),
            "seed {seed}: the paths' scores never differ: {rows:?}"
        );
    }
}

#[test]
fn an_mp_mappo_group_resumes_to_its_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    ok(&group(&whole, "0..2", &MP));
    let mut first = MP.to_vec();
    first.extend(["--set", "episodes=4"]);
    ok(&train_cmd(&cut, &["--seeds", "0..2"])
        .args(&first)
        .output()
        .unwrap());
    ok(&resume_to_eight(&cut));
    for seed in ["seed-0", "seed-1"] {
        assert_eq!(
            metrics_without_timing(&whole.join(seed)),
            metrics_without_timing(&cut.join(seed)),
            "{seed}: the resumed MP-MAPPO group differs from the uninterrupted one"
        );
        assert_eq!(
            mp_rows(&whole.join(seed)),
            mp_rows(&cut.join(seed)),
            "{seed}"
        );
    }
}

#[test]
fn another_seed_in_the_group_changes_nothing_of_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(&group(&a, "0,1,2", &[]));
    ok(&group(&b, "0,1,5", &[]));
    for seed in ["seed-0", "seed-1"] {
        assert_eq!(
            metrics_without_timing(&a.join(seed)),
            metrics_without_timing(&b.join(seed)),
            "{seed} changed with its neighbour's data"
        );
    }
    assert_ne!(
        metrics_without_timing(&a.join("seed-2")),
        metrics_without_timing(&b.join("seed-5"))
    );
}

#[test]
fn a_group_reruns_and_resumes_to_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    ok(&group(&a, "3..5", &[]));
    ok(&group(&b, "3..5", &[]));
    for seed in ["seed-3", "seed-4"] {
        assert_eq!(
            metrics_without_timing(&a.join(seed)),
            metrics_without_timing(&b.join(seed)),
            "{seed}: a rerun of the group differs"
        );
    }
    // Stop at 4 episodes, resume the whole group to 8.
    ok(&train_cmd(&c, &["--seeds", "3..5", "--set", "episodes=4"])
        .output()
        .unwrap());
    let resumed = resume_to_eight(&c);
    ok(&resumed);
    for seed in ["seed-3", "seed-4"] {
        assert_eq!(
            metrics_without_timing(&a.join(seed)),
            metrics_without_timing(&c.join(seed)),
            "{seed}: the resumed group differs from the uninterrupted one"
        );
    }
    // One seed's directory resumes on its own as a plain run.
    let one = host()
        .arg("--resume")
        .arg(c.join("seed-3"))
        .args(["--set", "episodes=10", "--quiet"])
        .output()
        .unwrap();
    ok(&one);
}

#[test]
fn a_non_finite_value_in_one_seed_stops_that_seed_only() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g");
    let out = train_cmd(&g, &["--seeds", "0..3", "--set", EPISODES])
        .env("CLIPLAB_INJECT_NONFINITE", "loss@2#1")
        .output()
        .unwrap();
    assert!(!out.status.success(), "a failed seed must fail the command");
    let err = stderr(&out);
    assert!(err.contains("seed 1: error"), "{err}");
    assert!(
        err.contains("non-finite value in loss during update 2"),
        "{err}"
    );
    assert!(err.contains("1 of 3 seeds failed"), "{err}");
    // Seed 1 kept its last good state (update 1) and no summary.
    let one = g.join("seed-1");
    assert!(!one.join("summary.json").exists());
    assert_eq!(updates(&metrics_without_timing(&one)).len(), 1);
    assert!(one.join("checkpoints/update-000001/model.bpk").is_file());
    // The others ran to the end, exactly as without the fault.
    let clean = dir.path().join("clean");
    ok(&group(&clean, "0,2", &[]));
    for seed in ["seed-0", "seed-2"] {
        assert!(g.join(seed).join("summary.json").is_file(), "{seed}");
        assert_eq!(
            metrics_without_timing(&g.join(seed)),
            metrics_without_timing(&clean.join(seed)),
            "{seed} was touched by seed 1's fault"
        );
    }
}

/// The update of a run's latest checkpoint.
fn checkpoint_update(run: &Path) -> String {
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).unwrap();
    latest.trim().to_string()
}

#[test]
fn ctrl_c_during_the_rollouts_stops_every_seed_at_one_update() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    ok(&group(&whole, "0..3", &[]));
    // Ctrl-C as seed 1 starts collecting update 3's batch: seed 0's
    // rollout has begun by then (its first step sent), seed 2's has not.
    let out = train_cmd(&cut, &["--seeds", "0..3", "--set", EPISODES])
        .env("CLIPLAB_INJECT_NONFINITE", "interrupt@3#1")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    for seed in ["seed-0", "seed-1", "seed-2"] {
        assert_eq!(
            checkpoint_update(&cut.join(seed)),
            "update-000002",
            "{seed} did not stop at the boundary before the interrupted rollouts"
        );
    }
    // So the group resumes as one, to the uninterrupted runs.
    let resumed = resume_to_eight(&cut);
    ok(&resumed);
    assert!(
        !stderr(&resumed).contains("different updates"),
        "{}",
        stderr(&resumed)
    );
    for seed in ["seed-0", "seed-1", "seed-2"] {
        assert_eq!(
            metrics_without_timing(&whole.join(seed)),
            metrics_without_timing(&cut.join(seed)),
            "{seed}: the resumed group differs from the uninterrupted one"
        );
    }
}

#[test]
fn bad_seed_lists_and_ungroupable_configs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str], &str); 5] = [
        ("4..4", &[], "empty seed list"),
        ("0,1,1", &[], "names seed 1 twice"),
        ("0..2", &["--set", "seed=3"], "drop --set seed"),
        (
            "0..2",
            &["--set", "mp.paths=2", "--set", "mp.update=picked"],
            "mp.update = all only",
        ),
        ("0..2", &["--set", "env.obs_mode=pixels64"], "MLP only"),
    ];
    for (i, (seeds, extra, want)) in cases.iter().enumerate() {
        let out_dir = dir.path().join(format!("bad-{i}"));
        let out = group(&out_dir, seeds, extra);
        assert!(
            !out.status.success(),
            "--seeds {seeds} {extra:?} was accepted"
        );
        let err = stderr(&out);
        assert!(err.contains(want), "--seeds {seeds} {extra:?}: {err}");
        assert!(
            !out_dir.join("seed-0").exists(),
            "{seeds}: a run directory was created"
        );
    }
}

#[test]
fn seeds_resumed_from_different_updates_each_get_their_own_run() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    let every = ["--set", "checkpoint_every=1"];
    ok(&group(&whole, "3..5", &every));
    ok(&train_cmd(
        &cut,
        &[
            "--seeds",
            "3..5",
            "--set",
            "episodes=4",
            "--set",
            "checkpoint_every=1",
        ],
    )
    .output()
    .unwrap());
    // Seed 4's newest checkpoint is damaged: it falls back to the one
    // before, so the two seeds resume from different updates.
    let ckpts = cut.join("seed-4").join("checkpoints");
    let newest = std::fs::read_to_string(ckpts.join("latest")).unwrap();
    std::fs::write(ckpts.join(newest.trim()).join("model.bpk"), b"damaged").unwrap();
    let resumed = resume_to_eight(&cut);
    ok(&resumed);
    let err = stderr(&resumed);
    assert!(
        err.contains("resume from different updates") && err.contains("is damaged"),
        "the fall-back and the split are not said: {err}"
    );
    for seed in ["seed-3", "seed-4"] {
        assert_eq!(
            metrics_without_timing(&whole.join(seed)),
            metrics_without_timing(&cut.join(seed)),
            "{seed}: resumed from its own update, it differs from the uninterrupted run"
        );
    }
}

/// A seed of a group that stopped before its first checkpoint trains from
/// the start when the group is resumed, to the run a fresh start gives it.
#[test]
fn a_seed_without_a_checkpoint_resumes_from_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("group");
    ok(&group(&g, "0..2", &[]));
    let seed1 = g.join("seed-1");
    let want = metrics_without_timing(&seed1);
    std::fs::remove_dir_all(seed1.join("checkpoints")).unwrap();
    std::fs::remove_file(seed1.join("summary.json")).unwrap();
    let out = resume_to_eight(&g);
    ok(&out);
    assert!(
        stderr(&out).contains("no checkpoint yet"),
        "{}",
        stderr(&out)
    );
    assert_eq!(metrics_without_timing(&seed1), want);
}
