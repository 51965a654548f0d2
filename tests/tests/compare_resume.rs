//! Resuming a study: finished cells are not rerun, crashed and interrupted
//! cells are, and every attempt is recorded. The cells are "trained" by a
//! substitute runner that writes synthetic runs, so no training is needed.

#[path = "compare_support.rs"]
mod support;

use std::path::Path;
use std::sync::Mutex;

use host::compare::runner::{CellExit, CellJob, CellRunner, run_study};
use host::compare::study::{AttemptOutcome, CellStatus, Study};
use support::*;

/// Finishes the first `succeed_first` cells it is given, then crashes (writes
/// part of a run and an error on stderr, no summary.json).
struct FakeTrainer {
    succeed_first: usize,
    calls: Mutex<Vec<String>>,
}

impl FakeTrainer {
    fn new(succeed_first: usize) -> Self {
        FakeTrainer {
            succeed_first,
            calls: Mutex::new(Vec::new()),
        }
    }

    fn calls(&self) -> Vec<String> {
        self.calls.lock().unwrap().clone()
    }
}

impl CellRunner for FakeTrainer {
    fn command(&self, job: &CellJob) -> Vec<String> {
        trainer_command(job)
    }

    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit> {
        assert!(
            !job.run_dir.exists(),
            "an unfinished run directory must be cleared before a rerun"
        );
        let n = {
            let mut calls = self.calls.lock().unwrap();
            calls.push(job.cell.id.clone());
            calls.len()
        };
        let eps = synthetic_episodes(job.cell.seed, 20, 0.5);
        if n <= self.succeed_first {
            write_run(&job.run_dir, &eps, "sha", true);
            std::fs::write(&job.stderr_log, "training...\n").unwrap();
            Ok(CellExit {
                description: "exit code 0".into(),
            })
        } else {
            write_run(&job.run_dir, &eps[..5], "sha", false);
            std::fs::write(
                &job.stderr_log,
                "step 1\nstep 2\nerror: the environment process died\n",
            )
            .unwrap();
            Ok(CellExit {
                description: "exit code 1".into(),
            })
        }
    }
}

fn load(dir: &Path) -> Study {
    Study::load_existing(dir).unwrap()
}

#[test]
fn a_study_interrupted_after_one_cell_does_not_rerun_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let grid = synthetic_grid(&[15], &[0, 1], 20);
    let all: Vec<String> = grid.cells().iter().map(|c| c.id.clone()).collect();
    assert_eq!(all.len(), 6, "3 rows x 1 piston count x 2 seeds");

    // First session: one cell finishes, the rest crash.
    let first = FakeTrainer::new(1);
    let out = run_study(&dir, grid.clone(), &invocation(), &first, 1, false).unwrap();
    assert_eq!((out.skipped, out.finished, out.crashed.len()), (0, 1, 5));
    let done = first.calls()[0].clone();
    let study = load(&dir);
    let crashed = study.cells.iter().find(|c| c.id != done).unwrap();
    assert_eq!(crashed.status, CellStatus::Crashed);
    assert_eq!(crashed.attempts.len(), 1);
    assert_eq!(crashed.attempts[0].outcome, "crashed");
    assert_eq!(crashed.attempts[0].exit.as_deref(), Some("exit code 1"));
    assert!(
        crashed.attempts[0]
            .stderr_tail
            .ends_with("error: the environment process died")
    );
    let cmd = crashed.attempts[0].command.join(" ");
    assert!(
        cmd.contains(&format!("--set seed={}", crashed.seed))
            && cmd.contains("--set env.n_pistons=15"),
        "{cmd}"
    );
    assert!(
        cmd.contains("--set episodes=20") && cmd.contains("--preset cpu"),
        "{cmd}"
    );

    // Second session: the finished cell is skipped, every other one rerun once.
    let second = FakeTrainer::new(usize::MAX);
    let out = run_study(&dir, grid.clone(), &invocation(), &second, 2, false).unwrap();
    assert_eq!((out.skipped, out.finished, out.crashed.len()), (1, 5, 0));
    let mut rerun = second.calls();
    rerun.sort();
    let mut expected: Vec<String> = all.iter().filter(|id| **id != done).cloned().collect();
    expected.sort();
    assert_eq!(rerun, expected);
    let study = load(&dir);
    assert!(study.cells.iter().all(|c| c.status == CellStatus::Finished));
    let retried = study.cells.iter().find(|c| c.id == crashed.id).unwrap();
    let outcomes: Vec<&str> = retried
        .attempts
        .iter()
        .map(|a| a.outcome.as_str())
        .collect();
    assert_eq!(
        outcomes,
        ["crashed", "finished"],
        "the crash stays on record"
    );
    assert_eq!(study.sessions.len(), 2);
    assert!(study.sessions.iter().all(|s| s.wall_s.is_some()));

    // A third session has nothing to do.
    let third = FakeTrainer::new(usize::MAX);
    let out = run_study(&dir, grid, &invocation(), &third, 2, false).unwrap();
    assert_eq!((out.skipped, out.finished), (6, 0));
    assert!(third.calls().is_empty());
}

