//! The study's statistics on fixed inputs, against values computed by hand or
//! by an independent formula (exact enumeration of the bootstrap distribution).

use host::compare::stats::{
    Bootstrap, Interval, bootstrap_mean, bootstrap_poi, episodes_to_reach, permutation_p_value,
    probability_of_improvement, rolling_mean, success_auc,
};

#[path = "compare_support.rs"]
mod support;
use support::pairwise_poi;

fn boot() -> Bootstrap {
    Bootstrap::tables()
}

/// Type-1 quantile of an exact discrete distribution given as (value, prob):
/// the smallest value whose CDF reaches q. Panics if some CDF value is within
/// `margin` of q, where a Monte Carlo bootstrap could land on either side.
fn exact_quantile(dist: &mut [(f64, f64)], q: f64, margin: f64) -> f64 {
    dist.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut cdf = 0.0;
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for &(v, p) in dist.iter() {
        cdf += p;
        match merged.last_mut() {
            Some(last) if (last.0 - v).abs() < 1e-12 => last.1 = cdf,
            _ => merged.push((v, cdf)),
        }
    }
    for &(_, c) in &merged {
        assert!(
            (c - q).abs() > margin,
            "test input has a CDF step at {c} too close to {q}"
        );
    }
    merged.iter().find(|(_, c)| *c >= q).unwrap().0
}

/// Every ordered resample of `values` (n^n of them, equally likely).
fn all_resamples(values: &[f64]) -> Vec<Vec<f64>> {
    let n = values.len();
    let mut out = Vec::new();
    for code in 0..n.pow(n as u32) {
        let mut c = code;
        out.push(
            (0..n)
                .map(|_| {
                    let v = values[c % n];
                    c /= n;
                    v
                })
                .collect(),
        );
    }
    out
}

#[test]
fn bootstrap_of_zero_one_data_matches_the_binomial_by_hand() {
    // Resample means of [1,1,1,0,0] are K/5 with K ~ Binomial(5, 0.6):
    // F(0) = 0.4^5 = 0.010 < 0.025 <= F(1) = 0.087, so lo = 1/5;
    // F(4) = 1 - 0.6^5 = 0.922 < 0.975 <= F(5) = 1, so hi = 5/5.
    let ci = bootstrap_mean(&[1.0, 1.0, 1.0, 0.0, 0.0], &boot()).unwrap();
    assert_eq!(
        ci,
        Interval {
            estimate: 0.6,
            lo: 0.2,
            hi: 1.0
        }
    );
}

#[test]
fn bootstrap_matches_exact_enumeration() {
    let values = [1.0, 2.0, 4.0, 8.0, 5.0];
    let resamples = all_resamples(&values);
    let p = 1.0 / resamples.len() as f64;
    let mut dist: Vec<(f64, f64)> = resamples
        .iter()
        .map(|r| (r.iter().sum::<f64>() / r.len() as f64, p))
        .collect();
    let lo = exact_quantile(&mut dist, 0.025, 0.003);
    let hi = exact_quantile(&mut dist, 0.975, 0.003);
    let ci = bootstrap_mean(&values, &boot()).unwrap();
    assert!((ci.estimate - 4.0).abs() < 1e-12);
    assert_eq!(
        (ci.lo, ci.hi),
        (lo, hi),
        "exact bootstrap interval is [{lo}, {hi}]"
    );
}

#[test]
fn bootstrap_degenerate_cases() {
    assert_eq!(bootstrap_mean(&[], &boot()), None);
    assert_eq!(
        bootstrap_mean(&[2.5], &boot()),
        Some(Interval {
            estimate: 2.5,
            lo: 2.5,
            hi: 2.5
        })
    );
    assert_eq!(
        bootstrap_mean(&[3.0; 4], &boot()),
        Some(Interval {
            estimate: 3.0,
            lo: 3.0,
            hi: 3.0
        })
    );
}

#[test]
fn bootstrap_is_reproducible_and_depends_on_the_seed() {
    let values = [0.1, 0.5, 0.35, 0.9, 0.2, 0.6];
    let a = bootstrap_mean(&values, &boot()).unwrap();
    assert_eq!(a, bootstrap_mean(&values, &boot()).unwrap());
    // One setting changed at a time: the seed alone, then the resample
    // count alone, each moves the interval (not the point estimate).
    let mut seed_only = boot();
    seed_only.seed += 1;
    let b = bootstrap_mean(&values, &seed_only).unwrap();
    assert_eq!(a.estimate, b.estimate);
    assert!(
        a.lo != b.lo || a.hi != b.hi,
        "a different seed gave the same interval: {a:?}"
    );
    let mut count_only = boot();
    count_only.resamples = 50;
    let c = bootstrap_mean(&values, &count_only).unwrap();
    assert_eq!(a.estimate, c.estimate);
    assert!(
        a.lo != c.lo || a.hi != c.hi,
        "a different resample count gave the same interval: {a:?}"
    );
}

