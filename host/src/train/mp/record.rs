//! What an MP-MAPPO run (`mp.paths > 1`) adds to its run directory:
//! `mp.jsonl`, one row per update (the path that collected the batch, the
//! path picked for the next one, every path's surrogate score on the batch,
//! whether the pick switched, and the episodes that ended in the batch:
//! `first_episode..=last_episode` were played, at their end, by `collected`),
//! and an `mp` section in `summary.json` (picks per path, switches). A
//! one-path run writes neither, so its files are a plain run's.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::json;

use super::paths::MpState;
use super::picker::Pick;

pub const MP_JSONL: &str = "mp.jsonl";

/// `mp.jsonl`, opened for appending; a resume first cuts it back to what the
/// checkpoint had written.
pub struct MpLog {
    path: PathBuf,
}

/// One update's row.
pub struct MpRow<'a> {
    pub update: u64,
    pub pick: Pick,
    pub scores: &'a [f64],
    /// Episodes that ended in the batch (`first > last`: none).
    pub episodes: (u64, u64),
    pub score_s: f64,
}

impl MpLog {
    /// A new log, or (`resume`) the run's, cut to `state.log_bytes`.
    pub fn open(run_dir: &Path, state: &MpState, resume: bool) -> anyhow::Result<MpLog> {
        let path = run_dir.join(MP_JSONL);
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(!resume)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        file.set_len(state.log_bytes)
            .with_context(|| format!("cannot cut {} back to the checkpoint", path.display()))?;
        Ok(MpLog { path })
    }

    /// Appends a row; records the log's new length in `state`.
    pub fn write(&self, state: &mut MpState, row: &MpRow) -> anyhow::Result<()> {
        let line = json!({
            "update": row.update,
            "collected": row.pick.collected,
            "next": row.pick.next,
            "switched": row.pick.switched,
            "scores": row.scores,
            "first_episode": row.episodes.0,
            "last_episode": row.episodes.1,
            "score_s": row.score_s,
        });
        let mut file = std::fs::OpenOptions::new()
            .append(true)
            .open(&self.path)
            .with_context(|| format!("cannot open {}", self.path.display()))?;
        let text = format!("{line}\n");
        file.write_all(text.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        state.log_bytes += text.len() as u64;
        Ok(())
    }
}

/// Adds the picker's totals to `summary.json` as its `mp` section.
pub fn add_to_summary(dir: &Path, state: &MpState) -> anyhow::Result<()> {
    let path = dir.join(crate::rundir::summary::SUMMARY_JSON);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut summary: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("cannot parse {}", path.display()))?;
    summary["mp"] = json!({
        "paths": state.picker.counts.len(),
        "picks": state.picker.counts,
        "switches": state.picker.switches,
        "current": state.picker.current,
    });
    crate::rundir::write_atomic(&path, serde_json::to_string_pretty(&summary)?.as_bytes())
}
