//! Every `--set` key of the trainer: what values it takes and what it means.
//! [`TrainConfig::validate`](super::TrainConfig::validate) checks
//! each key against this table, `config.toml` writes the `f32` keys from it,
//! and `host config keys` prints it with the presets' values; a test keeps
//! it complete.

use std::process::ExitCode;

use super::Preset;

/// The values a key takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    IntAtLeast(i64),
    IntIn(i64, i64),
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// In [0, 1].
    Unit,
    Bool,
    Choice(&'static [&'static str]),
}

impl Allowed {
    /// Whether `v` (the key's TOML value) is allowed.
    pub fn admits(self, v: &toml::Value) -> bool {
        use toml::Value::{Boolean, Float, Integer, String};
        match (self, v) {
            (Allowed::IntAtLeast(lo), Integer(i)) => *i >= lo,
            (Allowed::IntIn(lo, hi), Integer(i)) => (lo..=hi).contains(i),
            (Allowed::Finite, Float(x)) => x.is_finite(),
            (Allowed::Positive, Float(x)) => x.is_finite() && *x > 0.0,
            (Allowed::NonNegative, Float(x)) => x.is_finite() && *x >= 0.0,
            (Allowed::Unit, Float(x)) => x.is_finite() && (0.0..=1.0).contains(x),
            (Allowed::Bool, Boolean(_)) => true,
            (Allowed::Choice(names), String(s)) => names.contains(&s.as_str()),
            _ => false,
        }
    }

    /// The range in words, as error messages and the listing give it.
    pub fn describe(self) -> String {
        match self {
            Allowed::IntAtLeast(lo) => format!("an integer >= {lo}"),
            Allowed::IntIn(lo, hi) => format!("an integer in {lo}..={hi}"),
            Allowed::Finite => "a finite number".into(),
            Allowed::Positive => "a finite number > 0".into(),
            Allowed::NonNegative => "a finite number >= 0".into(),
            Allowed::Unit => "a number in [0, 1]".into(),
            Allowed::Bool => "true or false".into(),
            Allowed::Choice(names) => format!("one of {}", names.join(", ")),
        }
    }
}

/// One settable key.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    pub key: &'static str,
    pub allowed: Allowed,
    /// Stored as an `f32`: written with the shortest decimal that reads back
    /// to the same `f32` (`0.3`, not `0.30000001192092896`).
    pub f32: bool,
    pub meaning: &'static str,
}

const fn key(key: &'static str, allowed: Allowed, meaning: &'static str) -> Key {
    Key {
        key,
        allowed,
        f32: false,
        meaning,
    }
}

const fn key_f32(key: &'static str, allowed: Allowed, meaning: &'static str) -> Key {
    Key {
        key,
        allowed,
        f32: true,
        meaning,
    }
}

use Allowed::{Bool, Choice, Finite, IntAtLeast, IntIn, NonNegative, Positive, Unit};

