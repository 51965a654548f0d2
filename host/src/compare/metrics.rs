//! Reading a training run's stored metrics: `metrics.jsonl` (every number in
//! the report is computed from it) and `summary.json` (only to tell whether
//! the run finished, and which plugin build trained it).
//!
//! Parsing is tolerant of extra fields and of row types it does not know, so
//! the trainer can log more without breaking reports.

use std::path::Path;

use anyhow::{Context, bail};
use serde::Deserialize;

/// One finished episode.
#[derive(Clone, Debug, Deserialize)]
pub struct EpisodeRow {
    /// 1-based episode number.
    pub episode: u64,
    #[serde(default)]
    pub env_steps: u64,
    pub length: f64,
    #[serde(rename = "return")]
    pub ret: f64,
    pub success: bool,
}

/// One policy update.
#[derive(Clone, Debug, Deserialize)]
pub struct UpdateRow {
    #[serde(default)]
    pub update: u64,
    /// Episodes completed when the update ran.
    pub episodes: u64,
    pub clip_fraction: f64,
    #[serde(default)]
    pub active_clip_fraction: Option<f64>,
    /// Mean of the plugin's L over the update's samples.
    #[serde(default)]
    pub policy_objective: Option<f64>,
    #[serde(default)]
    pub value_loss: Option<f64>,
    #[serde(default)]
    pub entropy: Option<f64>,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Row {
    Episode(EpisodeRow),
    Update(UpdateRow),
    #[serde(other)]
    Other,
}

/// A run's per-episode and per-update rows, episodes in episode order.
#[derive(Clone, Debug, Default)]
pub struct RunMetrics {
    pub episodes: Vec<EpisodeRow>,
    pub updates: Vec<UpdateRow>,
    /// c1 and c2 of the run (`ppo.value_coef`, `ppo.entropy_coef` of its
    /// config.toml), to rebuild the total loss; `None` when unknown.
    pub loss_weights: Option<(f64, f64)>,
}

impl RunMetrics {
    pub fn lengths(&self) -> Vec<f64> {
        self.episodes.iter().map(|e| e.length).collect()
    }

    pub fn returns(&self) -> Vec<f64> {
        self.episodes.iter().map(|e| e.ret).collect()
    }

    pub fn successes(&self) -> Vec<bool> {
        self.episodes.iter().map(|e| e.success).collect()
    }

    /// Clip fraction at each episode: that of the latest update that ran at
    /// or before the episode's end, `None` before the first update.
    pub fn clip_fraction_per_episode(&self) -> Vec<Option<f64>> {
        self.update_value_per_episode(|u| Some(u.clip_fraction))
    }

    /// `value` of the latest update that ran at or before each episode's
    /// end; `None` before the first update and where `value` is `None`.
    pub fn update_value_per_episode(
        &self,
        value: impl Fn(&UpdateRow) -> Option<f64>,
    ) -> Vec<Option<f64>> {
        let mut updates = self.updates.iter().peekable();
        let mut current = None;
        self.episodes
            .iter()
            .map(|e| {
                while let Some(u) = updates.next_if(|u| u.episodes <= e.episode) {
                    current = value(u);
                }
                current
            })
            .collect()
    }

    /// What the trainer minimised at an update (host/src/train/update.rs):
    /// -L_policy + c1 L_value - c2 entropy, with the policy term's value
    /// taken as -mean(L) (the injected term has its gradient, not its value).
    pub fn total_loss(&self, u: &UpdateRow) -> Option<f64> {
        let (c1, c2) = self.loss_weights?;
        Some(-u.policy_objective? + c1 * u.value_loss? - c2 * u.entropy?)
    }
}

/// c1 and c2 of a run from its `config.toml` text (`ppo.value_coef`,
/// `ppo.entropy_coef`); `None` when either is missing or the text does not parse.
pub fn loss_weights(config_toml: &str) -> Option<(f64, f64)> {
    let table: toml::Table = config_toml.parse().ok()?;
    let ppo = table.get("ppo")?;
    let number = |key: &str| ppo.get(key)?.as_float();
    Some((number("value_coef")?, number("entropy_coef")?))
}

/// Parses `metrics.jsonl` text. Episode rows must be numbered 1, 2, 3, ...
pub fn parse_metrics(text: &str, origin: &str) -> anyhow::Result<RunMetrics> {
    let mut metrics = RunMetrics::default();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: Row = serde_json::from_str(line)
            .with_context(|| format!("{origin}:{}: not a metrics row", i + 1))?;
        match row {
            Row::Episode(e) => {
                let expected = metrics.episodes.len() as u64 + 1;
                if e.episode != expected {
                    bail!(
                        "{origin}:{}: episode {} where episode {expected} was expected; \
                         the file is damaged or was written by two runs",
                        i + 1,
                        e.episode
                    );
                }
                metrics.episodes.push(e);
            }
            Row::Update(u) => metrics.updates.push(u),
            Row::Other => {}
        }
    }
    Ok(metrics)
}

/// Reads `<run_dir>/metrics.jsonl`.
pub fn read_metrics(run_dir: &Path) -> anyhow::Result<RunMetrics> {
    let path = run_dir.join("metrics.jsonl");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    parse_metrics(&text, &path.display().to_string())
}

