//! A study's floors: `ppo.learn = false` plays every episode with the
//! initial network (the untrained floor), and with `model.actor_head_gain
//! = 0` that network picks every action with probability 1/3 (the
//! uniform-random floor); both are ordinary rows of a grid study, reported
//! by the same code as the objectives.
//! Needs the release build (`cargo build --release --workspace`).

#[path = "reliability_support.rs"]
mod rsupport;
#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Command;

use host::compare::metrics::ENTROPY_PRECISION;
use rsupport::update_rows;
use support::{TINY_SETS, built, ok, train};

/// The model files of the run's kept checkpoints, oldest first.
fn checkpoint_models(run: &Path) -> Vec<Vec<u8>> {
    let mut dirs: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("model.bpk").is_file())
        .collect();
    dirs.sort();
    assert!(dirs.len() >= 2, "two checkpoints kept: {dirs:?}");
    dirs.iter()
        .map(|d| std::fs::read(d.join("model.bpk")).unwrap())
        .collect()
}

#[test]
fn a_run_that_does_not_learn_keeps_its_initial_network() {
    let dir = tempfile::tempdir().unwrap();
    let frozen = dir.path().join("frozen");
    ok(&train(
        &frozen,
        &["--set", "episodes=8", "--set", "ppo.learn=false"],
    ));
    let models = checkpoint_models(&frozen);
    assert!(
        models.windows(2).all(|w| w[0] == w[1]),
        "the network changed between checkpoints"
    );
    // The same run learning: its checkpoints differ (the test can fail).
    let learning = dir.path().join("learning");
    ok(&train(&learning, &["--set", "episodes=8"]));
    let models = checkpoint_models(&learning);
    assert_ne!(models[0], models[models.len() - 1]);
}

#[test]
fn a_zero_actor_head_that_does_not_learn_is_the_uniform_policy() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("uniform");
    ok(&train(
        &run,
        &[
            "--set",
            "episodes=6",
            "--set",
            "ppo.learn=false",
            "--set",
            "model.actor_head_gain=0",
        ],
    ));
    let rows = update_rows(&run);
    assert!(rows.len() >= 3, "{} updates", rows.len());
    let ln3 = 3f64.ln();
    for row in &rows {
        // Every logit is 0: every ratio exactly 1, the entropy ln 3.
        assert_eq!(row["ratio_min"], 1.0, "{row}");
        assert_eq!(row["ratio_max"], 1.0, "{row}");
        assert_eq!(row["clip_fraction"], 0.0, "{row}");
        let entropy = row["entropy"].as_f64().unwrap();
        assert!((entropy - ln3).abs() < 1e-6, "entropy {entropy} vs ln 3");
    }
}

#[test]
fn the_floors_are_rows_of_a_study_reported_like_the_objectives() {
    let dir = tempfile::tempdir().unwrap();
    let ppo = built("libppo.so").display().to_string();
    let grid = dir.path().join("grid.toml");
    // The compare tests' tiny settings, as TOML strings.
    let sets: Vec<String> = TINY_SETS.iter().map(|s| format!("{s:?}")).collect();
    let sets = sets.join(", ");
    std::fs::write(
        &grid,
        format!(
            r#"
preset = "cpu"
episodes = 4
n_pistons = [15]
sets = [{sets}]

[[row]]
name = "ppo"
label = "MAPPO"
plugin = "{ppo}"

[[row]]
name = "random"
label = "uniform random"
plugin = "{ppo}"
sets = ["ppo.learn=false", "model.actor_head_gain=0"]

[[row]]
name = "untrained"
label = "untrained network"
plugin = "{ppo}"
sets = ["ppo.learn=false"]
"#
        ),
    )
    .unwrap();
    let out = dir.path().join("study");
    ok(&Command::new(built("host"))
        .args(["compare", "--grid"])
        .arg(&grid)
        .args(["--seeds", "0..2", "--jobs", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let rows = report["pistons"][0]["rows"].as_array().unwrap();
    let labels: Vec<&str> = rows.iter().map(|r| r["label"].as_str().unwrap()).collect();
    for want in ["MAPPO", "uniform random", "untrained network"] {
        let row = rows
            .iter()
            .find(|r| r["label"] == want)
            .unwrap_or_else(|| panic!("no row {want} in {labels:?}"));
        assert_eq!(row["seeds"].as_array().unwrap().len(), 2, "{want}");
        assert!(
            row["whole"]["success"]["estimate"].is_number(),
            "{want}: {row}"
        );
    }
    let random = rows
        .iter()
        .find(|r| r["label"] == "uniform random")
        .unwrap();
    // Every update's entropy is ln 3 (a uniform policy over 3 actions),
    // which the report reads at the packed precision (compare::metrics).
    let uniform = ENTROPY_PRECISION.round(3f64.ln());
    for seed in random["seeds"].as_array().unwrap() {
        let entropy = seed["late_entropy"].as_f64().unwrap();
        assert!((entropy - uniform).abs() < 1e-12, "{seed}");
    }
}