#[test]
fn probability_of_improvement_by_hand() {
    // x = 1: beats 0, loses to 2 and 2 -> 1; x = 2: ties 2 and 2, beats 0 -> 2;
    // x = 3: beats all three -> 3. Total 6 of 9.
    let p = probability_of_improvement(&[1.0, 2.0, 3.0], &[2.0, 2.0, 0.0]).unwrap();
    assert!((p - 6.0 / 9.0).abs() < 1e-12);
    assert_eq!(probability_of_improvement(&[1.0], &[1.0]), Some(0.5));
    assert_eq!(probability_of_improvement(&[], &[1.0]), None);
    // P(A > B) + P(B > A) = 1.
    let q = probability_of_improvement(&[2.0, 2.0, 0.0], &[1.0, 2.0, 3.0]).unwrap();
    assert!((p + q - 1.0).abs() < 1e-12);
}

#[test]
fn poi_interval_matches_exact_enumeration() {
    let xs = [0.4, 0.7, 0.55];
    let ys = [0.5, 0.3, 0.6];
    let rx = all_resamples(&xs);
    let ry = all_resamples(&ys);
    let p = 1.0 / (rx.len() * ry.len()) as f64;
    let mut dist = Vec::new();
    for a in &rx {
        for b in &ry {
            dist.push((pairwise_poi(a, b), p));
        }
    }
    let lo = exact_quantile(&mut dist, 0.025, 0.003);
    let hi = exact_quantile(&mut dist, 0.975, 0.003);
    let ci = bootstrap_poi(&xs, &ys, &boot()).unwrap();
    // By hand: 0.4 beats 0.3; 0.7 beats all; 0.55 beats 0.5 and 0.3 -> 6 of 9.
    assert!((ci.estimate - 6.0 / 9.0).abs() < 1e-12);
    assert_eq!(
        (ci.lo, ci.hi),
        (lo, hi),
        "exact bootstrap interval is [{lo}, {hi}]"
    );
}

#[test]
fn poi_interval_of_complete_separation_is_one() {
    let ci = bootstrap_poi(&[5.0, 6.0, 7.0], &[1.0, 2.0, 3.0], &boot()).unwrap();
    assert_eq!(
        ci,
        Interval {
            estimate: 1.0,
            lo: 1.0,
            hi: 1.0
        }
    );
    assert!(ci.excludes(0.5));
}

#[test]
fn permutation_p_values_by_hand() {
    // Complete separation: only the observed split and its mirror are as
    // extreme, 2 of C(6, 3) = 20 and 2 of C(10, 5) = 252.
    let p3 = permutation_p_value(&[5.0, 6.0, 7.0], &[1.0, 2.0, 3.0], 1).unwrap();
    assert!((p3 - 0.1).abs() < 1e-12, "{p3}");
    let p5 =
        permutation_p_value(&[6.0, 7.0, 8.0, 9.0, 10.0], &[1.0, 2.0, 3.0, 4.0, 5.0], 1).unwrap();
    assert!((p5 - 2.0 / 252.0).abs() < 1e-12, "{p5}");
    // Two seeds each can never reach 0.05: 2 of C(4, 2) = 6.
    let p2 = permutation_p_value(&[3.0, 4.0], &[1.0, 2.0], 1).unwrap();
    assert!((p2 - 1.0 / 3.0).abs() < 1e-12);
    // All equal: every split is as extreme.
    assert_eq!(permutation_p_value(&[1.0, 1.0], &[1.0, 1.0], 1), Some(1.0));
}

#[test]
fn rolling_success_threshold_and_auc_by_hand() {
    let s: Vec<bool> = [0, 1, 1, 0, 1, 1, 1, 1].iter().map(|&v| v == 1).collect();
    // Window 4, full windows end at episodes 4..8 with rates 2/4, 3/4, 3/4, 3/4, 4/4.
    assert_eq!(episodes_to_reach(&s, 4, 0.5), Some(4));
    assert_eq!(episodes_to_reach(&s, 4, 0.75), Some(5));
    assert_eq!(episodes_to_reach(&s, 4, 0.9), Some(8));
    assert_eq!(episodes_to_reach(&s, 4, 1.01), None);
    // A run shorter than the window uses the whole run as its window.
    assert_eq!(episodes_to_reach(&[true, true], 100, 0.9), Some(2));
    // Trailing means with a partial window at the start (window 4):
    // 0, 1/2, 2/3, 2/4, 3/4, 3/4, 3/4, 4/4.
    let r = rolling_mean(
        &s.iter()
            .map(|&b| f64::from(u8::from(b)))
            .collect::<Vec<_>>(),
        4,
    );
    let expected = [0.0, 0.5, 2.0 / 3.0, 0.5, 0.75, 0.75, 0.75, 1.0];
    for (a, b) in r.iter().zip(expected) {
        assert!((a - b).abs() < 1e-12);
    }
    let auc = success_auc(&s, 4).unwrap();
    assert!((auc - expected.iter().sum::<f64>() / 8.0).abs() < 1e-12);
}
