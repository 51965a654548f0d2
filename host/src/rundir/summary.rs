//! `RUN/summary.json`: written last (atomically), so its presence with
//! `completed = true` means the run finished.
//!
//! It also records what it summarises: the number of lines of
//! `metrics.jsonl` and their SHA-256 (`metrics_lines`, `metrics_sha256`). A
//! reader that finds the file differ knows the summary is not about these
//! metrics (a second writer replaced or cut them) and must not call the run
//! finished; see [`check_metrics`].

use std::path::Path;

use anyhow::{Context, bail};
use serde_json::json;

use super::config_file::ObjectiveInfo;
use super::metrics::{EpisodeRow, METRICS_JSONL, means, number};
use super::write_atomic;

pub const SUMMARY_JSON: &str = "summary.json";

/// What `summary.json` records.
pub struct Summary<'a> {
    pub objective: &'a ObjectiveInfo,
    pub seed: u64,
    /// The environment's name as its worker announces it (`pistonball`,
    /// `multiwalker`, ...).
    pub environment: &'a str,
    /// Agents per environment, whatever the environment.
    pub n_agents: usize,
    pub episodes: &'a [EpisodeRow],
    pub env_steps: u64,
    pub wall_time_s: f64,
    /// Workers lost in the whole run: (crashed, timed out).
    pub workers_lost: (u64, u64),
}

/// Episodes the summary's last-window means average at most.
pub const LAST_WINDOW: usize = 100;

/// The episodes of the last window: the last [`LAST_WINDOW`], or the whole
/// run when it is shorter.
pub fn last_window<T>(episodes: &[T]) -> &[T] {
    &episodes[episodes.len().saturating_sub(LAST_WINDOW)..]
}

/// How a printed summary names its last window: `last 100 episodes`, or
/// for a shorter run `last 20 episodes (the whole run)`, so a 20-episode
/// run is not said to average 100.
pub fn last_window_phrase(episodes: usize) -> String {
    let n = episodes.min(LAST_WINDOW);
    if episodes < LAST_WINDOW {
        format!("last {n} episodes (the whole run)")
    } else {
        format!("last {n} episodes")
    }
}

/// Writes `dir/summary.json`.
pub fn write(dir: &Path, s: &Summary) -> anyhow::Result<()> {
    let params: serde_json::Map<String, serde_json::Value> = s
        .objective
        .params
        .iter()
        .map(|(n, v)| (n.clone(), number(*v)))
        .collect();
    let last = last_window(s.episodes);
    let metrics = MetricsDigest::of_run(dir)?;
    // The metrics on disk must be this run's: a file another process
    // replaced (a second trainer on the same directory) holds other episodes,
    // and a summary over it would call a short run complete.
    if metrics.episodes != s.episodes.len() as u64 {
        bail!(
            "{} holds {} episodes but this run trained {}: another process wrote the run \
             directory while it trained; its results cannot be trusted: train it again in a \
             fresh directory (or delete {} and rerun)",
            dir.join(METRICS_JSONL).display(),
            metrics.episodes,
            s.episodes.len(),
            dir.display()
        );
    }
    let mut summary = json!({
        "completed": true,
        "metrics_lines": metrics.lines,
        "metrics_sha256": metrics.sha256,
        "objective": {
            "name": s.objective.name,
            "version": s.objective.version,
            "path": s.objective.path,
            "sha256": s.objective.sha256,
            "params": params,
        },
        "seed": s.seed,
        "environment": s.environment,
        "n_agents": s.n_agents,
        "episodes": s.episodes.len(),
        "env_steps": s.env_steps,
        "wall_time_s": s.wall_time_s,
        "worker_crashes": s.workers_lost.0,
        "worker_timeouts": s.workers_lost.1,
        "whole_run": means(s.episodes),
        // Named for its longest window, as readers know it; how many
        // episodes it averages is beside it (fewer in a short run).
        "last_100": means(last),
        "last_window_episodes": last.len(),
    });
    // Pistonball runs keep the key that readers of earlier runs know.
    if s.environment == env_pistonball::ENV_NAME {
        summary["n_pistons"] = s.n_agents.into();
    }
    let text = serde_json::to_string_pretty(&summary)?;
    write_atomic(&dir.join(SUMMARY_JSON), text.as_bytes())
}

/// What `summary.json` records of `metrics.jsonl`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetricsDigest {
    /// Lines (rows of every type).
    pub lines: u64,
    /// Episode rows.
    pub episodes: u64,
    /// SHA-256 of the file's bytes, lowercase hex.
    pub sha256: String,
}

impl MetricsDigest {
    /// The digest of `dir/metrics.jsonl` (an absent file is an error: a
    /// summary without metrics summarises nothing).
    pub fn of_run(dir: &Path) -> anyhow::Result<MetricsDigest> {
        use sha2::{Digest, Sha256};
        let path = dir.join(METRICS_JSONL);
        let bytes =
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let text = String::from_utf8_lossy(&bytes);
        let mut episodes = 0;
        for line in text.lines() {
            // Cheaper than parsing every row, and exact: a row's only
            // string value is its type.
            if line.contains(r#""type":"episode""#) {
                episodes += 1;
            }
        }
        Ok(MetricsDigest {
            lines: text.lines().count() as u64,
            episodes,
            sha256: crate::objective::hex(&Sha256::digest(&bytes)),
        })
    }
}

/// Whether `dir/metrics.jsonl` is still the file a summary recorded
/// (`lines`, `sha256`); `Err` says how it differs. A summary that predates
/// the record (`None`s) is taken at its word.
pub fn check_metrics(dir: &Path, lines: Option<u64>, sha256: Option<&str>) -> Result<(), String> {
    if lines.is_none() && sha256.is_none() {
        return Ok(());
    }
    let now = MetricsDigest::of_run(dir).map_err(|e| format!("{e:#}"))?;
    if lines.is_some_and(|l| l != now.lines) || sha256.is_some_and(|h| h != now.sha256) {
        return Err(format!(
            "{} has {} lines (sha256 {}) but {} records {} (sha256 {}): the metrics were cut or \
             rewritten after the run finished",
            dir.join(METRICS_JSONL).display(),
            now.lines,
            &now.sha256[..16],
            SUMMARY_JSON,
            lines.map_or("?".to_string(), |l| l.to_string()),
            sha256.map_or("?", |h| &h[..h.len().min(16)]),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_run_names_the_window_it_averaged() {
        assert_eq!(last_window_phrase(20), "last 20 episodes (the whole run)");
        assert_eq!(last_window_phrase(100), "last 100 episodes");
        assert_eq!(last_window_phrase(150), "last 100 episodes");
        assert_eq!(last_window(&[1, 2, 3]), &[1, 2, 3]);
        assert_eq!(last_window(&(0..150).collect::<Vec<_>>()).len(), 100);
        assert_eq!(last_window(&(0..150).collect::<Vec<_>>())[0], 50);
    }
}
