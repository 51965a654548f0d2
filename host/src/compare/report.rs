//! `runs/<study>/report.md`, `report.html` and `report.json`, rebuilt from
//! the stored metrics of the finished cells (never from the trainer's own
//! summary arithmetic).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::Serialize;

use super::analysis::{
    CurveMetric, PistonRuns, PistonStats, REACH_THRESHOLDS, SeedRun, VariantRuns, analyse,
    learning_curves,
};
use super::claims::{ClaimResult, evaluate, paper_claims};
use super::doc::{Block, to_html, to_markdown};
use super::metrics::{RunMetrics, RunSummary, finished_summary, loss_weights, read_metrics};
use super::pack::{PackedCell, read_study_pack};
use super::paper_report;
use super::plots::{window_note, write_curve_figure};
use super::plugin_info::plot_objective_curves;
mod run_folders;
mod view;

use super::session_accounts::{session_accounts, total_wall};
use super::stats::{
    Bootstrap, CONFIDENCE, CURVE_RESAMPLES, Interval, ROLLING_WINDOW, TABLE_RESAMPLES,
};
use super::study::{Cell, CellStatus, Study, format_utc};
use crate::train::config::Preset;
use run_folders::study_of_runs;
pub use view::Scope;
use view::{Source, View, ViewCell};

/// Folder of the report's figures inside the study folder.
pub const FIGURES_DIR: &str = "report";
/// Points per learning curve.
pub const CURVE_POINTS: usize = 200;

/// The files a report consists of.
#[derive(Clone, Debug)]
pub struct ReportFiles {
    pub markdown: PathBuf,
    pub html: PathBuf,
    pub json: PathBuf,
    pub figures: Vec<PathBuf>,
    /// Problems found while reading cells (also listed in the report).
    pub warnings: Vec<String>,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    bootstrap_resamples: usize,
    curve_resamples: usize,
    confidence: f64,
    rolling_window: usize,
    pistons: &'a [PistonStats],
    /// The paper's claims, decided (studies of a grid file with tables).
    #[serde(skip_serializing_if = "Option::is_none")]
    claims: Option<&'a [ClaimResult]>,
}

/// Rebuilds the report of the study in `dir` from its stored metrics: the
/// cells its latest command named (what `host compare` writes).
pub fn build_report(dir: &Path) -> anyhow::Result<ReportFiles> {
    build_study_report(dir, Scope::Requested)
}

/// The report of the study in `dir` showing the cells `scope` picks
/// (`host report STUDY` shows [`Scope::Everything`]).
pub fn build_study_report(dir: &Path, scope: Scope) -> anyhow::Result<ReportFiles> {
    let study = Study::load_existing(dir)?;
    let view = View::of_study(&study, dir, scope);
    let packed: HashMap<String, PackedCell> = read_study_pack(dir)?
        .into_iter()
        .map(|c| (c.id.clone(), c))
        .collect();
    write_report(dir, &view, &packed)
}

/// The report of finished run folders, written to `out`: one row per
/// objective and parameter values (`host report RUN... --out DIR`).
pub fn build_runs_report(runs: &[PathBuf], out: &Path) -> anyhow::Result<ReportFiles> {
    let (study, folders) = study_of_runs(runs)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    if out.join(super::study::STUDY_FILE).is_file() {
        bail!(
            "{} is a study folder: its report would be replaced by one of other runs; \
             choose another --out",
            out.display()
        );
    }
    let view = View::of_runs(&study, &folders, runs.to_vec());
    write_report(out, &view, &HashMap::new())
}

