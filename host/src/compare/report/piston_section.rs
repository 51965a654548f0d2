//! The report's section for one piston count: the results tables (last
//! window and whole run), the learning-speed table and the probabilities of
//! improvement between the rows.

use crate::compare::analysis::{PistonStats, REACH_THRESHOLDS};
use crate::compare::doc::Block;
use crate::compare::report_format::{DIGITS, fmt_interval};
use crate::compare::stats::{CONFIDENCE, ROLLING_WINDOW};

/// `## N pistons` and everything measured at that piston count.
pub(super) fn piston_section(p: &PistonStats) -> Vec<Block> {
    let mut b = vec![Block::Heading(2, format!("{} {}", p.n_pistons, p.agents))];
    b.extend(results_tables(p));
    b.extend(learning_speed(p));
    b.extend(improvement_tables(p));
    b
}

/// Average episode length, return and success rate per row, over the last
/// window and over the whole run.
fn results_tables(p: &PistonStats) -> Vec<Block> {
    let mut b = Vec::new();
    for (name, pick) in [
        (format!("Last {ROLLING_WINDOW} episodes"), true),
        ("Whole run".to_string(), false),
    ] {
        b.push(Block::Heading(
            3,
            format!("{name} (mean [{:.0}% CI] over seeds)", CONFIDENCE * 100.0),
        ));
        b.push(Block::Table {
            header: [
                "objective",
                "seeds",
                "average episode length",
                "average episode return",
                "success rate",
            ]
            .map(String::from)
            .to_vec(),
            rows: p
                .rows
                .iter()
                .map(|r| {
                    let a = if pick { r.last } else { r.whole };
                    let mut row = vec![r.label.clone(), r.seeds.len().to_string()];
                    match a {
                        Some(a) => row.extend([
                            fmt_interval(&a.length, DIGITS.0),
                            fmt_interval(&a.ret, DIGITS.1),
                            fmt_interval(&a.success, DIGITS.2),
                        ]),
                        None => {
                            row.extend(["no finished runs".into(), String::new(), String::new()])
                        }
                    }
                    row
                })
                .collect(),
        });
    }
    b
}

/// Episodes to each success threshold and the success AUC per row, with the
/// note on the first full window where it matters.
fn learning_speed(p: &PistonStats) -> Vec<Block> {
    let mut b = Vec::new();
    b.push(Block::Heading(3, "Learning speed".into()));
    let mut header = vec!["objective".to_string()];
    for t in REACH_THRESHOLDS {
        header.push(format!("episodes to success {t}"));
        header.push(format!("seeds reaching {t}"));
    }
    header.push("success AUC".into());
    b.push(Block::Table {
        header,
        rows: p
            .rows
            .iter()
            .map(|r| {
                let mut row = vec![r.label.clone()];
                for reach in &r.reach {
                    row.push(
                        reach
                            .episodes
                            .as_ref()
                            .map(|i| fmt_interval(i, 0))
                            .unwrap_or_else(|| "-".into()),
                    );
                    row.push(format!("{}/{}", reach.reached, reach.of));
                }
                row.push(
                    r.auc
                        .as_ref()
                        .map(|i| fmt_interval(i, 3))
                        .unwrap_or_else(|| "-".into()),
                );
                row
            })
            .collect(),
    });
    // Full windows only: a threshold met within the first window shows as that window's end.
    let floor = p
        .rows
        .iter()
        .flat_map(|r| &r.seeds)
        .find(|s| s.reach.contains(&Some(s.last_window)))
        .map(|s| s.last_window);
    if let Some(floor) = floor {
        b.push(Block::Paragraph(format!(
            "Episode {floor} is the end of the first full window, the earliest a threshold can be seen: \
             a value of {floor} means the threshold was met by then, possibly earlier."
        )));
    }
    b
}

/// One table of pairwise probabilities of improvement per metric.
fn improvement_tables(p: &PistonStats) -> Vec<Block> {
    let mut b = Vec::new();
    for table in &p.pair_tables {
        b.push(Block::Heading(
            3,
            format!("Probability of improvement: {}", table.metric.description()),
        ));
        b.push(Block::Paragraph(table.verdict.clone()));
        if !table.pairs.is_empty() {
            b.push(Block::Table {
                header: [
                    "A",
                    "B",
                    "P(A > B) [95% CI]",
                    "permutation p",
                    "distinguishable",
                ]
                .map(String::from)
                .to_vec(),
                rows: table
                    .pairs
                    .iter()
                    .map(|c| {
                        vec![
                            c.a.clone(),
                            c.b.clone(),
                            fmt_interval(&c.poi, 2),
                            format!("{:.3}", c.p_value),
                            if c.distinguishable { "yes" } else { "no" }.into(),
                        ]
                    })
                    .collect(),
            });
        }
    }
    b
}
