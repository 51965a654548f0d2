//! Comparison studies: `host compare` trains the grid objectives x parameter
//! values x piston counts x seeds as independent `host train` processes
//! (with `--group-seeds N`, up to N seeds of one configuration per process;
//! resumable, crashes recorded in `study.json`), and `host report` turns the
//! stored metrics into paper-style tables with bootstrap confidence
//! intervals, probabilities of improvement and learning curves.
//!
//! Layout of a study folder:
//!
//! ```text
//! runs/<study>/study.json        grid, commands, per-cell status and attempts
//! runs/<study>/cells/<cell id>/  one ordinary training run per cell
//! runs/<study>/packed/<cell>.csv.bz2 finished cells packed for committing (`host pack`, pack.rs)
//! runs/<study>/logs/<cell id>.stderr
//! runs/<study>/report.md, report.html (self-contained), report.json
//! runs/<study>/report/           figures (SVG and PNG)
//! runs/<study>/plan.tsv          unfinished cells for a cluster scheduler (--plan)
//! runs/<study>/claims/<cell id>/ the lock a `run-cell` task holds while it trains
//! runs/<study>/attempts/<cell id>/*.json  one record per `run-cell` attempt
//! ```
//!
//! Beyond one machine: `host compare ... --plan` writes `plan.tsv`, any array
//! scheduler runs `host compare run-cell S --index I` for each row on nodes
//! that share the folder, and `host compare collect S` folds their attempt
//! records into `study.json` (its only writer) and builds the report.
//!
//! `docs/study-six-objectives-cpu.md` at the repository root reports the six-objective cpu-preset study.

pub mod analysis;
pub mod cell_claim;
pub mod claims;
pub mod cli;
pub mod cluster_cli;
pub mod collect;
pub mod doc;
pub mod grid_file;
pub mod groups;
pub mod metrics;
pub mod pack;
pub mod pack_cli;
pub mod paper_report;
pub mod plan;
pub mod plots;
pub mod plugin_info;
pub mod power;
pub mod provenance;
pub mod report;
pub mod report_format;
pub mod run_cell;
pub mod runner;
pub mod session_accounts;
pub mod stats;
pub mod study;
