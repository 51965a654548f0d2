//! The trainer's configuration: every setting with its documented default, the
//! two presets, and setting keys from TOML files and `--set key=value`.
//!
//! Keys are dotted paths into [`TrainConfig`]: top-level `seed`, `episodes`,
//! `threads`, `checkpoint_every`, `device`; `env.*` (the environment, see
//! `env_pistonball::config::Config`), `rollout.*`, `ppo.*` and `model.*`.
//! Every key is set the same way: the config is turned into a TOML table, the
//! value is parsed as the type the key already has, and the table is turned
//! back into a config and validated. So a key that exists in the struct is
//! settable, and an unknown one is refused with the list of valid keys.

pub mod keys;
pub mod worker;

use std::collections::BTreeSet;

use anyhow::{Context, anyhow, bail};
use env_pistonball::config::{Config as EnvConfig, ObsMode};
use serde::{Deserialize, Serialize};

use super::action::ActionSpace;
use super::device::Backend;
use super::mp::paths::MpConfig;
use keys::KEYS;
pub use worker::WorkerConfig;

/// Named starting points; `--config` files and `--set` apply on top.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Vector observations and an MLP, sized so ALR reaches the learning
    /// target on a 2-core CPU in minutes.
    Cpu,
    /// The paper's setting: pixels64 + CNN, Adam 1e-3 / eps 1e-5, gamma 0.99,
    /// c1 = c2 = 0.1, minibatch 32, 3 passes, 5000 episodes.
    Paper,
    /// Every setting of `paper` except the observations and the network:
    /// `local` observations (each piston's own crop, as vectors) and the MLP,
    /// one thread (bit-reproducible); fast enough on a CPU for many seeds.
    #[serde(rename = "paper-mlp")]
    PaperMlp,
    /// `paper` as the paper's Algorithm 1 and eqs. 20 and 24 have it: one
    /// update per episode, the value clipped with the objective's `eps`;
    /// the CNN's torso is shared already.
    #[serde(rename = "paper-faithful")]
    PaperFaithful,
    /// `paper-mlp` as the paper's Algorithm 1 and eqs. 20 and 24 have it:
    /// one update per episode, one MLP torso with two heads, the value
    /// clipped with the objective's `eps`.
    #[serde(rename = "paper-faithful-mlp")]
    PaperFaithfulMlp,
}

/// Which implementation of `VecEnv` steps the environments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvBackend {
    /// Worker processes over shared memory (`host::pool::Pool`).
    Pool,
    /// In-process, on the trainer's thread (`host::pool::local::LocalVecEnv`).
    Local,
}

/// Which network maps observations to action logits and a value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// `mlp` for `vector` observations, `cnn` for `pixels64`.
    Auto,
    Mlp,
    Cnn,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RolloutConfig {
    /// Environments stepped in lock step. Default (cpu preset): 8.
    pub n_envs: usize,
    /// Worker processes of the pool (ignored by `local`). Default: 2.
    pub n_workers: usize,
    /// Steps per environment between two updates; one update learns from
    /// `steps * n_envs * n_pistons` samples. Default (cpu): 64.
    pub steps: usize,
    /// `pool` (worker processes, the default) or `local` (in-process).
    pub backend: EnvBackend,
    /// Double buffering: with two or more workers, each half of them steps
    /// while the policy chooses the other half's actions (`host bench
    /// double-buffer` measures the gain). Without effect on `local` and on a
    /// single worker. Default: true (false in runs made before it existed).
    #[serde(default)]
    pub double_buffer: bool,
    /// Seconds a worker may take for one reset or step before it is
    /// declared hung, killed and replaced (counted as a timeout, not a
    /// crash). Default: 10.
    #[serde(default = "default_step_timeout_s")]
    pub step_timeout_s: f64,
    /// What one update learns from: `steps` (`rollout.steps` steps of every
    /// environment, across episode ends; the default, and the reading of
    /// configs written before the setting existed) or `episode` (one whole
    /// episode of the single environment, played until it ends: the
    /// paper's Algorithm 1; `rollout.steps` is then unused).
    #[serde(default = "RolloutUnit::legacy")]
    pub unit: RolloutUnit,
}

/// What one update learns from (`rollout.unit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RolloutUnit {
    /// `rollout.steps` steps of every environment.
    Steps,
    /// One episode of the single environment, until it terminates or is
    /// truncated (`env.max_cycles` steps at most).
    Episode,
}

impl RolloutUnit {
    /// The value of configs written before the setting existed.
    fn legacy() -> RolloutUnit {
        RolloutUnit::Steps
    }
}

fn default_step_timeout_s() -> f64 {
    10.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// Adam learning rate. Default (cpu): 1e-3 (the paper's).
    pub lr: f64,
    /// Adam epsilon. Default: 1e-5 (the paper's).
    pub adam_eps: f64,
    /// Discount. Default: 0.99.
    pub gamma: f64,
    /// GAE lambda; 1 gives the paper's n-step return (eq. 23). Default (cpu): 0.95.
    pub gae_lambda: f64,
    /// Passes over each rollout. Default (cpu): 4 (paper: 3).
    pub epochs: usize,
    /// Samples per minibatch; each minibatch is one gradient step and one
    /// plugin call. Default (cpu): 1920 (paper: 32).
    pub minibatch_size: usize,
    /// c1, weight of the value loss (eq. 24). Default (cpu): 0.5 (paper: 0.1).
    pub value_coef: f64,
    /// c2, weight of the entropy bonus (eq. 24). Default (cpu): 0.01 (paper: 0.1).
    pub entropy_coef: f64,
    /// Global L2 gradient-norm clip (torch's `clip_grad_norm_`); 0 = off. Default: 0.5.
    pub max_grad_norm: f64,
    /// e of the clipped value loss (eq. 20), in normalised-value units when
    /// `value_norm` is on; 0 = plain squared error. Default: 0.2. Unused
    /// when `value_clip_from = eps`.
    pub value_clip: f64,
    /// Where the value clip's e comes from: `fixed` (`value_clip`; the
    /// default, and the reading of configs written before the setting
    /// existed) or `eps` (the objective's own `eps` parameter, as the
    /// paper's eq. 20 clips the value with the row's e).
    #[serde(default = "ValueClipFrom::legacy")]
    pub value_clip_from: ValueClipFrom,
    /// Running mean/variance normalisation of value targets (MAPPO's ValueNorm). Default: true.
    pub value_norm: bool,
    /// Normalise advantages to mean 0, std 1 per minibatch. Default: true.
    pub normalize_advantages: bool,
    /// Anneal the learning rate linearly to 0 over the run (CleanRL's
    /// `--anneal-lr`): an update that starts after e of the run's
    /// `episodes` uses lr (1 - e / episodes). CleanRL anneals over its
    /// updates; a run here is a number of episodes, whose updates are not
    /// known in advance. Default: false (every preset).
    #[serde(default)]
    pub anneal_lr: bool,
    /// Stop an update's passes early once a pass's mean approximate KL
    /// exceeds this (CleanRL's `--target-kl`, checked after each pass as
    /// CleanRL does, on the pass's sample-weighted mean rather than its
    /// last minibatch's value); 0 = off. Default: 0 (every preset).
    #[serde(default)]
    pub target_kl: f64,
    /// Whether updates change the network. false: every update runs at
    /// learning rate 0 (its statistics are still logged), so the run plays
    /// all its episodes with the initial network: a study's untrained
    /// floor (and with `model.actor_head_gain = 0`, its uniform-random
    /// one). Default: true.
    #[serde(default = "learns_by_default")]
    pub learn: bool,
}

