//! Reading a training run's stored metrics: `metrics.jsonl` (every number in
//! the report is computed from it) and `summary.json` (only to tell whether
//! the run finished, and which plugin build trained it).
//!
//! Parsing is tolerant of extra fields and of row types it does not know, so
//! the trainer can log more without breaking reports.
//!
//! The per-update diagnostics are read through [`UpdateRow::quantised`]
//! (a stated precision, [`CLIP_PRECISION`], [`LOSS_PRECISION`],
//! [`ENTROPY_PRECISION`]): the digits beyond them are noise of a mean over a
//! few thousand samples, and dropping them is what lets a study's pack
//! (super::pack) stay small. Every reader applies the same quantiser, so a
//! report from run directories and one from the pack are the same bytes.

use std::path::Path;

use anyhow::{Context, bail};
use serde::Deserialize;

/// One finished episode.
#[derive(Clone, Debug, Deserialize)]
pub struct EpisodeRow {
    /// 1-based episode number.
    pub episode: u64,
    #[serde(default)]
    pub env_steps: u64,
    pub length: f64,
    #[serde(rename = "return")]
    pub ret: f64,
    pub success: bool,
}

/// One policy update.
#[derive(Clone, Debug, Deserialize)]
pub struct UpdateRow {
    #[serde(default)]
    pub update: u64,
    /// Episodes completed when the update ran.
    pub episodes: u64,
    pub clip_fraction: f64,
    #[serde(default)]
    pub active_clip_fraction: Option<f64>,
    /// Mean of the plugin's L over the update's samples.
    #[serde(default)]
    pub policy_objective: Option<f64>,
    #[serde(default)]
    pub value_loss: Option<f64>,
    /// The approximate KL of the new policy from the old (CleanRL's
    /// `approx_kl`); the report does not read it, the pack keeps it.
    #[serde(default)]
    pub approx_kl: Option<f64>,
    #[serde(default)]
    pub entropy: Option<f64>,
}

/// How finely an update diagnostic is kept: to a number of decimal places
/// (a fixed step, for values of known scale) or of significant digits (for
/// values whose scale is not known in advance).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    Decimals(usize),
    Significant(usize),
}

impl Precision {
    /// `x` at this precision (see [`quantise`], [`quantise_decimals`]).
    pub fn round(self, x: f64) -> f64 {
        match self {
            Precision::Decimals(places) => quantise_decimals(x, places),
            Precision::Significant(digits) => quantise(x, digits),
        }
    }
}

/// An update's clip fraction and active clip fraction, fractions in 0-1
/// that the report prints (as late means) to 3 decimals: a step of 0.001.
pub const CLIP_PRECISION: Precision = Precision::Decimals(3);
/// An update's policy objective, value loss and approximate KL, which the
/// report only plots (as trailing means over 100 episodes) and whose scale
/// varies over decades: 2 significant digits, a relative step of 1 to 10%
/// per update that a 100-update mean shrinks tenfold.
pub const LOSS_PRECISION: Precision = Precision::Significant(2);
/// An update's entropy in nats (at most ln 3 = 1.099 for Pistonball's three
/// actions), printed as late means to 3 decimals: a step of 0.001.
pub const ENTROPY_PRECISION: Precision = Precision::Decimals(3);

/// `x` rounded to `places` decimal places (ties to even on `x`'s exact
/// binary value), as the `f64` nearest that decimal; idempotent. Not
/// finite: `x` itself. A value that rounds to zero keeps its sign (`-0`).
pub fn quantise_decimals(x: f64, places: usize) -> f64 {
    if !x.is_finite() {
        return x;
    }
    format!("{x:.places$}").parse::<f64>().unwrap_or(x)
}

/// `x` rounded to `digits` significant decimal digits (ties to even), as
/// the `f64` nearest that decimal. Idempotent: the nearest `f64` to a short
/// decimal rounds back to it (and a subnormal too far from it for that is
/// its own rounding). Not finite, zero, or within a rounding step of the
/// `f64` range's end (where the decimal would overflow): `x` itself.
pub fn quantise(x: f64, digits: usize) -> f64 {
    if !x.is_finite() || x == 0.0 || digits == 0 {
        return x;
    }
    let text = format!("{:.*e}", digits - 1, x);
    match text.parse::<f64>() {
        Ok(q) if q.is_finite() => q,
        _ => x,
    }
}

