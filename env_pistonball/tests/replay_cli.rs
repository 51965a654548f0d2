//! `env-pistonball replay` on good and bad input.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_env-pistonball"))
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A small valid file (two pistons, two cycles) with one field changed by `edit`.
fn write_case(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let mut v = serde_json::json!({
        "n_pistons": 2,
        "random_rotate": true,
        "ball_fields": ["x", "y", "vx", "vy", "angle", "angvel"],
        "episodes": [
            {"seed": 1, "init": {"piston_y": [491.0, 487.0], "ball_x": 81.0, "ball_y": 410.0, "ball_angvel": 0.0},
             "actions": [[1, 1], [1, 1]]},
            {"seed": 2, "init": {"piston_y": [491.0, 479.0], "ball_x": 81.0, "ball_y": 410.0, "ball_angvel": 3.0},
             "actions": [[0, 2], [1, 1]]}
        ]
    });
    edit(&mut v);
    let dir = std::env::temp_dir().join(format!("cliplab-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, v.to_string()).unwrap();
    path
}

/// Runs replay on `path`; returns (success, stdout, stderr).
fn run(path: &std::path::Path, json: bool) -> (bool, String, String) {
    let mut cmd = bin();
    cmd.arg("replay").arg("--traces").arg(path);
    if json {
        cmd.arg("--json");
    }
    let out = cmd.output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn assert_refused(path: &std::path::Path, needles: &[&str]) {
    for json in [false, true] {
        let (ok, stdout, stderr) = run(path, json);
        assert!(!ok, "{} accepted: {stdout}", path.display());
        assert!(
            stdout.is_empty(),
            "printed as if it had succeeded: {stdout}"
        );
        for needle in needles {
            assert!(stderr.contains(needle), "`{needle}` not in: {stderr}");
        }
    }
}

#[test]
fn json_output_has_one_entry_per_episode() {
    let (ok, stdout, stderr) = run(&data("spin_drop_n20.json"), true);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let episodes = v["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 13);
    for e in episodes {
        let ball = e["ball"].as_array().unwrap();
        assert_eq!(ball.len() as u64, e["length"].as_u64().unwrap());
        assert_eq!(ball[0].as_array().unwrap().len(), 6);
        assert_eq!(e["reward_mean"].as_array().unwrap().len(), ball.len());
        assert!(e["terminated"].is_boolean());
    }
    // The summary names the cycles it reports.
    let (ok, stdout, _) = run(&data("spin_drop_n20.json"), false);
    assert!(ok);
    assert!(stdout.contains("13 episodes replayed"), "{stdout}");
    assert!(
        stdout.lines().any(|l| l.trim_start().starts_with("10 |")),
        "{stdout}"
    );
}

#[test]
fn an_episode_without_actions_is_refused() {
    let path = write_case("empty-actions.json", |v| {
        v["episodes"][1]["actions"] = serde_json::json!([]);
    });
    assert_refused(&path, &["episode 1", "`actions` is empty"]);
}

#[test]
fn small_valid_file_replays() {
    let path = write_case("ok.json", |_| {});
    let (ok, stdout, stderr) = run(&path, true);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["episodes"].as_array().unwrap().len(), 2);
}

#[test]
fn missing_file_is_refused() {
    assert_refused(
        std::path::Path::new("/nonexistent/traces.json"),
        &["cannot read trace file", "/nonexistent/traces.json"],
    );
}

#[test]
fn malformed_json_is_refused() {
    let dir = std::env::temp_dir().join(format!("cliplab-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.json");
    std::fs::write(&path, "{\"n_pistons\": 20, \"episodes\": [").unwrap();
    assert_refused(&path, &["not a trace file"]);
}

#[test]
fn wrong_piston_count_is_refused() {
    let path = write_case("count.json", |v| {
        v["episodes"][1]["init"]["piston_y"] = serde_json::json!([491.0, 487.0, 483.0]);
    });
    assert_refused(&path, &["episode 1", "piston_y", "3 values", "2 pistons"]);
    let path = write_case("count2.json", |v| {
        v["episodes"][0]["actions"][1] = serde_json::json!([1, 1, 1]);
    });
    assert_refused(&path, &["episode 0", "actions[1]", "3 actions"]);
    let path = write_case("count3.json", |v| v["n_pistons"] = serde_json::json!(1));
    assert_refused(&path, &["n_pistons"]);
}

#[test]
fn action_out_of_range_is_refused() {
    let path = write_case("action.json", |v| {
        v["episodes"][1]["actions"][0][1] = serde_json::json!(3);
    });
    assert_refused(&path, &["episode 1", "actions[0][1]", "= 3", "0 = down"]);
    let path = write_case("action2.json", |v| {
        v["episodes"][0]["actions"][0][0] = serde_json::json!(0.5);
    });
    assert_refused(&path, &["episode 0", "actions[0][0]"]);
}

#[test]
fn piston_height_out_of_range_is_refused() {
    let path = write_case("height.json", |v| {
        v["episodes"][1]["init"]["piston_y"][1] = serde_json::json!(420.0);
    });
    assert_refused(&path, &["episode 1", "piston_y[1]", "420", "[427, 491]"]);
}
