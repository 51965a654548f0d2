//! `RUN/metrics.jsonl` and `RUN/metrics.csv`: one row per finished episode
//! and one per update.
//!
//! Both metrics files are append-only; a checkpoint remembers their lengths,
//! so a resumed run truncates them to the checkpoint and continues, and ends
//! up byte-identical to an uninterrupted run (apart from the timing columns).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::tensorboard::{EventFile, scalars_of_row};
use super::write_error::Writing;

pub const METRICS_JSONL: &str = "metrics.jsonl";
pub const METRICS_CSV: &str = "metrics.csv";

/// The CSV's columns: the union of both row types' fields.
pub const CSV_COLUMNS: [&str; 20] = [
    "type",
    "episode",
    "env_steps",
    "length",
    "return",
    "success",
    "update",
    "episodes",
    "policy_objective",
    "value_loss",
    "entropy",
    "approx_kl",
    "clip_fraction",
    "active_clip_fraction",
    "ratio_min",
    "ratio_max",
    "env_steps_per_s",
    "update_time_s",
    "worker_crashes",
    "worker_timeouts",
];

/// One finished episode, as logged.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    pub episode: u64,
    pub env_steps: u64,
    pub length: u32,
    pub ret: f32,
    pub success: bool,
}

/// An update's statistics: sample-weighted means over its minibatches, the
/// extremes of the ratio (the trainer computes them,
/// `train::update::UpdateStats::from_sums`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateStats {
    pub policy_objective: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub active_clip_fraction: f64,
    pub ratio_min: f64,
    pub ratio_max: f64,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f64,
    pub minibatches: usize,
}

/// One update's row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateRow {
    pub update: u64,
    pub episodes: u64,
    pub env_steps: u64,
    pub stats: UpdateStats,
    pub env_steps_per_s: f64,
    pub update_time_s: f64,
    /// Workers that crashed, and that timed out, during this update's rollout.
    pub worker_crashes: u64,
    pub worker_timeouts: u64,
}

/// Byte lengths of the two metrics files (kept in checkpoints).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogOffsets {
    pub jsonl: u64,
    pub csv: u64,
}

pub struct RunLog {
    dir: PathBuf,
    jsonl: File,
    csv: File,
    /// The same rows as TensorBoard scalars (derived, see `tensorboard`).
    events: EventFile,
    offsets: LogOffsets,
    /// Every logged episode (summary and curves).
    pub episodes: Vec<EpisodeRow>,
    /// (episodes so far, clip fraction) per update, for the curves.
    pub clip_curve: Vec<(u64, f64)>,
}

