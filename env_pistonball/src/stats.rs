//! Summary statistics with 95% confidence intervals, for rollouts.

/// z for a two-sided 95% interval.
const Z95: f64 = 1.959_963_984_540_054;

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
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let std = var.sqrt();
    let half = Z95 * std / (n as f64).sqrt();
    Summary {
        n,
        mean,
        std,
        median: median(values),
        ci95: [mean - half, mean + half],
    }
}

/// The median (the mean of the two middle values for an even count).
/// Panics on no values.
pub fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[m]
    } else {
        (sorted[m - 1] + sorted[m]) / 2.0
    }
}

/// Wilson score 95% interval for a proportion of `successes` out of `n`
/// (well-behaved at 0% and 100%, unlike the normal approximation).
pub fn wilson_ci95(successes: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [f64::NAN; 2];
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = Z95 * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;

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
