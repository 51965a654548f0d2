//! A batch of environments stepped together, writing into caller-provided buffers
//! (which may be shared memory), with automatic reset and episode statistics.

use crate::config::{Config, ConfigError};
use crate::game::Game;
use crate::observe::Observer;

/// Caller-provided buffers. Observations are bytes; F32 features are written
/// little-endian with `to_le_bytes` (the buffer need not be 4-byte aligned).
/// Per-agent arrays are env-major: index `env * n_agents + agent`.
///
/// Sizes: `obs` and `final_obs` are `n_envs * n_agents * bytes_per_agent`,
/// `rewards` `n_envs * n_agents`, and the flags `n_envs` (all pistons end an
/// episode together).
pub struct StepBuffers<'a> {
    pub obs: &'a mut [u8],
    /// Written only for environments that finished on this step (their last
    /// observation before the automatic reset); other environments' parts are left as
    /// they were.
    pub final_obs: &'a mut [u8],
    pub rewards: &'a mut [f32],
    /// 1 where the ball reached the left wall on this step, else 0.
    pub terminated: &'a mut [u8],
    /// 1 where the episode hit max_cycles on this step, else 0 (both can be 1).
    pub truncated: &'a mut [u8],
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    pub env: usize,
    /// Cycles (environment steps).
    pub length: u32,
    /// Return, mean over agents.
    pub ret: f32,
    /// The episode terminated (the ball reached the left wall).
    pub success: bool,
}

struct Slot {
    game: Game,
    observer: Observer,
    /// Running return per agent (f64 so long sums do not drift).
    returns: Vec<f64>,
}

impl Slot {
    fn new(config: &Config, seed: u64) -> Slot {
        let game = Game::new(config, seed);
        let mut observer = Observer::new(config);
        observer.on_reset(&game);
        Slot {
            game,
            observer,
            returns: vec![0.0; config.n_pistons],
        }
    }

    fn restart(&mut self) {
        self.game.reset();
        self.observer.on_reset(&self.game);
        self.returns.fill(0.0);
    }
}

pub struct BatchEnv {
    config: Config,
    slots: Vec<Slot>,
    bytes_per_agent: usize,
}

impl BatchEnv {
    /// One environment per seed; environment i's episodes are drawn from its own RNG
    /// stream seeded by seeds[i], so a batch built from seeds[a..b] reproduces
    /// environments a..b of a batch built from all seeds exactly.
    pub fn new(config: &Config, seeds: &[u64]) -> Result<BatchEnv, ConfigError> {
        config.validate()?;
        if seeds.is_empty() {
            return Err(ConfigError::Batch(
                "no seeds: give one seed per environment".into(),
            ));
        }
        let slots: Vec<Slot> = seeds.iter().map(|&seed| Slot::new(config, seed)).collect();
        let bytes_per_agent = config.obs_layout().bytes_per_agent;
        Ok(BatchEnv {
            config: config.clone(),
            slots,
            bytes_per_agent,
        })
    }

    pub fn n_envs(&self) -> usize {
        self.slots.len()
    }
    pub fn n_agents(&self) -> usize {
        self.config.n_pistons
    }
    pub fn config(&self) -> &Config {
        &self.config
    }
    /// Bytes of one agent's observation (`config().obs_layout().bytes_per_agent`).
    pub fn bytes_per_agent(&self) -> usize {
        self.bytes_per_agent
    }
    /// Environment i's game (for policies that read the true state, and for tools).
    pub fn game(&self, env: usize) -> &Game {
        &self.slots[env].game
    }
    /// Environment i's current full frame, in pixel modes.
    pub fn frame(&self, env: usize) -> Option<&crate::render::Frame> {
        self.slots[env].observer.frame()
    }

    fn check(&self, out: &StepBuffers<'_>) {
        let agents = self.n_envs() * self.n_agents();
        let obs = agents * self.bytes_per_agent;
        let n_envs = self.n_envs();
        let per_env = "n_envs (all pistons end an episode together)";
        for (len, expected, what, rule) in [
            (
                out.obs.len(),
                obs,
                "obs",
                "n_envs * n_agents * bytes_per_agent bytes",
            ),
            (out.final_obs.len(), obs, "final_obs", "same size as obs"),
            (out.rewards.len(), agents, "rewards", "n_envs * n_agents"),
            (out.terminated.len(), n_envs, "terminated", per_env),
            (out.truncated.len(), n_envs, "truncated", per_env),
        ] {
            assert_eq!(len, expected, "{what} buffer: {rule}");
        }
    }

