//! Advantages and value targets: GAE with termination versus truncation, and
//! the running normalisation of value targets.
//!
//! Correct GAE (not the tutorial's: it uses gamma*gamma where gamma*lambda
//! belongs and masks the bootstrap with the wrong flag):
//!
//! ```text
//! delta_t = r_t + gamma * (1 - terminated_t) * V(next_t) - V(s_t)
//! A_t     = delta_t + gamma * lambda * (1 - done_t) * A_{t+1}
//! R_t     = A_t + V(s_t)
//! ```
//!
//! where `V(next_t)` is the value of the episode's own next state: `V(s_{t+1})`
//! inside an episode, `V(final_obs_t)` when the episode was truncated at t
//! (max_cycles or a crashed worker: the game did not end, so its value is
//! bootstrapped), unused when it terminated, and the value of the observation
//! after the rollout's last step at t = T - 1. `done_t` is terminated or
//! truncated: no advantage flows across an episode boundary. With lambda = 1
//! this is the paper's n-step return (eq. 23).

use abi::stats::Moments;
use serde::{Deserialize, Serialize};

/// A rollout of `steps` x `streams` samples, time-major (`t * streams + s`);
/// a stream is one piston of one environment.
pub struct Rollout<'a> {
    pub streams: usize,
    pub rewards: &'a [f32],
    /// V(s_t) in return units (denormalised).
    pub values: &'a [f32],
    /// 1 where the episode terminated at t (no bootstrap).
    pub terminated: &'a [u8],
    /// 1 where the episode was truncated at t (bootstrap with `truncated_values`).
    pub truncated: &'a [u8],
    /// V(final_obs_t) where truncated; ignored elsewhere.
    pub truncated_values: &'a [f32],
    /// V of the observation after the last step, one per stream.
    pub last_values: &'a [f32],
}