/// Every key, in the order of `config.toml`'s sections.
pub const KEYS: &[Key] = &[
    key(
        "seed",
        IntAtLeast(0),
        "seeds the network, the sampling, the shuffles and (seed * 1000 + env) every environment",
    ),
    key(
        "episodes",
        IntAtLeast(1),
        "training length in completed episodes, over all environments",
    ),
    key(
        "threads",
        IntAtLeast(0),
        "threads of burn's CPU kernels (0 = one per core; 1 makes runs bit-reproducible on any machine)",
    ),
    key(
        "checkpoint_every",
        IntAtLeast(0),
        "save a checkpoint every this many updates (0: only the final one)",
    ),
    key(
        "device",
        Choice(&["flex", "ndarray", "cuda", "wgpu"]),
        "burn backend of the networks (ndarray, cuda, wgpu need the host built with that feature)",
    ),
    key(
        "env.n_pistons",
        IntIn(2, 64),
        "pistons (agents) per environment",
    ),
    key_f32(
        "env.time_penalty",
        Finite,
        "added to every piston's reward on each step that does not terminate",
    ),
    key(
        "env.continuous",
        Bool,
        "continuous actions: each piston's move in [-1, 1] from a Gaussian policy (learned log std; burn's learner, single runs); false: down/hold/up from a categorical one",
    ),
    key(
        "env.random_drop",
        Bool,
        "random integer offset of the ball's start (h in [-30, 30], v in [-15, 15])",
    ),
    key(
        "env.random_rotate",
        Bool,
        "initial angular velocity uniform in (-6 pi, 6 pi) rad/s",
    ),
    key_f32(
        "env.ball_mass",
        Positive,
        "ball mass (no effect on the motion: every other body is static or kinematic)",
    ),
    key_f32(
        "env.ball_friction",
        NonNegative,
        "ball friction, combined with walls and pistons (0.64) by product",
    ),
    key_f32(
        "env.ball_elasticity",
        NonNegative,
        "ball elasticity, combined with walls and pistons (0) by product",
    ),
    key(
        "env.max_cycles",
        IntAtLeast(1),
        "truncation after this many cycles (environment steps)",
    ),
    key_f32(
        "env.local_ratio",
        Unit,
        "weight of the older local reward term (PettingZoo < 1.12; 0 = the current reference)",
    ),
    key(
        "env.obs_mode",
        Choice(&["vector", "local", "pixels64"]),
        "observations: vector features of the whole scene (MLP), local: only the piston's own crop's features (MLP), or the paper's 4x64x64 grey stack (CNN)",
    ),
    key(
        "rollout.n_envs",
        IntAtLeast(1),
        "environments stepped in lock step",
    ),
    key(
        "rollout.n_workers",
        IntAtLeast(1),
        "worker processes of the pool, at most rollout.n_envs (ignored by local)",
    ),
    key(
        "rollout.steps",
        IntAtLeast(1),
        "steps per environment between two updates (samples per update: steps x n_envs x n_pistons)",
    ),
    key(
        "rollout.backend",
        Choice(&["pool", "local"]),
        "worker processes over shared memory, or in-process",
    ),
    key(
        "rollout.double_buffer",
        Bool,
        "with two or more workers, each half steps while the policy acts for the other",
    ),
    key(
        "rollout.step_timeout_s",
        Positive,
        "seconds a worker may take for one step before it is killed and replaced (a timeout)",
    ),
    key(
        "rollout.unit",
        Choice(&["steps", "episode"]),
        "what an update learns from: rollout.steps steps of every environment (across episode ends), or one whole episode of the single environment (the paper's Algorithm 1; needs rollout.n_envs = 1)",
    ),
    key("ppo.lr", Positive, "Adam learning rate"),
    key("ppo.adam_eps", Positive, "Adam epsilon"),
    key("ppo.gamma", Unit, "discount"),
    key(
        "ppo.gae_lambda",
        Unit,
        "GAE lambda (1: the paper's n-step return)",
    ),
    key("ppo.epochs", IntAtLeast(1), "passes over each rollout"),
    key(
        "ppo.minibatch_size",
        IntAtLeast(1),
        "samples per minibatch (one gradient step, one plugin call), at most the samples per update",
    ),
    key(
        "ppo.value_coef",
        NonNegative,
        "c1, weight of the value loss",
    ),
    key(
        "ppo.entropy_coef",
        NonNegative,
        "c2, weight of the entropy bonus",
    ),
    key(
        "ppo.max_grad_norm",
        NonNegative,
        "global L2 gradient-norm clip (0 = off)",
    ),
    key(
        "ppo.value_clip",
        NonNegative,
        "e of the clipped value loss (0 = plain squared error; unused with value_clip_from = eps)",
    ),
    key(
        "ppo.learn",
        Bool,
        "false: updates run at learning rate 0, the run plays with its initial network (a study's untrained floor)",
    ),
    key(
        "ppo.anneal_lr",
        Bool,
        "anneal the learning rate linearly to 0 over the run's episodes (CleanRL's --anneal-lr)",
    ),
    key(
        "ppo.target_kl",
        NonNegative,
        "stop an update's passes once a pass's mean approximate KL exceeds this (CleanRL's --target-kl; 0 = off)",
    ),
    key(
        "ppo.value_clip_from",
        Choice(&["fixed", "eps"]),
        "the value clip's e: ppo.value_clip, or the objective's eps parameter (eq. 20 with the row's e)",
    ),
    key(
        "ppo.value_norm",
        Bool,
        "running mean/variance normalisation of value targets",
    ),
    key(
        "ppo.normalize_advantages",
        Bool,
        "normalise advantages to mean 0, std 1 per minibatch",
    ),
    key(
        "model.kind",
        Choice(&["auto", "mlp", "cnn"]),
        "network: auto is mlp for vector, cnn for pixels64",
    ),
    key("model.hidden", IntAtLeast(1), "MLP hidden width"),
    key(
        "model.layers",
        IntAtLeast(1),
        "MLP hidden layers (of each torso)",
    ),
    key(
        "model.torso",
        Choice(&["separate", "shared"]),
        "MLP torso: the actor and critic each have their own, or one torso feeds both heads (eq. 24; the CNN's is always shared)",
    ),
    key(
        "model.tanh",
        Choice(&["sigmoid", "libm"]),
        "MLP tanh: 2 sigmoid(2x) - 1 (faster) or burn's exact tanh (runs made before the setting)",
    ),
    key(
        "model.learner",
        Choice(&["auto", "fused", "burn"]),
        "what trains the network: fused (the MLP written out over gemm, fast), burn (autodiff, the reference), auto (fused for the MLP)",
    ),
    key("model.cnn_hidden", IntAtLeast(1), "CNN torso output width"),
    key(
        "model.orthogonal_init",
        Bool,
        "orthogonal initialisation as CleanRL (false: burn's default)",
    ),
    key(
        "model.actor_head_gain",
        NonNegative,
        "the actor head's orthogonal gain (0: a zero head, every action equally likely; with ppo.learn = false the uniform-random floor)",
    ),
    key(
        "mp.paths",
        IntAtLeast(1),
        "MP-MAPPO: policy paths, each a complete actor-critic with its own Adam and value normaliser (1 = plain MAPPO)",
    ),
    key(
        "mp.pick",
        Choice(&["surrogate", "round_robin", "fixed"]),
        "which path collects the next batch: best surrogate score on the last batch, in turn, or path 0 always",
    ),
    key(
        "mp.update",
        Choice(&["picked", "all"]),
        "which paths learn from a batch: every path (own ratio against the collector; the default), or only the one that collected it",
    ),
];

