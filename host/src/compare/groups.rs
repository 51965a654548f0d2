//! `host compare --group-seeds N`: which unfinished cells train together.
//!
//! Cells that differ only in their seed (one objective, parameter values,
//! row and piston count) train as one `host train --seeds` process of at
//! most N seeds, each seed in its own cell folder. Seeds of a group move in
//! lock step (one batched update per minibatch for all), so a group only
//! holds seeds at the same point: all fresh, or all resuming checkpoints of
//! the same update. Configurations the group trainer refuses (the CNN,
//! MP-MAPPO with `mp.update = picked`: [`crate::train::group::check_config`]) train one seed per
//! process, as every cell does with N = 1.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::study::{Cell, Grid, Study, trainer_config};
use crate::train::config::TrainConfig;
use crate::train::group::check_config;
use crate::train::group::cli::SEED_PLACEHOLDER;

/// One training process of a study session.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Job {
    /// A cell trained alone (`host train`): it continues its checkpoint
    /// (`resume`), else starts afresh.
    Single { cell: usize, resume: bool },
    /// Cells of one configuration trained as a seed group (`host train --seeds`).
    Group {
        /// Indices into the study's cells, in seed order.
        cells: Vec<usize>,
        /// Every cell resumes its checkpoint (all of the same update); else
        /// every cell starts afresh.
        resume: bool,
    },
}

impl Job {
    pub fn cells(&self) -> Vec<usize> {
        match self {
            Job::Single { cell, .. } => vec![*cell],
            Job::Group { cells, .. } => cells.clone(),
        }
    }

    /// Whether the job continues its cells' checkpoints.
    pub fn resumes(&self) -> bool {
        match self {
            Job::Single { resume, .. } | Job::Group { resume, .. } => *resume,
        }
    }
}

/// The session's jobs, and why some cells could not be grouped.
#[derive(Debug, Default)]
pub struct JobPlan {
    pub jobs: Vec<Job>,
    /// (reason, number of cells) of the configurations trained one seed per process.
    pub ungrouped: Vec<(String, usize)>,
}

/// The jobs that train the cells `queue` (indices into `study.cells`, in
/// the order they should start), at most `group_seeds` seeds per process.
/// Groups start in the order of their first cell, so with seeds outermost
/// in `queue` every configuration's first seeds train before later ones.
pub fn plan_jobs(
    study: &Study,
    dir: &Path,
    queue: &[usize],
    group_seeds: usize,
) -> anyhow::Result<JobPlan> {
    let mut plan = JobPlan::default();
    if group_seeds <= 1 {
        plan.jobs = queue
            .iter()
            .map(|&cell| Job::Single {
                cell,
                resume: resume_point(&dir.join(study.cells[cell].rel_dir())).is_some(),
            })
            .collect();
        return Ok(plan);
    }
    let mut buckets: Vec<Bucket> = Vec::new();
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for &i in queue {
        let cell = &study.cells[i];
        let groupable = match groupable(&study.grid, cell) {
            Ok(()) => true,
            Err(why) => {
                *reasons.entry(format!("{why:#}")).or_default() += 1;
                false
            }
        };
        let config = group_key(cell);
        let resume_point = resume_point(&dir.join(cell.rel_dir()));
        match buckets
            .iter_mut()
            .find(|b| b.config == config && b.resume_point == resume_point)
        {
            Some(b) => b.cells.push(i),
            None => buckets.push(Bucket {
                config,
                resume_point,
                groupable,
                cells: vec![i],
            }),
        }
    }
    let position = |i: usize| queue.iter().position(|&q| q == i).unwrap_or(usize::MAX);
    // (chunk number within its configuration, first queue position, job):
    // the first N seeds of every configuration, then the next N, ...
    let mut ordered: Vec<(usize, usize, Job)> = Vec::new();
    for mut b in buckets {
        b.cells.sort_by_key(|&i| study.cells[i].seed);
        for (chunk_no, chunk) in b.cells.chunks(group_seeds).enumerate() {
            let first = chunk
                .iter()
                .map(|&i| position(i))
                .min()
                .unwrap_or(usize::MAX);
            if b.groupable {
                let job = Job::Group {
                    cells: chunk.to_vec(),
                    resume: b.resume_point.is_some(),
                };
                ordered.push((chunk_no, first, job));
            } else {
                ordered.extend(chunk.iter().map(|&cell| {
                    let resume = b.resume_point.is_some();
                    (chunk_no, position(cell), Job::Single { cell, resume })
                }));
            }
        }
    }
    ordered.sort_by_key(|(chunk_no, first, _)| (*chunk_no, *first));
    plan.jobs = ordered.into_iter().map(|(_, _, job)| job).collect();
    plan.ungrouped = reasons.into_iter().collect();
    Ok(plan)
}

/// Cells of one configuration at one resume point, in queue order.
struct Bucket {
    config: String,
    resume_point: Option<String>,
    groupable: bool,
    cells: Vec<usize>,
}

/// What a group's cells share: everything but the seed.
fn group_key(cell: &Cell) -> String {
    format!(
        "{}\u{0}{}",
        run_dir_template(cell).display(),
        serde_json::to_string(&cell.settings()).unwrap_or_default()
    )
}

/// The update a cell's run would resume from (its latest checkpoint's
/// folder name), None for a cell that starts afresh.
fn resume_point(run_dir: &Path) -> Option<String> {
    let latest = crate::rundir::checkpoint::latest(run_dir).ok()?;
    crate::rundir::checkpoint::update_name(&latest)
}

/// The cell's run directory with its seed as `{seed}`, relative to the
/// study folder: `cells/alr-n15-s{seed}` for `cells/alr-n15-s3`.
pub fn run_dir_template(cell: &Cell) -> PathBuf {
    let prefix = cell
        .id
        .strip_suffix(&format!("-s{}", cell.seed))
        .unwrap_or(&cell.id);
    super::study::Cell {
        id: format!("{prefix}-s{SEED_PLACEHOLDER}"),
        ..cell.clone()
    }
    .rel_dir()
}

/// Whether the group trainer takes the cell's configuration, and its
/// folder can be named by a `{seed}` template.
fn groupable(grid: &Grid, cell: &Cell) -> anyhow::Result<()> {
    let template = run_dir_template(cell).display().to_string();
    let own = template.replacen(SEED_PLACEHOLDER, &cell.seed.to_string(), 1);
    if template.matches(SEED_PLACEHOLDER).count() != 1 || Path::new(&own) != cell.rel_dir() {
        anyhow::bail!("cell ids that do not end in -s<seed> cannot share a process");
    }
    let config = cell_config(grid, cell)?;
    // Whether a group takes it depends on what the worker announces (its
    // action space), which the plan does not start a worker to learn.
    if config.worker.is_some() {
        anyhow::bail!("cells on a [worker] environment train one per process");
    }
    check_config(&config)
}

/// The training configuration of a cell, as its trainer resolves it.
fn cell_config(grid: &Grid, cell: &Cell) -> anyhow::Result<TrainConfig> {
    let sets: Vec<String> = grid.sets.iter().chain(&cell.sets).cloned().collect();
    trainer_config(
        grid.preset.as_deref(),
        &sets,
        grid.agents_key(),
        cell.n_pistons,
    )
    .with_context(|| format!("the settings of cell {}", cell.id))
}