impl UpdateRow {
    /// The row with its diagnostics at the precision every reader keeps
    /// ([`CLIP_PRECISION`], [`LOSS_PRECISION`], [`ENTROPY_PRECISION`]); the counters
    /// as they are.
    pub fn quantised(self) -> UpdateRow {
        let q = |x: Option<f64>, precision: Precision| x.map(|x| precision.round(x));
        UpdateRow {
            clip_fraction: CLIP_PRECISION.round(self.clip_fraction),
            active_clip_fraction: q(self.active_clip_fraction, CLIP_PRECISION),
            policy_objective: q(self.policy_objective, LOSS_PRECISION),
            value_loss: q(self.value_loss, LOSS_PRECISION),
            approx_kl: q(self.approx_kl, LOSS_PRECISION),
            entropy: q(self.entropy, ENTROPY_PRECISION),
            ..self
        }
    }

    /// The row's numbers, floats as their bits: what two readings of a run
    /// must agree on exactly.
    pub fn bits(&self) -> [Option<u64>; 8] {
        [
            Some(self.update),
            Some(self.episodes),
            Some(self.clip_fraction.to_bits()),
            self.active_clip_fraction.map(f64::to_bits),
            self.policy_objective.map(f64::to_bits),
            self.value_loss.map(f64::to_bits),
            self.approx_kl.map(f64::to_bits),
            self.entropy.map(f64::to_bits),
        ]
    }
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Row {
    Episode(EpisodeRow),
    Update(UpdateRow),
    #[serde(other)]
    Other,
}

/// A run's per-episode and per-update rows, episodes in episode order.
#[derive(Clone, Debug, Default)]
pub struct RunMetrics {
    pub episodes: Vec<EpisodeRow>,
    pub updates: Vec<UpdateRow>,
    /// c1 and c2 of the run (`ppo.value_coef`, `ppo.entropy_coef` of its
    /// config.toml), to rebuild the total loss; `None` when unknown.
    pub loss_weights: Option<(f64, f64)>,
}

impl RunMetrics {
    pub fn lengths(&self) -> Vec<f64> {
        self.episodes.iter().map(|e| e.length).collect()
    }

    pub fn returns(&self) -> Vec<f64> {
        self.episodes.iter().map(|e| e.ret).collect()
    }

    pub fn successes(&self) -> Vec<bool> {
        self.episodes.iter().map(|e| e.success).collect()
    }

    /// Clip fraction at each episode: that of the latest update that ran at
    /// or before the episode's end, `None` before the first update.
    pub fn clip_fraction_per_episode(&self) -> Vec<Option<f64>> {
        self.update_value_per_episode(|u| Some(u.clip_fraction))
    }

    /// `value` of the latest update that ran at or before each episode's
    /// end; `None` before the first update and where `value` is `None`.
    pub fn update_value_per_episode(
        &self,
        value: impl Fn(&UpdateRow) -> Option<f64>,
    ) -> Vec<Option<f64>> {
        let mut updates = self.updates.iter().peekable();
        let mut current = None;
        self.episodes
            .iter()
            .map(|e| {
                while let Some(u) = updates.next_if(|u| u.episodes <= e.episode) {
                    current = value(u);
                }
                current
            })
            .collect()
    }

