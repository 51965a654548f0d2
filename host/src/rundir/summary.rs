//! `RUN/summary.json`: written last (atomically), so its presence with
//! `completed = true` means the run finished.

use std::path::Path;

use serde_json::json;

use super::config_file::ObjectiveInfo;
use super::metrics::{EpisodeRow, means, number};
use super::write_atomic;

pub const SUMMARY_JSON: &str = "summary.json";

/// What `summary.json` records.
pub struct Summary<'a> {
    pub objective: &'a ObjectiveInfo,
    pub seed: u64,
    pub n_pistons: usize,
    pub episodes: &'a [EpisodeRow],
    pub env_steps: u64,
    pub wall_time_s: f64,
    /// Workers lost in the whole run: (crashed, timed out).
    pub workers_lost: (u64, u64),
}

/// Writes `dir/summary.json`.
pub fn write(dir: &Path, s: &Summary) -> anyhow::Result<()> {
    let params: serde_json::Map<String, serde_json::Value> = s
        .objective
        .params
        .iter()
        .map(|(n, v)| (n.clone(), number(*v)))
        .collect();
    let last = &s.episodes[s.episodes.len().saturating_sub(100)..];
    let summary = json!({
        "completed": true,
        "objective": {
            "name": s.objective.name,
            "version": s.objective.version,
            "path": s.objective.path,
            "sha256": s.objective.sha256,
            "params": params,
        },
        "seed": s.seed,
        "n_pistons": s.n_pistons,
        "episodes": s.episodes.len(),
        "env_steps": s.env_steps,
        "wall_time_s": s.wall_time_s,
        "worker_crashes": s.workers_lost.0,
        "worker_timeouts": s.workers_lost.1,
        "whole_run": means(s.episodes),
        "last_100": means(last),
    });
    let text = serde_json::to_string_pretty(&summary)?;
    write_atomic(&dir.join(SUMMARY_JSON), text.as_bytes())
}
