//! The report's closing tables: every seed's numbers, then every cell's
//! status and attempts with the crashes and interruptions.

use super::view::{View, ViewCell};
use crate::compare::analysis::PistonStats;
use crate::compare::doc::Block;
use crate::compare::report_format::DIGITS;
use crate::compare::study::{AttemptOutcome, format_utc};

/// `## Per-seed results`: one row per finished cell.
pub(super) fn per_seed_results(stats: &[PistonStats]) -> Vec<Block> {
    let mut b = Vec::new();
    b.push(Block::Heading(2, "Per-seed results".into()));
    let agents = stats.first().map_or("pistons", |p| p.agents.as_str());
    b.push(Block::Table {
        header: [
            agents,
            "objective",
            "seed",
            "episodes",
            "last-window length",
            "last-window return",
            "last-window success",
            "whole-run success",
            "success AUC",
            "last-window clip fraction",
            "last-window entropy",
        ]
        .map(String::from)
        .to_vec(),
        rows: stats
            .iter()
            .flat_map(|p| {
                p.rows.iter().flat_map(move |r| {
                    r.seeds.iter().map(move |s| {
                        vec![
                            p.n_pistons.to_string(),
                            r.label.clone(),
                            s.seed.to_string(),
                            s.episodes.to_string(),
                            format!("{:.1$}", s.last.length, DIGITS.0),
                            format!("{:.1$}", s.last.ret, DIGITS.1),
                            format!("{:.1$}", s.last.success, DIGITS.2),
                            format!("{:.1$}", s.whole.success, DIGITS.2),
                            format!("{:.3}", s.auc),
                            optional(s.late_clip_fraction, 3),
                            optional(s.late_entropy, 3),
                        ]
                    })
                })
            })
            .collect(),
    });
    b
}

/// `## Cells`: status, attempts and last exit of each cell, then the
/// attempts that crashed or were interrupted.
pub(super) fn cells_section(view: &View) -> Vec<Block> {
    let mut b = Vec::new();
    b.push(Block::Heading(2, "Cells".into()));
    b.push(Block::Table {
        header: [
            "cell",
            "status",
            "attempts",
            "last exit",
            "training wall time (s)",
        ]
        .map(String::from)
        .to_vec(),
        rows: view
            .cells
            .iter()
            .map(
                |ViewCell {
                     cell: c, set_aside, ..
                 }| {
                    let last = c.attempts.last();
                    let status = format!("{:?}", c.status).to_lowercase();
                    vec![
                        c.id.clone(),
                        if *set_aside {
                            format!("{status} (set aside)")
                        } else {
                            status
                        },
                        c.attempts.len().to_string(),
                        last.and_then(|a| a.exit.clone()).unwrap_or_default(),
                        last.and_then(|a| a.wall_s)
                            .map(|w| format!("{w:.1}"))
                            .unwrap_or_default(),
                    ]
                },
            )
            .collect(),
    });
    let crashes: Vec<String> = view
        .cells
        .iter()
        .flat_map(|c| c.cell.attempts.iter().map(move |a| (c.cell, a)))
        .filter(|(_, a)| {
            matches!(
                a.outcome,
                AttemptOutcome::Crashed | AttemptOutcome::Interrupted
            )
        })
        .map(|(c, a)| {
            let tail = a.stderr_tail.lines().last().unwrap_or("(no stderr)");
            format!(
                "{} {} at {} ({}): {tail}",
                c.id,
                a.outcome,
                format_utc(a.started_unix),
                a.exit.clone().unwrap_or_default()
            )
        })
        .collect();
    if !crashes.is_empty() {
        b.push(Block::Heading(
            3,
            "Crashes and interruptions (full stderr tails in study.json, logs in logs/)".into(),
        ));
        b.push(Block::Bullets(crashes));
    }
    b
}

/// A number that old runs may lack, as "-" then.
fn optional(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}