/// A JSON number, or null for NaN and infinities.
pub fn number(x: f64) -> serde_json::Value {
    // JSON has no NaN or inf; the trainer stops before writing one, but keep
    // the file valid regardless.
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

impl RunLog {
    /// Creates fresh files (writing the CSV header).
    pub fn create(dir: &Path) -> anyhow::Result<RunLog> {
        let open = |name: &str| {
            let path = dir.join(name);
            File::create(&path).writing("create", &path)
        };
        let jsonl = open(METRICS_JSONL)?;
        let mut csv = open(METRICS_CSV)?;
        let header = format!("{}\n", CSV_COLUMNS.join(","));
        csv.write_all(header.as_bytes())
            .writing("write", &dir.join(METRICS_CSV))?;
        Ok(RunLog {
            dir: dir.to_path_buf(),
            jsonl,
            csv,
            events: EventFile::create(dir)?,
            offsets: LogOffsets {
                jsonl: 0,
                csv: header.len() as u64,
            },
            episodes: Vec::new(),
            clip_curve: Vec::new(),
        })
    }

    /// Reopens the files of a run, cut back to a checkpoint's offsets, with
    /// the checkpoint's episode and clip histories.
    pub fn resume(
        dir: &Path,
        offsets: LogOffsets,
        episodes: Vec<EpisodeRow>,
        clip_curve: Vec<(u64, f64)>,
    ) -> anyhow::Result<RunLog> {
        let open = |name: &str, len: u64| -> anyhow::Result<File> {
            let path = dir.join(name);
            let f = OpenOptions::new()
                .write(true)
                .open(&path)
                .writing("reopen", &path)?;
            let actual = f.metadata().writing("read the length of", &path)?.len();
            if actual < len {
                anyhow::bail!(
                    "{} is shorter ({actual} bytes) than its checkpoint says ({len}); the run directory is damaged",
                    path.display()
                );
            }
            f.set_len(len)
                .writing("cut to the checkpoint's length", &path)?;
            Ok(OpenOptions::new()
                .append(true)
                .open(&path)
                .writing("reopen", &path)?)
        };
        let jsonl = open(METRICS_JSONL, offsets.jsonl)?;
        let csv = open(METRICS_CSV, offsets.csv)?;
        Ok(RunLog {
            dir: dir.to_path_buf(),
            jsonl,
            csv,
            events: rebuilt_events(dir)?,
            offsets,
            episodes,
            clip_curve,
        })
    }

    pub fn offsets(&self) -> LogOffsets {
        self.offsets
    }

    fn write_row(
        &mut self,
        json_row: serde_json::Value,
        csv_fields: &[(&str, String)],
    ) -> anyhow::Result<()> {
        let line = format!("{json_row}\n");
        self.jsonl
            .write_all(line.as_bytes())
            .writing("write", &self.dir.join(METRICS_JSONL))?;
        self.offsets.jsonl += line.len() as u64;
        let mut cells = vec![String::new(); CSV_COLUMNS.len()];
        for (name, value) in csv_fields {
            if let Some(i) = CSV_COLUMNS.iter().position(|c| c == name) {
                cells[i] = value.clone();
            }
        }
        let line = format!("{}\n", cells.join(","));
        self.csv
            .write_all(line.as_bytes())
            .writing("write", &self.dir.join(METRICS_CSV))?;
        self.offsets.csv += line.len() as u64;
        if let Some((step, scalars)) = scalars_of_row(&json_row) {
            self.events.scalars(step, &scalars)?;
        }
        Ok(())
    }

    pub fn episode(&mut self, row: EpisodeRow) -> anyhow::Result<()> {
        let j = json!({
            "type": "episode",
            "episode": row.episode,
            "env_steps": row.env_steps,
            "length": row.length,
            "return": number(f64::from(row.ret)),
            "success": row.success,
        });
        self.write_row(
            j,
            &[
                ("type", "episode".into()),
                ("episode", row.episode.to_string()),
                ("env_steps", row.env_steps.to_string()),
                ("length", row.length.to_string()),
                ("return", row.ret.to_string()),
                ("success", row.success.to_string()),
            ],
        )?;
        self.episodes.push(row);
        Ok(())
    }

    pub fn update(&mut self, row: &UpdateRow) -> anyhow::Result<()> {
        let s = &row.stats;
        let fields: [(&str, f64); 11] = [
            ("policy_objective", s.policy_objective),
            ("value_loss", s.value_loss),
            ("entropy", s.entropy),
            ("approx_kl", s.approx_kl),
            ("clip_fraction", s.clip_fraction),
            ("active_clip_fraction", s.active_clip_fraction),
            ("ratio_min", s.ratio_min),
            ("ratio_max", s.ratio_max),
            ("env_steps_per_s", row.env_steps_per_s),
            ("update_time_s", row.update_time_s),
            ("grad_norm", s.grad_norm),
        ];
        let mut j = serde_json::Map::new();
        j.insert("type".into(), json!("update"));
        j.insert("update".into(), json!(row.update));
        j.insert("episodes".into(), json!(row.episodes));
        j.insert("env_steps".into(), json!(row.env_steps));
        let mut csv = vec![
            ("type", "update".to_string()),
            ("update", row.update.to_string()),
            ("episodes", row.episodes.to_string()),
            ("env_steps", row.env_steps.to_string()),
        ];
        for (name, v) in fields {
            j.insert(name.into(), number(v));
            csv.push((name, v.to_string()));
        }
        for (name, n) in [
            ("worker_crashes", row.worker_crashes),
            ("worker_timeouts", row.worker_timeouts),
        ] {
            j.insert(name.into(), json!(n));
            csv.push((name, n.to_string()));
        }
        self.write_row(serde_json::Value::Object(j), &csv)?;
        self.clip_curve.push((row.episodes, s.clip_fraction));
        Ok(())
    }

    /// Flushes both files to the OS (before a checkpoint records their lengths).
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.jsonl
            .flush()
            .writing("write", &self.dir.join(METRICS_JSONL))?;
        self.csv
            .flush()
            .writing("write", &self.dir.join(METRICS_CSV))?;
        self.events.flush()
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// A fresh events file holding the rows `dir`'s metrics.jsonl keeps (read
/// after a resume cut it back to its checkpoint).
fn rebuilt_events(dir: &Path) -> anyhow::Result<EventFile> {
    let path = dir.join(METRICS_JSONL);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut events = EventFile::create(dir)?;
    for line in text.lines() {
        let row = serde_json::from_str::<serde_json::Value>(line).ok();
        if let Some((step, scalars)) = row.as_ref().and_then(scalars_of_row) {
            events.scalars(step, &scalars)?;
        }
    }
    Ok(events)
}

/// Means of length, return and success over some episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeans {
    pub length_mean: f64,
    pub return_mean: f64,
    pub success_rate: f64,
}

pub fn means(episodes: &[EpisodeRow]) -> EpisodeMeans {
    let n = episodes.len().max(1) as f64;
    EpisodeMeans {
        length_mean: episodes.iter().map(|e| f64::from(e.length)).sum::<f64>() / n,
        return_mean: episodes.iter().map(|e| f64::from(e.ret)).sum::<f64>() / n,
        success_rate: episodes.iter().filter(|e| e.success).count() as f64 / n,
    }
}

/// Rolling means over the last `window` episodes, one per episode.
pub fn rolling(episodes: &[EpisodeRow], window: usize) -> Vec<EpisodeMeans> {
    (0..episodes.len())
        .map(|i| means(&episodes[(i + 1).saturating_sub(window)..=i]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(i: u64, len: u32, ret: f32, success: bool) -> EpisodeRow {
        EpisodeRow {
            episode: i,
            env_steps: u64::from(len) * i,
            length: len,
            ret,
            success,
        }
    }

    #[test]
    fn rows_csv_union_and_resume_truncation() {
        let dir = tempfile::tempdir().unwrap();
        let mut log = RunLog::create(dir.path()).unwrap();
        log.episode(ep(1, 100, 5.5, true)).unwrap();
        log.flush().unwrap();
        let at = log.offsets();
        let episodes = log.episodes.clone();
        log.episode(ep(2, 125, -3.0, false)).unwrap();
        log.flush().unwrap();
        drop(log);
        let jsonl = std::fs::read_to_string(dir.path().join(METRICS_JSONL)).unwrap();
        assert_eq!(jsonl.lines().count(), 2);
        let first: serde_json::Value = serde_json::from_str(jsonl.lines().next().unwrap()).unwrap();
        assert_eq!(first["type"], "episode");
        assert_eq!(first["return"], 5.5);
        assert_eq!(first["success"], true);
        let csv = std::fs::read_to_string(dir.path().join(METRICS_CSV)).unwrap();
        let line = csv.lines().nth(1).unwrap();
        assert_eq!(line.split(',').count(), CSV_COLUMNS.len());
        assert!(line.starts_with("episode,1,100,100,5.5,true,,"), "{line}");
        // Resume at the first row: the second disappears.
        let mut log = RunLog::resume(dir.path(), at, episodes, Vec::new()).unwrap();
        log.episode(ep(2, 90, 1.0, true)).unwrap();
        log.flush().unwrap();
        let jsonl = std::fs::read_to_string(dir.path().join(METRICS_JSONL)).unwrap();
        assert_eq!(jsonl.lines().count(), 2);
        assert!(jsonl.lines().nth(1).unwrap().contains("\"length\":90"));
        assert_eq!(log.episodes.len(), 2);
    }

    #[test]
    fn means_over_last_episodes() {
        let eps: Vec<EpisodeRow> = (1..=4)
            .map(|i| ep(i, 10 * i as u32, i as f32, i % 2 == 0))
            .collect();
        let m = means(&eps);
        assert_eq!(
            (m.length_mean, m.return_mean, m.success_rate),
            (25.0, 2.5, 0.5)
        );
        let r = rolling(&eps, 2);
        assert_eq!(r[0].length_mean, 10.0);
        assert_eq!(r[3].length_mean, 35.0);
        assert_eq!(r[3].success_rate, 0.5);
    }
}