    /// What the trainer minimised at an update (host/src/train/update.rs):
    /// -L_policy + c1 L_value - c2 entropy, with the policy term's value
    /// taken as -mean(L) (the injected term has its gradient, not its value).
    pub fn total_loss(&self, u: &UpdateRow) -> Option<f64> {
        let (c1, c2) = self.loss_weights?;
        Some(-u.policy_objective? + c1 * u.value_loss? - c2 * u.entropy?)
    }
}

/// c1 and c2 of a run from its `config.toml` text (`ppo.value_coef`,
/// `ppo.entropy_coef`); `None` when either is missing or the text does not parse.
pub fn loss_weights(config_toml: &str) -> Option<(f64, f64)> {
    let table: toml::Table = config_toml.parse().ok()?;
    let ppo = table.get("ppo")?;
    let number = |key: &str| ppo.get(key)?.as_float();
    Some((number("value_coef")?, number("entropy_coef")?))
}

/// Parses `metrics.jsonl` text. Episode rows must be numbered 1, 2, 3, ...
/// Update rows are [quantised](UpdateRow::quantised).
pub fn parse_metrics(text: &str, origin: &str) -> anyhow::Result<RunMetrics> {
    let mut metrics = RunMetrics::default();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: Row = serde_json::from_str(line)
            .with_context(|| format!("{origin}:{}: not a metrics row", i + 1))?;
        match row {
            Row::Episode(e) => {
                let expected = metrics.episodes.len() as u64 + 1;
                if e.episode != expected {
                    bail!(
                        "{origin}:{}: episode {} where episode {expected} was expected; \
                         the file is damaged or was written by two runs",
                        i + 1,
                        e.episode
                    );
                }
                metrics.episodes.push(e);
            }
            Row::Update(u) => metrics.updates.push(u.quantised()),
            Row::Other => {}
        }
    }
    Ok(metrics)
}

/// Reads `<run_dir>/metrics.jsonl`.
pub fn read_metrics(run_dir: &Path) -> anyhow::Result<RunMetrics> {
    let path = run_dir.join("metrics.jsonl");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    parse_metrics(&text, &path.display().to_string())
}

