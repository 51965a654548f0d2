//! What a checkpoint of a training run holds: every policy path's network
//! and optimiser (`model.bpk`, `optim.bpk`; path k's `model-k.bpk`,
//! `optim-k.bpk`) and [`TrainState`] (`state.json`): the value normaliser,
//! the counters and the metrics histories. The folder itself (atomic
//! writes, checksums, retention, `latest`) is [`crate::rundir::checkpoint`].
//!
//! There is no separate RNG state: the sampling and shuffling RNGs of update
//! u are seeded from (seed, u), so the update counter is the RNG state.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use burn::module::Module;
use serde::{Deserialize, Serialize};

use super::mp::paths::MpState;
use super::returns::ValueNorm;
use super::setup::Learner;
use crate::rundir::checkpoint::{self, burn_err, tensor_file, verify, write_record};
use crate::rundir::metrics::{EpisodeRow, LogOffsets};
use crate::rundir::write_error::Writing;
use crate::vecenv::Restart;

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

/// Saves a complete checkpoint of `paths` and `state` and makes it the
/// latest ([`checkpoint::save`]: atomic, checksummed).
pub fn save(run_dir: &Path, paths: &[Learner], state: &TrainState) -> anyhow::Result<PathBuf> {
    checkpoint::save(run_dir, state.update, |dir| write_files(dir, paths, state))
}

/// The tensors of every path and the state into `dir`.
fn write_files(dir: &Path, paths: &[Learner], state: &TrainState) -> anyhow::Result<()> {
    for (k, path) in paths.iter().enumerate() {
        let model_path = dir.join(tensor_file("model", k));
        write_record(
            &model_path,
            path.model.clone().into_record().into_bytes(),
            "cannot pack the model for",
        )?;
        let optim_path = dir.join(tensor_file("optim", k));
        write_record(
            &optim_path,
            path.optim.into_bytes(),
            "cannot pack the optimiser for",
        )?;
    }
    let state_path = dir.join("state.json");
    std::fs::write(&state_path, serde_json::to_vec(state)?).writing("write", &state_path)?;
    Ok(())
}

/// Loads a checkpoint's tensors into `paths` (freshly built networks of
/// the same shape, one per path).
pub fn load(dir: &Path, paths: Vec<Learner>) -> anyhow::Result<(Vec<Learner>, TrainState)> {
    // A flipped byte inside a tensor still parses: only the record tells.
    verify(dir)?;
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
    // A checkpoint without a checksum record (or one saved from weights
    // that had already diverged) can hold NaN or infinite weights: such a
    // checkpoint cannot continue the run, an earlier one may.
    let mut finite = FiniteWeights { ok: true };
    model.visit(&mut finite);
    if !finite.ok {
        bail!(
            "{} holds non-finite weights (NaN or infinity)",
            model_path.display()
        );
    }
    let optim_path = dir.join(tensor_file("optim", k));
    let optim = path
        .optim
        .load(&optim_path)
        .map_err(burn_err("cannot load the optimiser from", &optim_path))?;
    Ok(Learner { model, optim })
}

/// Visits a network's float parameters; `ok` turns false at the first
/// non-finite value.
struct FiniteWeights {
    ok: bool,
}

impl burn::module::ModuleVisitor for FiniteWeights {
    fn visit_float<const D: usize>(
        &mut self,
        param: &burn::module::Param<burn::tensor::Tensor<D>>,
    ) {
        if !self.ok {
            return;
        }
        let data = param.val().into_data().convert::<f32>();
        self.ok = match data.as_slice::<f32>() {
            Ok(values) => values.iter().all(|v| v.is_finite()),
            // Not readable as f32: nothing to judge, the load succeeded.
            Err(_) => true,
        };
    }
}
