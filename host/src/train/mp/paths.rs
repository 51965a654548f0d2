//! MP-MAPPO's policy paths: their settings (`[mp]`), what a checkpoint
//! keeps of them besides their tensors, each one's shuffling stream and
//! value normaliser, and the surrogate score the picker compares. The paths
//! themselves are [`Learner`](crate::train::setup::Learner)s, path k built
//! from the initialisation stream k
//! ([`fresh_paths`](crate::train::setup::fresh_paths)).
//!
//! Path 0 is built from the stream a plain run uses and updated with the
//! plain run's shuffles, and its value normaliser is the run's own
//! (`TrainState::value_norm`): so `mp.paths = 1` is plain MAPPO, bit for
//! bit, and path 0 of `mp.pick = fixed` is a plain run.

use anyhow::anyhow;
use serde::{Deserialize, Serialize};

use super::picker::{MpPick, PickerState};
use crate::train::objective::ClipObjective;
use crate::train::returns::ValueNorm;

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
    /// The state of a run with `mp` that has not started; `value_norm`:
    /// whether the paths normalise their values (`ppo.value_norm`).
    pub fn new(mp: &MpConfig, value_norm: bool) -> Option<MpState> {
        let k = mp.paths;
        (k > 1).then(|| MpState {
            norms: (1..k)
                .map(|_| {
                    if value_norm {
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

/// The shuffling stream of path `path` in update `index`: path 0's is a
/// plain run's.
pub fn update_stream(path: usize, index: u64) -> u64 {
    index ^ ((path as u64) << 40)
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