/// The parts of `summary.json` the study uses.
#[derive(Clone, Debug, Deserialize)]
pub struct RunSummary {
    #[serde(default)]
    pub completed: bool,
    #[serde(default)]
    pub objective: Option<SummaryObjective>,
    #[serde(default)]
    pub wall_time_s: Option<f64>,
    #[serde(default)]
    pub episodes: Option<u64>,
    /// Lines of `metrics.jsonl` the summary covers (absent in older runs).
    #[serde(default)]
    pub metrics_lines: Option<u64>,
    /// SHA-256 of that `metrics.jsonl` (absent in older runs).
    #[serde(default)]
    pub metrics_sha256: Option<String>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct SummaryObjective {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub version: Option<String>,
    #[serde(default)]
    pub sha256: Option<String>,
}

/// What a cell's run directory holds, as far as finishing goes.
#[derive(Clone, Debug)]
pub enum RunState {
    /// `summary.json` says `completed` and the metrics it records are there.
    Finished(RunSummary),
    /// `summary.json` says `completed`, but `metrics.jsonl` is not the file
    /// it summarises (why, in words): the run was written by two processes
    /// or damaged afterwards, and must be trained again.
    Damaged(String),
    /// No completed summary: the run crashed, was interrupted, or never ran.
    Unfinished,
}

/// The state of the run in `run_dir`: finished only when `summary.json`
/// exists, parses, says `"completed": true`, and `metrics.jsonl` has the
/// lines and SHA-256 it records (summaries written before that record are
/// taken at their word). The trainer writes the summary last, so anything
/// else means the run crashed or was interrupted.
pub fn run_state(run_dir: &Path) -> RunState {
    let Ok(text) = std::fs::read_to_string(run_dir.join("summary.json")) else {
        return RunState::Unfinished;
    };
    let Ok(summary) = serde_json::from_str::<RunSummary>(&text) else {
        return RunState::Unfinished;
    };
    if !summary.completed {
        return RunState::Unfinished;
    }
    match crate::rundir::summary::check_metrics(
        run_dir,
        summary.metrics_lines,
        summary.metrics_sha256.as_deref(),
    ) {
        Ok(()) => RunState::Finished(summary),
        Err(why) => RunState::Damaged(why),
    }
}

/// `Some(summary)` if the run finished ([`run_state`] says `Finished`).
pub fn finished_summary(run_dir: &Path) -> Option<RunSummary> {
    match run_state(run_dir) {
        RunState::Finished(summary) => Some(summary),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_ignores_unknown_fields_and_types() {
        let text = r#"{"type":"episode","episode":1,"env_steps":10,"length":10,"return":-1.5,"success":false,"extra":3}
{"type":"update","update":1,"episodes":1,"env_steps":10,"clip_fraction":0.25,"entropy":1.0}
{"type":"eval","score":3}
{"type":"episode","episode":2,"env_steps":20,"length":8,"return":2.0,"success":true}
"#;
        let m = parse_metrics(text, "t").unwrap();
        assert_eq!(m.episodes.len(), 2);
        assert_eq!(m.updates.len(), 1);
        assert_eq!(m.returns(), vec![-1.5, 2.0]);
        assert_eq!(m.clip_fraction_per_episode(), vec![Some(0.25), Some(0.25)]);
        assert_eq!(m.updates[0].entropy, Some(1.0));
        assert_eq!(m.total_loss(&m.updates[0]), None, "no weights, no total");
    }

    #[test]
    fn update_diagnostics_read_at_the_stated_digits_and_episodes_exactly() {
        let text = r#"{"type":"episode","episode":1,"length":125,"return":-0.6632659435272217,"success":false}
{"type":"update","episodes":1,"clip_fraction":0.04888888888888889,"active_clip_fraction":0.0012349,"policy_objective":-0.0049451917891287145,"value_loss":1.28118258611891,"approx_kl":0.003724318072094,"entropy":1.0936393218782212}
"#;
        let m = parse_metrics(text, "t").unwrap();
        assert_eq!(m.episodes[0].ret, -0.6632659435272217, "returns stay exact");
        let u = &m.updates[0];
        assert_eq!(u.clip_fraction, 0.049, "3 decimals");
        assert_eq!(u.active_clip_fraction, Some(0.001), "3 decimals");
        assert_eq!(u.policy_objective, Some(-0.0049), "2 significant digits");
        assert_eq!(u.value_loss, Some(1.3), "2 significant digits");
        assert_eq!(u.approx_kl, Some(0.0037), "2 significant digits");
        assert_eq!(u.entropy, Some(1.094), "3 decimals");
    }

    #[test]
    fn decimal_places_round_ties_to_even_keep_the_sign_and_are_idempotent() {
        // 0.0625 and 0.1875 are exact in binary: true ties.
        let cases: [(f64, usize, f64); 7] = [
            (0.0625, 3, 0.062),
            (0.1875, 3, 0.188),
            (0.99951, 3, 1.0),
            (1.0986122886681098, 3, 1.099),
            (123.4567, 1, 123.5),
            (0.0004, 3, 0.0),
            (f64::INFINITY, 3, f64::INFINITY),
        ];
        for (x, places, want) in cases {
            let q = quantise_decimals(x, places);
            assert_eq!(
                q.to_bits(),
                want.to_bits(),
                "{x:e} at {places} places: {q:e}"
            );
        }
        assert_eq!(quantise_decimals(-0.0004, 3).to_bits(), (-0.0f64).to_bits());
        assert!(quantise_decimals(f64::NAN, 3).is_nan());
        let mut bits: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            bits = bits
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Magnitudes a diagnostic has: up to about 1e6.
            let x = (bits >> 11) as f64 / (1u64 << 53) as f64 * 2e6 - 1e6;
            for places in 0..=5 {
                let q = quantise_decimals(x, places);
                assert_eq!(
                    quantise_decimals(q, places).to_bits(),
                    q.to_bits(),
                    "{x:e} at {places}"
                );
                assert!(
                    (q - x).abs() <= 0.5 * 10f64.powi(-(places as i32)) * (1.0 + 1e-9),
                    "{x} {q}"
                );
            }
        }
    }

    #[test]
    fn the_quantiser_is_idempotent_and_rounds_at_each_boundary() {
        // Decade edges, ties (exact in binary), signs, zeros, the ends of the range.
        let cases: [(f64, usize, f64); 12] = [
            (0.9995, 3, 1.0),
            (0.99949, 3, 0.999),
            (9.9951, 3, 10.0),
            (0.125, 2, 0.12),
            (0.375, 2, 0.38),
            (-0.0001234567, 3, -0.000123),
            (123456.0, 3, 123000.0),
            (0.0, 3, 0.0),
            (5e-324, 3, 5e-324),
            (1.2345e-320, 3, 1.23e-320),
            (f64::MAX, 3, f64::MAX),
            (f64::MIN_POSITIVE, 3, 2.23e-308),
        ];
        for (x, digits, want) in cases {
            let q = quantise(x, digits);
            assert_eq!(
                q.to_bits(),
                want.to_bits(),
                "{x:e} at {digits} digits: {q:e}"
            );
        }
        assert_eq!(quantise(-0.0, 3).to_bits(), (-0.0f64).to_bits());
        assert!(quantise(f64::NAN, 3).is_nan());
        assert_eq!(quantise(f64::INFINITY, 3), f64::INFINITY);
        // Idempotent over every magnitude and sign, subnormals included.
        let mut bits: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            bits = bits
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = f64::from_bits(bits);
            for digits in 1..=6 {
                let q = quantise(x, digits);
                assert_eq!(
                    quantise(q, digits).to_bits(),
                    q.to_bits(),
                    "{x:e} at {digits}"
                );
            }
        }
    }