fn learns_by_default() -> bool {
    true
}

impl PpoConfig {
    /// The learning rate of an update that starts after `episodes_done` of
    /// a run's `episodes` (see `anneal_lr`).
    pub fn lr_after(&self, episodes_done: u64, episodes: u64) -> f64 {
        if !self.anneal_lr || episodes == 0 {
            return self.base_lr();
        }
        let left = 1.0 - episodes_done.min(episodes) as f64 / episodes as f64;
        self.base_lr() * left
    }

    /// The learning rate before any annealing: 0 when the run does not learn.
    pub fn base_lr(&self) -> f64 {
        if self.learn { self.lr } else { 0.0 }
    }
}

/// Where the value clip's e comes from (`ppo.value_clip_from`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ValueClipFrom {
    /// `ppo.value_clip`.
    Fixed,
    /// The objective's `eps` parameter (`--param eps=...`).
    Eps,
}

impl ValueClipFrom {
    /// The value of configs written before the setting existed.
    fn legacy() -> ValueClipFrom {
        ValueClipFrom::Fixed
    }
}

/// The MLP's torso (`model.torso`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Torso {
    /// The actor and the critic each have their own torso.
    Separate,
    /// One torso feeds both heads (the paper's network, eq. 24): its
    /// gradient is the sum of both heads' gradients.
    Shared,
}

impl Torso {
    /// The value of configs written before the setting existed.
    fn legacy() -> Torso {
        Torso::Separate
    }
}

/// How the MLP computes tanh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TanhImpl {
    /// 2 sigmoid(2x) - 1: one `expf` per element instead of libm's `tanhf`
    /// (`host bench backend`: the MLP's training step 1.6-1.8x faster on flex).
    Sigmoid,
    /// burn's tanh (libm's `tanhf` per element on flex): what every run
    /// made before this setting existed used.
    Libm,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// `auto` (mlp for vector, cnn for pixels64), `mlp` or `cnn`.
    pub kind: ModelKind,
    /// MLP hidden width. Default: 64.
    pub hidden: usize,
    /// MLP hidden layers (of each torso). Default: 2.
    pub layers: usize,
    /// MLP torso: `separate` (actor and critic each have their own; the
    /// default, and the reading of configs written before the setting
    /// existed) or `shared` (one torso, two heads). The MLP's only: the
    /// CNN's torso is always shared (the paper's network).
    #[serde(default = "Torso::legacy")]
    pub torso: Torso,
    /// How the MLP computes tanh: `sigmoid` (2 sigmoid(2x) - 1, the default)
    /// or `libm` (burn's exact tanh, slower; the one of runs made before
    /// this setting existed, which therefore reproduce bit for bit).
    #[serde(default = "TanhImpl::legacy")]
    pub tanh: TanhImpl,
    /// What computes the update's gradients and Adam steps and the
    /// rollout's inference: `auto` (the default: `fused` for the MLP, `burn`
    /// for the CNN; a Gaussian MLP infers on `fused` and updates on `burn`,
    /// `TrainConfig::fused_inference`), `fused` (the MLP's passes written out over `gemm`,
    /// `train::fused`, several times faster) or `burn` (autodiff on the
    /// configured backend, the reference the fused learner is tested
    /// against; the one of runs made before this setting existed, which
    /// therefore reproduce bit for bit).
    #[serde(default = "LearnerKind::legacy")]
    pub learner: LearnerKind,
    /// CNN torso output width (the paper's Linear 512). Default: 512.
    pub cnn_hidden: usize,
    /// Orthogonal initialisation (gain sqrt 2; actor head 0.01, critic head 1),
    /// zero biases, as CleanRL. false: burn's default (Kaiming uniform). Default: true.
    pub orthogonal_init: bool,
    /// The actor head's orthogonal gain (CleanRL's 0.01: near-uniform
    /// first actions). 0 makes the head zero, every action exactly equally
    /// likely: with `ppo.learn = false`, the uniform-random floor of a
    /// study. Used with `orthogonal_init`. Default: 0.01.
    #[serde(default = "default_actor_head_gain")]
    pub actor_head_gain: f64,
}

