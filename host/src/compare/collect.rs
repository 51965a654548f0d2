//! `host compare collect S`: the only writer of a cluster study's
//! `study.json`. It folds the attempt records of `run-cell` tasks into the
//! manifest, says which cells are missing, failed or still running, warns
//! when cells ran on different CPU models, and builds the report as
//! `host report S` does.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;

use super::cell_claim::claim_holder;
use super::cli::print_report_files;
use super::metrics::finished_summary;
use super::report::build_report;
use super::run_cell::{AttemptRecord, read_records};
use super::study::{AttemptOutcome, CellStatus, Study};

#[derive(clap::Args, Debug)]
#[command(after_help = "Exit status: 0 every cell is finished, 1 some are not (listed).")]
pub struct CollectArgs {
    /// The study folder (the --out of `host compare ... --plan`).
    pub study: PathBuf,
}

/// Where the cells stand after folding.
#[derive(Debug, Default)]
struct Tally {
    finished: usize,
    running: Vec<String>,
    failed: Vec<String>,
    interrupted: Vec<String>,
    missing: Vec<String>,
}

pub fn run_collect(args: CollectArgs) -> anyhow::Result<ExitCode> {
    let dir = &args.study;
    let mut study = Study::load_existing(dir)?;
    let _lock = crate::lock::DirLock::acquire(
        dir,
        "study folder",
        "wait for that command to end, then collect again",
    )?;
    let records = read_records(dir)?;
    let folded = fold(&mut study, &records, |r| is_live(dir, r));
    let packed = super::pack::packed_ids(dir)?;
    let tally = settle(&mut study, dir, &packed);
    note_session(&mut study, &records);
    study.save(dir)?;

    eprintln!(
        "{}: {} of {} cells finished; {folded} new attempt records folded into study.json",
        dir.display(),
        tally.finished,
        study.cells.len()
    );
    let list = |what: &str, cells: &[String]| {
        if !cells.is_empty() {
            eprintln!("{what} ({}): {}", cells.len(), cells.join(", "));
        }
    };
    list("still running", &tally.running);
    list("failed (see attempts/ and study.json)", &tally.failed);
    list(
        "interrupted, checkpoint saved (requeue to resume)",
        &tally.interrupted,
    );
    list("missing (never run)", &tally.missing);
    let models = cpu_models(&study);
    if models.len() > 1 {
        eprintln!(
            "warning: cells ran on {} CPU models ({}): results are not bit-identical across \
             CPUs, so a cell rerun elsewhere may differ slightly",
            models.len(),
            models.into_iter().collect::<Vec<_>>().join("; ")
        );
    }
    if tally.finished == 0 {
        eprintln!("no finished cell yet: no report");
        return Ok(ExitCode::FAILURE);
    }
    let files = build_report(dir)?;
    print_report_files(&files);
    Ok(if tally.finished == study.cells.len() {
        ExitCode::SUCCESS
    } else {
        if !tally.failed.is_empty() || !tally.missing.is_empty() || !tally.interrupted.is_empty() {
            eprintln!(
                "to run what is left: plan again (the same command with --plan) and submit the new rows"
            );
        }
        ExitCode::FAILURE
    })
}

/// Whether a record's task still trains: its pid and host hold the claim.
fn is_live(dir: &std::path::Path, record: &AttemptRecord) -> bool {
    claim_holder(dir, &record.cell)
        .is_some_and(|h| h == format!("pid {} host {}", record.pid, record.host()))
}

/// Adds each record that ended (or whose task died) to its cell's attempts,
/// once: an attempt is known by its start time. Returns how many were added.
fn fold(
    study: &mut Study,
    records: &[AttemptRecord],
    live: impl Fn(&AttemptRecord) -> bool,
) -> usize {
    let mut added = 0;
    for record in records {
        let Some(cell) = study.cells.iter_mut().find(|c| c.id == record.cell) else {
            continue;
        };
        if cell
            .attempts
            .iter()
            .any(|a| a.started_unix == record.attempt.started_unix)
        {
            continue;
        }
        let mut attempt = record.attempt.clone();
        if attempt.outcome == AttemptOutcome::Running {
            if live(record) {
                continue;
            }
            attempt.outcome = AttemptOutcome::Killed;
            attempt.exit =
                Some("the task died without recording an exit (SIGKILL, OOM, node lost)".into());
        }
        cell.attempts.push(attempt);
        cell.attempts
            .sort_by(|a, b| a.started_unix.total_cmp(&b.started_unix));
        added += 1;
    }
    added
}

/// Sets every cell's status from its run directory (or the study's pack,
/// `packed`) and attempts.
fn settle(study: &mut Study, dir: &std::path::Path, packed: &BTreeSet<String>) -> Tally {
    let mut tally = Tally::default();
    for cell in &mut study.cells {
        let id = cell.id.clone();
        if finished_summary(&dir.join(cell.rel_dir())).is_some() || packed.contains(&id) {
            cell.status = CellStatus::Finished;
            tally.finished += 1;
        } else if claim_holder(dir, &id).is_some() {
            cell.status = CellStatus::Running;
            tally.running.push(id);
        } else {
            match cell.attempts.last().map(|a| a.outcome) {
                None => {
                    cell.status = CellStatus::Pending;
                    tally.missing.push(id);
                }
                Some(AttemptOutcome::Interrupted) => {
                    cell.status = CellStatus::Pending;
                    tally.interrupted.push(id);
                }
                Some(_) => {
                    cell.status = CellStatus::Crashed;
                    tally.failed.push(id);
                }
            }
        }
    }
    tally
}

