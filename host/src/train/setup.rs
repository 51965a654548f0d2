//! What a run is built from: its seeded RNG streams, its environments (the
//! pool of worker processes or in-process), and fresh networks and
//! optimisers: one per policy path.

use anyhow::{Context, bail};
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::Device;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::config::{EnvBackend, TrainConfig};
use super::model::ActorCritic;
use crate::pool::local::LocalVecEnv;
use crate::pool::{InjectedCrash, Pool, PoolConfig};
use crate::splitmix::splitmix64;
use crate::vecenv::VecEnv;

/// Independent, reproducible RNG streams: (seed, purpose, index) -> Pcg64.
pub fn rng_for(seed: u64, purpose: u64, index: u64) -> Pcg64 {
    Pcg64::seed_from_u64(splitmix64(seed ^ splitmix64((purpose << 56) ^ index)))
}

pub const RNG_INIT: u64 = 1;
pub const RNG_ROLLOUT: u64 = 2;
pub const RNG_UPDATE: u64 = 3;

/// Environment i of a run with seed s is seeded with s * 1000 + i.
pub fn env_seeds(seed: u64, n_envs: usize) -> Vec<u64> {
    (0..n_envs as u64)
        .map(|i| seed.wrapping_mul(1000).wrapping_add(i))
        .collect()
}

/// Builds the configured `VecEnv`.
pub fn make_env(cfg: &TrainConfig, seeds: Vec<u64>) -> anyhow::Result<Box<dyn VecEnv>> {
    Ok(match cfg.rollout.backend {
        EnvBackend::Local => Box::new(LocalVecEnv::new(&cfg.env, &seeds)?),
        EnvBackend::Pool => Box::new(Pool::start(pool_config(cfg, seeds)?).context(
            "starting the environment workers (use --set rollout.backend=local to run in-process)",
        )?),
    })
}

/// The configured pool's settings for environments seeded by `seeds`
/// (a seed group's pool starts from them too).
pub fn pool_config(cfg: &TrainConfig, seeds: Vec<u64>) -> anyhow::Result<PoolConfig> {
    let run_name = format!("tr{}-{}", std::process::id(), now_millis() % 1_000_000);
    let mut pool_cfg = match &cfg.worker {
        None => PoolConfig::pistonball(run_name, &cfg.env, seeds, cfg.rollout.n_workers)?,
        Some(worker) => worker.pool_config(run_name, seeds, cfg.rollout.n_workers)?,
    };
    pool_cfg.inject_crash = injected_crash()?;
    pool_cfg.step_timeout = std::time::Duration::from_secs_f64(cfg.rollout.step_timeout_s);
    Ok(pool_cfg)
}

/// Fault injection for the end-to-end tests (a worker crash at a chosen step
/// of a real training): `CLIPLAB_INJECT_WORKER_CRASH=W:N` makes worker W's
/// first process abort on its step request after N answered ones;
/// `W:N:every` makes every process of slot W do so (the pool gives up);
/// `W:N:reset` makes the first process abort on its reset request after N
/// answered ones.
pub const INJECT_CRASH_VAR: &str = "CLIPLAB_INJECT_WORKER_CRASH";

fn injected_crash() -> anyhow::Result<Option<InjectedCrash>> {
    let Ok(text) = std::env::var(INJECT_CRASH_VAR) else {
        return Ok(None);
    };
    match InjectedCrash::parse(&text) {
        Some(x) => {
            let which = if x.every_process {
                "every"
            } else {
                "the first"
            };
            let at = if x.at_reset { "resets" } else { "steps" };
            tracing::warn!(
                "{INJECT_CRASH_VAR}={text}: {which} process of worker {} will crash after {} {at}",
                x.worker,
                x.after_steps
            );
            Ok(Some(x))
        }
        None => bail!(
            "{INJECT_CRASH_VAR}={text:?}: expected WORKER:STEPS, WORKER:STEPS:every or \
             WORKER:RESETS:reset, e.g. 1:20"
        ),
    }
}

fn now_millis() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

/// A new network and optimiser for `cfg`.
pub fn fresh_model(
    cfg: &TrainConfig,
    obs_len: usize,
    dev: &burn::tensor::Device,
) -> (ActorCritic, ModuleOptimizer) {
    fresh_model_from(cfg, obs_len, dev, &mut rng_for(cfg.seed, RNG_INIT, 0))
}

/// As [`fresh_model`], initialised from the stream `rng`.
pub fn fresh_model_from(
    cfg: &TrainConfig,
    obs_len: usize,
    dev: &burn::tensor::Device,
    rng: &mut Pcg64,
) -> (ActorCritic, ModuleOptimizer) {
    let space = cfg.action_space();
    let model = ActorCritic::for_actions(cfg.model_kind(), &cfg.model, obs_len, &space, rng, dev);
    (model, fresh_optim(cfg))
}

/// A new Adam optimiser (no state yet) for `cfg`.
pub fn fresh_optim(cfg: &TrainConfig) -> ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(cfg.ppo.adam_eps as f32)
        .init()
}

/// One policy path: a network and its optimiser (a plain run has one;
/// MP-MAPPO `mp.paths`, [`crate::train::mp`]).
pub struct Learner {
    pub model: ActorCritic,
    pub optim: ModuleOptimizer,
}

/// Fresh paths for `cfg`: path k from the initialisation stream k (path
/// 0's is a plain run's).
pub fn fresh_paths(cfg: &TrainConfig, obs_len: usize, dev: &Device) -> Vec<Learner> {
    (0..cfg.mp.paths.max(1) as u64)
        .map(|k| {
            let (model, optim) =
                fresh_model_from(cfg, obs_len, dev, &mut rng_for(cfg.seed, RNG_INIT, k));
            Learner { model, optim }
        })
        .collect()
}

/// Observation elements per agent of a config.
pub fn obs_len(cfg: &TrainConfig) -> usize {
    cfg.obs_shape().iter().product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_streams_differ_by_purpose_and_index() {
        use rand::Rng;
        let a: u64 = rng_for(0, RNG_ROLLOUT, 0).random();
        let b: u64 = rng_for(0, RNG_ROLLOUT, 1).random();
        let c: u64 = rng_for(0, RNG_UPDATE, 0).random();
        let d: u64 = rng_for(0, RNG_ROLLOUT, 0).random();
        assert!(a != b && a != c);
        assert_eq!(a, d);
    }
}
