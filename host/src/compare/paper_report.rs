//! The report's sections for a grid file with tables (the paper's study,
//! docs/studies/paper.toml): per table and piston count the paper's numbers
//! beside ours, the figures the paper draws for those rows, and the verdict
//! on each of the paper's claims.

use std::path::{Path, PathBuf};

use super::analysis::{AveragesCi, CurveMetric, PistonRuns, PistonStats, learning_curves};
use super::claims::{ClaimResult, Verdict};
use super::doc::Block;
use super::plots::{window_note, write_curve_figure};
use super::report_format::{CURVE_POINTS, DIGITS, fmt_interval};
use super::stats::{Bootstrap, CONFIDENCE, ROLLING_WINDOW};
use super::study::{Grid, TableSpec};

/// What the paper's figure for a curve shows, for the caption.
pub fn paper_counterpart(metric: CurveMetric, table: Option<usize>) -> String {
    let table_fig = match table {
        Some(0) => "Fig. 6 (the five systems of Tables 2-3)",
        Some(1) => "Fig. 8 (the hybrids of Tables 4-5)",
        Some(_) => "Figs. 9-10 (the clip ranges of Tables 6-7)",
        None => "Figs. 6, 8, 9 and 10",
    };
    match metric {
        CurveMetric::ClipFraction => "Paper counterpart: Fig. 5, the proportion of likelihood ratios outside the clipping range per update (one run per system); the paper reads ALR's as settling at a stable non-zero value and MAPPO's and MP-MAPPO's as going to zero.".into(),
        CurveMetric::ActiveClipFraction => "Paper counterpart: Fig. 5 read as the share of samples whose L the clipping branch sets (for PPO the ratio is outside the range on the side that clips); the paper does not say which of the two it plots.".into(),
        CurveMetric::PolicyObjective | CurveMetric::ValueLoss | CurveMetric::TotalLoss => "Paper counterpart: Fig. 7, policy, value and total loss per update of one run per system. Total = -mean(L) + c1 value loss - c2 entropy, the trainer's loss with its policy term's value written as -mean(L) (the trainer injects a term with that gradient).".into(),
        CurveMetric::Entropy => "No paper counterpart (the paper plots no entropy): how close the entropy bonus c2 H keeps the policy to uniform, which for Pistonball's three discrete actions is ln 3 = 1.099 nats.".into(),
        CurveMetric::Length | CurveMetric::Return | CurveMetric::Success => format!(
            "Paper counterpart: {table_fig}, average episode length, return and success against episodes of one run per system, without bands."
        ),
    }
}

/// Runs of the rows of `table` only, in the table's order.
fn table_runs(runs: &[PistonRuns], table: &TableSpec) -> Vec<PistonRuns> {
    runs.iter()
        .map(|p| PistonRuns {
            n_pistons: p.n_pistons,
            agents: p.agents.clone(),
            variants: table
                .rows
                .iter()
                .filter_map(|name| p.variants.iter().find(|v| &v.variant.slug() == name))
                .cloned()
                .collect(),
        })
        .collect()
}

