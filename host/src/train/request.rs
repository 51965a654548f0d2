//! What a training run is asked to do: its settings, its objective, its
//! run directory, and whether it starts fresh or resumes. Both loops (one
//! run, [`super::trainer`]; a seed group, [`super::group`]) take it, and a
//! [`super::session::Session`] is opened from it.

use std::path::PathBuf;

use super::config::TrainConfig;
use super::objective::ClipObjective;
use crate::rundir::config_file::ObjectiveInfo;

pub struct TrainRequest<'a> {
    pub config: TrainConfig,
    pub objective: &'a dyn ClipObjective,
    pub info: ObjectiveInfo,
    pub run_dir: PathBuf,
    pub quiet: bool,
    /// Continue from the run directory's latest checkpoint.
    pub resume: bool,
    /// Set by the training benchmark (and tests that time a few updates);
    /// None for every real run.
    pub bench: Option<BenchStop>,
}

/// How the training benchmark cuts a run short: it stops after
/// `max_updates` updates instead of at `episodes`, and writes no summary
/// or curves at the end.
#[derive(Clone, Copy, Debug)]
pub struct BenchStop {
    pub max_updates: u64,
}

impl TrainRequest<'_> {
    /// Whether the run writes its summary and curves at the end (not under
    /// the benchmark).
    pub fn finish_files(&self) -> bool {
        self.bench.is_none()
    }

    /// Whether a run that has done `updates` updates has reached the
    /// benchmark's limit.
    pub fn at_update_limit(&self, updates: u64) -> bool {
        self.bench.is_some_and(|b| updates >= b.max_updates)
    }
}
