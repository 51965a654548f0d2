//! Summary statistics with 95% confidence intervals, for rollouts.

use abi::stats::{Moments, wilson95};

/// Mean, spread and a 95% interval of a sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1).
    pub std: f64,
    pub median: f64,
    /// Normal-approximation interval of the mean: mean -+ 1.96 std / sqrt(n).
    pub ci95: [f64; 2],
}

/// Summary of `values` (empty gives NaNs).
pub fn summarize(values: &[f64]) -> Summary {
    let n = values.len();
    if n == 0 {
        return Summary {
            n,
            mean: f64::NAN,
            std: f64::NAN,
            median: f64::NAN,
            ci95: [f64::NAN; 2],
        };
    }
    let m = Moments::of_slice(values);
    let half = m.ci95_half_width();
    Summary {
        n,
        mean: m.mean,
        std: m.sample_std(),
        median: median(values),
        ci95: [m.mean - half, m.mean + half],
    }
}

/// The median (the mean of the two middle values for an even count).
pub use abi::stats::median;

/// Wilson score 95% interval for a proportion of `successes` out of `n`
/// (well-behaved at 0% and 100%, unlike the normal approximation).
pub fn wilson_ci95(successes: usize, n: usize) -> [f64; 2] {
    let (_, lo, hi) = wilson95(successes, n);
    [lo, hi]
}

#[cfg(test)]
mod tests {
    use super::*;
    use abi::stats::Z95;

    #[test]
    fn summary_of_known_sample() {
        let s = summarize(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        assert!((s.std - 1.290_994_448_735_805_6).abs() < 1e-12);
        let half = Z95 * s.std / 2.0;
        assert!((s.ci95[0] - (2.5 - half)).abs() < 1e-12);
    }

    #[test]
    fn wilson_bounds() {
        let [lo, hi] = wilson_ci95(0, 100);
        assert!(lo.abs() < 1e-12, "{lo}");
        assert!(hi > 0.03 && hi < 0.04, "{hi}");
        let [lo, hi] = wilson_ci95(50, 100);
        assert!(lo < 0.5 && hi > 0.5 && (0.5 - lo - (hi - 0.5)).abs() < 1e-12);
    }
}
