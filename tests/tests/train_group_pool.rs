//! A seed group's one pool in a real training: a worker crash in one
//! seed's part of it costs no seed its run. The crashed seed's run is the
//! one it has alone with the same crash (its own pool's worker 1, at the
//! same step), the other seed's the one it has without any, and a group
//! stopped after the crash resumes to the run that went on (the resume
//! replays the crash's restarts).
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{host, metrics_without_timing, ok, ok_after_a_handled_crash, train_cmd};

const CRASH_VAR: &str = "CLIPLAB_INJECT_WORKER_CRASH";

/// Seeds 4 and 5 on the tiny training's 2 workers each: the group's pool
/// slots 0-1 are seed 4's workers, 2-3 seed 5's; slot 3 is seed 5's worker 1.
fn group_with_crash(out: &Path, episodes: u32) -> Output {
    let episodes = format!("episodes={episodes}");
    train_cmd(out, &["--seeds", "4..6", "--set", &episodes])
        .env(CRASH_VAR, "3:12")
        .output()
        .unwrap()
}

fn single(out: &Path, seed: u64, crash: Option<&str>) -> Output {
    let seed = format!("seed={seed}");
    let mut cmd = train_cmd(out, &["--set", "episodes=8", "--set", &seed]);
    match crash {
        Some(c) => cmd.env(CRASH_VAR, c),
        None => cmd.env_remove(CRASH_VAR),
    };
    cmd.output().unwrap()
}

#[test]
fn a_worker_crash_in_a_group_costs_no_seed_its_run() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("group");
    let out = group_with_crash(&g, 8);
    ok_after_a_handled_crash(&out);
    let crashed_alone = dir.path().join("crashed-alone");
    ok(&single(&crashed_alone, 5, Some("1:12")));
    assert_eq!(
        metrics_without_timing(&g.join("seed-5")),
        metrics_without_timing(&crashed_alone),
        "seed 5's run in the group differs from its run alone with the same crash"
    );
    let clean_alone = dir.path().join("clean-alone");
    ok(&single(&clean_alone, 4, None));
    assert_eq!(
        metrics_without_timing(&g.join("seed-4")),
        metrics_without_timing(&clean_alone),
        "seed 4 was touched by seed 5's crash"
    );
    // The crash changed seed 5's run (so the comparisons above can fail).
    let clean5 = dir.path().join("clean-5");
    ok(&single(&clean5, 5, None));
    assert_ne!(
        metrics_without_timing(&clean5),
        metrics_without_timing(&crashed_alone)
    );

    // Stopped after the crash and resumed without one: the replay repeats it.
    let stopped = dir.path().join("stopped");
    ok(&group_with_crash(&stopped, 4));
    let resumed = host()
        .env_remove(CRASH_VAR)
        .arg("--resume")
        .arg(&stopped)
        .args(["--set", "episodes=8", "--quiet"])
        .output()
        .unwrap();
    ok(&resumed);
    for seed in ["seed-4", "seed-5"] {
        assert_eq!(
            metrics_without_timing(&g.join(seed)),
            metrics_without_timing(&stopped.join(seed)),
            "{seed}: the resumed group differs from the group that crashed and went on"
        );
    }
}
