//! From the runs' metrics to every number in the report: per-seed summaries,
//! per-objective means with confidence intervals, learning speed, pairwise
//! probabilities of improvement with a verdict on seed noise, and the
//! learning-curve bands. No I/O.

use serde::Serialize;

use super::metrics::{RunMetrics, UpdateRow};
use super::stats::{
    Bootstrap, Interval, ROLLING_WINDOW, bootstrap_mean, bootstrap_poi, episodes_to_reach,
    full_window, permutation_p_value, rolling_mean, success_auc,
};
use super::study::Variant;

/// Success thresholds of the learning-speed table.
pub const REACH_THRESHOLDS: [f64; 2] = [0.5, 0.9];
/// Significance level of the permutation test in the seed-noise verdict.
pub const ALPHA: f64 = 0.05;

/// One finished cell's metrics.
#[derive(Clone, Debug)]
pub struct SeedRun {
    pub seed: u64,
    pub metrics: RunMetrics,
}

/// All seeds of one table row at one piston count.
#[derive(Clone, Debug)]
pub struct VariantRuns {
    pub variant: Variant,
    pub runs: Vec<SeedRun>,
    /// Only cells a narrower rerun set aside (the report marks the row).
    pub set_aside: bool,
}

impl VariantRuns {
    /// The row's name in tables and legends.
    pub fn label(&self) -> String {
        if self.set_aside {
            format!("{} (set aside)", self.variant.label())
        } else {
            self.variant.label()
        }
    }
}

/// Everything trained at one piston (agent) count.
#[derive(Clone, Debug)]
pub struct PistonRuns {
    pub n_pistons: u32,
    /// What the agents are called: `pistons`, or a study's own word.
    pub agents: String,
    pub variants: Vec<VariantRuns>,
}

/// Average episode length, return and success rate over some episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Averages {
    pub length: f64,
    pub ret: f64,
    pub success: f64,
}

/// [`Averages`] as mean and interval over seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AveragesCi {
    pub length: Interval,
    pub ret: Interval,
    pub success: Interval,
}

/// One seed's summary numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeedStats {
    pub seed: u64,
    pub episodes: usize,
    /// Episodes in the "last" window: min(100, episodes).
    pub last_window: usize,
    pub last: Averages,
    pub whole: Averages,
    /// First episode at which the rolling success reaches each of [`REACH_THRESHOLDS`].
    pub reach: Vec<Option<usize>>,
    pub auc: f64,
    /// Mean clip fraction of the updates in the "last" window (the level
    /// the paper's Fig. 5 says it settles at); `None` without updates there.
    pub late_clip_fraction: Option<f64>,
    /// Mean policy entropy of the same updates; `None` where the metrics
    /// lack it (runs older than the entropy column).
    pub late_entropy: Option<f64>,
}

/// Episodes to a success threshold over seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReachStats {
    pub threshold: f64,
    pub reached: usize,
    pub of: usize,
    /// Mean (and interval) over the seeds that reached it.
    pub episodes: Option<Interval>,
}

/// One table row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VariantStats {
    pub label: String,
    pub variant: Variant,
    pub seeds: Vec<SeedStats>,
    pub last: Option<AveragesCi>,
    pub whole: Option<AveragesCi>,
    pub reach: Vec<ReachStats>,
    pub auc: Option<Interval>,
}

/// P(A > B) for one pair of rows on one per-seed metric.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairComparison {
    pub a: String,
    pub b: String,
    pub poi: Interval,
    /// Two-sided permutation p-value of "A and B do not differ".
    pub p_value: f64,
    /// The PoI interval excludes 0.5 and p < [`ALPHA`].
    pub distinguishable: bool,
}

/// A per-seed metric the pairwise comparison uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum PairMetric {
    LastSuccess,
    SuccessAuc,
    WholeReturn,
}

impl PairMetric {
    pub const ALL: [PairMetric; 3] = [
        PairMetric::LastSuccess,
        PairMetric::SuccessAuc,
        PairMetric::WholeReturn,
    ];

    pub fn description(self) -> &'static str {
        match self {
            PairMetric::LastSuccess => "success rate over the last 100 episodes",
            PairMetric::SuccessAuc => "area under the success curve",
            // Success and speed together: every step costs the time penalty.
            PairMetric::WholeReturn => "average episode return over the whole run",
        }
    }

    fn of(self, s: &SeedStats) -> f64 {
        match self {
            PairMetric::LastSuccess => s.last.success,
            PairMetric::SuccessAuc => s.auc,
            PairMetric::WholeReturn => s.whole.ret,
        }
    }
}