fn default_actor_head_gain() -> f64 {
    0.01
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Seeds the network initialisation, the action sampling, the minibatch
    /// shuffles and (through `seed * 1000 + env`) every environment. Default: 0.
    pub seed: u64,
    /// Training length in completed episodes, over all environments. Default
    /// (cpu): 2000 (paper: 5000).
    pub episodes: u64,
    /// Threads of burn's CPU kernels (the rayon global pool); 0 = one per core.
    /// 1 makes runs bit-reproducible regardless of the machine. Default: 1.
    pub threads: usize,
    /// Save a checkpoint every this many updates (a final one is always saved). Default: 20.
    pub checkpoint_every: u64,
    /// burn backend the networks run on: `flex` (CPU, the default), or
    /// `ndarray`, `cuda`, `wgpu` when the host is built with that feature (a
    /// host built with a GPU feature defaults to it). Runs of one seed on
    /// different backends need not match bit for bit (different kernels).
    #[serde(default = "Backend::build_default")]
    pub device: Backend,
    pub env: EnvConfig,
    pub rollout: RolloutConfig,
    pub ppo: PpoConfig,
    pub model: ModelConfig,
    /// MP-MAPPO's policy paths (`mp.paths = 1`, the default, is plain MAPPO);
    /// configs written before it existed read as one path.
    #[serde(default)]
    pub mp: MpConfig,
    /// An environment other than Pistonball, served by its own worker
    /// binary ([`worker`]); `[env]` is then unused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worker: Option<WorkerConfig>,
}

impl TanhImpl {
    /// The value of configs written before the setting existed.
    fn legacy() -> TanhImpl {
        TanhImpl::Libm
    }
}

/// What runs the network's training passes (`model.learner`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LearnerKind {
    /// `fused` for the MLP, `burn` for the CNN.
    Auto,
    /// The MLP's forward and backward passes and Adam written out over
    /// `gemm` (`train::fused`).
    Fused,
    /// burn's autodiff and optimiser on the configured device.
    Burn,
}

impl LearnerKind {
    /// The value of configs written before the setting existed.
    fn legacy() -> LearnerKind {
        LearnerKind::Burn
    }
}

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Preset::Cpu => "cpu",
            Preset::Paper => "paper",
            Preset::PaperMlp => "paper-mlp",
            Preset::PaperFaithful => "paper-faithful",
            Preset::PaperFaithfulMlp => "paper-faithful-mlp",
        }
    }

    /// Every preset, in the order `host config keys` lists them.
    pub const ALL: [Preset; 5] = [
        Preset::Cpu,
        Preset::Paper,
        Preset::PaperMlp,
        Preset::PaperFaithful,
        Preset::PaperFaithfulMlp,
    ];

    /// The preset called `name` (as `--preset` spells it).
    pub fn from_name(name: &str) -> anyhow::Result<Preset> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
                anyhow!("unknown preset `{name}`; presets: {}", names.join(", "))
            })
    }

    pub fn config(self) -> TrainConfig {
        match self {
            Preset::Cpu => cpu_preset(),
            Preset::Paper => paper_preset(),
            Preset::PaperMlp => paper_mlp_preset(),
            Preset::PaperFaithful => faithful(paper_preset()),
            Preset::PaperFaithfulMlp => faithful(paper_mlp_preset()),
        }
    }
}

/// Both presets use the paper's environment (15 pistons, discrete actions,
/// no random drop, random rotation on); the cpu preset observes vectors.
fn cpu_preset() -> TrainConfig {
    TrainConfig {
        seed: 0,
        episodes: 2000,
        threads: 1,
        checkpoint_every: 20,
        device: Backend::build_default(),
        env: EnvConfig {
            obs_mode: ObsMode::Vector,
            ..EnvConfig::paper()
        },
        rollout: RolloutConfig {
            n_envs: 8,
            n_workers: 2,
            steps: 64,
            backend: EnvBackend::Pool,
            double_buffer: true,
            step_timeout_s: default_step_timeout_s(),
            unit: RolloutUnit::Steps,
        },
        ppo: PpoConfig {
            lr: 1e-3,
            adam_eps: 1e-5,
            gamma: 0.99,
            gae_lambda: 0.95,
            epochs: 4,
            minibatch_size: 1920,
            value_coef: 0.5,
            entropy_coef: 0.01,
            max_grad_norm: 0.5,
            value_clip: 0.2,
            value_clip_from: ValueClipFrom::Fixed,
            value_norm: true,
            normalize_advantages: true,
            anneal_lr: false,
            target_kl: 0.0,
            learn: true,
        },
        model: ModelConfig {
            kind: ModelKind::Auto,
            hidden: 64,
            layers: 2,
            torso: Torso::Separate,
            tanh: TanhImpl::Sigmoid,
            learner: LearnerKind::Auto,
            cnn_hidden: 512,
            orthogonal_init: true,
            actor_head_gain: default_actor_head_gain(),
        },
        mp: MpConfig::default(),
        worker: None,
    }
}

/// The paper's setting, as its differences from the cpu preset: pixels64
/// and the CNN, one environment and one episode's worth of steps per update
/// (as the tutorial the paper follows), its PPO constants.
fn paper_preset() -> TrainConfig {
    let cpu = cpu_preset();
    TrainConfig {
        episodes: 5000,
        threads: 0,
        env: EnvConfig {
            obs_mode: ObsMode::Pixels64,
            ..cpu.env
        },
        rollout: RolloutConfig {
            n_envs: 1,
            n_workers: 1,
            steps: 125,
            ..cpu.rollout
        },
        ppo: PpoConfig {
            gae_lambda: 1.0,
            epochs: 3,
            minibatch_size: 32,
            value_coef: 0.1,
            entropy_coef: 0.1,
            ..cpu.ppo
        },
        ..cpu
    }
}

/// The paper's optimisation and rollout on the observations the paper's
/// agents have (only the piston's own crop: `local`), through the MLP
/// instead of the CNN, so that 5000-episode runs take minutes, not days.
/// Nothing else differs from `paper`; one thread makes runs bit-reproducible.
fn paper_mlp_preset() -> TrainConfig {
    let paper = paper_preset();
    TrainConfig {
        threads: 1,
        env: EnvConfig {
            obs_mode: ObsMode::Local,
            ..paper.env
        },
        model: ModelConfig {
            kind: ModelKind::Mlp,
            ..paper.model
        },
        ..paper
    }
}

/// `base` (`paper` or `paper-mlp`) with the three settings in which the
/// paper's Algorithm 1 and eqs. 20 and 24 differ from it: one update per
/// episode (played until it ends, then shuffled into minibatches of 32),
/// one torso with two heads, the value clipped with the row's e. What the
/// paper leaves open keeps `base`'s value, each a key of its own (the
/// table of departures in docs/guide/train.md): 3 passes per episode
/// (`ppo.epochs`), advantage normalisation, the gradient-norm clip at 0.5,
/// orthogonal initialisation; value normalisation (its Section 2.2.2) on.
fn faithful(base: TrainConfig) -> TrainConfig {
    TrainConfig {
        rollout: RolloutConfig {
            unit: RolloutUnit::Episode,
            ..base.rollout
        },
        ppo: PpoConfig {
            value_clip_from: ValueClipFrom::Eps,
            ..base.ppo
        },
        model: ModelConfig {
            torso: Torso::Shared,
            ..base.model
        },
        ..base
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Preset::Cpu.config()
    }
}

