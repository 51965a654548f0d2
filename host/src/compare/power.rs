//! What a study's design can detect, and how its many comparisons are
//! corrected: Holm's step-down adjustment of a claim's p-values, and the
//! smallest difference between two rows that the report's permutation test
//! finds with a given power at the seed spread a study measured. No I/O.
//!
//! The report's test (stats::permutation_p_value) is a two-sided
//! permutation test of |P(A > B) - 0.5|; without ties P(A > B) is the
//! Mann-Whitney U statistic over |A| |B|, so its null distribution is U's,
//! counted here exactly, and its power under a shift is estimated by
//! simulating U alone (no permutations needed).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Holm's step-down adjustment of `p` (the p-values of one family of
/// comparisons), in the order given: the i-th smallest p is multiplied by
/// m - i + 1, the results are made non-decreasing in that order and capped
/// at 1. Rejecting where the adjusted p is below alpha controls the
/// family-wise error rate at alpha under any dependence between the tests,
/// which the comparisons of a claim have (they share rows).
pub fn holm_adjust(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// The number of ways to split `n_a + n_b` distinct values into groups of
/// `n_a` and `n_b` that give each Mann-Whitney count U = #(a > b), for U
/// from 0 to n_a n_b.
pub fn u_null_counts(n_a: usize, n_b: usize) -> Vec<f64> {
    // f(i, j)[u]: splits of i + j values into i and j with count u; the
    // largest value is either an a (above all j b's: u - j) or a b.
    let cells = n_a * n_b + 1;
    let mut f = vec![vec![vec![0.0f64; cells]; n_b + 1]; n_a + 1];
    for i in 0..=n_a {
        for j in 0..=n_b {
            if i == 0 || j == 0 {
                f[i][j][0] = 1.0;
                continue;
            }
            for u in 0..=i * j {
                let from_a = if u >= j { f[i - 1][j][u - j] } else { 0.0 };
                f[i][j][u] = from_a + f[i][j - 1][u];
            }
        }
    }
    f[n_a][n_b].clone()
}

/// The two-sided permutation p-value of each U (the fraction of splits at
/// least as far from n_a n_b / 2), as stats::permutation_p_value gives it
/// for tie-free values.
pub fn u_p_values(n_a: usize, n_b: usize) -> Vec<f64> {
    let counts = u_null_counts(n_a, n_b);
    let total: f64 = counts.iter().sum();
    let centre = (n_a * n_b) as f64 / 2.0;
    let distance = |u: usize| (u as f64 - centre).abs();
    (0..counts.len())
        .map(|u| {
            let as_far: f64 = (0..counts.len())
                .filter(|&v| distance(v) >= distance(u) - 1e-12)
                .map(|v| counts[v])
                .sum();
            as_far / total
        })
        .collect()
}

/// The smallest p-value the report's permutation test can give for `n_a`
/// seeds against `n_b` (the most extreme split); 1 when a side is empty.
pub fn smallest_p(n_a: usize, n_b: usize) -> f64 {
    if n_a == 0 || n_b == 0 {
        return 1.0;
    }
    u_p_values(n_a, n_b).into_iter().fold(1.0, f64::min)
}

/// The fewest seeds per row (the same on both sides) with which the test
/// can reach p < `alpha`.
pub fn seeds_needed(alpha: f64) -> usize {
    (1..)
        .find(|&n| smallest_p(n, n) < alpha)
        .unwrap_or(usize::MAX)
}

/// What to tell a user before a study of `rows` rows with `seeds` seeds
/// each trains: `None` when its comparisons can reach p < `alpha`, or when
/// it has nothing to compare (one row).
pub fn seed_count_warning(rows: usize, seeds: usize, alpha: f64) -> Option<String> {
    let floor = smallest_p(seeds, seeds);
    if rows < 2 || floor < alpha {
        return None;
    }
    let needed = seeds_needed(alpha);
    Some(format!(
        "with {seeds} seed(s) per row the report's two-sided permutation test can give no p below \
         {floor:.3}, so no difference between rows can be called distinguishable (p < {alpha}); \
         give at least {needed} seeds (--seeds 0..{needed}) for a study that can tell rows apart"
    ))
}

/// One standard normal draw (Box-Muller).
fn normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]: ln is finite
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The probability that the permutation test gives p < `alpha` for `n_a`
/// seeds against `n_b` when one row's per-seed values are the other's
/// shifted by `shift` standard deviations (normal seed noise), estimated
/// from `draws` simulated studies with a fixed RNG seed.
pub fn power(n_a: usize, n_b: usize, shift: f64, alpha: f64, draws: usize) -> f64 {
    let rejects: Vec<bool> = u_p_values(n_a, n_b).iter().map(|&p| p < alpha).collect();
    let mut rng = Pcg64::seed_from_u64(0x9e37_79b9);
    let (mut a, mut b) = (vec![0.0; n_a], vec![0.0; n_b]);
    let mut hits = 0usize;
    for _ in 0..draws {
        a.iter_mut().for_each(|x| *x = shift + normal(&mut rng));
        b.iter_mut().for_each(|y| *y = normal(&mut rng));
        let u: usize = a.iter().map(|x| b.iter().filter(|y| x > *y).count()).sum();
        hits += usize::from(rejects[u]);
    }
    hits as f64 / draws as f64
}

/// Simulated studies per power estimate: the estimate's standard error at
/// power 0.8 is sqrt(0.16 / 20 000) = 0.003.
pub const POWER_DRAWS: usize = 20_000;