/// Writes `dir/report.{md,html,json}` and `dir/report/` of `view`.
fn write_report(
    dir: &Path,
    view: &View,
    packed: &HashMap<String, PackedCell>,
) -> anyhow::Result<ReportFiles> {
    let study = view.study;
    let mut warnings = Vec::new();
    let runs = collect_runs(view, packed, &mut warnings)?;
    let stats = analyse(&runs, &Bootstrap::tables());

    let fig_dir = dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir)
        .with_context(|| format!("cannot create {}", fig_dir.display()))?;
    let mut figures = Vec::new();
    let mut curve_blocks = Vec::new();
    let any_runs = runs
        .iter()
        .any(|p| p.variants.iter().any(|v| !v.runs.is_empty()));
    if any_runs {
        for metric in CurveMetric::ALL {
            let panels = learning_curves(&runs, metric, CURVE_POINTS, &Bootstrap::curves());
            let stem = fig_dir.join(format!("curves-{}", metric.slug()));
            let (svg, png) = write_curve_figure(&panels, metric, &stem)?;
            figures.extend([svg.clone(), png.clone()]);
            curve_blocks.push(Block::Figure {
                svg: relative(dir, &svg),
                png: Some(relative(dir, &png)),
                caption: format!(
                    "{} against episodes: trailing mean over the last {ROLLING_WINDOW} episodes of each seed, \
                     then the mean over seeds (line) with its {:.0}% bootstrap interval (band). {}",
                    metric.axis(),
                    CONFIDENCE * 100.0,
                    window_note()
                ),
            });
        }
    }

    // A grid file with tables is the paper's study: its tables, figures and claims.
    let mut paper_blocks = Vec::new();
    let mut claims = None;
    if !study.grid.tables.is_empty() {
        paper_blocks.extend(paper_report::tables(&study.grid, &stats));
        if any_runs {
            paper_blocks.extend(paper_report::figures(
                dir,
                &fig_dir,
                &study.grid,
                &runs,
                &mut figures,
            )?);
        }
        let results = evaluate(&stats, &paper_claims(), &Bootstrap::tables());
        paper_blocks.extend(paper_report::claims(&results));
        paper_blocks.extend(paper_report::detectable_differences(&stats));
        claims = Some(results);
    }

    let objective_block = objective_curves(dir, view, &fig_dir, &mut figures, &mut warnings);
    let mut blocks = document(dir, view, &stats, curve_blocks, objective_block, &warnings);
    // After the method, before the per-piston-count sections.
    let at = blocks
        .iter()
        .position(|b| matches!(b, Block::Heading(2, t) if t.ends_with(" pistons")))
        .unwrap_or(blocks.len());
    blocks.splice(at..at, paper_blocks);

    let markdown = dir.join("report.md");
    let html = dir.join("report.html");
    let json = dir.join("report.json");
    std::fs::write(&markdown, to_markdown(&blocks))
        .with_context(|| format!("cannot write {}", markdown.display()))?;
    let read_svg = |rel: &Path| std::fs::read_to_string(dir.join(rel)).ok();
    std::fs::write(
        &html,
        to_html(&title(dir, &view.source), &blocks, &read_svg),
    )
    .with_context(|| format!("cannot write {}", html.display()))?;
    let report_json = ReportJson {
        bootstrap_resamples: TABLE_RESAMPLES,
        curve_resamples: CURVE_RESAMPLES,
        confidence: CONFIDENCE,
        rolling_window: ROLLING_WINDOW,
        pistons: &stats,
        claims: claims.as_deref(),
    };
    std::fs::write(&json, serde_json::to_string_pretty(&report_json)?)
        .with_context(|| format!("cannot write {}", json.display()))?;
    Ok(ReportFiles {
        markdown,
        html,
        json,
        figures,
        warnings,
    })
}

/// The preset the cells ran: the grid's, or the one the trainer falls
/// back to when the study names none (as [`super::study::trainer_config`] does).
pub fn preset_ran(preset: Option<&str>) -> String {
    match preset {
        Some(name) => name.to_string(),
        None => format!("{} (the trainer's default)", Preset::Cpu.name()),
    }
}

fn title(dir: &Path, source: &Source) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "study".into());
    match source {
        Source::Study(_) => format!("cliplab study {name}"),
        Source::RunFolders(_) => format!("cliplab runs {name}"),
    }
}