/// The plan's session (the latest) gets the cluster's figures: the span from
/// the first attempt start to the last end, and the most attempts that ran
/// at once.
fn note_session(study: &mut Study, records: &[AttemptRecord]) {
    let Some(session) = study.sessions.last_mut() else {
        return;
    };
    let mine: Vec<&AttemptRecord> = records
        .iter()
        .filter(|r| r.attempt.started_unix >= session.started_unix)
        .collect();
    if mine.is_empty() {
        return;
    }
    let start = mine
        .iter()
        .map(|r| r.attempt.started_unix)
        .fold(f64::MAX, f64::min);
    let end = mine
        .iter()
        .map(|r| r.ended_unix.unwrap_or(r.attempt.started_unix))
        .fold(f64::MIN, f64::max);
    session.wall_s = Some((end - start).max(0.0));
    session.jobs = max_overlap(&mine);
}

fn max_overlap(records: &[&AttemptRecord]) -> usize {
    let mut events: Vec<(f64, i32)> = Vec::new();
    for r in records {
        events.push((r.attempt.started_unix, 1));
        events.push((r.ended_unix.unwrap_or(r.attempt.started_unix), -1));
    }
    // Ends before starts at the same instant.
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut now, mut most) = (0i32, 0i32);
    for (_, step) in events {
        now += step;
        most = most.max(now);
    }
    most as usize
}

/// The CPU models that finished cells ran on (every attempt counts: a
/// resumed cell may span two machines).
fn cpu_models(study: &Study) -> BTreeSet<String> {
    study
        .cells
        .iter()
        .filter(|c| c.status == CellStatus::Finished)
        .flat_map(|c| &c.attempts)
        .filter_map(|a| a.cpu_model.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::study::{Attempt, Grid, PluginRecord};

    fn record(cell: &str, start: f64, end: Option<f64>, outcome: AttemptOutcome) -> AttemptRecord {
        AttemptRecord {
            cell: cell.into(),
            index: 0,
            pid: 7,
            ended_unix: end,
            resumed_from: None,
            scheduler_task: None,
            attempt: Attempt {
                started_unix: start,
                wall_s: end.map(|e| e - start),
                outcome,
                exit: None,
                stderr_tail: String::new(),
                command: vec![],
                host: Some("node".into()),
                cpu_model: Some("cpu".into()),
            },
        }
    }

    fn study() -> Study {
        let plugin = PluginRecord {
            key: "ppo".into(),
            name: "ppo".into(),
            version: "1".into(),
            given_path: "libppo.so".into(),
            path: "/p/libppo.so".into(),
            sha256: "00".into(),
            behaviour_sha256: None,
            earlier_builds_sha256: Vec::new(),
            params: vec![],
        };
        Study::new(
            Grid {
                objectives: vec![plugin],
                sweeps: vec![],
                n_pistons: vec![15],
                seeds: vec![0, 1],
                episodes: Some(5),
                preset: None,
                sets: vec![],
                rows: vec![],
                tables: vec![],
                agents: None,
            },
            None,
        )
    }

    #[test]
    fn records_fold_once_and_a_dead_running_task_counts_as_killed() {
        let mut s = study();
        let records = vec![
            record("ppo-n15-s0", 1.0, None, AttemptOutcome::Running),
            record("ppo-n15-s0", 2.0, Some(3.0), AttemptOutcome::Finished),
            record("ppo-n15-s1", 1.5, None, AttemptOutcome::Running),
            record("not-in-grid", 1.0, Some(2.0), AttemptOutcome::Finished),
        ];
        // The s1 task still holds its claim; the s0 one died.
        let live = |r: &AttemptRecord| r.cell == "ppo-n15-s1";
        assert_eq!(fold(&mut s, &records, live), 2);
        let outcomes: Vec<&str> = s.cells[0]
            .attempts
            .iter()
            .map(|a| a.outcome.as_str())
            .collect();
        assert_eq!(outcomes, ["killed", "finished"]);
        assert_eq!(s.cells[0].attempts[0].host.as_deref(), Some("node"));
        assert!(s.cells[1].attempts.is_empty());
        // Folding again adds nothing; once s1's task is gone it is added.
        assert_eq!(fold(&mut s, &records, live), 0);
        assert_eq!(fold(&mut s, &records, |_| false), 1);
        assert_eq!(s.cells[1].attempts[0].outcome, "killed");
        // Two CPU models among finished cells: collect warns.
        s.cells[1].attempts[0].cpu_model = Some("other cpu".into());
        for c in &mut s.cells {
            c.status = CellStatus::Finished;
        }
        assert_eq!(cpu_models(&s).len(), 2);
    }

    #[test]
    fn overlap_counts_attempts_running_at_once() {
        let a = record("x", 0.0, Some(10.0), AttemptOutcome::Finished);
        let b = record("x", 5.0, Some(12.0), AttemptOutcome::Finished);
        let c = record("x", 10.0, Some(11.0), AttemptOutcome::Finished);
        assert_eq!(max_overlap(&[&a, &b, &c]), 2);
        assert_eq!(max_overlap(&[&a]), 1);
    }
}