/// Sections of a resolved `config.toml` that describe the run rather than
/// configure it; a `--config` file may contain them (so a run's own
/// `config.toml` can be reused) and they are ignored there.
pub const RECORD_SECTIONS: [&str; 2] = ["objective", "cliplab"];

fn range_error(key: &str, value: impl std::fmt::Display, allowed: &str) -> anyhow::Error {
    anyhow!("invalid value {value} for `{key}`: allowed {allowed}")
}

impl TrainConfig {
    /// Learns what a `[worker]` environment is from its worker's hello
    /// (it starts one), then checks the settings against it; nothing to
    /// do for Pistonball, whose shape follows from `[env]`.
    pub fn announce(&mut self) -> anyhow::Result<()> {
        if let Some(worker) = &mut self.worker {
            worker::announce(worker)?;
            self.validate()?;
        }
        Ok(())
    }

    /// The environment's name as its worker announces it.
    pub fn env_name(&self) -> &str {
        match &self.worker {
            None => env_pistonball::ENV_NAME,
            Some(w) => &w.spec().name,
        }
    }

    /// Agents per environment: `env.n_pistons`, or what the worker announced.
    pub fn n_agents(&self) -> usize {
        match &self.worker {
            None => self.env.n_pistons,
            Some(w) => w.spec().n_agents,
        }
    }

    /// One agent's observation shape.
    pub fn obs_shape(&self) -> Vec<usize> {
        match &self.worker {
            None => self.env.obs_layout().shape,
            Some(w) => w.spec().obs_shape.clone(),
        }
    }

    /// The network this config trains.
    pub fn model_kind(&self) -> ModelKind {
        match (self.model.kind, &self.worker, self.env.obs_mode) {
            (ModelKind::Auto, None, ObsMode::Pixels64) => ModelKind::Cnn,
            (ModelKind::Auto, _, _) => ModelKind::Mlp,
            (kind, _, _) => kind,
        }
    }

    /// Whether the rollout infers with the fused learner's forward pass:
    /// for every MLP unless `model.learner = burn` asks for burn's. The
    /// forward pass is the same for both action spaces (a Gaussian's means
    /// are the actor head's outputs, its log standard deviations a parameter
    /// outside the layers), so continuous actions infer on it even where the
    /// update runs on burn.
    pub fn fused_inference(&self) -> bool {
        self.model_kind() == ModelKind::Mlp && self.model.learner != LearnerKind::Burn
    }

    /// Whether the fused learner trains this config's network.
    pub fn fused_learner(&self) -> bool {
        match self.model.learner {
            LearnerKind::Fused => true,
            LearnerKind::Burn => false,
            LearnerKind::Auto => {
                self.model_kind() == ModelKind::Mlp && !self.action_space().is_continuous()
            }
        }
    }

    /// What the policy acts in: Pistonball's three discrete actions, or with
    /// `env.continuous` one value in [-1, 1] per piston; or the space a
    /// `[worker]` announced.
    pub fn action_space(&self) -> ActionSpace {
        match &self.worker {
            None => ActionSpace::pistonball(self.env.continuous),
            Some(w) => ActionSpace::of_announced(&w.spec().actions)
                .expect("internal: an announced box has been checked by the wire"),
        }
    }

    /// Steps per environment of one update: `rollout.steps`, or with
    /// `rollout.unit = episode` the most an episode can take
    /// (`env.max_cycles`, or the worker's announced limit; a terminated
    /// episode is shorter).
    pub fn steps_per_update(&self) -> usize {
        match (self.rollout.unit, &self.worker) {
            (RolloutUnit::Steps, _) => self.rollout.steps,
            (RolloutUnit::Episode, None) => self.env.max_cycles as usize,
            (RolloutUnit::Episode, Some(w)) => w.spec().max_episode_steps,
        }
    }

    /// Samples per update (at most, with `rollout.unit = episode`): steps x
    /// environments x agents.
    pub fn batch_size(&self) -> usize {
        self.steps_per_update() * self.rollout.n_envs * self.n_agents()
    }

