//! Which cells `host compare --group-seeds N` trains together: up to N seeds
//! of one configuration per process, the first N seeds of every
//! configuration before the next N, and only seeds at the same point (all
//! fresh, or all resuming checkpoints of one update) in one group; every
//! cell gets its own attempt. A substitute runner writes synthetic runs, so
//! no training is needed.

#[path = "compare_support.rs"]
mod support;

use std::path::Path;
use std::sync::Mutex;

use host::compare::runner::{CellExit, CellJob, CellRunner, GroupJob, RunOptions, run_study_with};
use host::compare::study::{CellStatus, Study};
use host::train::group::cli::seed_dir;
use support::*;

/// Records each process it is asked to run: (cell ids, resume); finishes
/// every cell, or crashes every cell of a group when `crash_groups`.
#[derive(Default)]
struct FakeTrainer {
    crash_groups: bool,
    calls: Mutex<Vec<(Vec<String>, bool)>>,
}

impl FakeTrainer {
    fn calls(&self) -> Vec<(Vec<String>, bool)> {
        self.calls.lock().unwrap().clone()
    }
}

impl CellRunner for FakeTrainer {
    fn command(&self, job: &CellJob) -> Vec<String> {
        trainer_command(job)
    }

    fn run(&self, job: &CellJob) -> anyhow::Result<CellExit> {
        self.calls
            .lock()
            .unwrap()
            .push((vec![job.cell.id.clone()], false));
        write_run(
            &job.run_dir,
            &synthetic_episodes(job.cell.seed, 20, 0.5),
            "sha",
            true,
        );
        Ok(CellExit {
            description: "exit code 0".into(),
        })
    }

    fn run_group(&self, job: &GroupJob) -> anyhow::Result<CellExit> {
        let ids = job.cells.iter().map(|c| c.id.clone()).collect();
        self.calls.lock().unwrap().push((ids, job.resume));
        for (cell, log) in job.cells.iter().zip(&job.stderr_logs) {
            // Each seed writes into its own cell's folder, named by the template.
            let run_dir = seed_dir(&job.run_dirs, cell.seed);
            assert!(run_dir.ends_with(cell.rel_dir()), "{}", run_dir.display());
            if !job.resume {
                assert!(!run_dir.exists(), "a fresh group's folders must be cleared");
            }
            let eps = synthetic_episodes(cell.seed, 20, 0.5);
            write_run(&run_dir, &eps, "sha", !self.crash_groups);
            std::fs::write(log, "group stderr\nerror: the group died\n").unwrap();
        }
        Ok(CellExit {
            description: if self.crash_groups {
                "killed by signal 9".into()
            } else {
                "exit code 0".into()
            },
        })
    }
}

fn options(group_seeds: usize) -> RunOptions {
    RunOptions {
        jobs: 1,
        group_seeds,
        log_progress: false,
    }
}

fn ids(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// A checkpoint `update` in a cell's run directory, as the trainer leaves it.
fn checkpoint(run_dir: &Path, update: &str) {
    let root = run_dir.join("checkpoints");
    std::fs::create_dir_all(root.join(update)).unwrap();
    std::fs::write(root.join("latest"), update).unwrap();
}

#[test]
fn groups_hold_up_to_n_seeds_of_one_configuration_first_seeds_first() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let grid = synthetic_grid(&[15], &[0, 1, 2, 3, 4], 20);
    let runner = FakeTrainer::default();
    let out = run_study_with(&dir, grid, &invocation(), &runner, &options(2)).unwrap();
    assert_eq!(out.finished, 15);
    let fresh = |names: &[&str]| (ids(names), false);
    assert_eq!(
        runner.calls(),
        [
            fresh(&["good-eps0.05-n15-s0", "good-eps0.05-n15-s1"]),
            fresh(&["good-eps0.2-n15-s0", "good-eps0.2-n15-s1"]),
            fresh(&["bad-n15-s0", "bad-n15-s1"]),
            fresh(&["good-eps0.05-n15-s2", "good-eps0.05-n15-s3"]),
            fresh(&["good-eps0.2-n15-s2", "good-eps0.2-n15-s3"]),
            fresh(&["bad-n15-s2", "bad-n15-s3"]),
            fresh(&["good-eps0.05-n15-s4"]),
            fresh(&["good-eps0.2-n15-s4"]),
            fresh(&["bad-n15-s4"]),
        ]
    );
    // One attempt per cell, with the group's command.
    let study = Study::load_existing(&dir).unwrap();
    for cell in &study.cells {
        assert_eq!(cell.status, CellStatus::Finished, "{}", cell.id);
        assert_eq!(cell.attempts.len(), 1, "{}", cell.id);
        let cmd = cell.attempts[0].command.join(" ");
        assert!(cmd.contains("--seeds") && cmd.contains("-s{seed}"), "{cmd}");
    }
}

