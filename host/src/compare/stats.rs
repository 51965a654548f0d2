//! Statistics over seeds: means with percentile-bootstrap confidence
//! intervals, the probability of improvement, rolling success rates, episodes
//! to a success threshold and the area under the success curve.
//!
//! No I/O here: every function takes numbers and returns numbers, so the
//! report's arithmetic can be tested on fixed inputs. Every bootstrap draws
//! from its own RNG seeded from [`Bootstrap::seed`], so the same inputs always
//! give the same interval and reports are reproducible.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;

/// Resamples the report uses for every table interval.
pub const TABLE_RESAMPLES: usize = 10_000;
/// Resamples per plotted point of a learning curve's band (there are a few
/// hundred points per curve, so fewer resamples keep the report fast).
pub const CURVE_RESAMPLES: usize = 1_000;
/// Fixed RNG seed of every bootstrap in the report.
pub const REPORT_SEED: u64 = 0x0063_6c69_706c_6162; // "cliplab" in ASCII
/// Confidence level of every interval.
pub const CONFIDENCE: f64 = 0.95;
/// Rolling window of the success curve (episodes), as in the paper's tables.
pub const ROLLING_WINDOW: usize = 100;

/// How a percentile bootstrap is drawn.
#[derive(Clone, Copy, Debug)]
pub struct Bootstrap {
    pub resamples: usize,
    pub seed: u64,
    /// Two-sided confidence level, e.g. 0.95.
    pub confidence: f64,
}

impl Bootstrap {
    /// The settings of the report's tables.
    pub fn tables() -> Self {
        Bootstrap {
            resamples: TABLE_RESAMPLES,
            seed: REPORT_SEED,
            confidence: CONFIDENCE,
        }
    }

    /// The settings of the report's curve bands.
    pub fn curves() -> Self {
        Bootstrap {
            resamples: CURVE_RESAMPLES,
            seed: REPORT_SEED,
            confidence: CONFIDENCE,
        }
    }

    fn rng(&self) -> Pcg64 {
        Pcg64::seed_from_u64(self.seed)
    }

    fn lower_q(&self) -> f64 {
        (1.0 - self.confidence) / 2.0
    }

    fn upper_q(&self) -> f64 {
        1.0 - self.lower_q()
    }
}

/// A point estimate with its confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    pub estimate: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// True when the interval lies entirely on one side of `value`.
    pub fn excludes(&self, value: f64) -> bool {
        self.lo > value || self.hi < value
    }
}

pub use abi::stats::{mean, quantile_sorted};

fn percentile_interval(estimate: f64, mut draws: Vec<f64>, boot: &Bootstrap) -> Interval {
    draws.sort_by(f64::total_cmp);
    Interval {
        estimate,
        lo: quantile_sorted(&draws, boot.lower_q()),
        hi: quantile_sorted(&draws, boot.upper_q()),
    }
}

/// Mean of `values` with a percentile-bootstrap interval: `boot.resamples`
/// times, draw `values.len()` values with replacement and take their mean;
/// the interval is the (1 - c)/2 and (1 + c)/2 quantiles of those means.
/// `None` for no values. One value gives the degenerate interval [x, x].
pub fn bootstrap_mean(values: &[f64], boot: &Bootstrap) -> Option<Interval> {
    let estimate = mean(values)?;
    let mut rng = boot.rng();
    let n = values.len();
    let draws = (0..boot.resamples.max(1))
        .map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    Some(percentile_interval(estimate, draws, boot))
}

/// Probability of improvement of X over Y: P(X > Y) + 0.5 P(X = Y) for X
/// drawn uniformly from `xs` and Y from `ys` (the Mann-Whitney U statistic
/// divided by |xs| |ys|). `None` if either side is empty.
pub fn probability_of_improvement(xs: &[f64], ys: &[f64]) -> Option<f64> {
    if xs.is_empty() || ys.is_empty() {
        return None;
    }
    let mut score = 0.0;
    for x in xs {
        for y in ys {
            score += pair_score(*x, *y);
        }
    }
    Some(score / (xs.len() * ys.len()) as f64)
}

/// One pair's share of the probability of improvement: 1 if x beats y, 1/2
/// for a tie, 0 otherwise (also when either is NaN).
fn pair_score(x: f64, y: f64) -> f64 {
    match x.partial_cmp(&y) {
        Some(std::cmp::Ordering::Greater) => 1.0,
        Some(std::cmp::Ordering::Equal) => 0.5,
        _ => 0.0,
    }
}