#[test]
fn a_cell_left_running_by_a_killed_study_is_recorded_as_interrupted_and_rerun() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let grid = synthetic_grid(&[20], &[3], 20);
    run_study(
        &dir,
        grid.clone(),
        &invocation(),
        &FakeTrainer::new(usize::MAX),
        1,
        false,
    )
    .unwrap();

    // Simulate a kill mid-run: status running, summary.json not yet written.
    let mut study = load(&dir);
    let victim = study.cells[0].id.clone();
    study.cells[0].status = CellStatus::Running;
    let killed = study.cells[0].attempts.last_mut().unwrap();
    killed.outcome = AttemptOutcome::Running;
    // A killed study never records the attempt's end.
    killed.wall_s = None;
    let started = killed.started_unix;
    study.save(&dir).unwrap();
    std::fs::remove_file(dir.join(study.cells[0].rel_dir()).join("summary.json")).unwrap();

    let resumed = FakeTrainer::new(usize::MAX);
    let out = run_study(&dir, grid, &invocation(), &resumed, 1, false).unwrap();
    assert_eq!(resumed.calls(), vec![victim.clone()]);
    assert_eq!((out.skipped, out.finished), (2, 1));
    let study = load(&dir);
    let outcomes: Vec<&str> = study.cells[0]
        .attempts
        .iter()
        .map(|a| a.outcome.as_str())
        .collect();
    assert_eq!(outcomes, ["interrupted", "finished"]);
    // Its time is taken from its metrics' last write: after it started,
    // before the resumed attempt began.
    let interrupted = &study.cells[0].attempts[0];
    let wall = interrupted
        .wall_s
        .expect("the interrupted attempt gets a wall time");
    assert!(wall >= 0.0, "{wall}");
    assert!(
        started + wall <= study.cells[0].attempts[1].started_unix + 1e-3,
        "{interrupted:?}"
    );
}

#[test]
fn a_study_grows_by_more_seeds_without_retraining_but_refuses_other_settings() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let first = FakeTrainer::new(usize::MAX);
    run_study(
        &dir,
        synthetic_grid(&[15], &[0], 20),
        &invocation(),
        &first,
        1,
        false,
    )
    .unwrap();
    assert_eq!(first.calls().len(), 3);

    // One more seed: only the new seed's cells train.
    let more = FakeTrainer::new(usize::MAX);
    let out = run_study(
        &dir,
        synthetic_grid(&[15], &[0, 1], 20),
        &invocation(),
        &more,
        1,
        false,
    )
    .unwrap();
    assert_eq!((out.skipped, out.finished), (3, 3));
    assert!(
        more.calls().iter().all(|id| id.ends_with("-s1")),
        "{:?}",
        more.calls()
    );
    let study = load(&dir);
    assert_eq!(study.grid.seeds, vec![0, 1]);
    assert_eq!(study.cells.len(), 6);

    // Other training settings would make the finished cells incomparable.
    let err = run_study(
        &dir,
        synthetic_grid(&[15], &[0, 1], 30),
        &invocation(),
        &FakeTrainer::new(0),
        1,
        false,
    )
    .unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains("other settings") && msg.contains("--episodes Some(30) instead of Some(20)"),
        "{msg}"
    );
    // A rebuild of the same objective (other file bytes, the same outputs
    // on the probe) continues the study without retraining anything...
    let mut rebuilt = synthetic_grid(&[15], &[0, 1], 20);
    rebuilt.objectives[0].sha256 = "f".repeat(64);
    let none = FakeTrainer::new(usize::MAX);
    let out = run_study(&dir, rebuilt.clone(), &invocation(), &none, 1, false).unwrap();
    assert_eq!((out.skipped, out.finished), (6, 0));
    assert!(none.calls().is_empty(), "{:?}", none.calls());
    let good = &load(&dir).grid.objectives[0];
    assert_eq!(good.sha256, "f".repeat(64));
    // The cells the first build trained are still this objective's.
    assert_eq!(good.earlier_builds_sha256, vec![format!("{:0>64}", "good")]);
    assert!(good.is_build(&format!("{:0>64}", "good")) && !good.is_build(&"d".repeat(64)));
    // ... but another objective under the same name does not.
    rebuilt.objectives[0].sha256 = "d".repeat(64);
    rebuilt.objectives[0].behaviour_sha256 = Some("e".repeat(64));
    let err = run_study(&dir, rebuilt, &invocation(), &FakeTrainer::new(0), 1, false).unwrap_err();
    assert!(
        format!("{err:#}").contains("plugin good changed since the study began")
            && format!("{err:#}").contains("its outputs on the probe differ"),
        "{err:#}"
    );
}