/// The figures of a study with tables: per table its length, return and
/// success curves; for all rows the clip fractions and the losses.
pub fn figures(
    dir: &Path,
    fig_dir: &Path,
    grid: &Grid,
    runs: &[PistonRuns],
    files: &mut Vec<PathBuf>,
) -> anyhow::Result<Vec<Block>> {
    let boot = Bootstrap::curves();
    let mut blocks = Vec::new();
    let mut draw = |panels: Vec<super::analysis::CurvePanel>,
                    metric: CurveMetric,
                    stem: PathBuf,
                    caption: String|
     -> anyhow::Result<()> {
        if panels
            .iter()
            .all(|p| p.curves.iter().all(|c| c.points.is_empty()))
        {
            return Ok(());
        }
        let (svg, png) = write_curve_figure(&panels, metric, &stem)?;
        files.extend([svg.clone(), png.clone()]);
        blocks.push(Block::Figure {
            svg: relative(dir, &svg),
            png: Some(relative(dir, &png)),
            caption,
        });
        Ok(())
    };
    let band = format!(
        "Trailing mean over {ROLLING_WINDOW} episodes per seed, then the mean over seeds with its {:.0}% bootstrap band. {}",
        CONFIDENCE * 100.0,
        window_note()
    );
    for (i, table) in grid.tables.iter().enumerate() {
        let subset = table_runs(runs, table);
        for metric in [
            CurveMetric::Length,
            CurveMetric::Return,
            CurveMetric::Success,
        ] {
            let panels = learning_curves(&subset, metric, CURVE_POINTS, &boot);
            let stem = fig_dir.join(format!("table{}-{}", i + 1, metric.slug()));
            let caption = format!(
                "{}: {} against episodes. {band} {}",
                table.title,
                metric.axis(),
                paper_counterpart(metric, Some(i))
            );
            draw(panels, metric, stem, caption)?;
        }
    }
    let per_update = [CurveMetric::ClipFraction]
        .into_iter()
        .chain(CurveMetric::UPDATES);
    for metric in per_update {
        let panels = learning_curves(runs, metric, CURVE_POINTS, &boot);
        let stem = fig_dir.join(format!("paper-{}", metric.slug()));
        let caption = format!(
            "{} of the update before each episode, every row. {band} {}",
            metric.axis(),
            paper_counterpart(metric, None)
        );
        draw(panels, metric, stem, caption)?;
    }
    Ok(blocks)
}

fn relative(base: &Path, path: &Path) -> PathBuf {
    path.strip_prefix(base)
        .map(Path::to_path_buf)
        .unwrap_or_else(|_| path.to_path_buf())
}

fn triple(a: Option<&AveragesCi>) -> [String; 3] {
    match a {
        Some(a) => [
            fmt_interval(&a.length, DIGITS.0),
            fmt_interval(&a.ret, DIGITS.1),
            fmt_interval(&a.success, DIGITS.2),
        ],
        None => ["-".into(), "-".into(), "-".into()],
    }
}

/// Per table and piston count: the paper's single run beside our whole-run
/// and last-100 means with their intervals.
pub fn tables(grid: &Grid, stats: &[PistonStats]) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(2, "The paper's tables beside ours".into()),
        Block::Paragraph(format!(
            "Paper: one run per cell (docs/spec/paper-results.md). Ours: mean [{:.0}% CI] over seeds, the whole run and the last {ROLLING_WINDOW} episodes. The paper's \"after 5000 episodes\" most likely means the whole-run average: its columns are named average episode length, average return and success rate, and it names no window of last episodes; the last-{ROLLING_WINDOW} columns give the other reading. The claims below are decided on the whole-run numbers.",
            CONFIDENCE * 100.0
        )),
    ];
    for table in &grid.tables {
        b.push(Block::Heading(3, table.title.clone()));
        if !table.note.is_empty() {
            b.push(Block::Paragraph(table.note.clone()));
        }
        for p in stats {
            let mut rows = Vec::new();
            for name in &table.rows {
                let Some(spec) = grid.row(name) else { continue };
                let ours = p.rows.iter().find(|r| &r.variant.slug() == name);
                let paper = spec
                    .paper
                    .iter()
                    .find(|n| n.n_pistons == p.n_pistons)
                    .map_or_else(
                        || "-".to_string(),
                        |n| format!("{} / {} / {}", n.length, n.ret, n.success),
                    );
                let mut row = vec![
                    spec.label.clone(),
                    paper,
                    ours.map_or(0, |r| r.seeds.len()).to_string(),
                ];
                row.extend(triple(ours.and_then(|r| r.whole.as_ref())));
                row.extend(triple(ours.and_then(|r| r.last.as_ref())));
                rows.push(row);
            }
            b.push(Block::Paragraph(format!("{} pistons:", p.n_pistons)));
            b.push(Block::Table {
                header: [
                    "row",
                    "paper: length / return / success",
                    "seeds",
                    "whole run: length",
                    "return",
                    "success",
                    "last 100: length",
                    "return",
                    "success",
                ]
                .map(String::from)
                .to_vec(),
                rows,
            });
        }
    }
    b
}

