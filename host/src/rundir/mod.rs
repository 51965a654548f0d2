//! The run directory: everything a training writes, and everything a resume
//! or `host eval` reads back.
//!
//! ```text
//! RUN/config.toml                 the resolved settings and the plugin (config_file)
//! RUN/metrics.jsonl, metrics.csv  a row per episode and per update (metrics)
//! RUN/events.out.tfevents.cliplab the same rows for TensorBoard (tensorboard)
//! RUN/checkpoints/update-NNNNNN/  model, optimiser and counters (checkpoint)
//! RUN/checkpoints/actions.bin     every action taken, for a resume's replay (actions)
//! RUN/curves.png, curves.svg      the learning curves (curves)
//! RUN/summary.json                written last: the run finished (summary)
//! ```
//!
//! Files a reader may find half-written are written through [`write_atomic`].

pub mod actions;
pub mod checkpoint;
pub mod config_file;
pub mod curves;
pub mod metrics;
pub mod summary;
pub mod tensorboard;
pub mod write_error;

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::bail;

use write_error::{WriteError, Writing};

/// Writes `bytes` to `path` through a temporary file and a rename; on
/// failure the temporary file is removed (a full disk keeps no half file).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    let written = File::create(&tmp)
        .writing("create", &tmp)
        .and_then(|mut f| {
            f.write_all(bytes)
                .and_then(|()| f.sync_all())
                .writing("write", path)
        })
        .and_then(|()| std::fs::rename(&tmp, path).writing("rename into place", path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    Ok(written?)
}

/// `runs/<date>-<time>-<objective>/` (UTC).
pub fn default_run_dir(objective_name: &str) -> PathBuf {
    let name: String = objective_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let stamp = crate::clock::folder_stamp(crate::clock::unix_now() as i64);
    Path::new("runs").join(format!("{stamp}-{name}"))
}

/// What a training writes into its run directory besides `config.toml`
/// (and the `.lock`): removed by [`clear_outputs`].
const OUTPUTS: [&str; 7] = [
    metrics::METRICS_JSONL,
    metrics::METRICS_CSV,
    checkpoint::CHECKPOINTS,
    summary::SUMMARY_JSON,
    "curves.png",
    "curves.svg",
    "mp.jsonl",
];

/// Removes what a training wrote into `run_dir` (metrics, checkpoints,
/// curves, summary), keeping its `config.toml`, its lock and any file that
/// is not the trainer's. The caller holds the run's lock.
pub fn clear_outputs(run_dir: &Path) -> anyhow::Result<()> {
    for name in OUTPUTS {
        let path = run_dir.join(name);
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        match removed {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(WriteError::new("remove", &path, e).into()),
        }
    }
    Ok(())
}

/// Creates a fresh run directory holding `config_toml`; refuses one that
/// already holds a run.
pub fn create(run_dir: &Path, config_toml: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(run_dir).writing("create the run directory", run_dir)?;
    if run_dir.join(metrics::METRICS_JSONL).exists() {
        bail!(
            "{} already holds a run; choose another --out, continue it with --resume {}, \
             or replace it with --force",
            run_dir.display(),
            run_dir.display()
        );
    }
    let path = run_dir.join(config_file::CONFIG_TOML);
    Ok(std::fs::write(&path, config_toml).writing("write", &path)?)
}
