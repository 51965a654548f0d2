//! Reports and run summaries say what they show (issue 35, "Why" point 4):
//! the preset cells ran when the study names none, that a seed count
//! cannot reach p < 0.05 before the study trains, where the curves'
//! trailing window becomes full, the window a short run's summary used,
//! and why `host eval` evaluates fewer episodes than the run logged.

#[path = "compare_support.rs"]
mod support;
#[path = "train_support.rs"]
mod train;

use std::path::Path;

use host::compare::report::{build_report, preset_ran};
use host::compare::study::{PISTONS_KEY, Study, trainer_config};
use support::*;

const EPISODES: usize = 150;

/// A finished synthetic study of `grid` in `dir` (no training).
fn finished_study(dir: &Path, grid: host::compare::study::Grid) -> Study {
    let mut study = Study::new(grid, None);
    finish_synthetic(dir, &mut study, EPISODES);
    study
}

#[test]
fn a_study_without_a_preset_names_the_one_its_cells_ran() {
    let tmp = tempfile::tempdir().unwrap();
    let mut grid = synthetic_grid(&[15], &[0, 1], EPISODES as u64);
    grid.preset = None;
    finished_study(tmp.path(), grid);
    let md = std::fs::read_to_string(build_report(tmp.path()).unwrap().markdown).unwrap();
    assert!(
        md.contains("preset cpu (the trainer's default)"),
        "{}",
        section(&md, "Study")
    );
    assert!(!md.contains("preset none"));
    // The name is the preset a cell's trainer resolves with none given.
    let named = preset_ran(None);
    let name = named.split(' ').next().unwrap();
    assert_eq!(
        trainer_config(None, &[], PISTONS_KEY, 15).unwrap(),
        trainer_config(Some(name), &[], PISTONS_KEY, 15).unwrap()
    );
    assert_eq!(preset_ran(Some("paper-mlp")), "paper-mlp");
}

#[test]
fn the_curves_mark_where_their_trailing_window_becomes_full() {
    let tmp = tempfile::tempdir().unwrap();
    finished_study(tmp.path(), synthetic_grid(&[15], &[0, 1], EPISODES as u64));
    let files = build_report(tmp.path()).unwrap();
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    assert!(
        md.contains("Before episode 100 a point is the mean of all episodes so far"),
        "the captions explain the kink:\n{}",
        section(&md, "Learning curves")
    );
    let svg = files
        .figures
        .iter()
        .find(|f| f.ends_with("curves-success.svg"))
        .expect("a success figure");
    let text = std::fs::read_to_string(svg).unwrap();
    assert!(
        text.contains("episode 100: window full from here"),
        "legend"
    );
    assert!(text.contains("of all so far before episode 100"), "axis");
}

/// `host compare --plan` (no training) of the tiny study with `seeds`.
fn plan_stderr(out: &Path, seeds: &str) -> String {
    let mut args = train::tiny_study_args(15);
    for (i, a) in args.iter().enumerate() {
        if a == "--seeds" {
            args[i + 1] = seeds.to_string();
            break;
        }
    }
    args.extend(["--episodes", "20", "--plan", "--out"].map(String::from));
    args.push(out.display().to_string());
    let o = train::host().args(&args).output().unwrap();
    train::ok(&o);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_study_too_small_for_significance_is_told_before_it_trains() {
    let tmp = tempfile::tempdir().unwrap();
    let three = plan_stderr(&tmp.path().join("three"), "0..3");
    assert!(
        three.contains("with 3 seed(s) per row")
            && three.contains("no p below 0.100")
            && three.contains("--seeds 0..4"),
        "{three}"
    );
    let four = plan_stderr(&tmp.path().join("four"), "0..4");
    assert!(!four.contains("per row the report's"), "{four}");
}

#[test]
fn a_short_run_names_its_window_and_eval_says_why_its_checkpoint_is_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    // 2 environments ending 30-step episodes together, 10-step rollouts:
    // the third episode ends in the 6th rollout, which the episode target
    // cuts short, so the last checkpoint (update 5) holds 2 episodes.
    let out = train::train(&run, &["--set", "episodes=3"]);
    train::ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("last 3 episodes (the whole run): success"),
        "{stdout}"
    );
    assert!(!stdout.contains("last 100"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["last_window_episodes"], 3);

    let eval = train::host()
        .arg("eval")
        .arg(&run)
        .args(["--episodes", "2", "--n-envs", "2"])
        .output()
        .unwrap();
    train::ok(&eval);
    let text = String::from_utf8_lossy(&eval.stdout);
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).unwrap();
    let checkpoint: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            run.join("checkpoints")
                .join(latest.trim())
                .join("state.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let held = checkpoint["episodes"]
        .as_u64()
        .expect("episodes in state.json");
    assert!(
        text.contains(&format!("checkpoint checkpoints/{}", latest.trim())),
        "names the checkpoint:\n{text}"
    );
    assert!(
        held < 3,
        "the setup must leave the checkpoint behind: {held}"
    );
    assert!(
        text.contains(&format!(
            "the run logged 3 episodes, {} more than the {held}",
            3 - held
        )),
        "{text}"
    );
}
