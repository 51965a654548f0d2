//! What a report shows: a study rerun with a narrower command keeps the
//! cells it did not name (issue 34 point 2): the report that command
//! writes shows what it asked for and says what it set aside, and
//! `host report` of the folder shows every cell, the set-aside ones
//! marked. And `host report RUN... --out DIR` reports finished run folders
//! of `host train`, one row per objective and parameter values (issue 35).

#[path = "compare_support.rs"]
mod support;
#[path = "train_support.rs"]
mod train;

use std::path::{Path, PathBuf};

use host::compare::report::{Scope, build_report, build_study_report};
use host::compare::runner::open_study;
use host::compare::study::Study;
use support::*;

const EPISODES: usize = 150;

fn finish_all(dir: &Path, study: &mut Study) {
    finish_synthetic(dir, study, EPISODES);
}

/// The row labels and seed counts of the "Last 100" table at 15 pistons.
fn rows(md: &str) -> Vec<(String, String)> {
    table_after(
        section(md, "15 pistons"),
        "### Last 100 episodes (mean [95% CI] over seeds)",
    )
    .into_iter()
    .map(|r| (r[0].clone(), r[1].clone()))
    .collect()
}

#[test]
fn host_report_shows_the_cells_a_narrower_rerun_set_aside_and_compare_shows_what_it_asked() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut study = Study::new(synthetic_grid(&[15], &[0, 1, 2], EPISODES as u64), None);
    finish_all(dir, &mut study);

    // The narrower rerun: objective `good` only, seeds 0 and 1.
    let mut narrow = synthetic_grid(&[15], &[0, 1], EPISODES as u64);
    narrow.objectives.retain(|p| p.key == "good");
    let study = open_study(dir, narrow, &invocation(), false).unwrap();
    assert_eq!(
        study.set_aside.len(),
        3 + 2,
        "bad x 3 seeds, good's seed 2 x 2 eps"
    );
    study.save(dir).unwrap();

    let asked = std::fs::read_to_string(build_report(dir).unwrap().markdown).unwrap();
    assert_eq!(
        rows(&asked),
        vec![
            ("good (eps=0.05)".to_string(), "2".to_string()),
            ("good (eps=0.2)".to_string(), "2".to_string()),
        ]
    );
    assert!(
        asked.contains("5 cells of earlier commands are set aside"),
        "{asked}"
    );
    assert!(
        !asked.contains("bad-n15-s0"),
        "the set-aside cells are not listed"
    );

    let all = std::fs::read_to_string(build_study_report(dir, Scope::Everything).unwrap().markdown)
        .unwrap();
    assert_eq!(
        rows(&all),
        vec![
            ("good (eps=0.05)".to_string(), "3".to_string()),
            ("good (eps=0.2)".to_string(), "3".to_string()),
            ("bad (set aside)".to_string(), "3".to_string()),
        ]
    );
    assert!(
        all.contains("| bad-n15-s0 | finished (set aside) |"),
        "{all}"
    );
    assert!(all.contains("| good-eps0.2-n15-s2 | finished (set aside) |"));
    assert!(all.contains("| good-eps0.2-n15-s1 | finished |"));
    assert!(all.contains("5 of them set aside by the latest command"));

    // The command line's `host report` is the whole study.
    let out = train::host().arg("report").arg(dir).output().unwrap();
    train::ok(&out);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert_eq!(md, all, "host report STUDY = the report of every cell");
}

/// A finished `host train` run folder of `objective` with `eps`.
fn run_folder(root: &Path, name: &str, objective: &str, eps: f64, seed: u64) -> PathBuf {
    let dir = root.join(name);
    let eps_list = synthetic_episodes(seed, EPISODES, 0.3 + eps);
    write_run(&dir, &eps_list, "0", true);
    let summary = serde_json::json!({
        "completed": true,
        "objective": {"name": objective, "version": "1", "path": format!("/nonexistent/lib{objective}.so"),
                      "sha256": "0", "params": {"eps": eps}},
        "seed": seed, "n_pistons": 15, "episodes": EPISODES,
    });
    std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    dir
}

fn last_100_success(seed: u64, eps: f64) -> f64 {
    let e = synthetic_episodes(seed, EPISODES, 0.3 + eps);
    e[EPISODES - 100..].iter().filter(|x| x.success).count() as f64 / 100.0
}

#[test]
fn host_report_of_run_folders_groups_them_by_objective_and_parameters() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let runs = [
        run_folder(root, "ppo-a", "ppo", 0.2, 0),
        run_folder(root, "alr-a", "alr", 0.2, 0),
        run_folder(root, "ppo-b", "ppo", 0.2, 1),
        run_folder(root, "ppo-small", "ppo", 0.1, 0),
        run_folder(root, "alr-b", "alr", 0.2, 1),
    ];
    let out_dir = root.join("mine");
    let out = train::host()
        .arg("report")
        .args(&runs)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    train::ok(&out);
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert_eq!(
        rows(&md),
        vec![
            ("ppo (eps=0.2)".to_string(), "2".to_string()),
            ("alr (eps=0.2)".to_string(), "2".to_string()),
            ("ppo (eps=0.1)".to_string(), "1".to_string()),
        ]
    );
    assert!(
        md.contains("## Runs") && md.contains("5 run folders"),
        "{md}"
    );
    // The ppo (eps=0.2) row's success is the mean of its two seeds' own.
    let table = table_after(
        section(&md, "15 pistons"),
        "### Last 100 episodes (mean [95% CI] over seeds)",
    );
    let (estimate, _, _) = parse_interval(&table[0][4]);
    let want = (last_100_success(0, 0.2) + last_100_success(1, 0.2)) / 2.0;
    assert!(
        (estimate - want).abs() < 0.0005 + 1e-9,
        "{estimate} vs {want}"
    );
    assert!(
        !out_dir.join("study.json").exists(),
        "no study is made on disk"
    );
}

fn report_error(args: &[&std::ffi::OsStr]) -> String {
    let out = train::host().arg("report").args(args).output().unwrap();
    assert!(!out.status.success(), "host report {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn host_report_names_what_is_wrong_with_a_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let a = run_folder(root, "a", "ppo", 0.2, 0);
    let b = run_folder(root, "b", "ppo", 0.2, 1);
    let out = root.join("out");
    let msg = report_error(&[a.as_os_str(), b.as_os_str()]);
    assert!(msg.contains("needs --out DIR"), "{msg}");

    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let msg = report_error(&[
        a.as_os_str(),
        empty.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(msg.contains("is neither a run folder"), "{msg}");

    let running = run_folder(root, "running", "ppo", 0.2, 2);
    std::fs::remove_file(running.join("summary.json")).unwrap();
    let msg = report_error(&[
        a.as_os_str(),
        running.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(
        msg.contains("has not finished") && msg.contains("--resume"),
        "{msg}"
    );

    let study = root.join("study");
    let mut s = Study::new(synthetic_grid(&[15], &[0], EPISODES as u64), None);
    finish_all(&study, &mut s);
    let msg = report_error(&[
        a.as_os_str(),
        study.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(msg.contains("is a study folder: report it alone"), "{msg}");
    let msg = report_error(&[study.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(msg.contains("drop --out"), "{msg}");
}