/// All comparisons at one piston count on one metric, and the verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairTable {
    pub metric: PairMetric,
    pub pairs: Vec<PairComparison>,
    pub verdict: String,
}

/// Everything the report says about one piston count.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PistonStats {
    pub n_pistons: u32,
    /// What the agents are called (written out only where they are not
    /// pistons, so Pistonball reports read as before).
    #[serde(skip_serializing_if = "are_pistons")]
    pub agents: String,
    pub rows: Vec<VariantStats>,
    pub pair_tables: Vec<PairTable>,
}

fn averages(m: &RunMetrics, from: usize) -> Averages {
    let slice = &m.episodes[from..];
    let n = slice.len().max(1) as f64;
    Averages {
        length: slice.iter().map(|e| e.length).sum::<f64>() / n,
        ret: slice.iter().map(|e| e.ret).sum::<f64>() / n,
        success: slice.iter().filter(|e| e.success).count() as f64 / n,
    }
}

/// One run's numbers; `None` for a run without episodes.
pub fn seed_stats(seed: u64, m: &RunMetrics) -> Option<SeedStats> {
    let episodes = m.episodes.len();
    if episodes == 0 {
        return None;
    }
    let last_window = full_window(ROLLING_WINDOW, episodes);
    let success = m.successes();
    Some(SeedStats {
        seed,
        episodes,
        last_window,
        last: averages(m, episodes - last_window),
        whole: averages(m, 0),
        reach: REACH_THRESHOLDS
            .iter()
            .map(|&t| episodes_to_reach(&success, ROLLING_WINDOW, t))
            .collect(),
        auc: success_auc(&success, ROLLING_WINDOW)?,
        late_clip_fraction: late_mean(m, (episodes - last_window) as u64, |u| {
            Some(u.clip_fraction)
        }),
        late_entropy: late_mean(m, (episodes - last_window) as u64, |u| u.entropy),
    })
}

/// Mean of an update quantity over the updates made after episode `after`;
/// `None` without such updates or when any of them lacks the quantity.
fn late_mean(m: &RunMetrics, after: u64, value: impl Fn(&UpdateRow) -> Option<f64>) -> Option<f64> {
    let late: Option<Vec<f64>> = m
        .updates
        .iter()
        .filter(|u| u.episodes > after)
        .map(value)
        .collect();
    super::stats::mean(&late?)
}

fn averages_ci(
    seeds: &[SeedStats],
    pick: impl Fn(&SeedStats) -> Averages,
    boot: &Bootstrap,
) -> Option<AveragesCi> {
    let column =
        |f: &dyn Fn(Averages) -> f64| -> Vec<f64> { seeds.iter().map(|s| f(pick(s))).collect() };
    Some(AveragesCi {
        length: bootstrap_mean(&column(&|a| a.length), boot)?,
        ret: bootstrap_mean(&column(&|a| a.ret), boot)?,
        success: bootstrap_mean(&column(&|a| a.success), boot)?,
    })
}

/// One row's statistics over its seeds.
pub fn variant_stats(runs: &VariantRuns, boot: &Bootstrap) -> VariantStats {
    let seeds: Vec<SeedStats> = runs
        .runs
        .iter()
        .filter_map(|r| seed_stats(r.seed, &r.metrics))
        .collect();
    let reach = REACH_THRESHOLDS
        .iter()
        .enumerate()
        .map(|(i, &threshold)| {
            let hit: Vec<f64> = seeds
                .iter()
                .filter_map(|s| s.reach[i])
                .map(|e| e as f64)
                .collect();
            ReachStats {
                threshold,
                reached: hit.len(),
                of: seeds.len(),
                episodes: bootstrap_mean(&hit, boot),
            }
        })
        .collect();
    let aucs: Vec<f64> = seeds.iter().map(|s| s.auc).collect();
    VariantStats {
        label: runs.label(),
        variant: runs.variant.clone(),
        last: averages_ci(&seeds, |s| s.last, boot),
        whole: averages_ci(&seeds, |s| s.whole, boot),
        reach,
        auc: bootstrap_mean(&aucs, boot),
        seeds,
    }
}