/// The parts of `summary.json` the study uses.
#[derive(Clone, Debug, Deserialize)]
pub struct RunSummary {
    #[serde(default)]
    pub completed: bool,
    #[serde(default)]
    pub objective: Option<SummaryObjective>,
    #[serde(default)]
    pub wall_time_s: Option<f64>,
    #[serde(default)]
    pub episodes: Option<u64>,
    /// Lines of `metrics.jsonl` the summary covers (absent in older runs).
    #[serde(default)]
    pub metrics_lines: Option<u64>,
    /// SHA-256 of that `metrics.jsonl` (absent in older runs).
    #[serde(default)]
    pub metrics_sha256: Option<String>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct SummaryObjective {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub version: Option<String>,
    #[serde(default)]
    pub sha256: Option<String>,
}

/// What a cell's run directory holds, as far as finishing goes.
#[derive(Clone, Debug)]
pub enum RunState {
    /// `summary.json` says `completed` and the metrics it records are there.
    Finished(RunSummary),
    /// `summary.json` says `completed`, but `metrics.jsonl` is not the file
    /// it summarises (why, in words): the run was written by two processes
    /// or damaged afterwards, and must be trained again.
    Damaged(String),
    /// No completed summary: the run crashed, was interrupted, or never ran.
    Unfinished,
}

/// The state of the run in `run_dir`: finished only when `summary.json`
/// exists, parses, says `"completed": true`, and `metrics.jsonl` has the
/// lines and SHA-256 it records (summaries written before that record are
/// taken at their word). The trainer writes the summary last, so anything
/// else means the run crashed or was interrupted.
pub fn run_state(run_dir: &Path) -> RunState {
    let Ok(text) = std::fs::read_to_string(run_dir.join("summary.json")) else {
        return RunState::Unfinished;
    };
    let Ok(summary) = serde_json::from_str::<RunSummary>(&text) else {
        return RunState::Unfinished;
    };
    if !summary.completed {
        return RunState::Unfinished;
    }
    match crate::rundir::summary::check_metrics(
        run_dir,
        summary.metrics_lines,
        summary.metrics_sha256.as_deref(),
    ) {
        Ok(()) => RunState::Finished(summary),
        Err(why) => RunState::Damaged(why),
    }
}

/// `Some(summary)` if the run finished ([`run_state`] says `Finished`).
pub fn finished_summary(run_dir: &Path) -> Option<RunSummary> {
    match run_state(run_dir) {
        RunState::Finished(summary) => Some(summary),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_ignores_unknown_fields_and_types() {
        let text = r#"{"type":"episode","episode":1,"env_steps":10,"length":10,"return":-1.5,"success":false,"extra":3}
{"type":"update","update":1,"episodes":1,"env_steps":10,"clip_fraction":0.25,"entropy":1.0}
{"type":"eval","score":3}
{"type":"episode","episode":2,"env_steps":20,"length":8,"return":2.0,"success":true}
"#;
        let m = parse_metrics(text, "t").unwrap();
        assert_eq!(m.episodes.len(), 2);
        assert_eq!(m.updates.len(), 1);
        assert_eq!(m.returns(), vec![-1.5, 2.0]);
        assert_eq!(m.clip_fraction_per_episode(), vec![Some(0.25), Some(0.25)]);
        assert_eq!(m.updates[0].entropy, Some(1.0));
        assert_eq!(m.total_loss(&m.updates[0]), None, "no weights, no total");
    }

    #[test]
    fn total_loss_is_what_the_trainer_minimises() {
        let text = r#"{"type":"episode","episode":1,"length":10,"return":1,"success":false}
{"type":"update","episodes":1,"clip_fraction":0.1,"policy_objective":0.5,"value_loss":2.0,"entropy":1.0}
"#;
        let mut m = parse_metrics(text, "t").unwrap();
        m.loss_weights = Some((0.1, 0.1));
        let total = m.total_loss(&m.updates[0]).unwrap();
        assert!((total - (-0.5 + 0.2 - 0.1)).abs() < 1e-12, "{total}");
    }

    fn finished_run(dir: &Path) {
        let metrics =
            "{\"type\":\"episode\",\"episode\":1,\"length\":1,\"return\":0,\"success\":false}\n";
        std::fs::write(dir.join("metrics.jsonl"), metrics).unwrap();
        let digest = crate::rundir::summary::MetricsDigest::of_run(dir).unwrap();
        assert_eq!((digest.lines, digest.episodes), (1, 1));
        let summary = serde_json::json!({
            "completed": true, "episodes": 1,
            "metrics_lines": digest.lines, "metrics_sha256": digest.sha256,
        });
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    }

    #[test]
    fn a_summary_counts_only_over_the_metrics_it_recorded() {
        let dir = tempfile::tempdir().unwrap();
        finished_run(dir.path());
        assert!(finished_summary(dir.path()).is_some());
        // A second writer's file: other bytes, same length.
        let other =
            "{\"type\":\"episode\",\"episode\":1,\"length\":2,\"return\":0,\"success\":false}\n";
        std::fs::write(dir.path().join("metrics.jsonl"), other).unwrap();
        match run_state(dir.path()) {
            RunState::Damaged(why) => assert!(why.contains("metrics.jsonl"), "{why}"),
            other => panic!("{other:?}"),
        }
        // Cut to nothing.
        std::fs::write(dir.path().join("metrics.jsonl"), "").unwrap();
        assert!(finished_summary(dir.path()).is_none());
    }

    #[test]
    fn an_older_summary_without_a_record_is_taken_at_its_word() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("summary.json"), r#"{"completed":true}"#).unwrap();
        assert!(finished_summary(dir.path()).is_some());
    }

    #[test]
    fn rejects_gaps_in_episode_numbers() {
        let text = r#"{"type":"episode","episode":2,"length":1,"return":0,"success":false}"#;
        let err = parse_metrics(text, "t").unwrap_err();
        assert!(format!("{err:#}").contains("episode 1 was expected"));
    }
}
