//! The categorical policy head of discrete actions: log-softmax of the
//! actor's logits and a draw by inverse CDF, on the host in f64 (the
//! rollout's and the evaluation's inference; the update's loss takes the
//! same log-softmax in burn, `update::policy_terms`).

use rand::Rng;
use rand_pcg::Pcg64;

/// Actions of discrete Pistonball: down, hold, up (the head's size when
/// nothing else is asked for; any other environment's count works the same).
pub const N_ACTIONS: usize = 3;

/// The log-softmax's normaliser of one row of logits: log sum exp, in f64.
fn log_normaliser(logits: &[f32]) -> f64 {
    let max = logits
        .iter()
        .fold(f64::NEG_INFINITY, |m, &x| m.max(f64::from(x)));
    logits
        .iter()
        .map(|&x| (f64::from(x) - max).exp())
        .sum::<f64>()
        .ln()
        + max
}

/// log-softmax of one row of logits (one per action), in f64.
pub fn log_probs(logits: &[f32]) -> Vec<f64> {
    let lse = log_normaliser(logits);
    logits.iter().map(|&x| f64::from(x) - lse).collect()
}

/// `log_probs(logits)[a]`, without building the row (it runs per sample).
pub fn log_prob(logits: &[f32], a: usize) -> f64 {
    f64::from(logits[a]) - log_normaliser(logits)
}

/// Samples an action from the softmax of `logits` (inverse CDF), or takes
/// the most likely one when `greedy`; returns it and its log-probability.
/// Allocates nothing: it runs per agent and step.
pub fn choose(logits: &[f32], greedy: bool, rng: &mut Pcg64) -> (usize, f64) {
    let lse = log_normaliser(logits);
    let lp = |a: usize| f64::from(logits[a]) - lse;
    if greedy {
        let mut best = 0;
        for a in 1..logits.len() {
            if lp(a) > lp(best) {
                best = a;
            }
        }
        return (best, lp(best));
    }
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for a in 0..logits.len() {
        acc += lp(a).exp();
        if u < acc {
            return (a, lp(a));
        }
    }
    let last = logits.len() - 1;
    (last, lp(last))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn sampling_follows_the_probabilities_and_greedy_takes_the_mode() {
        let logits = [0.0, (7.0f32).ln(), (2.0f32).ln()];
        let lp = log_probs(&logits);
        let total: f64 = lp.iter().map(|l| l.exp()).sum();
        assert!((total - 1.0).abs() < 1e-12);
        let mut rng = Pcg64::seed_from_u64(1);
        let mut counts = [0usize; 3];
        for _ in 0..20000 {
            let (a, logp) = choose(&logits, false, &mut rng);
            assert_eq!(logp, lp[a]);
            assert_eq!(log_prob(&logits, a), lp[a]);
            counts[a] += 1;
        }
        let freq: Vec<f64> = counts.iter().map(|&c| c as f64 / 20000.0).collect();
        for (f, p) in freq.iter().zip([0.1, 0.7, 0.2]) {
            assert!((f - p).abs() < 0.015, "{freq:?}");
        }
        assert_eq!(choose(&logits, true, &mut rng), (1, lp[1]));
    }
}
