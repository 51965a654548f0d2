//! The PPO-ALR paper's claims, each decided on the study's seeds: every
//! claim is a set of pairwise comparisons between rows of the paper's grid
//! (docs/studies/paper.toml names them), each decided by the probability of
//! improvement with its bootstrap interval and the permutation p-value, the
//! same statistics as the report's pair tables. No I/O.
//!
//! A comparison "A > B" is *supported* when the PoI interval lies above 0.5
//! and p < [`ALPHA`], *contradicted* when it lies below 0.5 and p < ALPHA,
//! else *not distinguishable from seed noise*; within a claim, p is Holm's
//! adjustment over the claim's comparisons (power::holm_adjust), so a claim
//! of eight comparisons is not decided at eight chances of a false one; so no verdict is ever drawn
//! from an interval that contains 0.5. "A on par with B" can only be
//! contradicted (a clear difference) or not distinguishable: a test of
//! improvement cannot show equality. A claim is contradicted if any of its
//! comparisons is, supported if all are, else not distinguishable; a claim
//! whose rows the study lacks is absent.

use serde::Serialize;

use super::analysis::{ALPHA, PistonStats, SeedStats, VariantStats};
use super::power::holm_adjust;
use super::stats::{Bootstrap, Interval, bootstrap_poi, permutation_p_value};

/// A per-seed number a claim is decided on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ClaimMetric {
    /// Success rate over the whole run (the paper's "average", most likely).
    WholeSuccess,
    /// Average return over the whole run.
    WholeReturn,
    /// Mean clip fraction of the updates in the last 100 episodes.
    LateClipFraction,
}

impl ClaimMetric {
    pub fn description(self) -> &'static str {
        match self {
            ClaimMetric::WholeSuccess => "whole-run success",
            ClaimMetric::WholeReturn => "whole-run return",
            ClaimMetric::LateClipFraction => "clip fraction over the last 100 episodes",
        }
    }

    fn of(self, s: &SeedStats) -> Option<f64> {
        match self {
            ClaimMetric::WholeSuccess => Some(s.whole.success),
            ClaimMetric::WholeReturn => Some(s.whole.ret),
            ClaimMetric::LateClipFraction => s.late_clip_fraction,
        }
    }
}

/// One side of a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Side {
    /// A row's per-seed values.
    Row(&'static str),
    /// How much worse the second row is than the first, seed by seed
    /// (seeds both rows have): "the drop from A to B".
    Drop(&'static str, &'static str),
}

impl Side {
    fn describe(self) -> String {
        match self {
            Side::Row(r) => r.to_string(),
            Side::Drop(a, b) => format!("drop {a} -> {b}"),
        }
    }
}

/// What a comparison expects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Expect {
    /// The first side is higher.
    Greater,
    /// The two sides do not differ.
    OnPar,
}

/// One comparison of a claim.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ComparisonSpec {
    pub a: Side,
    pub b: Side,
    pub n_pistons: u32,
    pub metric: ClaimMetric,
    pub expect: Expect,
}

/// A claim of the paper and the comparisons that decide it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClaimSpec {
    pub text: &'static str,
    pub comparisons: Vec<ComparisonSpec>,
}

/// The outcome of a comparison or a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Supported,
    Contradicted,
    NotDistinguishable,
    /// The study lacks a row (or seeds) the claim needs.
    Absent,
}

impl Verdict {
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::Contradicted => "contradicted",
            Verdict::NotDistinguishable => "not distinguishable from seed noise",
            Verdict::Absent => "absent (rows not in the study)",
        }
    }
}

/// One decided comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComparisonResult {
    pub spec: ComparisonSpec,
    /// P(A > B) with its interval and the permutation p; `None` when absent.
    pub poi: Option<Interval>,
    pub p_value: Option<f64>,
    /// `p_value` after Holm's adjustment over the comparisons of its claim
    /// (equal to it for a comparison decided alone); the verdict uses it.
    pub p_holm: Option<f64>,
    pub seeds: (usize, usize),
    pub verdict: Verdict,
}