    /// Checks every field; the error names the key and its allowed range.
    /// Single keys are checked against [`KEYS`]; the rest are the settings
    /// checked against each other.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.device.check_compiled()?;
        if self.worker.is_none() {
            self.env.validate().map_err(|e| anyhow!("env: {e}"))?;
            if self.env.obs_mode == ObsMode::Pixels {
                bail!(
                    "`env.obs_mode = pixels` (457x120x3 crops) has no model; use `vector` or \
                     `local` (MLP) or `pixels64` (the paper's CNN)"
                );
            }
        }
        let table = self.to_table()?;
        for k in KEYS {
            let v = leaf(&table, k.key).ok_or_else(|| anyhow!("internal: no key {}", k.key))?;
            if !k.allowed.admits(v) {
                return Err(range_error(k.key, v, &k.allowed.describe()));
            }
        }
        self.validate_relations()
    }

    fn validate_relations(&self) -> anyhow::Result<()> {
        if let Some(w) = &self.worker {
            return self.validate_worker(w);
        }
        self.validate_model_and_learning()
    }

    /// A `[worker]` environment: the MLP (on its observation, flattened),
    /// and once it has announced itself, the settings that depend on it.
    fn validate_worker(&self, w: &WorkerConfig) -> anyhow::Result<()> {
        if self.model_kind() != ModelKind::Mlp {
            bail!(
                "`model.kind = cnn` takes Pistonball's pixels64 frames; a [worker] environment \
                 trains the MLP on its flattened observation: set model.kind=auto or mlp"
            );
        }
        if self.rollout.backend == EnvBackend::Local {
            bail!(
                "`rollout.backend = local` steps Pistonball in-process; a [worker] environment \
                 runs in its worker processes: set rollout.backend=pool"
            );
        }
        let Some(spec) = &w.announced else {
            return Ok(());
        };
        if self.rollout.unit == RolloutUnit::Episode && spec.max_episode_steps == 0 {
            bail!(
                "`rollout.unit = episode` needs an episode limit, and the {} worker announces \
                 none: set rollout.unit=steps",
                spec.name
            );
        }
        self.validate_learning()
    }

    fn validate_model_and_learning(&self) -> anyhow::Result<()> {
        match (self.model_kind(), self.env.obs_mode) {
            (ModelKind::Mlp, ObsMode::Vector | ObsMode::Local)
            | (ModelKind::Cnn, ObsMode::Pixels64) => {}
            (kind, mode) => bail!(
                "`model.kind = {}` does not fit `env.obs_mode = {}`: the MLP takes `vector` or \
                 `local`, the CNN `pixels64` (or set model.kind=auto)",
                model_kind_name(kind),
                mode.name()
            ),
        }
        self.validate_learning()
    }

    /// The settings checked against each other and against the
    /// environment's shape.
    fn validate_learning(&self) -> anyhow::Result<()> {
        if self.rollout.n_workers > self.rollout.n_envs {
            return Err(range_error(
                "rollout.n_workers",
                self.rollout.n_workers,
                &format!("an integer in 1..=rollout.n_envs ({})", self.rollout.n_envs),
            ));
        }
        // The fused learner's passes are the MLP's; the CNN would reach the
        // refusal only at its first update, after a whole rollout.
        if self.model.learner == LearnerKind::Fused && self.model_kind() != ModelKind::Mlp {
            bail!(
                "`model.learner = fused` trains the MLP only; set model.learner=burn (or auto) \
                 for the CNN"
            );
        }
        if self.action_space().is_continuous() {
            let which = match &self.worker {
                None => "env.continuous=true".to_string(),
                Some(w) => format!("the continuous actions of {}", w.spec().name),
            };
            // The Gaussian head trains on burn's autodiff; the fused
            // learner's backward pass is written out for the categorical
            // head only.
            if self.model.learner == LearnerKind::Fused {
                bail!(
                    "`model.learner = fused` trains discrete actions only; set model.learner=burn \
                     (or auto) for {which}"
                );
            }
            if self.mp.paths > 1 {
                bail!(
                    "MP-MAPPO (mp.paths = {}) scores its paths on discrete actions only; set \
                     mp.paths=1 for {which}",
                    self.mp.paths
                );
            }
        }
        if self.rollout.unit == RolloutUnit::Episode && self.rollout.n_envs != 1 {
            bail!(
                "`rollout.unit = episode` updates on one episode of one environment, but \
                 rollout.n_envs = {}: set rollout.n_envs=1 (and rollout.n_workers=1), or \
                 rollout.unit=steps",
                self.rollout.n_envs
            );
        }
        let batch = self.batch_size();
        if self.ppo.minibatch_size > batch {
            let steps = match self.rollout.unit {
                RolloutUnit::Steps => "rollout.steps",
                RolloutUnit::Episode => "env.max_cycles",
            };
            return Err(range_error(
                "ppo.minibatch_size",
                self.ppo.minibatch_size,
                &format!(
                    "at most the samples per update, {steps} x rollout.n_envs x agents = {batch}"
                ),
            ));
        }
        Ok(())
    }

    /// The config as a TOML table, each `f32` key ([`KEYS`]) as the shortest
    /// decimal that reads back to the same `f32`.
    pub fn to_table(&self) -> anyhow::Result<toml::Table> {
        let mut table = toml::Table::try_from(self).context("serialising the training config")?;
        for k in KEYS.iter().filter(|k| k.f32) {
            if let Some(toml::Value::Float(x)) = leaf_mut(&mut table, k.key) {
                *x = shortest_f32(*x);
            }
        }
        Ok(table)
    }

    fn from_table(table: toml::Table) -> anyhow::Result<TrainConfig> {
        let config: TrainConfig = table
            .try_into()
            .map_err(|e: toml::de::Error| anyhow!("{}", e.message()))?;
        config.validate()?;
        Ok(config)
    }

    /// Every settable key, dotted, sorted.
    pub fn keys(&self) -> Vec<String> {
        let mut out = BTreeSet::new();
        if let Ok(table) = self.to_table() {
            collect_leaves(&table, "", &mut out);
        }
        out.into_iter().collect()
    }

    /// Sets one key from text, as `--set key=value` does. Validates the result.
    pub fn set(&mut self, key: &str, raw: &str) -> anyhow::Result<()> {
        self.set_many(&[(key.to_string(), raw.to_string())])
    }

    /// Sets several keys, then validates once (so `--set` order does not
    /// matter for settings checked against each other, such as the minibatch
    /// size against the rollout size). On error nothing changes.
    pub fn set_many(&mut self, assignments: &[(String, String)]) -> anyhow::Result<()> {
        let mut table = self.to_table()?;
        for (key, raw) in assignments {
            let key = key.trim();
            if let Some(slot) = leaf_mut(&mut table, key) {
                *slot = parse_like(slot, raw).with_context(|| format!("setting `{key}`"))?;
            } else if !worker::set_new_worker_key(&mut table, key, raw)? {
                return Err(self.unknown_key(key));
            }
        }
        let shown: Vec<String> = assignments
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        *self = Self::from_table(table)
            .with_context(|| format!("after setting {}", shown.join(" ")))?;
        Ok(())
    }

    /// The defaults with a TOML document applied (a run's `config.toml`,
    /// [`crate::rundir::config_file::read`]).
    pub fn from_toml(text: &str) -> anyhow::Result<TrainConfig> {
        let mut config = TrainConfig::default();
        config.apply_toml(text)?;
        Ok(config)
    }

    /// Applies a TOML document (a `--config` file) on top of this config. Every
    /// key it names must exist; sections in [`RECORD_SECTIONS`] are ignored.
    pub fn apply_toml(&mut self, text: &str) -> anyhow::Result<()> {
        let doc: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| anyhow!("invalid TOML: {}", e.message()))?;
        let mut leaves = BTreeSet::new();
        let mut doc = doc;
        for section in RECORD_SECTIONS {
            doc.remove(section);
        }
        // `[worker]` is taken whole: `[worker.config]` is the environment's
        // own, and its keys are not the trainer's to know.
        let worker = doc.remove("worker");
        collect_leaves(&doc, "", &mut leaves);
        let mut original = self.to_table()?;
        if let Some(worker) = worker {
            let parsed: WorkerConfig = worker
                .try_into()
                .map_err(|e: toml::de::Error| anyhow!("[worker]: {}", e.message()))?;
            original.insert(
                "worker".to_string(),
                toml::Value::try_from(parsed).context("serialising [worker]")?,
            );
        }
        let mut table = original.clone();
        for key in &leaves {
            self.put_leaf(&mut table, &doc, key)?;
        }
        match Self::from_table(table) {
            Ok(cfg) => {
                *self = cfg;
                Ok(())
            }
            Err(e) => {
                // serde's message names neither the key nor the file's line:
                // the first key that fails on its own is the one to name (a
                // clash between keys, checked on the whole, stays as it is).
                for key in &leaves {
                    let mut alone = original.clone();
                    self.put_leaf(&mut alone, &doc, key)?;
                    if let Err(e) = Self::from_table(alone) {
                        bail!("config key `{key}`: {e:#}");
                    }
                }
                Err(e)
            }
        }
    }

    /// Puts `doc`'s value of `key` into `table`.
    fn put_leaf(
        &self,
        table: &mut toml::Table,
        doc: &toml::Table,
        key: &str,
    ) -> anyhow::Result<()> {
        let value = leaf(doc, key)
            .cloned()
            .ok_or_else(|| anyhow!("internal: lost key {key}"))?;
        let slot = leaf_mut(table, key).ok_or_else(|| self.unknown_key(key))?;
        // Integers are accepted where a float is expected (`lr = 1` means 1.0).
        *slot = match (&*slot, value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
            (_, v) => v,
        };
        Ok(())
    }

    fn unknown_key(&self, key: &str) -> anyhow::Error {
        let keys = self.keys();
        // The closest valid key, if the given one looks like a typo of it.
        let suggestion = keys
            .iter()
            .map(|k| (edit_distance(k, key), k))
            .min()
            .filter(|(d, k)| *d <= 3.max(k.len() / 5))
            .map(|(_, k)| format!(" (did you mean `{k}`?)"))
            .unwrap_or_default();
        anyhow!(
            "unknown config key `{key}`{suggestion}; valid keys: {}",
            keys.join(", ")
        )
    }

    /// The canonical TOML form of the training settings.
    pub fn to_toml_string(&self) -> anyhow::Result<String> {
        toml::to_string(&self.to_table()?).context("serialising the training config")
    }
}