fn relative(base: &Path, path: &Path) -> PathBuf {
    path.strip_prefix(base)
        .map(Path::to_path_buf)
        .unwrap_or_else(|_| path.to_path_buf())
}

/// The finished cells' metrics grouped by piston count and table row: a
/// cell's run directory where it holds the finished run, else the cell's
/// record in the study's pack (`packed/`, [`super::pack`]), which
/// gives the same rows.
fn collect_runs(
    view: &View,
    packed: &HashMap<String, PackedCell>,
    warnings: &mut Vec<String>,
) -> anyhow::Result<Vec<PistonRuns>> {
    let mut pistons = Vec::new();
    for &n_pistons in &view.n_pistons {
        let mut rows = Vec::new();
        for row in &view.rows {
            let mut runs = Vec::new();
            let cells = view
                .cells
                .iter()
                .filter(|c| c.cell.n_pistons == n_pistons && c.cell.variant() == row.variant);
            for ViewCell { cell, run_dir, .. } in cells {
                let Some((summary, metrics)) = finished_cell(run_dir, cell, packed)? else {
                    continue;
                };
                let trained_with = summary.objective.as_ref().and_then(|o| o.sha256.as_deref());
                if let (Some(sha), Some(plugin)) = (trained_with, row.plugin)
                    && !plugin.is_build(sha)
                {
                    warnings.push(format!(
                        "cell {} was trained with a plugin build (sha256 {}) other than the study's ({})",
                        cell.id,
                        short(sha),
                        short(&plugin.sha256)
                    ));
                }
                match metrics {
                    Ok(metrics) if metrics.episodes.is_empty() => {
                        warnings.push(format!(
                            "cell {}: metrics.jsonl has no episodes; left out",
                            cell.id
                        ));
                    }
                    Ok(metrics) => runs.push(SeedRun {
                        seed: cell.seed,
                        metrics,
                    }),
                    Err(e) => warnings.push(format!("cell {}: {e:#}; left out", cell.id)),
                }
            }
            rows.push(VariantRuns {
                variant: row.variant.clone(),
                runs,
                set_aside: row.set_aside,
            });
        }
        pistons.push(PistonRuns {
            n_pistons,
            variants: rows,
        });
    }
    Ok(pistons)
}

/// A finished cell's summary and metrics (or why they do not read), from
/// its run directory or else the pack; `None` for a cell not finished.
fn finished_cell(
    run_dir: &Path,
    cell: &Cell,
    packed: &HashMap<String, PackedCell>,
) -> anyhow::Result<Option<(RunSummary, anyhow::Result<RunMetrics>)>> {
    if let Some(summary) = finished_summary(run_dir) {
        let weights = std::fs::read_to_string(run_dir.join("config.toml"))
            .ok()
            .and_then(|text| loss_weights(&text));
        let metrics = read_metrics(run_dir).map(|m| RunMetrics {
            loss_weights: weights,
            ..m
        });
        return Ok(Some((summary, metrics)));
    }
    match packed.get(&cell.id) {
        Some(p) => Ok(Some((p.summary()?, Ok(p.metrics())))),
        None => Ok(None),
    }
}

fn objective_curves(
    dir: &Path,
    view: &View,
    fig_dir: &Path,
    figures: &mut Vec<PathBuf>,
    warnings: &mut Vec<String>,
) -> Block {
    let stem = fig_dir.join("objectives");
    let curves: Vec<_> = view
        .rows
        .iter()
        .filter_map(|r| Some((r.plugin?, r.variant.params.clone())))
        .collect();
    match plot_objective_curves(&curves, &stem) {
        Ok(()) => {
            let svg = stem.with_extension("svg");
            let png = stem.with_extension("png");
            figures.extend([svg.clone(), png.clone(), stem.with_extension("csv")]);
            Block::Figure {
                svg: relative(dir, &svg),
                png: Some(relative(dir, &png)),
                caption: "Objective curves L(r) for A = +1 and A = -1 of every objective and parameter set in the study."
                    .into(),
            }
        }
        Err(e) => {
            warnings.push(format!("objective curves not drawn: {e:#}"));
            Block::Paragraph(format!("The objective curves could not be drawn: {e:#}."))
        }
    }
}

