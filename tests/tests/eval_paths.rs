//! `host eval RUN --path all`: every policy path of an MP-MAPPO run on the
//! same evaluation episodes, one table row each, each row what `--path K`
//! alone gives; bad `--path` values are refused naming the fix; `--record`
//! makes the folder of its GIF.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::Path;

use support::{host, ok, train};

fn eval(run: &Path, path: &str) -> std::process::Output {
    host()
        .arg("eval")
        .arg(run)
        .args(["--episodes", "4", "--n-envs", "2", "--path", path])
        .output()
        .unwrap()
}

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The three means of a one-path evaluation (length, return, success).
fn single_means(text: &str) -> Vec<String> {
    ["length", "return", "success"]
        .iter()
        .map(|name| {
            let line = text
                .lines()
                .find(|l| l.trim_start().starts_with(name))
                .unwrap_or_else(|| panic!("no {name} line in:\n{text}"));
            line.split_whitespace().nth(1).unwrap().to_string()
        })
        .collect()
}

/// Table rows of `--path all`: (path cell, the three means).
fn table_rows(text: &str) -> Vec<(String, Vec<String>)> {
    text.lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| path"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            let means = cells[1..]
                .iter()
                .map(|c| c.split_whitespace().next().unwrap().to_string())
                .collect();
            (cells[0].to_string(), means)
        })
        .collect()
}

#[test]
fn every_path_of_an_mp_run_is_evaluated_in_one_table() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("mp");
    ok(&train(
        &run,
        &[
            "--set",
            "episodes=8",
            "--set",
            "seed=3",
            "--set",
            "mp.paths=2",
            "--set",
            "mp.pick=round_robin",
        ],
    ));
    let all = eval(&run, "all");
    ok(&all);
    let rows = table_rows(&stdout(&all));
    assert_eq!(rows.len(), 2, "{}", stdout(&all));
    for (k, (cell, means)) in rows.iter().enumerate() {
        assert!(cell.starts_with(&k.to_string()), "row {k}: {cell}");
        let one = eval(&run, &k.to_string());
        ok(&one);
        assert_eq!(
            means,
            &single_means(&stdout(&one)),
            "path {k}'s row differs from `--path {k}`"
        );
    }
    assert_eq!(
        rows.iter()
            .filter(|(c, _)| c.contains("current pick"))
            .count(),
        1,
        "{rows:?}"
    );

    // A path the run does not have, or no number at all: refused.
    let three = eval(&run, "2");
    assert!(!three.status.success());
    let err = String::from_utf8_lossy(&three.stderr);
    assert!(
        err.contains("2 policy paths") && err.contains("--path all"),
        "{err}"
    );
    let word = eval(&run, "best");
    assert!(!word.status.success());
    assert!(String::from_utf8_lossy(&word.stderr).contains("`all`"));
}

#[test]
fn a_one_path_run_gives_a_one_row_table() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("plain");
    ok(&train(&run, &["--set", "episodes=4"]));
    let all = eval(&run, "all");
    ok(&all);
    let rows = table_rows(&stdout(&all));
    assert_eq!(rows.len(), 1, "{}", stdout(&all));
    assert_eq!(rows[0].1, single_means(&stdout(&eval(&run, "0"))));
}

#[test]
fn record_makes_the_folder_of_its_gif() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=2"]));
    // Relative to the directory eval runs in, two folders that do not exist.
    let out = host()
        .current_dir(dir.path())
        .arg("eval")
        .arg(&run)
        .args(["--episodes", "1", "--n-envs", "1"])
        .args(["--record", "gifs/new/x.gif"])
        .output()
        .unwrap();
    ok(&out);
    let gif = std::fs::read(dir.path().join("gifs/new/x.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"), "not a GIF");
}
