//! `host compare` on an environment other than Pistonball: a grid file
//! whose `sets` name a worker (`worker.exe=...`, `worker.config.*`) and
//! whose agent-count dimension is one of its settings (`agents = { key,
//! noun }`). The toy environment (tests/src/bin/toy_env.rs) stands in for
//! any worker: each cell must train the toy with its own agent count, a
//! cell must equal the same run trained by `host train` directly, and the
//! report must speak of the study's agents. Needs the release build of the
//! workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{built, host, metrics_without_timing, ok};

/// The trainer's settings shared by every cell (and by the direct run).
const SETS: [&str; 7] = [
    "worker.config.n_actions=4",
    "worker.config.length=8",
    "rollout.n_envs=4",
    "rollout.n_workers=2",
    "rollout.steps=16",
    "ppo.minibatch_size=64",
    "model.hidden=16",
];

fn grid_text(agents: &str) -> String {
    let toy = built("toy-env").display().to_string();
    let ppo = built("libppo.so").display().to_string();
    let alr = built("libalr.so").display().to_string();
    let sets: Vec<String> = std::iter::once(format!("worker.exe={toy}"))
        .chain(SETS.iter().map(|s| s.to_string()))
        .map(|s| format!("{s:?}"))
        .collect();
    format!(
        r#"
episodes = 40
n_agents = [2, 3]
{agents}
sets = [{}]

[[row]]
name = "ppo"
label = "MAPPO"
plugin = "{ppo}"

[[row]]
name = "alr"
label = "MAPPO-ALR"
plugin = "{alr}"
"#,
        sets.join(", ")
    )
}

const TOY_AGENTS: &str = r#"agents = { key = "worker.config.n_agents", noun = "cue agents" }"#;

fn compare(grid: &Path, out: &Path) -> Output {
    host()
        .args(["compare", "--grid"])
        .arg(grid)
        .args(["--seeds", "0..2", "--jobs", "2", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_study_on_a_worker_environment_trains_each_cell_with_its_agent_count() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("toy-grid.toml");
    std::fs::write(&grid, grid_text(TOY_AGENTS)).unwrap();
    let study = dir.path().join("study");
    ok(&compare(&grid, &study));

    let manifest = read_json(&study.join("study.json"));
    assert_eq!(
        manifest["grid"]["agents"]["key"], "worker.config.n_agents",
        "the study records the setting its agent count goes to"
    );
    let cells = manifest["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2 * 2 * 2, "rows x agent counts x seeds");
    for cell in cells {
        let id = cell["id"].as_str().unwrap();
        assert_eq!(cell["status"], "finished", "{id}");
        let n = cell["n_pistons"].as_u64().unwrap();
        let summary = read_json(&study.join("cells").join(id).join("summary.json"));
        assert_eq!(summary["n_agents"].as_u64(), Some(n), "{id}: {summary}");
        assert_eq!(summary["environment"], "toy-cues", "{id}: {summary}");
        assert!(summary.get("n_pistons").is_none(), "{id}: {summary}");
    }

    // A cell is the run `host train` makes of the same settings.
    let direct = dir.path().join("direct");
    let mut train = host();
    train
        .args(["train", "--objective"])
        .arg(built("libalr.so"))
        .args([
            "--set",
            &format!("worker.exe={}", built("toy-env").display()),
        ]);
    for set in SETS {
        train.args(["--set", set]);
    }
    let direct_run = train
        .args(["--set", "worker.config.n_agents=3", "--set", "seed=1"])
        .args(["--set", "episodes=40", "--out"])
        .arg(&direct)
        .arg("--quiet")
        .output()
        .unwrap();
    ok(&direct_run);
    let cell = cells
        .iter()
        .find(|c| c["n_pistons"] == 3 && c["seed"] == 1 && c["row"]["name"] == "alr")
        .expect("the study has the alr cell of 3 agents, seed 1");
    let cell_dir = study.join("cells").join(cell["id"].as_str().unwrap());
    assert_eq!(
        metrics_without_timing(&cell_dir),
        metrics_without_timing(&direct)
    );

    let report = std::fs::read_to_string(study.join("report.md")).unwrap();
    for heading in ["## 2 cue agents", "## 3 cue agents"] {
        assert!(report.contains(heading), "no {heading:?} in:\n{report}");
    }
    assert!(!report.contains(" pistons"), "{report}");
}

#[test]
fn a_worker_study_must_name_its_agent_count_setting_and_a_pistonball_one_must_not() {
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("toy-grid.toml");
    let study = dir.path().join("study");

    std::fs::write(&grid, grid_text("")).unwrap();
    let out = compare(&grid, &study);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("[worker] environment") && stderr.contains("agents = {"),
        "{stderr}"
    );

    // The agent count is the study's to set, not a row's or the sets'.
    let text = grid_text(TOY_AGENTS).replace(
        "\"worker.config.length=8\"",
        "\"worker.config.length=8\", \"worker.config.n_agents=5\"",
    );
    std::fs::write(&grid, text).unwrap();
    let out = compare(&grid, &study);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("worker.config.n_agents=... is set by the study itself"),
        "{stderr}"
    );

    // `agents` on a Pistonball study would record a dimension nothing sets.
    let pistonball = format!(
        "n_agents = [15]\n{TOY_AGENTS}\n[[row]]\nname = \"ppo\"\nplugin = \"{}\"\n",
        built("libppo.so").display()
    );
    std::fs::write(&grid, pistonball).unwrap();
    let out = compare(&grid, &study);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("drop `agents`"), "{stderr}");
    assert!(
        !study.join("study.json").exists(),
        "refused before anything"
    );
}