/// The entry of `key`.
pub fn spec(key: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.key == key)
}

/// `host config ...`.
#[derive(clap::Subcommand, Debug)]
pub enum ConfigCmd {
    /// Every --set key with its value in each preset, its range and meaning.
    #[command(after_help = "Example:\n  host config keys | grep ppo.")]
    Keys,
}

pub fn run(cmd: ConfigCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        ConfigCmd::Keys => print!("{}", listing()?),
    }
    Ok(ExitCode::SUCCESS)
}

/// The table `host config keys` prints.
pub fn listing() -> anyhow::Result<String> {
    let tables = Preset::ALL
        .iter()
        .map(|p| p.config().to_table())
        .collect::<anyhow::Result<Vec<_>>>()?;
    let value = |table: &toml::Table, key: &str| {
        super::leaf(table, key).map_or_else(String::new, |v| match v {
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
    };
    let mut header = vec!["key".to_string()];
    header.extend(Preset::ALL.iter().map(|p| p.name().to_string()));
    header.extend(["allowed".into(), "meaning".into()]);
    let mut rows = vec![header];
    for k in KEYS {
        let mut row = vec![k.key.to_string()];
        row.extend(tables.iter().map(|t| value(t, k.key)));
        row.extend([k.allowed.describe(), k.meaning.to_string()]);
        rows.push(row);
    }
    let aligned = rows[0].len() - 1;
    let mut widths = vec![0usize; aligned];
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.len());
        }
    }
    let mut out = String::from(
        "Settings of `host train` (--set KEY=VALUE, or a --config TOML file); the cpu preset is the default.\n\n",
    );
    for row in &rows {
        for (w, cell) in widths.iter().zip(row) {
            out.push_str(&format!("{cell:<w$}  "));
        }
        out.push_str(&row[aligned]);
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::TrainConfig;
    use super::*;

    #[test]
    fn the_table_has_every_key_once_and_the_presets_fit_it() {
        let keys = TrainConfig::default().keys();
        let mut listed: Vec<&str> = KEYS.iter().map(|k| k.key).collect();
        listed.sort_unstable();
        let before = listed.len();
        listed.dedup();
        assert_eq!(before, listed.len(), "a key is listed twice");
        assert_eq!(
            keys, listed,
            "the table must list exactly the config's keys"
        );
    }

    #[test]
    fn listing_shows_every_key_with_both_presets_and_its_range() {
        let text = listing().unwrap();
        for k in KEYS {
            let line = text
                .lines()
                .find(|l| l.split_whitespace().next() == Some(k.key))
                .unwrap_or_else(|| panic!("{} not listed", k.key));
            assert!(line.contains(&k.allowed.describe()), "{line}");
            assert!(line.contains(k.meaning), "{line}");
        }
        let lr = text.lines().find(|l| l.starts_with("ppo.lr ")).unwrap();
        assert!(
            lr.contains("0.001") && lr.contains("a finite number > 0"),
            "{lr}"
        );
        let friction = text
            .lines()
            .find(|l| l.starts_with("env.ball_friction "))
            .unwrap();
        assert!(friction.contains(" 0.3 "), "{friction}");
        let mb = text
            .lines()
            .find(|l| l.starts_with("ppo.minibatch_size "))
            .unwrap();
        assert!(mb.contains("1920") && mb.contains(" 32 "), "{mb}");
        let header = text.lines().find(|l| l.starts_with("key ")).unwrap();
        assert!(
            header.contains(" cpu ")
                && header.contains(" paper ")
                && header.contains(" paper-mlp "),
            "{header}"
        );
        let obs = text
            .lines()
            .find(|l| l.starts_with("env.obs_mode "))
            .unwrap();
        assert!(
            obs.contains(" vector ") && obs.contains(" pixels64 ") && obs.contains(" local "),
            "{obs}"
        );
    }

    #[test]
    fn ranges_admit_and_refuse() {
        use toml::Value;
        assert!(
            IntIn(2, 64).admits(&Value::Integer(2)) && !IntIn(2, 64).admits(&Value::Integer(65))
        );
        assert!(Unit.admits(&Value::Float(1.0)) && !Unit.admits(&Value::Float(1.5)));
        assert!(!Positive.admits(&Value::Float(0.0)) && NonNegative.admits(&Value::Float(0.0)));
        assert!(!Finite.admits(&Value::Float(f64::NAN)));
        assert!(Choice(&["a", "b"]).admits(&Value::String("b".into())));
        assert!(!Choice(&["a", "b"]).admits(&Value::String("c".into())));
    }
}
