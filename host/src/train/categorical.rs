//! The categorical policy head of discrete actions: log-softmax of the
//! actor's logits and a draw by inverse CDF, on the host in f64 (the
//! rollout's and the evaluation's inference; the update's loss takes the
//! same log-softmax in burn, `update::policy_terms`).

use rand::Rng;
use rand_pcg::Pcg64;

/// Actions of discrete Pistonball: down, hold, up (the head's size when
/// nothing else is asked for; any other environment's count works the same).
pub const N_ACTIONS: usize = 3;

/// log-softmax of one row of logits (one per action), in f64.
pub fn log_probs(logits: &[f32]) -> Vec<f64> {
    let max = logits
        .iter()
        .fold(f64::NEG_INFINITY, |m, &x| m.max(f64::from(x)));
    let lse = logits
        .iter()
        .map(|&x| (f64::from(x) - max).exp())
        .sum::<f64>()
        .ln()
        + max;
    logits.iter().map(|&x| f64::from(x) - lse).collect()
}

/// Samples an action from log-probabilities (inverse CDF), or takes the most
/// likely one when `greedy`.
pub fn choose(lp: &[f64], greedy: bool, rng: &mut Pcg64) -> usize {
    if greedy {
        let mut best = 0;
        for a in 1..lp.len() {
            if lp[a] > lp[best] {
                best = a;
            }
        }
        return best;
    }
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (a, l) in lp.iter().enumerate() {
        acc += l.exp();
        if u < acc {
            return a;
        }
    }
    lp.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn sampling_follows_the_probabilities_and_greedy_takes_the_mode() {
        let lp = log_probs(&[0.0, (7.0f32).ln(), (2.0f32).ln()]);
        let total: f64 = lp.iter().map(|l| l.exp()).sum();
        assert!((total - 1.0).abs() < 1e-12);
        let mut rng = Pcg64::seed_from_u64(1);
        let mut counts = [0usize; 3];
        for _ in 0..20000 {
            counts[choose(&lp, false, &mut rng)] += 1;
        }
        let freq: Vec<f64> = counts.iter().map(|&c| c as f64 / 20000.0).collect();
        for (f, p) in freq.iter().zip([0.1, 0.7, 0.2]) {
            assert!((f - p).abs() < 0.015, "{freq:?}");
        }
        assert_eq!(choose(&lp, true, &mut rng), 1);
    }
}