/// The smallest shift, in standard deviations of the seed noise, that the
/// test detects with probability `target` (e.g. 0.8) at `alpha`, to within
/// 0.01 SD; `None` when even a shift of 20 SD does not reach it (too few
/// seeds: with 3 against 3 no split reaches p < 0.05). Multiply by the seed
/// SD a study measured to get the detectable difference in its units.
pub fn detectable_shift(n_a: usize, n_b: usize, alpha: f64, target: f64) -> Option<f64> {
    let reaches = |shift: f64| power(n_a, n_b, shift, alpha, POWER_DRAWS) >= target;
    let (mut lo, mut hi) = (0.0, 20.0);
    if n_a == 0 || n_b == 0 || !reaches(hi) {
        return None;
    }
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if reaches(mid) { hi = mid } else { lo = mid }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_reachable_p_is_the_most_extreme_split() {
        // 3 against 3: U = 0 or 9 are 2 of C(6, 3) = 20 splits.
        assert!((smallest_p(3, 3) - 0.1).abs() < 1e-12);
        // 4 against 4: 2 of C(8, 4) = 70.
        assert!((smallest_p(4, 4) - 2.0 / 70.0).abs() < 1e-12);
        assert_eq!(smallest_p(0, 4), 1.0);
        assert_eq!(seeds_needed(0.05), 4);
        assert_eq!(seeds_needed(0.01), 5, "2 / 252 = 0.0079");
    }

    #[test]
    fn a_study_that_cannot_reach_significance_is_told_so_before_it_trains() {
        let three = seed_count_warning(2, 3, 0.05).expect("3 seeds cannot reach 0.05");
        assert!(three.contains("0.100"), "{three}");
        assert!(three.contains("--seeds 0..4"), "{three}");
        assert!(seed_count_warning(2, 1, 0.05).is_some());
        assert_eq!(seed_count_warning(2, 4, 0.05), None);
        assert_eq!(
            seed_count_warning(1, 3, 0.05),
            None,
            "one row: nothing compared"
        );
    }

    #[test]
    fn holm_matches_a_hand_computed_family() {
        // Sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06,
        // 0.04 x 1 = 0.04 -> raised to 0.06 (step-down is monotone).
        let adjusted = holm_adjust(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (a, w) in adjusted.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adjusted:?}");
        }
        assert_eq!(holm_adjust(&[0.6, 0.9]), vec![1.0, 1.0], "capped at 1");
        assert_eq!(holm_adjust(&[]), Vec::<f64>::new());
    }

    #[test]
    fn the_null_counts_are_u_distribution() {
        // 2 against 2: the six splits give U = 0, 1, 2, 2, 3, 4.
        assert_eq!(u_null_counts(2, 2), vec![1.0, 1.0, 2.0, 1.0, 1.0]);
        let counts = u_null_counts(5, 5);
        assert_eq!(counts.iter().sum::<f64>(), 252.0, "C(10, 5) splits");
        assert_eq!(u_null_counts(10, 10).iter().sum::<f64>(), 184_756.0);
    }

    #[test]
    fn five_against_five_fires_on_8_of_252_splits() {
        // Issue 30's count: with 5 seeds a side, U = 0, 1, 2 (and 25, 24,
        // 23) hold 1, 1 and 2 splits each and have p = 2/252, 4/252 and
        // 8/252; U = 3 (3 splits) has p = 14/252 = 0.056. So 2 (1 + 1 + 2)
        // = 8 splits of 252 fire at p < 0.05.
        let counts = u_null_counts(5, 5);
        let p = u_p_values(5, 5);
        let firing: f64 = (0..p.len())
            .filter(|&u| p[u] < 0.05)
            .map(|u| counts[u])
            .sum();
        assert_eq!(firing, 8.0);
        // And it agrees with the report's own test on tie-free values.
        let xs = [5.0, 6.0, 7.0, 8.0, 9.0];
        let ys = [0.0, 1.0, 2.0, 3.0, 4.0];
        let report = crate::compare::stats::permutation_p_value(&xs, &ys, 1).unwrap();
        assert!((report - p[25]).abs() < 1e-12, "{report} vs {}", p[25]);
    }

    #[test]
    fn power_is_the_size_at_no_shift_and_grows_with_it() {
        let counts = u_null_counts(10, 10);
        let p = u_p_values(10, 10);
        let total: f64 = counts.iter().sum();
        let size: f64 = (0..p.len())
            .filter(|&u| p[u] < 0.05)
            .map(|u| counts[u])
            .sum::<f64>()
            / total;
        let at_zero = power(10, 10, 0.0, 0.05, POWER_DRAWS);
        assert!(
            (at_zero - size).abs() < 0.006,
            "{at_zero} vs exact size {size}"
        );
        assert!(size < 0.05 && size > 0.03, "{size}");
        assert!(power(10, 10, 1.0, 0.05, POWER_DRAWS) > power(10, 10, 0.5, 0.05, POWER_DRAWS));
    }

    #[test]
    fn ten_seeds_detect_about_1_3_sd() {
        // The t-test's 80 % shift at 10 + 10 is (t_.975,18 + t_.8,18)
        // sqrt(2 / 10) = (2.101 + 0.862) 0.447 = 1.325 SD; the rank test is
        // a little weaker under normal noise (efficiency 3 / pi = 0.955),
        // and its exact size is below 0.05, so it needs a little more.
        let shift = detectable_shift(10, 10, 0.05, 0.8).unwrap();
        assert!((1.33..1.50).contains(&shift), "{shift}");
        // Five a side need more; three a side can never reach p < 0.05.
        assert!(detectable_shift(5, 5, 0.05, 0.8).unwrap() > shift + 0.4);
        assert_eq!(detectable_shift(3, 3, 0.05, 0.8), None);
    }
}