/// The claims section.
pub fn claims(results: &[ClaimResult]) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(2, "The paper's claims".into()),
        Block::Paragraph(
            "Each claim is decided by pairwise comparisons of per-seed numbers: P(A > B) with its 95% bootstrap interval and the exact permutation p, adjusted by Holm's step-down method over the claim's comparisons (a claim of m comparisons is not decided at m chances of a false one). A comparison supports \"A > B\" only when the interval lies above 0.5 and the adjusted p < 0.05, contradicts it only when the interval lies below 0.5 and the adjusted p < 0.05; otherwise it is not distinguishable from seed noise. \"On par\" can be contradicted by a clear difference but never shown by this test. A claim is contradicted if any comparison is, supported if all are, and absent if the study lacks its rows.".into(),
        ),
    ];
    for r in results {
        b.push(Block::Paragraph(format!(
            "{} Verdict: {}.",
            r.text,
            r.verdict.text()
        )));
        let lines: Vec<String> = r
            .comparisons
            .iter()
            .map(|c| {
                let mark = match c.verdict {
                    Verdict::Supported => "supports",
                    Verdict::Contradicted => "contradicts",
                    Verdict::NotDistinguishable => "undecided",
                    Verdict::Absent => "absent",
                };
                format!("[{mark}] {}", c.describe())
            })
            .collect();
        b.push(Block::Bullets(lines));
    }
    b
}

/// The pooled seed SD of the rows' whole-run success and the fewest seeds a
/// row has, at one piston count; `None` without two rows of two seeds.
pub fn seed_spread(stats: &PistonStats) -> Option<(f64, usize)> {
    let variances: Vec<(f64, usize)> = stats
        .rows
        .iter()
        .filter(|r| r.seeds.len() >= 2)
        .map(|r| {
            let xs: Vec<f64> = r.seeds.iter().map(|s| s.whole.success).collect();
            let n = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / n;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
            (var, xs.len())
        })
        .collect();
    if variances.len() < 2 {
        return None;
    }
    let pooled = variances.iter().map(|(v, _)| v).sum::<f64>() / variances.len() as f64;
    let fewest = variances.iter().map(|&(_, n)| n).min()?;
    Some((pooled.sqrt(), fewest))
}

/// What the design can detect: per piston count, the whole-run success
/// difference between two rows that the claims' test finds with 80 %
/// power at the seed spread the study measured (normal seed noise).
pub fn detectable_differences(stats: &[PistonStats]) -> Vec<Block> {
    let mut lines = Vec::new();
    for s in stats {
        let Some((sd, n)) = seed_spread(s) else {
            continue;
        };
        let line = match super::power::detectable_shift(n, n, super::analysis::ALPHA, 0.8) {
            Some(shift) => format!(
                "{} pistons: {n} seeds per row, pooled seed SD of the whole-run success {sd:.3}: \
                 a difference of {:.3} between two rows is found with 80% power ({shift:.2} SD)",
                s.n_pistons,
                shift * sd
            ),
            None => format!(
                "{} pistons: {n} seeds per row cannot reach p < 0.05, so no difference is detectable",
                s.n_pistons
            ),
        };
        lines.push(line);
    }
    if lines.is_empty() {
        return Vec::new();
    }
    vec![
        Block::Paragraph(
            "What the design detects: the smallest whole-run success difference the permutation test at p < 0.05 finds in 80% of studies like this one, with seed noise normal at the rows' pooled seed SD (compare::power; before Holm's adjustment, which asks for more).".into(),
        ),
        Block::Bullets(lines),
    ]
}
