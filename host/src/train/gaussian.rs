//! A diagonal Gaussian policy head for continuous actions, as CleanRL's
//! `ppo_continuous_action.py` builds it: the actor's outputs are the means of
//! the action dimensions, the log standard deviations are one learned,
//! state-independent parameter per dimension (initialised to 0, so std 1),
//! an action is drawn from N(mean, std^2), its log-probability is summed over
//! the dimensions, and the entropy bonus is the Gaussian's entropy.
//!
//! The environment executes the action clipped to its bounds (PettingZoo's
//! `ClipOutOfBoundsWrapper`: `np.clip(action, low, high)`), while the policy
//! learns from the sampled, unclipped action and its log-probability: the
//! clip is part of the environment, not of the policy, so the ratio of the
//! update is the Gaussian's own.
//!
//! Two forms of the same formulas: host-side functions for the rollout's
//! inference (f32 network outputs, f64 arithmetic, as `categorical::log_probs`),
//! and burn tensors for the update's loss (`update::policy_terms`).

use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_pcg::Pcg64;

/// 0.5 ln(2 pi): the normalising constant of each dimension's log-density.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// 0.5 ln(2 pi e): the entropy of a unit normal, per dimension.
const UNIT_NORMAL_ENTROPY: f64 = HALF_LN_2PI + 0.5;

/// A standard normal draw (Box-Muller; rand_distr is not a dependency).
pub(crate) fn normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// log N(action; mean, exp(log_std)^2), summed over the dimensions.
pub fn log_prob(mean: &[f32], log_std: &[f32], action: &[f32]) -> f64 {
    debug_assert!(mean.len() == log_std.len() && mean.len() == action.len());
    mean.iter()
        .zip(log_std)
        .zip(action)
        .map(|((&m, &ls), &a)| {
            let ls = f64::from(ls);
            let z = (f64::from(a) - f64::from(m)) * (-ls).exp();
            -0.5 * z * z - ls - HALF_LN_2PI
        })
        .sum()
}

/// The entropy of the diagonal Gaussian: sum(log_std + 0.5 ln(2 pi e)).
/// It does not depend on the mean, so it is the same for every observation.
pub fn entropy(log_std: &[f32]) -> f64 {
    log_std
        .iter()
        .map(|&ls| f64::from(ls) + UNIT_NORMAL_ENTROPY)
        .sum()
}

/// An action draw from N(mean, exp(log_std)^2) with the trainer's RNG, one
/// standard normal per dimension in order. The draw is rounded to f32, the
/// precision the rollout stores, here rather than later, so the
/// log-probability taken of it is that of the action the update sees.
pub fn sample(mean: &[f32], log_std: &[f32], rng: &mut Pcg64) -> Vec<f32> {
    mean.iter()
        .zip(log_std)
        .map(|(&m, &ls)| (f64::from(m) + f64::from(ls).exp() * normal(rng)) as f32)
        .collect()
}

/// A continuous action space's box: `low[i] <= action[i] <= high[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionBounds {
    low: Vec<f32>,
    high: Vec<f32>,
}

impl ActionBounds {
    /// The box `[low, high]`; refuses bounds of different lengths, a NaN,
    /// or a low above its high.
    pub fn new(low: Vec<f32>, high: Vec<f32>) -> anyhow::Result<Self> {
        anyhow::ensure!(
            low.len() == high.len(),
            "action bounds of {} low and {} high values",
            low.len(),
            high.len()
        );
        if let Some(i) =
            (0..low.len()).find(|&i| low[i].is_nan() || high[i].is_nan() || low[i] > high[i])
        {
            anyhow::bail!(
                "action dimension {i}: low {} is not at most high {}",
                low[i],
                high[i]
            );
        }
        Ok(ActionBounds { low, high })
    }

    pub fn low(&self) -> &[f32] {
        &self.low
    }

    pub fn high(&self) -> &[f32] {
        &self.high
    }

    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// The action the environment executes: each dimension clamped to its
    /// bounds, as `np.clip` (a NaN stays NaN, as it does there).
    pub fn clip(&self, action: &[f32]) -> Vec<f32> {
        debug_assert_eq!(action.len(), self.dim());
        action
            .iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(&a, (&lo, &hi))| a.clamp(lo, hi))
            .collect()
    }
}

/// One agent's step of the Gaussian policy: what the rollout stores
/// (`sampled`, `logp`) and what the environment executes.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianAction {
    /// The draw, unclipped: the action the update evaluates.
    pub sampled: Vec<f32>,
    /// `sampled` clipped to the bounds: the action sent to the environment.
    pub executed: Vec<f32>,
    /// log-probability of `sampled` (not of `executed`).
    pub logp: f64,
}

/// The policy's action for one agent: a draw (or, `greedy`, the mean, as
/// CleanRL's deterministic evaluation takes it), its log-probability, and
/// the clipped action to execute.
pub fn act(
    mean: &[f32],
    log_std: &[f32],
    bounds: &ActionBounds,
    greedy: bool,
    rng: &mut Pcg64,
) -> GaussianAction {
    let sampled = if greedy {
        mean.to_vec()
    } else {
        sample(mean, log_std, rng)
    };
    GaussianAction {
        logp: log_prob(mean, log_std, &sampled),
        executed: bounds.clip(&sampled),
        sampled,
    }
}

/// The learned, state-independent log standard deviations, one per action
/// dimension (CleanRL's `actor_logstd`, a `[1, D]` parameter there).
#[derive(Module, Debug)]
pub struct LogStd {
    pub log_std: Param<Tensor<1>>,
}

impl LogStd {
    /// `dim` log standard deviations of 0 (std 1), CleanRL's initial value.
    pub fn zeros(dim: usize, dev: &Device) -> Self {
        LogStd {
            log_std: Param::from_tensor(Tensor::from_data(
                TensorData::new(vec![0.0f32; dim], [dim]),
                dev,
            )),
        }
    }

    /// The parameter's values, host side (for the rollout's inference).
    pub fn to_host(&self) -> Vec<f32> {
        self.log_std
            .val()
            .into_data()
            .try_into_vec::<f32>()
            .unwrap_or_default()
    }
}

/// log N(actions; mean, exp(log_std)^2) per row, summed over the
/// dimensions: `mean` and `actions` are `[B, D]`, `log_std` is `[D]`;
/// returns `[B]`.
pub fn log_prob_tensor(mean: Tensor<2>, log_std: Tensor<1>, actions: Tensor<2>) -> Tensor<1> {
    let [b, d] = mean.dims();
    let log_std = log_std.unsqueeze::<2>().expand([b, d]);
    let z = (actions - mean) * log_std.clone().neg().exp();
    (z.powi_scalar(2).mul_scalar(-0.5) - log_std)
        .sum_dim(1)
        .reshape([b])
        .sub_scalar(d as f64 * HALF_LN_2PI)
}

/// The Gaussian's entropy from `log_std` (`[D]`), a `[1]` tensor: the same
/// for every sample, so it is also the minibatch's mean entropy.
pub fn entropy_tensor(log_std: Tensor<1>) -> Tensor<1> {
    let [d] = log_std.dims();
    log_std.sum().add_scalar(d as f64 * UNIT_NORMAL_ENTROPY)
}

#[cfg(test)]
mod tests;
