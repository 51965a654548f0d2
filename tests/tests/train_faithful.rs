//! The `paper-faithful-mlp` preset through the real `host` binary: one
//! update per episode (the paper's Algorithm 1), one torso with two heads in
//! the checkpoint (eq. 24), the value clip at the objective's eps (eq. 20)
//! recorded in the run's config; a resumed run equals an uninterrupted one;
//! a seed group gives every seed its single-seed run, on the fused learner
//! in lock step and on burn's (which cannot batch episodes of different
//! lengths) one seed after another.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{built, host, metrics_without_timing, ok};

const PRESET: [&str; 2] = ["--preset", "paper-faithful-mlp"];

/// A paper-faithful-mlp ALR training into `out` with `extra` arguments.
fn faithful(out: &Path, extra: &[&str]) -> Output {
    host()
        .arg("train")
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(PRESET)
        .args(["--set", "checkpoint_every=5"])
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap()
}

fn rows_of<'a>(rows: &'a [serde_json::Value], kind: &str) -> Vec<&'a serde_json::Value> {
    rows.iter().filter(|r| r["type"] == kind).collect()
}

/// The names of the tensors a burnpack checkpoint holds (`Mlp.actor.0.weight`, ...).
fn tensor_names(bpk: &Path) -> Vec<String> {
    let bytes = std::fs::read(bpk).unwrap();
    let name_char = |b: &u8| b.is_ascii_alphanumeric() || *b == b'_' || *b == b'.';
    let mut names = Vec::new();
    let mut i = 0;
    while let Some(at) = bytes[i..].windows(4).position(|w| w == b"Mlp.") {
        let start = i + at;
        let len = bytes[start..].iter().take_while(|b| name_char(b)).count();
        names.push(String::from_utf8_lossy(&bytes[start..start + len]).into_owned());
        i = start + len;
    }
    names.sort();
    names
}

#[test]
fn every_episode_is_one_update_and_the_checkpoint_has_one_torso() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&faithful(
        &run,
        &["--set", "episodes=60", "--param", "eps=0.05"],
    ));
    let rows = metrics_without_timing(&run);
    let (episodes, updates) = (rows_of(&rows, "episode"), rows_of(&rows, "update"));
    assert_eq!(episodes.len(), 60);
    assert_eq!(updates.len(), episodes.len(), "one update per episode");
    // Update i learnt from episode i exactly: its env steps are that
    // episode's length, and it comes after it.
    let mut steps_before = 0;
    for (i, (e, u)) in episodes.iter().zip(&updates).enumerate() {
        assert_eq!(u["update"], i as u64 + 1);
        assert_eq!(u["episodes"], i as u64 + 1, "update {}", i + 1);
        let steps = u["env_steps"].as_u64().unwrap();
        assert_eq!(
            steps - steps_before,
            e["length"].as_u64().unwrap(),
            "update {} learnt from other steps than episode {}'s",
            i + 1,
            i + 1
        );
        steps_before = steps;
    }
    // Some episode ended early, so a fixed 125-step rollout would differ.
    assert!(
        episodes.iter().any(|e| e["length"].as_u64().unwrap() < 125),
        "no episode ended before max_cycles: the check above proves nothing"
    );
    // One torso: the actor's layers and both heads, no critic torso.
    let latest = run.join("checkpoints/update-000060/model.bpk");
    let names = tensor_names(&latest);
    assert_eq!(
        names,
        [
            "Mlp.actor.0.bias",
            "Mlp.actor.0.weight",
            "Mlp.actor.1.bias",
            "Mlp.actor.1.weight",
            "Mlp.actor_head.bias",
            "Mlp.actor_head.weight",
            "Mlp.critic_head.bias",
            "Mlp.critic_head.weight",
        ],
        "{}",
        latest.display()
    );
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    for line in [
        "unit = \"episode\"",
        "value_clip_from = \"eps\"",
        "torso = \"shared\"",
    ] {
        assert!(config.contains(line), "config.toml lacks {line}:\n{config}");
    }
}

#[test]
fn paper_mlp_checkpoints_keep_two_torsos() {
    // The other side of the checkpoint check above: the same reading finds
    // a critic torso where there is one.
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = host()
        .arg("train")
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(["--preset", "paper-mlp", "--set", "episodes=2"])
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .output()
        .unwrap();
    ok(&out);
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).unwrap();
    let names = tensor_names(
        &run.join("checkpoints")
            .join(latest.trim())
            .join("model.bpk"),
    );
    assert!(
        names.iter().any(|n| n == "Mlp.critic.0.weight"),
        "{names:?}"
    );
}

#[test]
fn a_resumed_faithful_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    ok(&faithful(&whole, &["--set", "episodes=30"]));
    ok(&faithful(&cut, &["--set", "episodes=17"]));
    let resumed = host()
        .arg("--resume")
        .arg(&cut)
        .args(["--set", "episodes=30", "--quiet"])
        .output()
        .unwrap();
    ok(&resumed);
    let rows = metrics_without_timing(&whole);
    assert_eq!(rows_of(&rows, "update").len(), 30);
    assert_eq!(
        rows,
        metrics_without_timing(&cut),
        "the resumed run differs from the uninterrupted one"
    );
}

#[test]
fn a_group_gives_every_seed_its_single_run_on_both_learners() {
    let dir = tempfile::tempdir().unwrap();
    for learner in ["fused", "burn"] {
        let set = ["--set", "episodes=12", "--set"];
        let learner_key = format!("model.learner={learner}");
        let g = dir.path().join(format!("group-{learner}"));
        let out = faithful(&g, &[&set[..], &[&learner_key, "--seeds", "0..2"]].concat());
        ok(&out);
        let warning = String::from_utf8_lossy(&out.stderr).contains("one after another");
        assert_eq!(
            warning,
            learner == "burn",
            "{learner}: only burn's group falls back to one seed at a time:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut seen = Vec::new();
        for seed in 0..2u64 {
            let single = dir.path().join(format!("single-{learner}-{seed}"));
            let s = format!("seed={seed}");
            ok(&faithful(
                &single,
                &[&set[..], &[&learner_key, "--set", &s]].concat(),
            ));
            let rows = metrics_without_timing(&single);
            assert_eq!(
                metrics_without_timing(&g.join(format!("seed-{seed}"))),
                rows,
                "{learner}, seed {seed}"
            );
            seen.push(rows);
        }
        assert_ne!(seen[0], seen[1], "the seeds' runs must differ");
    }
}