impl ComparisonResult {
    /// `alr > ppo at 15 pistons, whole-run success: P = 0.80 [0.55, 1.00], p = 0.032 (supported)`.
    pub fn describe(&self) -> String {
        let s = &self.spec;
        let relation = match s.expect {
            Expect::Greater => ">",
            Expect::OnPar => "on par with",
        };
        let head = format!(
            "{} {relation} {} at {} pistons, {}",
            s.a.describe(),
            s.b.describe(),
            s.n_pistons,
            s.metric.description()
        );
        match (self.poi, self.p_value) {
            (Some(poi), Some(p)) => format!(
                "{head}: P(A > B) = {:.2} [{:.2}, {:.2}], p = {p:.3} (Holm {:.3}), {} vs {} seeds ({})",
                poi.estimate,
                poi.lo,
                poi.hi,
                self.p_holm.unwrap_or(p),
                self.seeds.0,
                self.seeds.1,
                self.verdict.text()
            ),
            _ => format!("{head}: {}", self.verdict.text()),
        }
    }
}

/// One decided claim.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClaimResult {
    pub text: &'static str,
    pub verdict: Verdict,
    pub comparisons: Vec<ComparisonResult>,
}

fn cmp(a: Side, b: Side, n_pistons: u32, metric: ClaimMetric, expect: Expect) -> ComparisonSpec {
    ComparisonSpec {
        a,
        b,
        n_pistons,
        metric,
        expect,
    }
}

/// `a > b` for each `b`, on each metric, at `n` pistons.
fn beats(
    a: &'static str,
    bs: &[&'static str],
    n: u32,
    metrics: &[ClaimMetric],
) -> Vec<ComparisonSpec> {
    let mut out = Vec::new();
    for &metric in metrics {
        for &b in bs {
            out.push(cmp(Side::Row(a), Side::Row(b), n, metric, Expect::Greater));
        }
    }
    out
}

/// The paper's claims (issue 13), on the rows of docs/studies/paper.toml.
pub fn paper_claims() -> Vec<ClaimSpec> {
    use ClaimMetric::*;
    let both = [WholeSuccess, WholeReturn];
    let strugglers = ["ppo", "rb", "mp2all"];
    let mut struggle = beats("alr", &strugglers, 20, &[WholeSuccess]);
    struggle.extend(beats("ppos", &strugglers, 20, &[WholeSuccess]));
    let mut hybrids = Vec::new();
    let mut eps_half = Vec::new();
    let mut clip = Vec::new();
    for n in [15, 20] {
        hybrids.extend(beats("ppo_alr", &["ppo"], n, &[WholeSuccess]));
        hybrids.extend(beats("rb_alr", &["rb"], n, &[WholeSuccess]));
        eps_half.extend(beats("alr", &["alr-eps0.5"], n, &[WholeSuccess]));
        eps_half.extend(beats("ppos", &["ppos-eps0.5"], n, &[WholeSuccess]));
        clip.extend(beats("alr", &["ppo", "mp2all"], n, &[LateClipFraction]));
    }
    let less = [15, 20]
        .map(|n| {
            cmp(
                Side::Drop("ppos", "ppos-eps0.5"),
                Side::Drop("alr", "alr-eps0.5"),
                n,
                WholeSuccess,
                Expect::Greater,
            )
        })
        .to_vec();
    vec![
        ClaimSpec {
            text: "At 15 pistons ALR has the highest success and return (above MAPPO, MAPPO-RB, MAPPOS, MP-MAPPO).",
            comparisons: beats("alr", &["ppo", "rb", "ppos", "mp2all"], 15, &both),
        },
        ClaimSpec {
            text: "At 20 pistons ALR is on par with MAPPOS.",
            comparisons: both
                .map(|m| cmp(Side::Row("alr"), Side::Row("ppos"), 20, m, Expect::OnPar))
                .to_vec(),
        },
        ClaimSpec {
            text: "At 20 pistons MAPPO, MAPPO-RB and MP-MAPPO struggle: below ALR and MAPPOS.",
            comparisons: struggle,
        },
        ClaimSpec {
            text: "The hybrids beat their parents: MAPPO + ALR > MAPPO, MAPPO-RB + ALR > MAPPO-RB (15 and 20 pistons).",
            comparisons: hybrids,
        },
        ClaimSpec {
            text: "e = 0.05 is best for ALR at 15 pistons (above e = 0.2 and e = 0.5).",
            comparisons: beats("alr-eps0.05", &["alr", "alr-eps0.5"], 15, &[WholeSuccess]),
        },
        ClaimSpec {
            text: "... but ALR at e = 0.05 fails at 20 pistons (below e = 0.2).",
            comparisons: beats("alr", &["alr-eps0.05"], 20, &[WholeSuccess]),
        },
        ClaimSpec {
            text: "Control the paper lacks: the gain at e = 0.05 is ALR's, not the small e's (ALR e = 0.05 > MAPPO e = 0.05 at 15 pistons).",
            comparisons: beats("alr-eps0.05", &["ppo-eps0.05"], 15, &[WholeSuccess]),
        },
        ClaimSpec {
            text: "e = 0.5 hurts ALR and MAPPOS (below their e = 0.2, 15 and 20 pistons).",
            comparisons: eps_half,
        },
        ClaimSpec {
            text: "... ALR less: MAPPOS loses more success from e = 0.2 to e = 0.5 than ALR does.",
            comparisons: less,
        },
        ClaimSpec {
            text: "ALR's clip fraction settles at a non-zero value while MAPPO's and MP-MAPPO's go to zero (ALR's late clip fraction above theirs).",
            comparisons: clip,
        },
    ]
}

/// The row called `name` at `n_pistons` (a grid-file row's name, or a
/// plain study's variant slug).
fn find_row<'a>(stats: &'a [PistonStats], n_pistons: u32, name: &str) -> Option<&'a VariantStats> {
    stats
        .iter()
        .find(|p| p.n_pistons == n_pistons)?
        .rows
        .iter()
        .find(|r| r.variant.slug() == name)
}