/// Probability of improvement with a percentile-bootstrap interval: each
/// resample draws `xs` and `ys` independently with replacement (each
/// objective's seeds are its own sample) and recomputes the probability.
pub fn bootstrap_poi(xs: &[f64], ys: &[f64], boot: &Bootstrap) -> Option<Interval> {
    let estimate = probability_of_improvement(xs, ys)?;
    let mut rng = boot.rng();
    let mut rx = vec![0.0; xs.len()];
    let mut ry = vec![0.0; ys.len()];
    let draws = (0..boot.resamples.max(1))
        .map(|_| {
            rx.iter_mut()
                .for_each(|v| *v = xs[rng.random_range(0..xs.len())]);
            ry.iter_mut()
                .for_each(|v| *v = ys[rng.random_range(0..ys.len())]);
            probability_of_improvement(&rx, &ry).unwrap_or(0.5)
        })
        .collect();
    Some(percentile_interval(estimate, draws, boot))
}

/// Most label splits [`permutation_p_value`] enumerates exactly; above this
/// it draws this many random splits instead (seeded, so still reproducible).
pub const MAX_EXACT_SPLITS: u64 = 200_000;

/// Two-sided permutation test of "X and Y come from the same distribution"
/// with the statistic |PoI - 0.5|: the fraction of all ways to split the
/// pooled values into groups of |xs| and |ys| whose statistic is at least the
/// observed one. Exact (every split enumerated) up to [`MAX_EXACT_SPLITS`]
/// splits. It guards against the percentile bootstrap's overconfidence with
/// few seeds: with 2 seeds each, complete separation gives a bootstrap
/// interval of [1, 1] but a p-value of 1/3.
pub fn permutation_p_value(xs: &[f64], ys: &[f64], seed: u64) -> Option<f64> {
    let observed = (probability_of_improvement(xs, ys)? - 0.5).abs();
    let pooled: Vec<f64> = xs.iter().chain(ys).copied().collect();
    let (n, k) = (pooled.len(), xs.len());
    // A split's PoI needs no comparisons: a value's score against the whole
    // pool (1 per value it exceeds, 1/2 per tie, as in
    // [`probability_of_improvement`]), summed over one side, counts its wins
    // over the other side plus one point per pair inside its own side (one
    // of the two wins, or both tie at 1/2). NaN compares as nothing, so only
    // pairs of numbers count. Every term is a multiple of 1/2, so the sum is
    // exact and the statistic is bit for bit the pairwise one.
    let pool_scores: Vec<f64> = pooled
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let others = pooled.iter().enumerate().filter(|&(j, _)| j != i);
            others.map(|(_, y)| pair_score(*x, *y)).sum()
        })
        .collect();
    let pairs_across = (k * (n - k)) as f64;
    let as_extreme = |chosen: &[usize]| {
        let (mut sum, mut numbers) = (0.0, 0usize);
        for &i in chosen {
            sum += pool_scores[i];
            numbers += usize::from(!pooled[i].is_nan());
        }
        let pairs_inside = (numbers * numbers.saturating_sub(1) / 2) as f64;
        let stat = ((sum - pairs_inside) / pairs_across - 0.5).abs();
        stat >= observed - 1e-12
    };
    if binomial(n as u64, k as u64) <= MAX_EXACT_SPLITS {
        let (mut hits, mut total) = (0u64, 0u64);
        for_each_combination(n, k, &mut |chosen| {
            total += 1;
            hits += u64::from(as_extreme(chosen));
        });
        Some(hits as f64 / total as f64)
    } else {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut order: Vec<usize> = (0..n).collect();
        let draws = MAX_EXACT_SPLITS;
        let mut hits = 0u64;
        for _ in 0..draws {
            // Partial Fisher-Yates: the first k of `order` are a uniform k-subset.
            for i in 0..k {
                let j = rng.random_range(i..n);
                order.swap(i, j);
            }
            hits += u64::from(as_extreme(&order[..k]));
        }
        // Counting the observed split itself keeps a Monte Carlo p-value above zero.
        Some((hits + 1) as f64 / (draws + 1) as f64)
    }
}

fn binomial(n: u64, k: u64) -> u64 {
    let k = k.min(n - k.min(n));
    let mut c: u64 = 1;
    for i in 0..k {
        c = c.saturating_mul(n - i) / (i + 1);
        if c > MAX_EXACT_SPLITS * 1000 {
            return u64::MAX;
        }
    }
    c
}

fn for_each_combination(n: usize, k: usize, f: &mut dyn FnMut(&[usize])) {
    fn go(start: usize, n: usize, k: usize, chosen: &mut Vec<usize>, f: &mut dyn FnMut(&[usize])) {
        if chosen.len() == k {
            f(chosen);
            return;
        }
        for i in start..=(n - (k - chosen.len())) {
            chosen.push(i);
            go(i + 1, n, k, chosen, f);
            chosen.pop();
        }
    }
    go(0, n, k, &mut Vec::with_capacity(k), f);
}

