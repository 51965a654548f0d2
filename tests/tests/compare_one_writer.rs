//! One writer per cell across study sessions (issue #34, point 1), with a
//! substitute runner (no training): a rerun never deletes a cell run that a
//! live process still writes, never calls a cell finished whose metrics are
//! not the ones its summary records, and gives an attempt that a stopped
//! study left running the outcome it really had.

#[path = "compare_support.rs"]
mod support;

use std::path::Path;
use std::sync::Mutex;

use host::compare::runner::{CellExit, CellJob, CellRunner, run_study};
use host::compare::study::{AttemptOutcome, CellStatus, Study};
use support::*;

/// Finishes every cell it is given (a run whose summary records its
/// metrics, as the trainer writes it) and remembers which.
#[derive(Default)]
struct Finisher {
    calls: Mutex<Vec<String>>,
}

impl CellRunner for Finisher {
    fn command(&self, job: &CellJob) -> Vec<String> {
        trainer_command(job)
    }

    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit> {
        assert!(
            !job.run_dir.exists(),
            "{}: a run that is trained afresh must have been cleared",
            job.cell.id
        );
        self.calls.lock().unwrap().push(job.cell.id.clone());
        finished_run(&job.run_dir, job.cell.seed, 20);
        Ok(CellExit {
            description: "exit code 0".into(),
        })
    }
}

/// A finished run whose summary.json records its metrics' lines and sha256.
fn finished_run(run_dir: &Path, seed: u64, episodes: usize) {
    write_run(
        run_dir,
        &synthetic_episodes(seed, episodes, 0.5),
        "sha",
        true,
    );
    let digest = host::rundir::summary::MetricsDigest::of_run(run_dir).unwrap();
    let path = run_dir.join("summary.json");
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    summary["metrics_lines"] = digest.lines.into();
    summary["metrics_sha256"] = digest.sha256.into();
    std::fs::write(&path, summary.to_string()).unwrap();
}

fn grid() -> host::compare::study::Grid {
    synthetic_grid(&[15], &[0], 20)
}

#[test]
fn a_rerun_refuses_to_touch_a_cell_that_a_live_process_writes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let first = Finisher::default();
    run_study(&dir, grid(), &invocation(), &first, 1, false).unwrap();
    // One cell is unfinished and still written by another process (an
    // orphaned trainer of a killed study): its lock is held.
    let study = Study::load_existing(&dir).unwrap();
    let cell = &study.cells[0];
    let run_dir = dir.join(cell.rel_dir());
    std::fs::remove_file(run_dir.join("summary.json")).unwrap();
    let lock = std::fs::File::create(run_dir.join(".lock")).unwrap();
    lock.try_lock().unwrap();
    std::fs::write(run_dir.join(".lock"), "pid 4242 host elsewhere\n").unwrap();

    let second = Finisher::default();
    let err = run_study(&dir, grid(), &invocation(), &second, 1, false).unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains("being written by another process")
            && msg.contains("pid 4242")
            && msg.contains(&cell.id),
        "{msg}"
    );
    assert!(second.calls.lock().unwrap().is_empty(), "nothing may start");
    assert!(
        run_dir.join("metrics.jsonl").is_file(),
        "the live writer's run was deleted under it"
    );

    // Once the writer is gone the rerun trains the cell again.
    drop(lock);
    let third = Finisher::default();
    let out = run_study(&dir, grid(), &invocation(), &third, 1, false).unwrap();
    assert_eq!(out.finished, 1);
    assert_eq!(*third.calls.lock().unwrap(), vec![cell.id.clone()]);
}

#[test]
fn a_summary_over_other_metrics_is_not_finished_and_the_cell_is_trained_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    run_study(&dir, grid(), &invocation(), &Finisher::default(), 1, false).unwrap();
    let study = Study::load_existing(&dir).unwrap();
    let damaged = &study.cells[0];
    // A second writer's metrics under the first one's summary: shorter.
    let run_dir = dir.join(damaged.rel_dir());
    let text = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    let half: Vec<&str> = text.lines().take(10).collect();
    std::fs::write(run_dir.join("metrics.jsonl"), half.join("\n") + "\n").unwrap();

    let rerun = Finisher::default();
    let out = run_study(&dir, grid(), &invocation(), &rerun, 1, false).unwrap();
    assert_eq!(*rerun.calls.lock().unwrap(), vec![damaged.id.clone()]);
    assert_eq!((out.finished, out.skipped), (1, study.cells.len() - 1));
    let lines = std::fs::read_to_string(run_dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!(lines > 10, "the cell was not trained again ({lines} lines)");
}

#[test]
fn an_attempt_a_stopped_study_left_running_gets_its_real_outcome() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    run_study(&dir, grid(), &invocation(), &Finisher::default(), 1, false).unwrap();
    // As study.json stands when the study is SIGKILLed while the cell's
    // trainer runs on and finishes it afterwards.
    let mut study = Study::load_existing(&dir).unwrap();
    let cell = &mut study.cells[0];
    cell.status = CellStatus::Running;
    let attempt = cell.attempts.last_mut().unwrap();
    attempt.outcome = AttemptOutcome::Running;
    attempt.wall_s = None;
    attempt.exit = None;
    attempt.started_unix -= 5.0;
    study.save(&dir).unwrap();

    let rerun = Finisher::default();
    let out = run_study(&dir, grid(), &invocation(), &rerun, 1, false).unwrap();
    assert!(rerun.calls.lock().unwrap().is_empty(), "it is finished");
    assert_eq!(out.skipped, study.cells.len());
    let cell = &Study::load_existing(&dir).unwrap().cells[0];
    assert_eq!(cell.status, CellStatus::Finished);
    let attempt = cell.attempts.last().unwrap();
    assert_eq!(attempt.outcome, "finished");
    let wall = attempt.wall_s.expect("its time, to the last metrics write");
    assert!((4.0..60.0).contains(&wall), "{wall}");
}

#[test]
fn a_narrower_rerun_keeps_the_records_of_the_cells_it_leaves_out() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let two_seeds = || synthetic_grid(&[15], &[0, 1], 20);
    run_study(
        &dir,
        two_seeds(),
        &invocation(),
        &Finisher::default(),
        1,
        false,
    )
    .unwrap();
    let all = Study::load_existing(&dir).unwrap().cells;

    // Seed 0 alone: nothing to train, seed 1's cells set aside, not lost.
    let narrow = Finisher::default();
    let out = run_study(&dir, grid(), &invocation(), &narrow, 1, false).unwrap();
    assert_eq!((out.skipped, out.finished), (all.len() / 2, 0));
    let study = Study::load_existing(&dir).unwrap();
    assert_eq!(study.cells.len(), all.len() / 2);
    assert_eq!(study.set_aside.len(), all.len() / 2);

    // The full command again: every cell back with its attempts.
    let full = Finisher::default();
    let out = run_study(&dir, two_seeds(), &invocation(), &full, 1, false).unwrap();
    assert!(full.calls.lock().unwrap().is_empty(), "nothing to retrain");
    assert_eq!(out.skipped, all.len());
    let study = Study::load_existing(&dir).unwrap();
    assert!(study.set_aside.is_empty());
    for before in &all {
        let now = study.cells.iter().find(|c| c.id == before.id).unwrap();
        assert_eq!(now.status, CellStatus::Finished, "{}", now.id);
        assert_eq!(now.attempts.len(), 1, "{}: its record was lost", now.id);
        assert_eq!(now.attempts[0].outcome, "finished");
    }
}