/// The per-seed values of one side; empty when its rows are missing.
fn side_values(stats: &[PistonStats], side: Side, n: u32, metric: ClaimMetric) -> Vec<f64> {
    let values = |name: &str| -> Vec<(u64, f64)> {
        find_row(stats, n, name).map_or_else(Vec::new, |r| {
            r.seeds
                .iter()
                .filter_map(|s| Some((s.seed, metric.of(s)?)))
                .collect()
        })
    };
    match side {
        Side::Row(r) => values(r).into_iter().map(|(_, v)| v).collect(),
        Side::Drop(a, b) => {
            let bs = values(b);
            values(a)
                .into_iter()
                .filter_map(|(seed, va)| {
                    let (_, vb) = bs.iter().find(|(s, _)| *s == seed)?;
                    Some(va - vb)
                })
                .collect()
        }
    }
}

/// Decides one comparison.
pub fn decide(stats: &[PistonStats], spec: ComparisonSpec, boot: &Bootstrap) -> ComparisonResult {
    let xs = side_values(stats, spec.a, spec.n_pistons, spec.metric);
    let ys = side_values(stats, spec.b, spec.n_pistons, spec.metric);
    let seeds = (xs.len(), ys.len());
    let (Some(poi), Some(p)) = (
        bootstrap_poi(&xs, &ys, boot),
        permutation_p_value(&xs, &ys, boot.seed),
    ) else {
        return ComparisonResult {
            spec,
            poi: None,
            p_value: None,
            p_holm: None,
            seeds,
            verdict: Verdict::Absent,
        };
    };
    ComparisonResult {
        spec,
        poi: Some(poi),
        p_value: Some(p),
        p_holm: Some(p),
        seeds,
        verdict: verdict_of(spec.expect, poi, p),
    }
}