/// Levenshtein distance between two keys (ASCII), for "did you mean".
fn edit_distance(a: &str, b: &str) -> usize {
    let b = b.as_bytes();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, &ca) in a.as_bytes().iter().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

fn model_kind_name(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Auto => "auto",
        ModelKind::Mlp => "mlp",
        ModelKind::Cnn => "cnn",
    }
}

fn collect_leaves(table: &toml::Table, prefix: &str, out: &mut BTreeSet<String>) {
    for (name, value) in table {
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        match value {
            toml::Value::Table(inner) => collect_leaves(inner, &key, out),
            _ => {
                out.insert(key);
            }
        }
    }
}

/// The value at a dotted key; `None` for a missing key or a section.
pub fn leaf<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let (head, rest) = match key.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (key, None),
    };
    match (table.get(head)?, rest) {
        (toml::Value::Table(inner), Some(rest)) => leaf(inner, rest),
        (toml::Value::Table(_), None) => None,
        (value, None) => Some(value),
        (_, Some(_)) => None,
    }
}

fn leaf_mut<'a>(table: &'a mut toml::Table, key: &str) -> Option<&'a mut toml::Value> {
    let (head, rest) = match key.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (key, None),
    };
    match (table.get_mut(head)?, rest) {
        (toml::Value::Table(inner), Some(rest)) => leaf_mut(inner, rest),
        (toml::Value::Table(_), None) => None,
        (value, None) => Some(value),
        (_, Some(_)) => None,
    }
}

/// The f64 nearest the shortest decimal of `x` as an `f32`: an `f32`
/// widened to f64 (0.30000001192092896) prints as it was written (0.3), and
/// reads back to the same `f32`. Values that are not an `f32` stay as they are.
fn shortest_f32(x: f64) -> f64 {
    let narrow = x as f32;
    if f64::from(narrow) != x {
        return x;
    }
    narrow.to_string().parse::<f64>().unwrap_or(x)
}

/// Parses `raw` as the TOML type `current` has.
fn parse_like(current: &toml::Value, raw: &str) -> anyhow::Result<toml::Value> {
    let raw = raw.trim();
    Ok(match current {
        toml::Value::Integer(_) => toml::Value::Integer(
            raw.parse::<i64>()
                .map_err(|_| anyhow!("`{raw}` is not an integer"))?,
        ),
        toml::Value::Float(_) => {
            let v = raw
                .parse::<f64>()
                .map_err(|_| anyhow!("`{raw}` is not a number"))?;
            toml::Value::Float(v)
        }
        toml::Value::Boolean(_) => toml::Value::Boolean(
            raw.parse::<bool>()
                .map_err(|_| anyhow!("`{raw}` is not true or false"))?,
        ),
        toml::Value::String(_) => toml::Value::String(raw.to_string()),
        other => bail!(
            "keys of type {} cannot be set from the command line",
            other.type_str()
        ),
    })
}

/// Splits every `--set key=value` of a command line.
pub fn split_assignments(texts: &[String]) -> anyhow::Result<Vec<(String, String)>> {
    texts
        .iter()
        .map(|t| split_assignment(t))
        .collect::<anyhow::Result<Vec<_>>>()
        .context("--set")
}