/// Every pair (a, b), a listed before b, on `metric`.
pub fn compare_pairs(
    rows: &[VariantStats],
    metric: PairMetric,
    boot: &Bootstrap,
) -> Vec<PairComparison> {
    let mut pairs = Vec::new();
    for (i, a) in rows.iter().enumerate() {
        for b in &rows[i + 1..] {
            let xs: Vec<f64> = a.seeds.iter().map(|s| metric.of(s)).collect();
            let ys: Vec<f64> = b.seeds.iter().map(|s| metric.of(s)).collect();
            let (Some(poi), Some(p_value)) = (
                bootstrap_poi(&xs, &ys, boot),
                permutation_p_value(&xs, &ys, boot.seed),
            ) else {
                continue;
            };
            pairs.push(PairComparison {
                a: a.label.clone(),
                b: b.label.clone(),
                poi,
                p_value,
                distinguishable: poi.excludes(0.5) && p_value < ALPHA,
            });
        }
    }
    pairs
}

fn are_pistons(agents: &str) -> bool {
    agents == "pistons"
}

/// The plain-language verdict for one piston count and metric.
pub fn verdict(
    n_pistons: u32,
    agents: &str,
    rows: &[VariantStats],
    metric: PairMetric,
    pairs: &[PairComparison],
) -> String {
    let seed_counts: Vec<usize> = rows.iter().map(|r| r.seeds.len()).collect();
    let (min_seeds, max_seeds) = (
        seed_counts.iter().copied().min().unwrap_or(0),
        seed_counts.iter().copied().max().unwrap_or(0),
    );
    let seeds = if min_seeds == max_seeds {
        format!("{min_seeds} seeds each")
    } else {
        format!("{min_seeds} to {max_seeds} seeds each")
    };
    let head = format!("{n_pistons} {agents}, {} ({seeds})", metric.description());
    if pairs.is_empty() {
        return format!(
            "{head}: nothing to compare (fewer than two objectives with finished runs)."
        );
    }
    let winner = |p: &PairComparison| {
        let (hi, lo, poi) = if p.poi.estimate > 0.5 {
            (&p.a, &p.b, p.poi)
        } else {
            (
                &p.b,
                &p.a,
                Interval {
                    estimate: 1.0 - p.poi.estimate,
                    lo: 1.0 - p.poi.hi,
                    hi: 1.0 - p.poi.lo,
                },
            )
        };
        format!(
            "{hi} > {lo} (P = {:.2} [{:.2}, {:.2}], p = {:.3})",
            poi.estimate, poi.lo, poi.hi, p.p_value
        )
    };
    let clear: Vec<String> = pairs
        .iter()
        .filter(|p| p.distinguishable)
        .map(winner)
        .collect();
    let unclear = pairs.len() - clear.len();
    let mut s = head + ": ";
    if clear.is_empty() {
        s.push_str(&format!(
            "no difference is distinguishable from seed noise (all {} pairs have a PoI interval containing 0.5 or p >= {ALPHA}).",
            pairs.len()
        ));
    } else {
        s.push_str(&format!(
            "distinguishable from seed noise: {}.",
            clear.join("; ")
        ));
        if unclear > 0 {
            s.push_str(&format!(
                " The other {unclear} of {} pairs are not.",
                pairs.len()
            ));
        } else {
            s.push_str(" Every pair is.");
        }
    }
    // The smallest two-sided permutation p with n seeds a side is
    // 2 / C(2n, n): 1/3 and 1/10 for 2 and 3 seeds, 1/35 for 4.
    if super::power::smallest_p(max_seeds, max_seeds) >= ALPHA {
        s.push_str(&format!(
            " With {max_seeds} or fewer seeds per objective the permutation test cannot reach p < {ALPHA}, \
             so no pair can be called distinguishable: run more seeds."
        ));
    }
    s
}

/// The statistics of every piston count.
pub fn analyse(pistons: &[PistonRuns], boot: &Bootstrap) -> Vec<PistonStats> {
    pistons
        .iter()
        .map(|p| {
            let rows: Vec<VariantStats> =
                p.variants.iter().map(|v| variant_stats(v, boot)).collect();
            let pair_tables = PairMetric::ALL
                .iter()
                .map(|&metric| {
                    let pairs = compare_pairs(&rows, metric, boot);
                    let verdict = verdict(p.n_pistons, &p.agents, &rows, metric, &pairs);
                    PairTable {
                        metric,
                        pairs,
                        verdict,
                    }
                })
                .collect();
            PistonStats {
                n_pistons: p.n_pistons,
                agents: p.agents.clone(),
                rows,
                pair_tables,
            }
        })
        .collect()
}