/// The verdict of a comparison from its interval and (adjusted) p.
fn verdict_of(expect: Expect, poi: Interval, p: f64) -> Verdict {
    let clear = poi.excludes(0.5) && p < ALPHA;
    match (expect, clear, poi.estimate > 0.5) {
        (_, false, _) => Verdict::NotDistinguishable,
        (Expect::Greater, true, true) => Verdict::Supported,
        (Expect::Greater, true, false) | (Expect::OnPar, true, _) => Verdict::Contradicted,
    }
}

/// Holm's adjustment over a claim's decided comparisons, and their
/// verdicts with the adjusted p (absent ones stay absent).
fn adjust_for_the_claim(comparisons: &mut [ComparisonResult]) {
    let decided: Vec<usize> = (0..comparisons.len())
        .filter(|&i| comparisons[i].p_value.is_some())
        .collect();
    let raw: Vec<f64> = decided
        .iter()
        .filter_map(|&i| comparisons[i].p_value)
        .collect();
    for (&i, adjusted) in decided.iter().zip(holm_adjust(&raw)) {
        let c = &mut comparisons[i];
        c.p_holm = Some(adjusted);
        if let Some(poi) = c.poi {
            c.verdict = verdict_of(c.spec.expect, poi, adjusted);
        }
    }
}

/// A claim from its comparisons' verdicts.
pub fn combine(verdicts: &[Verdict]) -> Verdict {
    if verdicts.is_empty() || verdicts.contains(&Verdict::Absent) {
        Verdict::Absent
    } else if verdicts.contains(&Verdict::Contradicted) {
        Verdict::Contradicted
    } else if verdicts.iter().all(|v| *v == Verdict::Supported) {
        Verdict::Supported
    } else {
        Verdict::NotDistinguishable
    }
}

