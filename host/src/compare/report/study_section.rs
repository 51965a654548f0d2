//! The report's opening: the study's command, versions, grid, cell counts
//! and sessions (or, for a report of run folders, the folders and how they
//! were grouped), then the objectives table and any warnings.

use std::path::PathBuf;

use super::view::{Scope, View};
use super::{preset_ran, short};
use crate::compare::doc::Block;
use crate::compare::session_accounts::{session_accounts, total_wall};
use crate::compare::study::{CellStatus, Grid, format_utc};

/// Which cells the report shows, when that is not simply every cell the
/// latest command named.
fn scope_fact(view: &View, scope: Scope) -> Option<String> {
    match scope {
        Scope::Requested if view.hidden > 0 => Some(format!(
            "shown: the cells the latest command named; {} cells of earlier commands are set \
             aside (kept in cells/ and study.json, not in this report): `host report` of this \
             folder shows them too",
            view.hidden
        )),
        Scope::Everything if view.set_aside_count() > 0 => Some(format!(
            "shown: every cell of the study, {} of them set aside by the latest command (which did \
             not name them), marked \"set aside\" in the Cells table, as are the rows made only of them",
            view.set_aside_count()
        )),
        _ => None,
    }
}

/// The study's command, versions, grid, cell counts and sessions.
pub(super) fn study_section(view: &View, scope: Scope) -> Vec<Block> {
    let study = view.study;
    let grid = &study.grid;
    let count = |status: CellStatus| {
        view.cells
            .iter()
            .filter(|c| c.cell.status == status)
            .count()
    };
    let (finished, crashed) = (count(CellStatus::Finished), count(CellStatus::Crashed));
    let cell_wall: f64 = view
        .cells
        .iter()
        .flat_map(|c| &c.cell.attempts)
        .filter_map(|a| a.wall_s)
        .sum();

    let accounts = session_accounts(study);
    let (total_wall_s, stopped_sessions) = total_wall(&accounts);

    let mut b = vec![Block::Heading(2, "Study".into())];
    if let Some(last) = study.sessions.last() {
        b.push(Block::Paragraph(format!(
            "Command (latest run, from {}):",
            last.cwd
        )));
        b.push(Block::Code(command_line(&last.command)));
    }
    let mut facts = vec![
        format!(
            "cliplab {}{}",
            study.cliplab_version,
            study
                .git_commit
                .as_ref()
                .map(|c| format!(", git commit {c}"))
                .unwrap_or_default()
        ),
        format!("created {}", format_utc(study.created_unix)),
        grid_fact(grid),
        format!(
            "cells: {finished} finished, {crashed} crashed, {} not run, of {}",
            view.cells.len() - finished - crashed,
            view.cells.len()
        ),
        format!(
            "wall time: {}{:.0} s over {} session(s) of `host compare`{}; {:.0} s of training summed over cell attempts",
            if stopped_sessions > 0 {
                "at least "
            } else {
                ""
            },
            total_wall_s,
            study.sessions.len(),
            if stopped_sessions > 0 {
                format!(
                    " ({stopped_sessions} stopped before they recorded their end, each counted to its last ended cell)"
                )
            } else {
                String::new()
            },
            cell_wall
        ),
    ];
    for (s, account) in study.sessions.iter().zip(&accounts) {
        facts.push(format!(
            "session {}: {} jobs, {} cells ended, {}{}",
            format_utc(s.started_unix),
            s.jobs,
            account.cells_ended,
            if account.stopped {
                format!("stopped after at least {:.0} s", account.wall_s)
            } else {
                format!("{:.0} s", account.wall_s)
            },
            s.host_sha256
                .as_deref()
                .map(|h| format!(", host binary sha256 {}", short(h)))
                .unwrap_or_default()
        ));
    }
    facts.extend(scope_fact(view, scope));
    b.push(Block::Bullets(facts));
    b
}

/// The run folders a report of runs shows, and how they were grouped.
pub(super) fn runs_section(view: &View, given: &[PathBuf]) -> Vec<Block> {
    vec![
        Block::Heading(2, "Runs".into()),
        Block::Paragraph(format!(
            "{} run folders of `host train`, one row per objective and parameter values \
             (other settings are not compared: check their config.toml).",
            given.len()
        )),
        Block::Table {
            header: ["run folder", "row", "pistons", "seed"]
                .map(String::from)
                .to_vec(),
            rows: view
                .cells
                .iter()
                .map(|c| {
                    vec![
                        c.run_dir.display().to_string(),
                        c.cell.variant().label(),
                        c.cell.n_pistons.to_string(),
                        c.cell.seed.to_string(),
                    ]
                })
                .collect(),
        },
    ]
}

/// The objectives the study compares (name, version, file, build, default
/// parameters), then the problems found while reading its cells.
pub(super) fn objectives_and_warnings(grid: &Grid, warnings: &[String]) -> Vec<Block> {
    let mut b = Vec::new();
    b.push(Block::Table {
        header: [
            "objective",
            "plugin name",
            "version",
            "file",
            "sha256 (first 16)",
            "parameters (defaults)",
        ]
        .map(String::from)
        .to_vec(),
        rows: grid
            .objectives
            .iter()
            .map(|p| {
                vec![
                    p.key.clone(),
                    p.name.clone(),
                    p.version.clone(),
                    p.given_path.clone(),
                    short(&p.sha256).to_string(),
                    p.params
                        .iter()
                        .map(|q| format!("{}={}", q.name, q.default))
                        .collect::<Vec<_>>()
                        .join(", "),
                ]
            })
            .collect(),
    });
    if !warnings.is_empty() {
        b.push(Block::Heading(3, "Warnings".into()));
        b.push(Block::Bullets(warnings.to_vec()));
    }
    b
}

/// Shell-quotes one argument where needed, so a printed command can be pasted.
pub fn shell_quote(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', "'\\''"))
    }
}

fn command_line(args: &[String]) -> String {
    args.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The grid in one line: rows, agent counts (and the setting they go to),
/// seeds, episodes, preset and the shared overrides.
fn grid_fact(grid: &Grid) -> String {
    format!(
        "grid: {} objectives x parameter values = {} rows, {} counts {:?}{}, seeds {:?}, episodes {}, preset {}{}",
        grid.objectives.len(),
        grid.variants().len(),
        grid.agents_noun().trim_end_matches('s'),
        grid.n_pistons,
        grid.agents
            .as_ref()
            .map(|a| format!(" (set as {})", a.key))
            .unwrap_or_default(),
        grid.seeds,
        grid.episodes
            .map(|e| e.to_string())
            .unwrap_or_else(|| "trainer default".into()),
        preset_ran(grid.preset.as_deref()),
        if grid.sets.is_empty() {
            String::new()
        } else {
            format!(", overrides {}", grid.sets.join(" "))
        }
    )
}