/// Splits `key=value`.
pub fn split_assignment(text: &str) -> anyhow::Result<(String, String)> {
    let (k, v) = text
        .split_once('=')
        .ok_or_else(|| anyhow!("`{text}` is not of the form key=value"))?;
    if k.trim().is_empty() {
        bail!("`{text}` has an empty key; write key=value");
    }
    Ok((k.trim().to_string(), v.trim().to_string()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_bad_value_names_its_key() {
        let mut cfg = super::TrainConfig::default();
        let err = cfg
            .apply_toml("episodes = \"sixty\"")
            .unwrap_err()
            .to_string();
        assert!(err.contains("config key `episodes`"), "{err}");
        let err = cfg
            .apply_toml("[model]\nlearner = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(err.contains("config key `model.learner`"), "{err}");
        assert!(err.contains("fused"), "the valid choices: {err}");
        cfg.apply_toml("[model]\nlearner = \"burn\"").unwrap();
        assert_eq!(cfg.model.learner, super::LearnerKind::Burn);
    }

    #[test]
    fn a_typo_gets_the_key_it_meant() {
        let mut cfg = super::TrainConfig::default();
        let err = cfg.set("env.npistons", "20").unwrap_err().to_string();
        assert!(err.contains("did you mean `env.n_pistons`?"), "{err}");
        let err = cfg.set("zzzz.qqqq", "1").unwrap_err().to_string();
        assert!(!err.contains("did you mean"), "{err}");
        assert_eq!(super::edit_distance("kitten", "sitting"), 3);
    }

    use super::*;

    #[test]
    fn presets_validate_and_use_the_papers_environment() {
        for preset in Preset::ALL {
            let c = preset.config();
            c.validate().unwrap();
            assert_eq!(c.env.n_pistons, 15);
            assert!(!c.env.continuous);
            assert!(!c.env.random_drop);
            assert!(c.env.random_rotate);
        }
        assert_eq!(Preset::Cpu.config().model_kind(), ModelKind::Mlp);
        let paper = Preset::Paper.config();
        assert_eq!(paper.model_kind(), ModelKind::Cnn);
        assert_eq!(
            (paper.ppo.lr, paper.ppo.adam_eps, paper.ppo.gamma),
            (1e-3, 1e-5, 0.99)
        );
        assert_eq!((paper.ppo.value_coef, paper.ppo.entropy_coef), (0.1, 0.1));
        assert_eq!((paper.ppo.minibatch_size, paper.episodes), (32, 5000));
    }

    #[test]
    fn paper_mlp_is_the_paper_preset_with_local_observations_the_mlp_and_one_thread() {
        let paper = Preset::Paper.config();
        let mlp = Preset::PaperMlp.config();
        assert_eq!(mlp.env.obs_mode, ObsMode::Local);
        assert_eq!(mlp.model_kind(), ModelKind::Mlp);
        assert_eq!(mlp.threads, 1);
        // Everything else is the paper's: undo the three differences and
        // the configs are equal.
        let mut back = mlp.clone();
        back.env.obs_mode = paper.env.obs_mode;
        back.model.kind = paper.model.kind;
        back.threads = paper.threads;
        assert_eq!(back, paper);
        assert_eq!((mlp.rollout.n_envs, mlp.rollout.steps), (1, 125));
        assert_eq!((mlp.ppo.epochs, mlp.ppo.minibatch_size), (3, 32));
    }

    #[test]
    fn the_faithful_presets_are_the_paper_presets_with_algorithm_1_and_eqs_20_and_24() {
        for (faithful, base) in [
            (Preset::PaperFaithfulMlp, Preset::PaperMlp),
            (Preset::PaperFaithful, Preset::Paper),
        ] {
            let f = faithful.config();
            f.validate().unwrap();
            assert_eq!(f.rollout.unit, RolloutUnit::Episode);
            assert_eq!(f.ppo.value_clip_from, ValueClipFrom::Eps);
            assert_eq!(f.model.torso, Torso::Shared);
            assert!(f.ppo.value_norm, "the paper's Section 2.2.2");
            // Undo the three and it is the base preset.
            let mut back = f.clone();
            let b = base.config();
            back.rollout.unit = b.rollout.unit;
            back.ppo.value_clip_from = b.ppo.value_clip_from;
            back.model.torso = b.model.torso;
            assert_eq!(back, b, "{}", faithful.name());
            // One episode of at most max_cycles steps per update.
            assert_eq!(f.batch_size(), 125 * 15);
        }
    }

    #[test]
    fn configs_without_the_new_keys_read_as_before() {
        // A config.toml written before rollout.unit, ppo.value_clip_from and
        // model.torso existed: the keys' lines dropped.
        for preset in [Preset::PaperMlp, Preset::Cpu, Preset::Paper] {
            let text = preset.config().to_toml_string().unwrap();
            let old: String = text
                .lines()
                .filter(|l| {
                    !["unit =", "value_clip_from =", "torso ="]
                        .iter()
                        .any(|k| l.starts_with(k))
                })
                .map(|l| format!("{l}\n"))
                .collect();
            assert_ne!(old, text, "the keys were written");
            let read: TrainConfig = toml::from_str(&old).unwrap();
            assert_eq!(read, preset.config(), "{}", preset.name());
        }
    }

    #[test]
    fn the_new_keys_refuse_bad_values_naming_the_fix() {
        let mut c = Preset::PaperFaithfulMlp.config();
        let err = format!("{:#}", c.set("rollout.n_envs", "2").unwrap_err());
        assert!(
            err.contains("rollout.unit = episode") && err.contains("rollout.n_envs=1"),
            "{err}"
        );
        for (key, bad, choices) in [
            ("rollout.unit", "episodes", "`steps` or `episode`"),
            ("ppo.value_clip_from", "e", "`fixed` or `eps`"),
            ("model.torso", "one", "`separate` or `shared`"),
        ] {
            let err = format!("{:#}", c.set(key, bad).unwrap_err());
            assert!(err.contains(key), "{err}");
            assert!(err.contains(choices), "{key}: {err}");
        }
        assert_eq!(c, Preset::PaperFaithfulMlp.config());
        // The minibatch is checked against an episode's most samples.
        let err = format!("{:#}", c.set("ppo.minibatch_size", "2000").unwrap_err());
        assert!(err.contains("env.max_cycles x"), "{err}");
    }

    #[test]
    fn presets_are_found_by_their_command_line_names() {
        use clap::ValueEnum;
        for preset in Preset::ALL {
            assert_eq!(Preset::from_name(preset.name()).unwrap(), preset);
            let clap_name = preset.to_possible_value().unwrap();
            assert_eq!(clap_name.get_name(), preset.name());
        }
        let err = Preset::from_name("paper_mlp").unwrap_err().to_string();
        assert!(err.contains("paper-mlp"), "{err}");
    }

    #[test]
    fn set_parses_each_type_and_reaches_the_env_section() {
        let mut c = TrainConfig::default();
        c.set("episodes", "3").unwrap();
        c.set("seed", "7").unwrap();
        c.set("ppo.lr", "3e-4").unwrap();
        c.set("ppo.value_norm", "false").unwrap();
        c.set("env.n_pistons", "20").unwrap();
        c.set("rollout.backend", "local").unwrap();
        assert_eq!((c.episodes, c.seed, c.ppo.lr), (3, 7, 3e-4));
        assert!(!c.ppo.value_norm);
        assert_eq!(c.env.n_pistons, 20);
        assert_eq!(c.rollout.backend, EnvBackend::Local);
    }

    #[test]
    fn unknown_key_lists_the_valid_ones() {
        let mut c = TrainConfig::default();
        let err = format!("{:#}", c.set("ppo.learning_rate", "1").unwrap_err());
        assert!(
            err.contains("unknown config key `ppo.learning_rate`"),
            "{err}"
        );
        assert!(
            err.contains("ppo.lr") && err.contains("env.n_pistons"),
            "{err}"
        );
        let err = format!("{:#}", c.set("ppo", "1").unwrap_err());
        assert!(err.contains("unknown config key `ppo`"), "{err}");
    }

    #[test]
    fn out_of_range_and_unparsable_values_name_the_key() {
        let mut c = TrainConfig::default();
        let before = c.clone();
        let err = format!("{:#}", c.set("ppo.gamma", "1.5").unwrap_err());
        assert!(err.contains("ppo.gamma") && err.contains("[0, 1]"), "{err}");
        let err = format!("{:#}", c.set("env.n_pistons", "1").unwrap_err());
        assert!(err.contains("n_pistons"), "{err}");
        let err = format!("{:#}", c.set("episodes", "many").unwrap_err());
        assert!(
            err.contains("episodes") && err.contains("not an integer"),
            "{err}"
        );
        let err = format!("{:#}", c.set("rollout.backend", "gpu").unwrap_err());
        assert!(err.contains("rollout.backend"), "{err}");
        assert_eq!(c, before, "a refused value leaves the config as it was");
    }

    #[test]
    fn toml_round_trip_and_file_overrides() {
        let c = Preset::Paper.config();
        let text = c.to_toml_string().unwrap();
        let mut d = Preset::Cpu.config();
        d.apply_toml(&text).unwrap();
        assert_eq!(c, d);
        let mut e = TrainConfig::default();
        e.apply_toml("episodes = 10\n[ppo]\nlr = 1\n[objective]\nname = \"x\"\n")
            .unwrap();
        assert_eq!((e.episodes, e.ppo.lr), (10, 1.0));
        let err = format!("{:#}", e.apply_toml("[ppo]\nclip = 0.1\n").unwrap_err());
        assert!(err.contains("unknown config key `ppo.clip`"), "{err}");
    }

    #[test]
    fn settings_checked_together_are_validated_after_all_assignments() {
        let mut c = TrainConfig::default();
        // Alone, steps = 10 would make the default minibatch too large.
        let pairs = [("rollout.steps", "10"), ("ppo.minibatch_size", "100")];
        c.set_many(&pairs.map(|(k, v)| (k.to_string(), v.to_string())))
            .unwrap();
        assert_eq!((c.rollout.steps, c.ppo.minibatch_size), (10, 100));
    }

    #[test]
    fn f32_keys_are_written_as_their_shortest_decimal_and_read_back_exactly() {
        let c = TrainConfig::default();
        let text = c.to_toml_string().unwrap();
        assert!(text.contains("ball_friction = 0.3\n"), "{text}");
        assert!(!text.contains("0000000"), "float noise in:\n{text}");
        // Every float key, at a value with more digits than an f32 holds:
        // an f32 key is written as its f32's shortest decimal, an f64 key
        // exactly; either way the config reads back unchanged.
        let odd = 0.123_456_789_012_345_f64;
        for k in KEYS {
            let mut c = TrainConfig::default();
            if !matches!(
                leaf(&c.to_table().unwrap(), k.key),
                Some(toml::Value::Float(_))
            ) {
                continue;
            }
            if c.set(k.key, &odd.to_string()).is_err() {
                continue;
            }
            let text = c.to_toml_string().unwrap();
            let mut back = TrainConfig::default();
            back.apply_toml(&text).unwrap();
            assert_eq!(back, c, "{} does not read back", k.key);
            let name = k.key.rsplit('.').next().unwrap();
            let want = if k.f32 {
                (odd as f32).to_string()
            } else {
                odd.to_string()
            };
            assert!(
                text.contains(&format!("{name} = {want}\n")),
                "{} written as:\n{text}",
                k.key
            );
        }
    }

    /// A Gaussian MLP infers on the flat forward pass (the same network
    /// for either head) and updates on burn's learner; `model.learner =
    /// burn` puts both on burn's, and the CNN has no flat copy.
    #[test]
    fn which_paths_infer_and_learn() {
        let mut c = TrainConfig::default();
        assert!(c.fused_inference() && c.fused_learner());
        c.set("env.continuous", "true").unwrap();
        assert!(c.fused_inference() && !c.fused_learner());
        c.set("model.learner", "burn").unwrap();
        assert!(!c.fused_inference() && !c.fused_learner());
        let mut cnn = Preset::Paper.config();
        cnn.set("env.continuous", "true").unwrap();
        assert!(!cnn.fused_inference() && !cnn.fused_learner());
        let err = format!("{:#}", cnn.set("model.learner", "fused").unwrap_err());
        assert!(err.contains("trains the MLP only"), "{err}");
    }

    #[test]
    fn minibatch_larger_than_the_batch_is_refused() {
        let mut c = TrainConfig::default();
        let err = format!("{:#}", c.set("ppo.minibatch_size", "1000000").unwrap_err());
        assert!(
            err.contains("ppo.minibatch_size") && err.contains("samples per update"),
            "{err}"
        );
    }
}