    /// Starts a new episode in every environment (the next one of each stream) and
    /// writes the first observations. Rewards and flags are zeroed.
    pub fn reset(&mut self, out: StepBuffers<'_>) {
        self.check(&out);
        let env_bytes = self.n_agents() * self.bytes_per_agent;
        for (slot, obs) in self
            .slots
            .iter_mut()
            .zip(out.obs.chunks_exact_mut(env_bytes))
        {
            slot.restart();
            slot.observer.write(&slot.game, obs);
        }
        out.rewards.fill(0.0);
        out.terminated.fill(0);
        out.truncated.fill(0);
    }

    /// Replaces environment `env` by a new stream seeded with `seed` and starts
    /// its first episode: afterwards it is exactly environment 0 of a batch
    /// built on `[seed]` and reset (what a restarted worker holds). Writes
    /// its first observation to `obs` (`n_agents * bytes_per_agent` bytes).
    pub fn reseed(&mut self, env: usize, seed: u64, obs: &mut [u8]) {
        assert!(env < self.n_envs(), "environment {env} is not in the batch");
        assert_eq!(
            obs.len(),
            self.n_agents() * self.bytes_per_agent,
            "obs buffer: one environment's n_agents * bytes_per_agent bytes"
        );
        let slot = &mut self.slots[env];
        *slot = Slot::new(&self.config, seed);
        slot.restart();
        slot.observer.write(&slot.game, obs);
    }

    /// actions: n_envs * n_agents, env-major (discrete: 0.0/1.0/2.0; continuous:
    /// clipped to [-1, 1]). Auto-resets finished environments; `final_obs` receives
    /// the last observation of each finished one and `obs` the first of its next
    /// episode. Appends one `EpisodeStats` per finished environment to `finished`.
    pub fn step(
        &mut self,
        actions: &[f32],
        out: StepBuffers<'_>,
        finished: &mut Vec<EpisodeStats>,
    ) {
        self.check(&out);
        let n = self.n_agents();
        assert_eq!(
            actions.len(),
            self.n_envs() * n,
            "actions: n_envs * n_agents"
        );
        let env_bytes = n * self.bytes_per_agent;
        let per_env = self
            .slots
            .iter_mut()
            .zip(actions.chunks_exact(n))
            .zip(out.obs.chunks_exact_mut(env_bytes))
            .zip(out.final_obs.chunks_exact_mut(env_bytes))
            .zip(out.rewards.chunks_exact_mut(n))
            .zip(out.terminated.iter_mut())
            .zip(out.truncated.iter_mut());
        for (env, ((((((slot, act), obs), final_obs), rewards), terminated), truncated)) in
            per_env.enumerate()
        {
            let outcome = slot.game.step(act, rewards);
            slot.observer.on_step(&slot.game);
            for (ret, &r) in slot.returns.iter_mut().zip(rewards.iter()) {
                *ret += f64::from(r);
            }
            *terminated = u8::from(outcome.terminated);
            *truncated = u8::from(outcome.truncated);
            if outcome.terminated || outcome.truncated {
                slot.observer.write(&slot.game, final_obs);
                let mean = slot.returns.iter().sum::<f64>() / n as f64;
                finished.push(EpisodeStats {
                    env,
                    length: slot.game.frames(),
                    ret: mean as f32,
                    success: outcome.terminated,
                });
                slot.restart();
            }
            slot.observer.write(&slot.game, obs);
        }
    }
}

/// Owned buffers of the right sizes for a batch (for tools and tests; a shared-memory
/// caller brings its own).
pub struct OwnedBuffers {
    pub obs: Vec<u8>,
    pub final_obs: Vec<u8>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<u8>,
    pub truncated: Vec<u8>,
}

impl OwnedBuffers {
    pub fn for_batch(batch: &BatchEnv) -> OwnedBuffers {
        let agents = batch.n_envs() * batch.n_agents();
        let obs = agents * batch.bytes_per_agent();
        OwnedBuffers {
            obs: vec![0; obs],
            final_obs: vec![0; obs],
            rewards: vec![0.0; agents],
            terminated: vec![0; batch.n_envs()],
            truncated: vec![0; batch.n_envs()],
        }
    }

    pub fn view(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            obs: &mut self.obs,
            final_obs: &mut self.final_obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
        }
    }
}
