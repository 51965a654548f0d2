//! A batch of environments stepped together, writing into caller-provided
//! buffers (which may be shared memory), with automatic reset and episode
//! statistics.

use crate::config::{Config, ConfigError};
use crate::consts::{ACT_DIM, OBS_DIM};
use crate::game::{ActionError, Game};

/// Caller-provided buffers. Observations are little-endian f32 bytes (the
/// buffer need not be 4-byte aligned); per-agent arrays are env-major
/// (`env * n_agents + agent`).
///
/// Sizes: `obs` and `final_obs` `n_envs * n_walkers * 31 * 4` bytes,
/// `rewards` `n_envs * n_walkers`, the flags `n_envs`.
pub struct StepBuffers<'a> {
    pub obs: &'a mut [u8],
    /// Written only for environments that ended on this step (their last
    /// observation before the automatic reset).
    pub final_obs: &'a mut [u8],
    pub rewards: &'a mut [f32],
    pub terminated: &'a mut [u8],
    pub truncated: &'a mut [u8],
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    pub env: usize,
    pub length: u32,
    /// Return, mean over agents.
    pub ret: f32,
    /// The package passed the goal.
    pub success: bool,
    /// Some walker fell.
    pub fell: bool,
    /// The package touched the ground (or anything but a hull).
    pub package_fell: bool,
    /// How far the package moved along x from its start (m).
    pub package_travel: f32,
}

#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("environment {env}: {source}")]
    Action { env: usize, source: ActionError },
    #[error("buffer `{what}` holds {got} elements, expected {expected}")]
    Buffer {
        what: &'static str,
        got: usize,
        expected: usize,
    },
}

struct Slot {
    game: Game,
    returns: Vec<f64>,
    obs: Vec<f32>,
}

pub struct BatchEnv {
    config: Config,
    slots: Vec<Slot>,
    rewards: Vec<f32>,
}

