//! The small statistics the tools report: mean and variance, a normal 95%
//! interval, Wilson's interval for a proportion, median and quantile. One
//! home for them, so every report computes a mean (say) the same way.

/// The two-sided 95% normal quantile.
pub const Z95: f64 = 1.96;

/// Count, mean and sum of squared deviations, computed in two passes (the
/// mean first, then the deviations from it: no cancellation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    pub n: usize,
    /// NaN for no values.
    pub mean: f64,
    /// Sum of `(x - mean)^2`.
    pub sum_sq_dev: f64,
}

impl Moments {
    /// The moments of `xs` (iterated twice).
    pub fn of<I>(xs: I) -> Moments
    where
        I: Iterator<Item = f64> + Clone,
    {
        let n = xs.clone().count();
        let mean = xs.clone().sum::<f64>() / n as f64;
        let sum_sq_dev = xs.map(|x| (x - mean).powi(2)).sum::<f64>();
        Moments {
            n,
            mean,
            sum_sq_dev,
        }
    }

    /// The moments of a slice.
    pub fn of_slice(xs: &[f64]) -> Moments {
        Moments::of(xs.iter().copied())
    }

    /// Variance with divisor n (NaN for no values).
    pub fn population_var(&self) -> f64 {
        self.sum_sq_dev / self.n as f64
    }

    /// Variance with divisor n - 1; 0 for fewer than two values.
    pub fn sample_var(&self) -> f64 {
        if self.n > 1 {
            self.sum_sq_dev / (self.n - 1) as f64
        } else {
            0.0
        }
    }

    /// Standard deviation with divisor n - 1; 0 for fewer than two values.
    pub fn sample_std(&self) -> f64 {
        self.sample_var().sqrt()
    }

    /// Half the width of the normal-approximation 95% interval of the mean.
    pub fn ci95_half_width(&self) -> f64 {
        Z95 * self.sample_std() / (self.n as f64).sqrt()
    }
}

/// Arithmetic mean; `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// `(mean, lo, hi)`: the mean and its 95% interval by the normal
/// approximation (sample standard deviation); NaNs for no values.
pub fn mean_ci95(values: &[f64]) -> (f64, f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let m = Moments::of_slice(values);
    let half = m.ci95_half_width();
    (m.mean, m.mean - half, m.mean + half)
}

/// `(p, lo, hi)`: the proportion `successes / n` and its Wilson score 95%
/// interval (well-behaved at 0% and 100%, unlike the normal
/// approximation); NaNs for `n = 0`.
pub fn wilson95(successes: usize, n: usize) -> (f64, f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let (k, n) = (successes as f64, n as f64);
    let z2 = Z95 * Z95;
    let p = k / n;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    (p, (centre - half).max(0.0), (centre + half).min(1.0))
}

/// The median (the mean of the two middle values for an even count); NaN
/// for no values.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[m]
    } else {
        (sorted[m - 1] + sorted[m]) / 2.0
    }
}

/// The q-quantile of sorted values by the inverse empirical CDF: the
/// smallest value whose empirical CDF is at least q (Hyndman and Fan's type
/// 1). No interpolation, so a quantile is always one of the values. Panics
/// on no values.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    sorted[quantile_index(sorted.len(), q)]
}

/// The index [`quantile_sorted`] takes among `n` sorted values (for values
/// that are not `f64`, e.g. durations); 0 for `n = 0`.
pub fn quantile_index(n: usize, q: f64) -> usize {
    // The small slack keeps q * n = 250 (say) from rounding up to 251.
    let rank = ((q * n as f64) - 1e-9).ceil() as usize;
    rank.clamp(1, n.max(1)) - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_by_hand() {
        let m = Moments::of_slice(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((m.n, m.mean, m.sum_sq_dev), (4, 2.5, 5.0));
        assert_eq!(m.population_var(), 1.25);
        assert!((m.sample_var() - 5.0 / 3.0).abs() < 1e-15);
        assert_eq!(Moments::of_slice(&[7.0]).sample_var(), 0.0);
        assert!(Moments::of_slice(&[]).mean.is_nan());
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[1.0, 2.0]), Some(1.5));
    }

    #[test]
    fn intervals_by_hand() {
        let (m, lo, hi) = mean_ci95(&[1.0, 2.0, 3.0, 4.0]);
        // sd = sqrt(5/3); half = 1.96 * sd / 2.
        let half = 1.96 * (5.0f64 / 3.0).sqrt() / 2.0;
        assert!((m - 2.5).abs() < 1e-12);
        assert!((hi - m - half).abs() < 1e-12 && (m - lo - half).abs() < 1e-12);
        let (p, lo, hi) = wilson95(9, 10);
        assert!((p - 0.9).abs() < 1e-12);
        assert!((lo - 0.5958).abs() < 1e-3 && (hi - 0.9821).abs() < 1e-3);
        let (_, lo, hi) = wilson95(0, 10);
        assert!(lo == 0.0 && hi > 0.2);
        assert!(wilson95(0, 0).0.is_nan() && mean_ci95(&[]).0.is_nan());
    }

    #[test]
    fn median_and_quantiles() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
        let sorted: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(quantile_sorted(&sorted, 0.0), 1.0);
        assert_eq!(quantile_sorted(&sorted, 0.25), 3.0);
        assert_eq!(quantile_sorted(&sorted, 0.5), 5.0);
        assert_eq!(quantile_sorted(&sorted, 0.95), 10.0);
        assert_eq!(quantile_sorted(&sorted, 1.0), 10.0);
    }
}