/// A learning-curve quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveMetric {
    ClipFraction,
    Length,
    Return,
    Success,
    /// Share of samples where the clipping branch sets L (Fig. 5's other reading).
    ActiveClipFraction,
    /// Mean of the plugin's L per update (Fig. 7's policy loss, sign as L).
    PolicyObjective,
    ValueLoss,
    /// -L + c1 L_value - c2 entropy (Fig. 7's total loss).
    TotalLoss,
    /// The policy's mean entropy per update: how far from uniform the
    /// entropy bonus lets it move (no paper counterpart).
    Entropy,
}

impl CurveMetric {
    /// The curves every report draws.
    pub const ALL: [CurveMetric; 4] = [
        CurveMetric::ClipFraction,
        CurveMetric::Length,
        CurveMetric::Return,
        CurveMetric::Success,
    ];

    /// Per-update curves drawn where the metrics have them (the paper's
    /// Figs. 5 and 7, and the entropy, which the paper does not draw).
    pub const UPDATES: [CurveMetric; 5] = [
        CurveMetric::ActiveClipFraction,
        CurveMetric::PolicyObjective,
        CurveMetric::ValueLoss,
        CurveMetric::TotalLoss,
        CurveMetric::Entropy,
    ];

    /// File-name fragment.
    pub fn slug(self) -> &'static str {
        match self {
            CurveMetric::ClipFraction => "clip_fraction",
            CurveMetric::Length => "length",
            CurveMetric::Return => "return",
            CurveMetric::Success => "success",
            CurveMetric::ActiveClipFraction => "active_clip_fraction",
            CurveMetric::PolicyObjective => "policy_objective",
            CurveMetric::ValueLoss => "value_loss",
            CurveMetric::TotalLoss => "total_loss",
            CurveMetric::Entropy => "entropy",
        }
    }

    /// Axis label.
    pub fn axis(self) -> &'static str {
        match self {
            CurveMetric::ClipFraction => "clip fraction (|r - 1| > e)",
            CurveMetric::Length => "episode length",
            CurveMetric::Return => "episode return",
            CurveMetric::Success => "success rate",
            CurveMetric::ActiveClipFraction => "active clip fraction (clip branch sets L)",
            CurveMetric::PolicyObjective => "policy objective mean L",
            CurveMetric::ValueLoss => "value loss",
            CurveMetric::TotalLoss => "total loss -L + c1 L_V - c2 H",
            CurveMetric::Entropy => "policy entropy H (nats)",
        }
    }

    /// Whether the curve starts at 0 (fractions).
    pub fn from_zero(self) -> bool {
        matches!(
            self,
            CurveMetric::ClipFraction | CurveMetric::ActiveClipFraction
        )
    }

    /// One seed's per-episode series, smoothed by the trailing rolling mean
    /// over [`ROLLING_WINDOW`] episodes; per-update quantities are `None`
    /// before the first update (and where the metrics lack them).
    pub fn series(self, m: &RunMetrics) -> Vec<Option<f64>> {
        let smooth = |v: Vec<f64>| {
            rolling_mean(&v, ROLLING_WINDOW)
                .into_iter()
                .map(Some)
                .collect()
        };
        match self {
            CurveMetric::Length => smooth(m.lengths()),
            CurveMetric::Return => smooth(m.returns()),
            CurveMetric::Success => smooth(
                m.successes()
                    .iter()
                    .map(|s| f64::from(u8::from(*s)))
                    .collect(),
            ),
            CurveMetric::ClipFraction => smooth_updates(m.clip_fraction_per_episode()),
            CurveMetric::ActiveClipFraction => {
                smooth_updates(m.update_value_per_episode(|u| u.active_clip_fraction))
            }
            CurveMetric::PolicyObjective => {
                smooth_updates(m.update_value_per_episode(|u| u.policy_objective))
            }
            CurveMetric::ValueLoss => smooth_updates(m.update_value_per_episode(|u| u.value_loss)),
            CurveMetric::TotalLoss => {
                smooth_updates(m.update_value_per_episode(|u| m.total_loss(u)))
            }
            CurveMetric::Entropy => smooth_updates(m.update_value_per_episode(|u| u.entropy)),
        }
    }
}

