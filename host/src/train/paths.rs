//! MP-MAPPO's policy paths (after Pan, Cai and Huang, Multi-Path Policy
//! Optimization, arXiv 1911.04207): `mp.paths` complete actor-critics, each
//! with its own Adam state and value normaliser, initialised from its own
//! stream of the run's seed. One path collects each batch ([`super::picker`]
//! says which); the picked one, or every one, learns from it through the
//! unchanged update and the loaded objective.
//!
//! Path 0 is built from the stream a plain run uses and updated with the
//! plain run's shuffles, and its value normaliser is the run's own
//! (`TrainState::value_norm`): so `mp.paths = 1` is plain MAPPO, bit for
//! bit, and path 0 of `mp.pick = fixed` is a plain run.

use anyhow::anyhow;
use burn::optim::ModuleOptimizer;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::categorical::log_probs;
use super::config::TrainConfig;
use super::model::ActorCritic;
use super::model::N_ACTIONS;
use super::objective::ClipObjective;
use super::picker::PickerState;
use super::returns::ValueNorm;
use super::rollout::{RolloutBuffer, infer};
use super::setup::{RNG_INIT, fresh_model_from, rng_for};

/// `[mp]` of the config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpConfig {
    /// Policy paths; 1 (the default) is plain MAPPO.
    pub paths: usize,
    /// Which path collects the next batch. Default: `surrogate`.
    pub pick: MpPick,
    /// Which paths learn from a batch. Default: `all`: with `picked` only
    /// the collector learns, so under the `surrogate` pick the path just
    /// updated on a batch always out-scores the frozen ones on it and the
    /// run never switches (0 switches in 4,471 updates of a 5000-episode
    /// paper-mlp run): plain MAPPO, bit for bit.
    pub update: MpUpdate,
}

impl Default for MpConfig {
    fn default() -> Self {
        MpConfig {
            paths: 1,
            pick: MpPick::Surrogate,
            update: MpUpdate::All,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpPick {
    /// The path with the best surrogate score on the batch just learnt from.
    Surrogate,
    /// 0, 1, ..., K - 1, 0, ...
    RoundRobin,
    /// Path 0 always (a test fixture and a sanity baseline).
    Fixed,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpUpdate {
    /// Only the path that collected the batch.
    Picked,
    /// Every path, each with its own ratio against the collecting path.
    All,
}

/// What a checkpoint holds of the paths besides their tensors: the value
/// normalisers of paths 1.. (path 0's is the run's own), the picker, and
/// how far `mp.jsonl` was written. Absent from a one-path run's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MpState {
    pub norms: Vec<ValueNorm>,
    pub picker: PickerState,
    pub log_bytes: u64,
}

impl MpState {
    pub fn new(cfg: &TrainConfig) -> Option<MpState> {
        let k = cfg.mp.paths;
        (k > 1).then(|| MpState {
            norms: (1..k)
                .map(|_| {
                    if cfg.ppo.value_norm {
                        ValueNorm::default()
                    } else {
                        ValueNorm::identity()
                    }
                })
                .collect(),
            picker: PickerState::new(k),
            log_bytes: 0,
        })
    }
}

/// One path: a network and its optimiser.
pub struct Learner {
    pub model: ActorCritic,
    pub optim: ModuleOptimizer,
}

/// Fresh paths for `cfg`: path k from the initialisation stream k.
pub fn fresh_paths(cfg: &TrainConfig, obs_len: usize, dev: &Device) -> Vec<Learner> {
    (0..cfg.mp.paths.max(1) as u64)
        .map(|k| {
            let (model, optim) =
                fresh_model_from(cfg, obs_len, dev, &mut rng_for(cfg.seed, RNG_INIT, k));
            Learner { model, optim }
        })
        .collect()
}

/// The shuffling stream of path `path` in update `index`: path 0's is a
/// plain run's.
pub fn update_stream(path: usize, index: u64) -> u64 {
    index ^ ((path as u64) << 40)
}

/// Per sample of the batch: log pi(a | s) of `model` for the recorded
/// actions, and its (normalised) values. No gradients.
pub fn evaluate(
    model: &ActorCritic,
    buf: &RolloutBuffer,
    idev: &Device,
) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
    let (logits, values) = infer(model, &buf.obs, buf.obs_len, idev)?;
    if logits.len() != buf.actions.len() * N_ACTIONS {
        return Err(anyhow!(
            "internal: {} logits for {} samples",
            logits.len(),
            buf.actions.len()
        ));
    }
    let Some(actions) = buf.actions.discrete() else {
        return Err(anyhow!(
            "internal: MP-MAPPO's paths are scored on discrete actions only"
        ));
    };
    let logp = actions
        .iter()
        .enumerate()
        .map(|(i, &a)| log_probs(&logits[i * N_ACTIONS..(i + 1) * N_ACTIONS])[a as usize] as f32)
        .collect();
    Ok((logp, values))
}

/// The surrogate score of a path on a batch: the mean over the batch of
/// the objective's L(r, A), r = pi_path(a | s) / pi_behaviour(a | s), with
/// the raw (not normalised) advantages. One call of the objective.
pub fn score(
    logp: &[f32],
    behaviour_logp: &[f32],
    adv: &[f32],
    objective: &dyn ClipObjective,
) -> anyhow::Result<f64> {
    let n = logp.len();
    let ratio: Vec<f32> = logp
        .iter()
        .zip(behaviour_logp)
        .map(|(a, b)| (a - b).exp())
        .collect();
    let (mut l, mut g, mut active) = (vec![0.0; n], vec![0.0; n], vec![0u8; n]);
    objective
        .eval(&ratio, adv, &mut l, &mut g, &mut active)
        .map_err(|e| anyhow!("objective `{}` while scoring a path: {e}", objective.name()))?;
    Ok(l.iter().map(|&x| f64::from(x)).sum::<f64>() / n.max(1) as f64)
}

/// The norm of path `k` in the run's state.
pub fn norm_mut<'a>(
    value_norm: &'a mut ValueNorm,
    mp: &'a mut Option<MpState>,
    k: usize,
) -> &'a mut ValueNorm {
    match (k, mp) {
        (0, _) | (_, None) => value_norm,
        (k, Some(mp)) => &mut mp.norms[k - 1],
    }
}