    #[test]
    fn total_loss_is_what_the_trainer_minimises() {
        let text = r#"{"type":"episode","episode":1,"length":10,"return":1,"success":false}
{"type":"update","episodes":1,"clip_fraction":0.1,"policy_objective":0.5,"value_loss":2.0,"entropy":1.0}
"#;
        let mut m = parse_metrics(text, "t").unwrap();
        m.loss_weights = Some((0.1, 0.1));
        let total = m.total_loss(&m.updates[0]).unwrap();
        assert!((total - (-0.5 + 0.2 - 0.1)).abs() < 1e-12, "{total}");
    }

    fn finished_run(dir: &Path) {
        let metrics =
            "{\"type\":\"episode\",\"episode\":1,\"length\":1,\"return\":0,\"success\":false}\n";
        std::fs::write(dir.join("metrics.jsonl"), metrics).unwrap();
        let digest = crate::rundir::summary::MetricsDigest::of_run(dir).unwrap();
        assert_eq!((digest.lines, digest.episodes), (1, 1));
        let summary = serde_json::json!({
            "completed": true, "episodes": 1,
            "metrics_lines": digest.lines, "metrics_sha256": digest.sha256,
        });
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    }

    #[test]
    fn a_summary_counts_only_over_the_metrics_it_recorded() {
        let dir = tempfile::tempdir().unwrap();
        finished_run(dir.path());
        assert!(finished_summary(dir.path()).is_some());
        // A second writer's file: other bytes, same length.
        let other =
            "{\"type\":\"episode\",\"episode\":1,\"length\":2,\"return\":0,\"success\":false}\n";
        std::fs::write(dir.path().join("metrics.jsonl"), other).unwrap();
        match run_state(dir.path()) {
            RunState::Damaged(why) => assert!(why.contains("metrics.jsonl"), "{why}"),
            other => panic!("{other:?}"),
        }
        // Cut to nothing.
        std::fs::write(dir.path().join("metrics.jsonl"), "").unwrap();
        assert!(finished_summary(dir.path()).is_none());
    }

    #[test]
    fn an_older_summary_without_a_record_is_taken_at_its_word() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("summary.json"), r#"{"completed":true}"#).unwrap();
        assert!(finished_summary(dir.path()).is_some());
    }

    #[test]
    fn rejects_gaps_in_episode_numbers() {
        let text = r#"{"type":"episode","episode":2,"length":1,"return":0,"success":false}"#;
        let err = parse_metrics(text, "t").unwrap_err();
        assert!(format!("{err:#}").contains("episode 1 was expected"));
    }
}