fn write_f32(out: &mut [u8], values: &[f32]) {
    for (chunk, v) in out.chunks_exact_mut(4).zip(values) {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
}

impl BatchEnv {
    /// One environment per seed; environment i's episodes are a function of
    /// `seeds[i]` alone.
    pub fn new(config: &Config, seeds: &[u64]) -> Result<BatchEnv, BatchError> {
        config.validate()?;
        if seeds.is_empty() {
            return Err(
                ConfigError::Batch("no seeds: give one seed per environment".into()).into(),
            );
        }
        let n = config.n_walkers;
        let slots = seeds
            .iter()
            .map(|&seed| Slot {
                game: Game::new(config, seed),
                returns: vec![0.0; n],
                obs: vec![0.0; n * OBS_DIM],
            })
            .collect();
        Ok(BatchEnv {
            config: config.clone(),
            slots,
            rewards: vec![0.0; n],
        })
    }

    pub fn n_envs(&self) -> usize {
        self.slots.len()
    }
    pub fn n_agents(&self) -> usize {
        self.config.n_walkers
    }
    pub fn config(&self) -> &Config {
        &self.config
    }
    pub fn game(&self, env: usize) -> &Game {
        &self.slots[env].game
    }

    fn check(&self, out: &StepBuffers<'_>) -> Result<(), BatchError> {
        let agents = self.n_envs() * self.n_agents();
        for (what, got, expected) in [
            ("obs", out.obs.len(), agents * OBS_DIM * 4),
            ("final_obs", out.final_obs.len(), agents * OBS_DIM * 4),
            ("rewards", out.rewards.len(), agents),
            ("terminated", out.terminated.len(), self.n_envs()),
            ("truncated", out.truncated.len(), self.n_envs()),
        ] {
            if got != expected {
                return Err(BatchError::Buffer {
                    what,
                    got,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// Resets every environment and writes the first observations; rewards
    /// and flags are zeroed.
    pub fn reset(&mut self, out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.check(&out)?;
        let bytes = self.n_agents() * OBS_DIM * 4;
        for (e, slot) in self.slots.iter_mut().enumerate() {
            slot.game.reset(&mut slot.obs);
            slot.returns.fill(0.0);
            write_f32(&mut out.obs[e * bytes..(e + 1) * bytes], &slot.obs);
        }
        out.rewards.fill(0.0);
        out.terminated.fill(0);
        out.truncated.fill(0);
        Ok(())
    }

    /// Steps every environment with `actions` (`n_envs * n_walkers * 4`).
    pub fn step(
        &mut self,
        actions: &[f32],
        out: StepBuffers<'_>,
        ended: &mut Vec<EpisodeStats>,
    ) -> Result<(), BatchError> {
        self.check(&out)?;
        let n = self.n_agents();
        let per_env = n * ACT_DIM;
        if actions.len() != self.n_envs() * per_env {
            return Err(BatchError::Buffer {
                what: "actions",
                got: actions.len(),
                expected: self.n_envs() * per_env,
            });
        }
        let bytes = n * OBS_DIM * 4;
        for (e, slot) in self.slots.iter_mut().enumerate() {
            let status = slot
                .game
                .step(
                    &actions[e * per_env..(e + 1) * per_env],
                    &mut slot.obs,
                    &mut self.rewards,
                )
                .map_err(|source| BatchError::Action { env: e, source })?;
            out.rewards[e * n..(e + 1) * n].copy_from_slice(&self.rewards);
            for (ret, &r) in slot.returns.iter_mut().zip(&self.rewards) {
                *ret += f64::from(r);
            }
            out.terminated[e] = u8::from(status.terminated);
            out.truncated[e] = u8::from(status.truncated);
            let obs_out = &mut out.obs[e * bytes..(e + 1) * bytes];
            if status.ended() {
                write_f32(&mut out.final_obs[e * bytes..(e + 1) * bytes], &slot.obs);
                ended.push(EpisodeStats {
                    env: e,
                    length: slot.game.frames(),
                    ret: (slot.returns.iter().sum::<f64>() / n as f64) as f32,
                    success: status.success,
                    fell: slot.game.fallen().iter().any(|&f| f),
                    package_fell: slot.game.game_over(),
                    package_travel: slot.game.package_travel() as f32,
                });
                slot.game.reset(&mut slot.obs);
                slot.returns.fill(0.0);
            }
            write_f32(obs_out, &slot.obs);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Owned {
        obs: Vec<u8>,
        final_obs: Vec<u8>,
        rewards: Vec<f32>,
        terminated: Vec<u8>,
        truncated: Vec<u8>,
    }

    impl Owned {
        fn new(n_envs: usize, n: usize) -> Owned {
            Owned {
                obs: vec![0; n_envs * n * OBS_DIM * 4],
                final_obs: vec![0; n_envs * n * OBS_DIM * 4],
                rewards: vec![0.0; n_envs * n],
                terminated: vec![0; n_envs],
                truncated: vec![0; n_envs],
            }
        }
        fn parts(&mut self) -> StepBuffers<'_> {
            StepBuffers {
                obs: &mut self.obs,
                final_obs: &mut self.final_obs,
                rewards: &mut self.rewards,
                terminated: &mut self.terminated,
                truncated: &mut self.truncated,
            }
        }
    }

    #[test]
    fn a_sub_batch_reproduces_its_envs_and_ends_auto_reset() {
        let config = Config {
            max_cycles: 40,
            ..Config::default()
        };
        let mut all = BatchEnv::new(&config, &[10, 11]).unwrap();
        let mut one = BatchEnv::new(&config, &[11]).unwrap();
        let (mut a, mut b) = (Owned::new(2, 3), Owned::new(1, 3));
        all.reset(a.parts()).unwrap();
        one.reset(b.parts()).unwrap();
        let mut ended = Vec::new();
        let mut ended_one = Vec::new();
        let per_env = 3 * OBS_DIM * 4;
        for t in 0..100 {
            let act: Vec<f32> = (0..12)
                .map(|k| ((t * 7 + k) % 5) as f32 / 2.0 - 1.0)
                .collect();
            all.step(&[act.clone(), act.clone()].concat(), a.parts(), &mut ended)
                .unwrap();
            one.step(&act, b.parts(), &mut ended_one).unwrap();
            assert_eq!(&a.obs[per_env..], &b.obs[..], "step {t}");
            assert_eq!(&a.rewards[3..], &b.rewards[..]);
            assert_eq!(a.terminated[1], b.terminated[0]);
            if b.terminated[0] == 1 {
                assert_eq!(&a.final_obs[per_env..], &b.final_obs[..]);
            }
        }
        assert!(!ended_one.is_empty());
        assert!(ended_one.iter().all(|e| e.length >= 1 && e.length <= 40));
        let e1: Vec<_> = ended
            .iter()
            .filter(|e| e.env == 1)
            .map(|e| (e.length, e.ret))
            .collect();
        assert_eq!(
            e1,
            ended_one
                .iter()
                .map(|e| (e.length, e.ret))
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn wrong_sizes_and_nan_actions_are_errors() {
        let mut batch = BatchEnv::new(&Config::default(), &[0]).unwrap();
        let mut short = Owned::new(1, 3);
        short.rewards.pop();
        assert!(matches!(
            batch.reset(short.parts()),
            Err(BatchError::Buffer {
                what: "rewards",
                ..
            })
        ));
        let mut ok = Owned::new(1, 3);
        let mut ended = Vec::new();
        assert!(matches!(
            batch.step(&[0.0; 11], ok.parts(), &mut ended),
            Err(BatchError::Buffer {
                what: "actions",
                ..
            })
        ));
        let mut nan = [0.0f32; 12];
        nan[3] = f32::NAN;
        assert!(matches!(
            batch.step(&nan, ok.parts(), &mut ended),
            Err(BatchError::Action { env: 0, .. })
        ));
        assert!(BatchEnv::new(&Config::default(), &[]).is_err());
    }
}