/// Returns (advantages, returns), both time-major like the input.
pub fn gae(r: &Rollout, gamma: f64, lambda: f64) -> (Vec<f32>, Vec<f32>) {
    let s_n = r.streams;
    let n = r.rewards.len();
    assert!(
        s_n > 0 && n.is_multiple_of(s_n),
        "rollout length {n} is not a multiple of {s_n} streams"
    );
    let steps = n / s_n;
    let mut adv = vec![0.0f32; n];
    for s in 0..s_n {
        let mut next_adv = 0.0f64;
        for t in (0..steps).rev() {
            let i = t * s_n + s;
            let terminated = r.terminated[i] != 0;
            let truncated = r.truncated[i] != 0;
            let next_value = if terminated {
                0.0
            } else if truncated {
                f64::from(r.truncated_values[i])
            } else if t + 1 == steps {
                f64::from(r.last_values[s])
            } else {
                f64::from(r.values[i + s_n])
            };
            let delta = f64::from(r.rewards[i]) + gamma * next_value - f64::from(r.values[i]);
            let carry = if terminated || truncated {
                0.0
            } else {
                gamma * lambda * next_adv
            };
            next_adv = delta + carry;
            adv[i] = next_adv as f32;
        }
    }
    let returns = adv.iter().zip(r.values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// Running mean and variance of value targets (parallel Welford, f64), as
/// gym's `RunningMeanStd`: it starts at mean 0, variance 1 with a tiny count,
/// so the first batch dominates without dividing by a zero variance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueNorm {
    pub mean: f64,
    pub var: f64,
    pub count: f64,
}

const VAR_FLOOR: f64 = 1e-8;

impl Default for ValueNorm {
    fn default() -> Self {
        ValueNorm {
            mean: 0.0,
            var: 1.0,
            count: 1e-4,
        }
    }
}

impl ValueNorm {
    /// Normalisation switched off (`ppo.value_norm = false`): std exactly 1.
    pub fn identity() -> Self {
        ValueNorm {
            mean: 0.0,
            var: 1.0 - VAR_FLOOR,
            count: 0.0,
        }
    }

    /// Folds a batch into the statistics.
    pub fn update(&mut self, xs: &[f32]) {
        if xs.is_empty() {
            return;
        }
        let m = Moments::of(xs.iter().map(|&x| f64::from(x)));
        let (n, mean, var) = (m.n as f64, m.mean, m.population_var());
        let delta = mean - self.mean;
        let total = self.count + n;
        let m2 = self.var * self.count + var * n + delta * delta * self.count * n / total;
        self.mean += delta * n / total;
        self.var = m2 / total;
        self.count = total;
    }

    pub fn std(&self) -> f64 {
        (self.var + VAR_FLOOR).sqrt()
    }

    pub fn normalize(&self, x: f32) -> f32 {
        ((f64::from(x) - self.mean) / self.std()) as f32
    }

    pub fn denormalize(&self, x: f32) -> f32 {
        (f64::from(x) * self.std() + self.mean) as f32
    }
}

/// The clipped value loss of eq. 20 for one sample, on the host: the
/// reference the tensor version is tested against. `clip = 0` is the plain
/// squared error.
pub fn clipped_value_loss(v_new: f32, v_old: f32, target: f32, clip: f32) -> f32 {
    let plain = (v_new - target).powi(2);
    if clip <= 0.0 {
        return plain;
    }
    let clipped = v_old + (v_new - v_old).clamp(-clip, clip);
    plain.max((clipped - target).powi(2))
}

/// Normalises to mean 0, standard deviation 1 (population std + 1e-8).
pub fn normalize_in_place(xs: &mut [f32]) {
    if xs.is_empty() {
        return;
    }
    let m = Moments::of(xs.iter().map(|&x| f64::from(x)));
    let (mean, std) = (m.mean, m.population_var().sqrt() + 1e-8);
    for x in xs {
        *x = ((f64::from(*x) - mean) / std) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f32], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((f64::from(*x) - y).abs() < 1e-5, "[{i}] {x} vs {y}");
        }
    }

    /// The trajectory of the next two tests: one stream, 4 steps, bootstrap
    /// V = 4 after the last, with the given episode ends.
    fn four_steps<'a>(
        terminated: &'a [u8],
        truncated: &'a [u8],
        truncated_values: &'a [f32],
    ) -> Rollout<'a> {
        Rollout {
            streams: 1,
            rewards: &[1.0, 2.0, 0.5, -1.0],
            values: &[0.5, 1.0, 2.0, 3.0],
            terminated,
            truncated,
            truncated_values,
            last_values: &[4.0],
        }
    }

    /// One stream, 4 steps: terminated at t = 1 (a new episode starts at
    /// t = 2), then running into the rollout's end (bootstrap from last_values).
    #[test]
    fn gae_by_hand_with_termination_and_rollout_end() {
        let (g, l) = (0.9, 0.5);
        let r = four_steps(&[0, 1, 0, 0], &[0, 0, 0, 0], &[9.0; 4]);
        let (adv, ret) = gae(&r, g, l);
        // t=3: delta = -1 + 0.9*4 - 3 = -0.4;             A3 = -0.4
        // t=2: delta = 0.5 + 0.9*3 - 2 = 1.2;             A2 = 1.2 + 0.45*(-0.4) = 1.02
        // t=1: terminated: delta = 2 - 1 = 1;             A1 = 1 (nothing flows back across the end)
        // t=0: delta = 1 + 0.9*1 - 0.5 = 1.4;             A0 = 1.4 + 0.45*1 = 1.85
        close(&adv, &[1.85, 1.0, 1.02, -0.4]);
        close(&ret, &[2.35, 2.0, 3.02, 2.6]);
    }

    /// The same trajectory truncated (not terminated) at t = 1: the episode's
    /// value is bootstrapped from V(final_obs) = 9, still with no flow across.
    #[test]
    fn gae_truncation_bootstraps_from_the_final_observation() {
        let (g, l) = (0.9, 0.5);
        let r = four_steps(&[0, 0, 0, 0], &[0, 1, 0, 0], &[0.0, 9.0, 0.0, 0.0]);
        let (adv, _) = gae(&r, g, l);
        // t=1: delta = 2 + 0.9*9 - 1 = 9.1; A1 = 9.1
        // t=0: delta = 1 + 0.9*1 - 0.5 = 1.4; A0 = 1.4 + 0.45*9.1 = 5.495
        close(&adv, &[5.495, 9.1, 1.02, -0.4]);
        // Both flags (the ball arrived on the last cycle): termination wins.
        let r2 = Rollout {
            terminated: &[0, 1, 0, 0],
            ..r
        };
        let (adv2, _) = gae(&r2, g, l);
        close(&adv2, &[1.85, 1.0, 1.02, -0.4]);
    }

    /// lambda = 1 gives the discounted n-step return to the bootstrap (eq. 23),
    /// and streams are independent (time-major interleaving).
    #[test]
    fn lambda_one_is_the_n_step_return_and_streams_are_independent() {
        let g = 0.5;
        // Stream 0: rewards 1, 1, 1, bootstrap 8. Stream 1: rewards 0, 0, 4, terminated at the end.
        let rewards = [1.0, 0.0, 1.0, 0.0, 1.0, 4.0];
        let values = [0.3, 0.1, 0.2, 0.7, 0.9, 0.4];
        let r = Rollout {
            streams: 2,
            rewards: &rewards,
            values: &values,
            terminated: &[0, 0, 0, 0, 0, 1],
            truncated: &[0; 6],
            truncated_values: &[0.0; 6],
            last_values: &[8.0, 100.0],
        };
        let (_, ret) = gae(&r, g, 1.0);
        // Stream 0: R0 = 1 + .5 + .25 + .125*8 = 2.75; R1 = 1 + .5 + .25*8 = 3.5; R2 = 1 + .5*8 = 5.
        // Stream 1: R = 0 + 0 + .25*4 = 1; 0 + .5*4 = 2; 4 (the 100 is never used).
        close(&ret, &[2.75, 1.0, 3.5, 2.0, 5.0, 4.0]);
    }

    #[test]
    fn value_norm_matches_batch_statistics() {
        let mut vn = ValueNorm::default();
        vn.update(&[1.0, 2.0, 3.0]);
        vn.update(&[4.0, 5.0]);
        // Data 1..5 (mean 3, population variance 2), blended with the prior
        // (mean 0, var 1) at weight 1e-4.
        let c = 1e-4;
        let total = 5.0 + c;
        let mean = 15.0 / total;
        assert!((vn.mean - mean).abs() < 1e-9, "{}", vn.mean);
        let m2 = c * 1.0 + 10.0 + (0.0f64 - 3.0).powi(2) * c * 5.0 / total;
        assert!((vn.var - m2 / total).abs() < 1e-6, "{}", vn.var);
        let x = 4.5f32;
        assert!((vn.denormalize(vn.normalize(x)) - x).abs() < 1e-5);
        assert!((f64::from(vn.normalize(3.0 + 2.0f32.sqrt())) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn clipped_value_loss_by_hand() {
        // Inside the clip range: plain squared error.
        assert!((clipped_value_loss(1.1, 1.0, 2.0, 0.2) - 0.81).abs() < 1e-6);
        // v moved 0.5 away from v_old towards the target: the clipped
        // prediction (1.2) is farther from the target, so it sets the loss.
        assert!((clipped_value_loss(1.5, 1.0, 2.0, 0.2) - 0.64).abs() < 1e-6);
        // v moved past the target: the plain error (1.0) is the larger one.
        assert!((clipped_value_loss(3.0, 1.0, 2.0, 0.2) - 1.0).abs() < 1e-6);
        // Moving away from the target: unclipped error is larger.
        assert!((clipped_value_loss(0.0, 1.0, 2.0, 0.2) - 4.0).abs() < 1e-6);
        // clip = 0: plain.
        assert!((clipped_value_loss(1.5, 1.0, 2.0, 0.0) - 0.25).abs() < 1e-6);
    }
}
