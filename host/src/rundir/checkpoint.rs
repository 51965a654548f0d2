//! Checkpoints: model, optimiser state, value normaliser, counters and the
//! metrics histories, written atomically.
//!
//! Layout under `RUN/checkpoints/`:
//! - `update-NNNNNN/` with `model.bpk`, `optim.bpk` (burnpack) and `state.json`;
//!   written into a temporary folder and renamed into place;
//! - `latest`: the name of the newest complete checkpoint (temp file + rename);
//! - `actions.bin` (see [`super::actions`]): the actions a resume replays. A
//!   worker crash restarts its environments on new seeds; `state.json`
//!   records those restarts with their step, and the replay repeats them.
//!
//! There is no separate RNG state: the sampling and shuffling RNGs of update
//! u are seeded from (seed, u), so the update counter is the RNG state.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use burn::module::Module;
use serde::{Deserialize, Serialize};

use super::metrics::{EpisodeRow, LogOffsets};
use super::write_atomic;
use crate::train::paths::{Learner, MpState};
use crate::train::returns::ValueNorm;
use crate::vecenv::Restart;

pub const CHECKPOINTS: &str = "checkpoints";
const LATEST: &str = "latest";
/// Complete checkpoints kept (older ones are deleted).
const KEEP: usize = 2;

/// Everything but the tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Updates done.
    pub update: u64,
    /// Episodes logged.
    pub episodes: u64,
    /// Environment steps (summed over environments).
    pub env_steps: u64,
    /// Steps of the whole batch (records in `actions.bin`).
    pub batch_steps: u64,
    pub value_norm: ValueNorm,
    pub log_offsets: LogOffsets,
    pub episode_rows: Vec<EpisodeRow>,
    pub clip_curve: Vec<(u64, f64)>,
    /// Wall time of the run so far (all sessions).
    pub wall_time_s: f64,
    /// Environments a worker crash restarted on new seeds, with the index
    /// of the batch step after which it happened; a resume replays them
    /// with the actions.
    #[serde(default)]
    pub restarts: Vec<(u64, Restart)>,
    /// Workers that crashed, and that timed out, in the run so far.
    #[serde(default)]
    pub worker_crashes: u64,
    #[serde(default)]
    pub worker_timeouts: u64,
    /// MP-MAPPO's paths beyond the first (absent with one path).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mp: Option<MpState>,
}

impl TrainState {
    /// The state of a run that has not started.
    pub fn new(value_norm: ValueNorm) -> TrainState {
        TrainState {
            update: 0,
            episodes: 0,
            env_steps: 0,
            batch_steps: 0,
            value_norm,
            log_offsets: LogOffsets::default(),
            episode_rows: Vec::new(),
            clip_curve: Vec::new(),
            wall_time_s: 0.0,
            restarts: Vec::new(),
            worker_crashes: 0,
            worker_timeouts: 0,
            mp: None,
        }
    }
}

fn burn_err(what: &str, path: &Path) -> impl FnOnce(burn::store::RecordError) -> anyhow::Error {
    let msg = format!("{what} {}", path.display());
    move |e| anyhow!("{msg}: {e:?}")
}

/// Saves a complete checkpoint and makes it the latest.
pub fn save(run_dir: &Path, paths: &[Learner], state: &TrainState) -> anyhow::Result<PathBuf> {
    let root = run_dir.join(CHECKPOINTS);
    std::fs::create_dir_all(&root).with_context(|| format!("cannot create {}", root.display()))?;
    let name = format!("update-{:06}", state.update);
    let tmp = root.join(format!(".tmp-{name}"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    for (k, path) in paths.iter().enumerate() {
        let model_path = tmp.join(tensor_file("model", k));
        path.model
            .clone()
            .save_file(&model_path)
            .map_err(burn_err("cannot save the model to", &model_path))?;
        let optim_path = tmp.join(tensor_file("optim", k));
        path.optim
            .save(&optim_path)
            .map_err(burn_err("cannot save the optimiser to", &optim_path))?;
    }
    let state_path = tmp.join("state.json");
    std::fs::write(&state_path, serde_json::to_vec(state)?)
        .with_context(|| format!("cannot write {}", state_path.display()))?;
    let dest = root.join(&name);
    if dest.exists() {
        std::fs::remove_dir_all(&dest)?;
    }
    std::fs::rename(&tmp, &dest)?;
    write_atomic(&root.join(LATEST), name.as_bytes())?;
    prune(&root, &name)?;
    Ok(dest)
}

fn prune(root: &Path, newest: &str) -> anyhow::Result<()> {
    let mut names: Vec<String> = std::fs::read_dir(root)?
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| n.starts_with("update-") && n.as_str() <= newest)
        .collect();
    names.sort();
    let excess = names.len().saturating_sub(KEEP);
    for n in &names[..excess] {
        let _ = std::fs::remove_dir_all(root.join(n));
    }
    Ok(())
}

/// The newest complete checkpoint's folder.
pub fn latest(run_dir: &Path) -> anyhow::Result<PathBuf> {
    let root = run_dir.join(CHECKPOINTS);
    let latest = root.join(LATEST);
    let name = std::fs::read_to_string(&latest).with_context(|| {
        format!(
            "{} has no checkpoint yet ({} is missing); start a new run instead",
            run_dir.display(),
            latest.display()
        )
    })?;
    let dir = root.join(name.trim());
    if !dir.is_dir() {
        bail!(
            "{} names {}, which does not exist; the run directory is damaged",
            latest.display(),
            dir.display()
        );
    }
    Ok(dir)
}

/// Path 0's tensors are `model.bpk` and `optim.bpk` (a one-path run's
/// checkpoint is the plain one); path k's `model-k.bpk`, `optim-k.bpk`.
fn tensor_file(what: &str, path: usize) -> String {
    if path == 0 {
        format!("{what}.bpk")
    } else {
        format!("{what}-{path}.bpk")
    }
}

/// Loads a checkpoint's tensors into `paths` (freshly built networks of
/// the same shape, one per path).
pub fn load(dir: &Path, paths: Vec<Learner>) -> anyhow::Result<(Vec<Learner>, TrainState)> {
    let mut loaded = Vec::with_capacity(paths.len());
    for (k, path) in paths.into_iter().enumerate() {
        loaded.push(load_path(dir, k, path)?);
    }
    let paths = loaded;
    let state_path = dir.join("state.json");
    let state: TrainState = serde_json::from_slice(
        &std::fs::read(&state_path)
            .with_context(|| format!("cannot read {}", state_path.display()))?,
    )
    .with_context(|| format!("cannot parse {}", state_path.display()))?;
    let saved = state.mp.as_ref().map_or(1, |mp| mp.norms.len() + 1);
    if saved != paths.len() {
        bail!(
            "{} holds {saved} policy paths but the config has mp.paths = {}; a run keeps its paths",
            dir.display(),
            paths.len()
        );
    }
    Ok((paths, state))
}

fn load_path(dir: &Path, k: usize, path: Learner) -> anyhow::Result<Learner> {
    let model_path = dir.join(tensor_file("model", k));
    let model = path
        .model
        .try_load_file(&model_path)
        .map_err(burn_err("cannot load the model from", &model_path))?;
    let optim_path = dir.join(tensor_file("optim", k));
    let optim = path
        .optim
        .load(&optim_path)
        .map_err(burn_err("cannot load the optimiser from", &optim_path))?;
    Ok(Learner { model, optim })
}