/// Every claim of `claims`, decided on `stats`.
pub fn evaluate(stats: &[PistonStats], claims: &[ClaimSpec], boot: &Bootstrap) -> Vec<ClaimResult> {
    claims
        .iter()
        .map(|c| {
            let mut comparisons: Vec<ComparisonResult> = c
                .comparisons
                .iter()
                .map(|&s| decide(stats, s, boot))
                .collect();
            adjust_for_the_claim(&mut comparisons);
            let verdicts: Vec<Verdict> = comparisons.iter().map(|r| r.verdict).collect();
            ClaimResult {
                text: c.text,
                verdict: combine(&verdicts),
                comparisons,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::analysis::Averages;
    use crate::compare::study::{RowName, Variant};

    fn seed(seed: u64, success: f64, clip: f64) -> SeedStats {
        let a = Averages {
            length: 100.0,
            ret: success * 10.0,
            success,
        };
        SeedStats {
            seed,
            episodes: 200,
            last_window: 100,
            last: a,
            whole: a,
            reach: vec![],
            auc: success,
            late_clip_fraction: Some(clip),
            late_entropy: None,
        }
    }

    fn row(name: &str, successes: &[f64]) -> VariantStats {
        VariantStats {
            label: name.into(),
            variant: Variant {
                objective: name.into(),
                params: vec![],
                row: Some(RowName {
                    name: name.into(),
                    label: name.into(),
                }),
            },
            seeds: successes
                .iter()
                .enumerate()
                .map(|(i, &s)| seed(i as u64, s, s / 10.0))
                .collect(),
            last: None,
            whole: None,
            reach: vec![],
            auc: None,
        }
    }

    fn study(rows: Vec<VariantStats>) -> Vec<PistonStats> {
        vec![PistonStats {
            n_pistons: 15,
            agents: "pistons".into(),
            rows,
            pair_tables: vec![],
        }]
    }

    /// Row `a` against row `b` on whole-run success at 15 pistons.
    fn rows_compared(a: &'static str, b: &'static str, expect: Expect) -> ComparisonSpec {
        cmp(
            Side::Row(a),
            Side::Row(b),
            15,
            ClaimMetric::WholeSuccess,
            expect,
        )
    }

    fn greater(a: &'static str, b: &'static str) -> ComparisonSpec {
        rows_compared(a, b, Expect::Greater)
    }

    const HIGH: [f64; 6] = [0.80, 0.82, 0.85, 0.81, 0.84, 0.83];
    const LOW: [f64; 6] = [0.10, 0.12, 0.11, 0.13, 0.09, 0.14];
    const MIXED: [f64; 6] = [0.79, 0.86, 0.80, 0.85, 0.81, 0.82];

    #[test]
    fn each_verdict_outcome_from_synthetic_seeds() {
        let s = study(vec![row("hi", &HIGH), row("lo", &LOW), row("mid", &MIXED)]);
        let boot = Bootstrap::tables();
        let r = decide(&s, greater("hi", "lo"), &boot);
        assert_eq!(r.verdict, Verdict::Supported, "{}", r.describe());
        assert!(r.poi.unwrap().lo > 0.5 && r.p_value.unwrap() < ALPHA);
        let r = decide(&s, greater("lo", "hi"), &boot);
        assert_eq!(r.verdict, Verdict::Contradicted, "{}", r.describe());
        assert!(r.poi.unwrap().hi < 0.5);
        let r = decide(&s, greater("hi", "mid"), &boot);
        assert_eq!(r.verdict, Verdict::NotDistinguishable, "{}", r.describe());
        assert!(!r.poi.unwrap().excludes(0.5));
        let r = decide(&s, greater("hi", "nowhere"), &boot);
        assert_eq!((r.verdict, r.poi), (Verdict::Absent, None));
        let par = |a, b| rows_compared(a, b, Expect::OnPar);
        assert_eq!(
            decide(&s, par("hi", "mid"), &boot).verdict,
            Verdict::NotDistinguishable
        );
        assert_eq!(
            decide(&s, par("hi", "lo"), &boot).verdict,
            Verdict::Contradicted
        );
        // The clip-fraction metric reads the late clip fraction.
        let clip = cmp(
            Side::Row("hi"),
            Side::Row("lo"),
            15,
            ClaimMetric::LateClipFraction,
            Expect::Greater,
        );
        assert_eq!(decide(&s, clip, &boot).verdict, Verdict::Supported);
    }

    #[test]
    fn three_seeds_can_never_be_supported_however_far_apart() {
        let s = study(vec![row("hi", &HIGH[..3]), row("lo", &LOW[..3])]);
        let r = decide(&s, greater("hi", "lo"), &Bootstrap::tables());
        // p >= 1/10 for 3 seeds each: the permutation test forbids a verdict.
        assert!(r.p_value.unwrap() >= 0.1);
        assert_eq!(r.verdict, Verdict::NotDistinguishable);
    }

    #[test]
    fn drops_pair_seeds_and_compare_the_differences() {
        // b loses 0.7 per seed from b0 to b1, a loses about 0.02: b's drop is larger.
        let s = study(vec![
            row("a0", &HIGH),
            row("a1", &MIXED),
            row("b0", &HIGH),
            row("b1", &LOW),
        ]);
        let spec = cmp(
            Side::Drop("b0", "b1"),
            Side::Drop("a0", "a1"),
            15,
            ClaimMetric::WholeSuccess,
            Expect::Greater,
        );
        let r = decide(&s, spec, &Bootstrap::tables());
        assert_eq!(r.seeds, (6, 6));
        assert_eq!(r.verdict, Verdict::Supported, "{}", r.describe());
    }

    #[test]
    fn claims_combine_their_comparisons() {
        use Verdict::*;
        assert_eq!(combine(&[Supported, Supported]), Supported);
        assert_eq!(
            combine(&[Supported, NotDistinguishable]),
            NotDistinguishable
        );
        assert_eq!(
            combine(&[Supported, Contradicted, NotDistinguishable]),
            Contradicted
        );
        assert_eq!(combine(&[Supported, Absent]), Absent);
        assert_eq!(combine(&[]), Absent);
    }

    #[test]
    fn paper_claims_name_only_rows_of_the_paper_grid_file() {
        let text = include_str!("../../../docs/studies/paper.toml");
        let file = super::super::grid_file::parse_grid_file(text).unwrap();
        let names: Vec<String> = file.rows.iter().map(|(r, _)| r.name.clone()).collect();
        for claim in paper_claims() {
            assert!(!claim.comparisons.is_empty(), "{}", claim.text);
            for c in &claim.comparisons {
                for side in [c.a, c.b] {
                    let rows = match side {
                        Side::Row(r) => vec![r],
                        Side::Drop(a, b) => vec![a, b],
                    };
                    for r in rows {
                        assert!(names.iter().any(|n| n == r), "{r} of {:?}", claim.text);
                    }
                }
            }
        }
        // A study without the paper's rows: every claim absent.
        let s = study(vec![row("good", &HIGH), row("bad", &LOW)]);
        let results = evaluate(&s, &paper_claims(), &Bootstrap::tables());
        assert!(results.iter().all(|r| r.verdict == Verdict::Absent));
    }

    #[test]
    fn a_claim_decides_on_holm_adjusted_p_values() {
        // Three rows far above a fourth, 5 seeds each: every raw p is
        // 2/252 = 0.0079, supported alone; a claim of the three
        // comparisons multiplies the smallest by 3 (0.024, still below
        // 0.05), and one of eight by 8 (0.063): no longer supported.
        let s = study(vec![
            row("a", &HIGH[..5]),
            row("b", &HIGH[..5]),
            row("c", &HIGH[..5]),
            row("z", &LOW[..5]),
        ]);
        let boot = Bootstrap::tables();
        let three = ClaimSpec {
            text: "three",
            comparisons: vec![greater("a", "z"), greater("b", "z"), greater("c", "z")],
        };
        let eight = ClaimSpec {
            text: "eight",
            comparisons: [greater("a", "z"), greater("b", "z")].repeat(4),
        };
        let results = evaluate(&s, &[three, eight], &boot);
        let raw = results[0].comparisons[0].p_value.unwrap();
        assert!((raw - 2.0 / 252.0).abs() < 1e-12, "{raw}");
        for c in &results[0].comparisons {
            assert!((c.p_holm.unwrap() - 3.0 * raw).abs() < 1e-12);
            assert_eq!(c.verdict, Verdict::Supported);
        }
        assert_eq!(results[0].verdict, Verdict::Supported);
        for c in &results[1].comparisons {
            assert!((c.p_holm.unwrap() - 8.0 * raw).abs() < 1e-12);
            assert_eq!(c.verdict, Verdict::NotDistinguishable, "{}", c.describe());
        }
        assert_eq!(results[1].verdict, Verdict::NotDistinguishable);
    }

    #[test]
    fn the_seed_spread_pools_the_rows_variances() {
        // Variances 0.02 (0.1, 0.3) and 0.04 (0.2, 0.4, 0.6): pooled SD
        // sqrt(0.03); the fewest seeds 2; a one-seed row is left out.
        let s = study(vec![
            row("a", &[0.1, 0.3]),
            row("b", &[0.2, 0.4, 0.6]),
            row("c", &[0.9]),
        ]);
        let (sd, n) = super::super::paper_report::seed_spread(&s[0]).unwrap();
        assert!((sd - 0.03f64.sqrt()).abs() < 1e-12, "{sd}");
        assert_eq!(n, 2);
        let lone = study(vec![row("a", &[0.1, 0.3])]);
        assert!(super::super::paper_report::seed_spread(&lone[0]).is_none());
        // Two seeds a side can never reach p < 0.05: the line says so.
        let blocks = super::super::paper_report::detectable_differences(&s);
        let text = format!("{blocks:?}");
        assert!(text.contains("cannot reach p < 0.05"), "{text}");
    }
}
