//! A tiny real grid-file study through the real `host` binary: three rows
//! (ppo, MP-MAPPO as ppo with `mp.paths=2`, alr at e = 0.05) x 2 seeds x 15
//! pistons, a few episodes on a small network. The rows' own `sets` must
//! reach their cells' trainers and only theirs, the report must carry the
//! paper's tables, figures and claims, the study must grow by a seed without
//! retraining, and a changed row must be refused on resume.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::Path;

use std::process::{Command, Output};
use support::{attempt_command, built};

/// The grid file: small and quick settings shared, MP-MAPPO's paths per row.
fn grid_text(mp_paths: u32) -> String {
    let ppo = built("libppo.so").display().to_string();
    let alr = built("libalr.so").display().to_string();
    format!(
        r#"
preset = "cpu"
episodes = 4
n_pistons = [15]
sets = ["ppo.minibatch_size=32", "ppo.epochs=1", "model.hidden=8", "model.layers=1",
        "rollout.n_envs=2", "rollout.backend=local", "rollout.steps=32"]

[[row]]
name = "ppo"
label = "MAPPO"
plugin = "{ppo}"
params = {{ eps = 0.2 }}
paper = [{{ n_pistons = 15, length = 103.9, return = 48.26, success = 0.380 }}]

[[row]]
name = "mp2"
label = "MP-MAPPO (K = 2)"
plugin = "{ppo}"
params = {{ eps = 0.2 }}
sets = ["mp.paths={mp_paths}"]

[[row]]
name = "alr-eps0.05"
label = "MAPPO-ALR, e = 0.05"
plugin = "{alr}"
params = {{ eps = 0.05 }}

[[table]]
title = "Tables 2-3: the five systems"
rows = ["ppo", "mp2"]

[[table]]
title = "Tables 6-7: the clip range e"
rows = ["alr-eps0.05", "ppo"]
"#
    )
}

fn compare(grid: &Path, seeds: &str, out: &Path) -> Output {
    Command::new(built("host"))
        .args(["compare", "--grid"])
        .arg(grid)
        .args(["--seeds", seeds, "--jobs", "2", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

fn study_cells(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("study.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["cells"].as_array().unwrap().clone()
}

fn last_command(cell: &serde_json::Value) -> String {
    attempt_command(cell["attempts"].as_array().unwrap().last().unwrap())
}

#[test]
fn grid_file_rows_train_with_their_own_sets_report_the_paper_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let grid = tmp.path().join("grid.toml");
    let out = tmp.path().join("study");
    std::fs::write(&grid, grid_text(2)).unwrap();

    let run = compare(&grid, "0..2", &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "host compare --grid failed:\n{stderr}"
    );

    let cells = study_cells(&out);
    let ids: Vec<&str> = cells.iter().map(|c| c["id"].as_str().unwrap()).collect();
    assert_eq!(
        ids,
        [
            "ppo-n15-s0",
            "ppo-n15-s1",
            "mp2-n15-s0",
            "mp2-n15-s1",
            "alr-eps0.05-n15-s0",
            "alr-eps0.05-n15-s1"
        ]
    );
    for cell in &cells {
        let id = cell["id"].as_str().unwrap();
        assert_eq!(cell["status"], "finished", "{id}");
        let command = last_command(cell);
        assert_eq!(
            command.contains("mp.paths=2"),
            id.starts_with("mp2"),
            "{id}: {command}"
        );
        let config =
            std::fs::read_to_string(out.join("cells").join(id).join("config.toml")).unwrap();
        let paths = if id.starts_with("mp2") { 2 } else { 1 };
        assert!(
            config.contains(&format!("paths = {paths}\n")),
            "{id}:\n{config}"
        );
        if id.starts_with("alr") {
            assert!(command.contains("--param eps=0.05"), "{command}");
        }
    }

    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for text in [
        "The paper's tables beside ours",
        "Tables 2-3: the five systems",
        "| MP-MAPPO (K = 2) | - | 2 |",
        "| MAPPO | 103.9 / 48.26 / 0.38 | 2 |",
        "The paper's claims",
        // The study lacks rb, ppos, alr at e = 0.2: the first claim is absent.
        "Verdict: absent (rows not in the study)",
    ] {
        assert!(md.contains(text), "report.md lacks {text:?}:\n{md}");
    }
    for f in [
        "report/table1-success.svg",
        "report/table2-return.png",
        "report/paper-clip_fraction.svg",
        "report/paper-total_loss.svg",
        "report/paper-active_clip_fraction.png",
        "report/paper-entropy.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let claims = json["claims"]
        .as_array()
        .expect("report.json has the claims");
    assert_eq!(claims.len(), 10);
    // Two seeds per row can decide nothing: no claim supported or contradicted.
    for c in claims {
        let v = c["verdict"].as_str().unwrap();
        assert!(v == "absent" || v == "not_distinguishable", "{c}");
    }

    // Growing by a seed trains only the new seed's cells.
    let grow = compare(&grid, "0..3", &out);
    let stderr = String::from_utf8_lossy(&grow.stderr);
    assert!(grow.status.success(), "{stderr}");
    assert!(
        stderr.contains("3 cells trained, 6 already finished"),
        "{stderr}"
    );

    // A row whose settings changed cannot reuse its cells.
    std::fs::write(&grid, grid_text(3)).unwrap();
    let changed = compare(&grid, "0..3", &out);
    let stderr = String::from_utf8_lossy(&changed.stderr);
    assert!(!changed.status.success(), "a changed row was accepted");
    assert!(
        stderr.contains("cell mp2-n15-s0") && stderr.contains("mp.paths=3"),
        "{stderr}"
    );
}