#[test]
fn a_crashed_group_records_every_cell_and_resumes_them_by_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("study");
    let grid = synthetic_grid(&[15], &[0, 1, 2, 3], 20);
    let crashing = FakeTrainer {
        crash_groups: true,
        ..FakeTrainer::default()
    };
    let out = run_study_with(&dir, grid.clone(), &invocation(), &crashing, &options(4)).unwrap();
    assert_eq!(out.crashed.len(), 12);
    let study = Study::load_existing(&dir).unwrap();
    for cell in &study.cells {
        assert_eq!(cell.status, CellStatus::Crashed, "{}", cell.id);
        let a = &cell.attempts[0];
        assert_eq!(a.outcome, "crashed", "{}", cell.id);
        assert_eq!(a.exit.as_deref(), Some("killed by signal 9"));
        assert!(a.stderr_tail.contains("the group died"), "{}", cell.id);
    }
    // The kill left seeds 0 and 1 at update 2, seed 2 at update 4 and seed
    // 3 before its first checkpoint (of every configuration).
    for cell in &study.cells {
        let run_dir = dir.join(cell.rel_dir());
        match cell.seed {
            0 | 1 => checkpoint(&run_dir, "update-000002"),
            2 => checkpoint(&run_dir, "update-000004"),
            _ => {}
        }
    }
    let runner = FakeTrainer::default();
    let out = run_study_with(&dir, grid, &invocation(), &runner, &options(4)).unwrap();
    assert_eq!((out.finished, out.crashed.len()), (12, 0));
    let calls = runner.calls();
    assert_eq!(calls.len(), 9, "{calls:?}");
    for (slug, i) in [("good-eps0.05", 0), ("good-eps0.2", 1), ("bad", 2)] {
        let cell = |s: u64| format!("{slug}-n15-s{s}");
        assert_eq!(calls[i], (vec![cell(0), cell(1)], true), "{calls:?}");
        assert!(calls.contains(&(vec![cell(2)], true)), "{calls:?}");
        assert!(calls.contains(&(vec![cell(3)], false)), "{calls:?}");
    }
    let study = Study::load_existing(&dir).unwrap();
    for cell in &study.cells {
        assert_eq!(cell.attempts.len(), 2, "{}", cell.id);
        assert_eq!(cell.attempts[1].outcome, "finished", "{}", cell.id);
        let cmd = cell.attempts[1].command.join(" ");
        assert_eq!(cmd.contains("--resume"), cell.seed < 3, "{cmd}");
    }
}

#[test]
fn a_runner_without_groups_says_so() {
    struct Plain;
    impl CellRunner for Plain {
        fn command(&self, job: &CellJob) -> Vec<String> {
            vec![job.cell.id.clone()]
        }
        fn run(&self, _job: &CellJob) -> anyhow::Result<CellExit> {
            unreachable!("a group of two must not run cell by cell")
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    let grid = synthetic_grid(&[15], &[0, 1], 20);
    let err = run_study_with(
        &tmp.path().join("s"),
        grid,
        &invocation(),
        &Plain,
        &options(2),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--group-seeds 1"), "{err}");
}
