//! `runs/<study>/report.md`, `report.html` and `report.json`, rebuilt from
//! the stored metrics of the finished cells (never from the trainer's own
//! summary arithmetic).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::Serialize;

mod cell_tables;
mod piston_section;
mod run_folders;
mod study_section;
mod view;

use super::analysis::{
    CurveMetric, PistonRuns, PistonStats, SeedRun, VariantRuns, analyse, learning_curves,
};
use super::claims::{ClaimResult, evaluate, paper_claims};
use super::doc::{Block, to_html, to_markdown};
use super::metrics::{RunMetrics, RunSummary, finished_summary, loss_weights, read_metrics};
use super::pack::{PackedCell, read_study_pack};
use super::paper_report;
use super::plots::{window_note, write_curve_figure};
use super::plugin_info::plot_objective_curves;
use super::report_format::CURVE_POINTS;
use super::stats::{Bootstrap, CONFIDENCE, CURVE_RESAMPLES, ROLLING_WINDOW, TABLE_RESAMPLES};
use super::study::{Cell, Study};
use crate::train::config::Preset;
use cell_tables::{cells_section, per_seed_results};
use piston_section::piston_section;
use run_folders::study_of_runs;
use study_section::{objectives_and_warnings, runs_section, study_section};
pub use view::Scope;
use view::{Source, View, ViewCell};

/// Folder of the report's figures inside the study folder.
pub const FIGURES_DIR: &str = "report";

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
    let section_end = format!(" {}", study.grid.agents_noun());
    let at = blocks
        .iter()
        .position(|b| matches!(b, Block::Heading(2, t) if t.ends_with(&section_end)))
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
            agents: view.study.grid.agents_noun().to_string(),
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

/// The report's blocks in order; the paper study's are spliced in after the
/// method by [`write_report`].
fn document(
    dir: &Path,
    view: &View,
    stats: &[PistonStats],
    curve_blocks: Vec<Block>,
    objective_block: Block,
    warnings: &[String],
) -> Vec<Block> {
    let mut b = vec![Block::Heading(1, title(dir, &view.source))];
    match &view.source {
        Source::Study(scope) => b.extend(study_section(view, *scope)),
        Source::RunFolders(given) => b.extend(runs_section(view, given)),
    }
    b.extend(objectives_and_warnings(&view.study.grid, warnings));
    b.extend(method_section());
    for p in stats {
        b.extend(piston_section(p));
    }

    b.push(Block::Heading(2, "Learning curves".into()));
    if curve_blocks.is_empty() {
        b.push(Block::Paragraph("No finished runs yet.".into()));
    }
    b.extend(curve_blocks);
    b.push(Block::Heading(2, "Objective curves".into()));
    b.push(objective_block);

    b.extend(per_seed_results(stats));
    b.extend(cells_section(view));
    b
}

/// `## Method`: how every number of the report is computed.
fn method_section() -> Vec<Block> {
    let mut b = Vec::new();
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
    b
}