/// Trailing rolling mean: element i (0-based) is the mean of
/// `values[i + 1 - w ..= i]` with w = min(window, i + 1), so the first
/// elements average over the episodes seen so far.
pub fn rolling_mean(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

/// The window that [`episodes_to_reach`] and the last-window means use for a
/// run of `episodes` episodes: [`ROLLING_WINDOW`], or the whole run if shorter.
pub fn full_window(window: usize, episodes: usize) -> usize {
    window.min(episodes).max(1)
}

/// The first episode (1-based) at which the success rate over the last
/// w = min(window, len) episodes reaches `threshold`, counting only full
/// windows (episodes w, w + 1, ...), so one lucky first episode does not count
/// as "reached 0.9". `None` if it never does.
pub fn episodes_to_reach(success: &[bool], window: usize, threshold: f64) -> Option<usize> {
    if success.is_empty() {
        return None;
    }
    let w = full_window(window, success.len());
    let mut hits = 0usize;
    for (i, s) in success.iter().enumerate() {
        hits += usize::from(*s);
        if i >= w {
            hits -= usize::from(success[i - w]);
        }
        // Integer hits against threshold * w: the slack absorbs 0.9 * 100 = 90.00000000000001.
        if i + 1 >= w && hits as f64 >= threshold * w as f64 - 1e-9 {
            return Some(i + 1);
        }
    }
    None
}

/// Area under the success curve, normalised to [0, 1]: the mean over all
/// episodes of the trailing rolling success rate of [`rolling_mean`] (the
/// curve the report plots). `None` for no episodes.
pub fn success_auc(success: &[bool], window: usize) -> Option<f64> {
    let as_f64: Vec<f64> = success.iter().map(|s| f64::from(u8::from(*s))).collect();
    mean(&rolling_mean(&as_f64, window))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_is_inverse_cdf() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.25), 1.0);
        assert_eq!(quantile_sorted(&v, 0.26), 2.0);
        assert_eq!(quantile_sorted(&v, 1.0), 4.0);
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
    }

    #[test]
    fn rolling_mean_uses_partial_window_at_start() {
        let r = rolling_mean(&[1.0, 0.0, 1.0, 1.0], 2);
        assert_eq!(r, vec![1.0, 0.5, 0.5, 1.0]);
    }

    #[test]
    fn reach_counts_only_full_windows() {
        let s = [true, false, true, true];
        assert_eq!(episodes_to_reach(&s, 2, 0.9), Some(4));
        assert_eq!(episodes_to_reach(&s, 2, 0.5), Some(2));
        assert_eq!(episodes_to_reach(&[false; 5], 2, 0.5), None);
    }

    /// The permutation test as first written: every split's PoI from its
    /// pairwise comparisons.
    fn permutation_p_value_pairwise(xs: &[f64], ys: &[f64]) -> f64 {
        let observed = (probability_of_improvement(xs, ys).unwrap() - 0.5).abs();
        let pooled: Vec<f64> = xs.iter().chain(ys).copied().collect();
        let (mut hits, mut total) = (0u64, 0u64);
        for_each_combination(pooled.len(), xs.len(), &mut |chosen| {
            let a: Vec<f64> = chosen.iter().map(|&i| pooled[i]).collect();
            let b: Vec<f64> = (0..pooled.len())
                .filter(|i| !chosen.contains(i))
                .map(|i| pooled[i])
                .collect();
            let stat = (probability_of_improvement(&a, &b).unwrap() - 0.5).abs();
            total += 1;
            hits += u64::from(stat >= observed - 1e-12);
        });
        hits as f64 / total as f64
    }

    #[test]
    fn the_pool_score_permutation_test_equals_the_pairwise_one_bit_for_bit() {
        let mut rng = Pcg64::seed_from_u64(7);
        for case in 0..60 {
            let (k, m) = (1 + case % 6, 1 + (case / 6) % 7);
            // Few distinct values, so ties are common; a NaN now and then.
            let mut draw = |_| match rng.random_range(0..12) {
                0 => f64::NAN,
                v => f64::from(v % 5) * 0.25,
            };
            let xs: Vec<f64> = (0..k).map(&mut draw).collect();
            let ys: Vec<f64> = (0..m).map(&mut draw).collect();
            let fast = permutation_p_value(&xs, &ys, 1).unwrap();
            let slow = permutation_p_value_pairwise(&xs, &ys);
            assert_eq!(fast.to_bits(), slow.to_bits(), "{xs:?} against {ys:?}");
        }
    }
}