fn short(sha: &str) -> &str {
    &sha[..sha.len().min(16)]
}

/// `12.3 [10.1, 14.0]` with `digits` decimals.
pub fn fmt_interval(i: &Interval, digits: usize) -> String {
    format!(
        "{:.d$} [{:.d$}, {:.d$}]",
        i.estimate,
        i.lo,
        i.hi,
        d = digits
    )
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

/// Decimals of the length, return and success columns (as the paper prints them).
pub const DIGITS: (usize, usize, usize) = (1, 2, 3);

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
fn study_section(view: &View, scope: Scope) -> Vec<Block> {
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
        format!(
            "grid: {} objectives x parameter values = {} rows, piston counts {:?}, seeds {:?}, episodes {}, preset {}{}",
            grid.objectives.len(),
            grid.variants().len(),
            grid.n_pistons,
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
        ),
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
fn runs_section(view: &View, given: &[PathBuf]) -> Vec<Block> {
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

fn document(
    dir: &Path,
    view: &View,
    stats: &[PistonStats],
    curve_blocks: Vec<Block>,
    objective_block: Block,
    warnings: &[String],
) -> Vec<Block> {
    let mut b = vec![Block::Heading(1, title(dir, &view.source))];
    let study = view.study;
    let grid = &study.grid;
    match &view.source {
        Source::Study(scope) => b.extend(study_section(view, *scope)),
        Source::RunFolders(given) => b.extend(runs_section(view, given)),
    }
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

    b.push(Block::Heading(2, "Method".into()));
    b.push(Block::Bullets(vec![
        format!(
            "Every number is computed from the cells' metrics.jsonl. \"Last {ROLLING_WINDOW}\" means the last min({ROLLING_WINDOW}, episodes) episodes of a run; \"whole run\" means all its episodes. Averages are per seed first, then over seeds."
        ),
        format!(
            "Intervals: {:.0}% percentile bootstrap over seeds, {TABLE_RESAMPLES} resamples (curves: {CURVE_RESAMPLES} per point), fixed RNG seed, so a rebuilt report gives the same numbers. With few seeds these intervals are narrow for the wrong reason: read them with the seed count.",
            CONFIDENCE * 100.0
        ),
        format!(
            "Episodes to a success rate: the first episode at which the success rate over the last {ROLLING_WINDOW} episodes (full windows only) reaches the threshold; the mean is over the seeds that reached it."
        ),
        format!(
            "Success AUC: the mean over all episodes of the trailing {ROLLING_WINDOW}-episode success rate (the plotted success curve), so 1 is success from the first episode on."
        ),
        "Probability of improvement P(A > B) = P(X > Y) + 0.5 P(X = Y) for X a random seed of A and Y a random seed of B; its interval resamples each objective's seeds independently. A difference is called distinguishable from seed noise when that interval excludes 0.5 and an exact two-sided permutation test of the same statistic gives p < 0.05 (the permutation test keeps two or three seeds from looking decisive).".into(),
    ]));

    for p in stats {
        b.push(Block::Heading(2, format!("{} pistons", p.n_pistons)));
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
                            None => row.extend([
                                "no finished runs".into(),
                                String::new(),
                                String::new(),
                            ]),
                        }
                        row
                    })
                    .collect(),
            });
        }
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
    }

    b.push(Block::Heading(2, "Learning curves".into()));
    if curve_blocks.is_empty() {
        b.push(Block::Paragraph("No finished runs yet.".into()));
    }
    b.extend(curve_blocks);
    b.push(Block::Heading(2, "Objective curves".into()));
    b.push(objective_block);

    b.push(Block::Heading(2, "Per-seed results".into()));
    b.push(Block::Table {
        header: [
            "pistons",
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
        .filter(|(_, a)| a.outcome == "crashed" || a.outcome == "interrupted")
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