/// Rolling mean of a per-episode series of update values from its first
/// value on; all `None` when any later value is missing (an old run).
fn smooth_updates(raw: Vec<Option<f64>>) -> Vec<Option<f64>> {
    let first = raw.iter().position(Option::is_some).unwrap_or(raw.len());
    let Some(known) = raw[first..].iter().copied().collect::<Option<Vec<f64>>>() else {
        return vec![None; raw.len()];
    };
    std::iter::repeat_n(None, first)
        .chain(rolling_mean(&known, ROLLING_WINDOW).into_iter().map(Some))
        .collect()
}

/// One row's curve: (episode, mean over seeds with interval).
#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, Interval)>,
}

/// One piston count's curves.
#[derive(Clone, Debug)]
pub struct CurvePanel {
    pub n_pistons: u32,
    /// What the agents are called ([`PistonRuns::agents`]).
    pub agents: String,
    pub curves: Vec<Curve>,
}

impl CurvePanel {
    /// The panel's title: `15 pistons`, `3 walkers`.
    pub fn title(&self) -> String {
        format!("{} {}", self.n_pistons, self.agents)
    }
}

/// Episodes (1-based) at which curves are drawn: about `max_points` evenly
/// spaced, always including the last.
pub fn sample_episodes(episodes: usize, max_points: usize) -> Vec<usize> {
    if episodes == 0 {
        return Vec::new();
    }
    let step = episodes.div_ceil(max_points.max(1));
    let mut xs: Vec<usize> = (1..=episodes).step_by(step).collect();
    if xs.last() != Some(&episodes) {
        xs.push(episodes);
    }
    xs
}

/// Mean over seeds with a bootstrap band, at sampled episodes, for every row
/// of every piston count. A point is drawn only where every seed has a value.
pub fn learning_curves(
    pistons: &[PistonRuns],
    metric: CurveMetric,
    max_points: usize,
    boot: &Bootstrap,
) -> Vec<CurvePanel> {
    pistons
        .iter()
        .map(|p| CurvePanel {
            n_pistons: p.n_pistons,
            agents: p.agents.clone(),
            curves: p
                .variants
                .iter()
                .filter(|v| !v.runs.is_empty())
                .map(|v| {
                    let series: Vec<Vec<Option<f64>>> =
                        v.runs.iter().map(|r| metric.series(&r.metrics)).collect();
                    let episodes = series.iter().map(Vec::len).min().unwrap_or(0);
                    let points = sample_episodes(episodes, max_points)
                        .into_iter()
                        .filter_map(|x| {
                            let values: Option<Vec<f64>> =
                                series.iter().map(|s| s[x - 1]).collect();
                            Some((x as f64, bootstrap_mean(&values?, boot)?))
                        })
                        .collect();
                    Curve {
                        label: v.label(),
                        points,
                    }
                })
                .collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::metrics::parse_metrics;

    /// 150 episodes, one update after each, whose clip fraction and entropy
    /// step at episode 50: the last 100-episode window holds only the second
    /// level, so the late means must be exactly it.
    fn stepped_run(entropy_from: usize) -> String {
        let mut text = String::new();
        for e in 1..=150 {
            let (clip, entropy) = if e <= 50 { (0.5, 1.1) } else { (0.1, 0.7) };
            text += &format!(
                "{{\"type\":\"episode\",\"episode\":{e},\"length\":10,\"return\":1,\"success\":false}}\n"
            );
            let entropy = if e >= entropy_from {
                format!(",\"entropy\":{entropy}")
            } else {
                String::new()
            };
            text += &format!(
                "{{\"type\":\"update\",\"episodes\":{e},\"clip_fraction\":{clip}{entropy}}}\n"
            );
        }
        text
    }

    #[test]
    fn late_means_cover_the_updates_of_the_last_window_only() {
        let m = parse_metrics(&stepped_run(1), "t").unwrap();
        let s = seed_stats(0, &m).unwrap();
        assert_eq!(s.last_window, 100);
        assert!((s.late_clip_fraction.unwrap() - 0.1).abs() < 1e-12, "{s:?}");
        assert!((s.late_entropy.unwrap() - 0.7).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn late_entropy_is_unknown_when_an_update_of_the_window_lacks_it() {
        let m = parse_metrics(&stepped_run(120), "t").unwrap();
        let s = seed_stats(0, &m).unwrap();
        assert_eq!(s.late_entropy, None);
        assert!(s.late_clip_fraction.is_some());
    }
}
