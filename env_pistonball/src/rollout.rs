//! Rolling out a built-in policy for a number of episodes, and summarising them.

use serde::Serialize;

use crate::config::Config;
use crate::game::Game;
use crate::policy::{Policy, PolicyKind};
use crate::stats::{Summary, summarize, wilson_ci95};

/// Mixed into the rollout seed for the random policy's stream, so the policy's draws
/// are independent of the environment's.
const POLICY_STREAM: u64 = 0x9e37_79b9_7f4a_7c15;

/// One episode's result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Episode {
    pub length: u32,
    /// Return, mean over agents.
    pub ret: f64,
    pub success: bool,
}

/// Runs `episodes` episodes of `kind` on one game seeded by `seed` (episode k is the
/// k-th of that game's stream). `config` must be valid.
pub fn run(config: &Config, kind: PolicyKind, episodes: usize, seed: u64) -> Vec<Episode> {
    let n = config.n_pistons;
    let mut game = Game::new(config, seed);
    let mut policy = Policy::new(kind, seed ^ POLICY_STREAM);
    let mut actions = vec![0.0f32; n];
    let mut rewards = vec![0.0f32; n];
    let mut returns = vec![0.0f64; n];
    let mut out = Vec::with_capacity(episodes);
    for k in 0..episodes {
        if k > 0 {
            game.reset();
        }
        returns.fill(0.0);
        loop {
            policy.act(&game, &mut actions);
            let step = game.step(&actions, &mut rewards);
            for (ret, &r) in returns.iter_mut().zip(&rewards) {
                *ret += f64::from(r);
            }
            if step.terminated || step.truncated {
                out.push(Episode {
                    length: game.frames(),
                    ret: returns.iter().sum::<f64>() / n as f64,
                    success: step.terminated,
                });
                break;
            }
        }
    }
    out
}

/// What `env-pistonball rollout --json` prints.
#[derive(Clone, Debug, Serialize)]
pub struct RolloutReport {
    pub policy: &'static str,
    pub seed: u64,
    pub episodes: usize,
    pub n_pistons: usize,
    pub length_mean: f64,
    pub length_ci95: [f64; 2],
    pub return_mean: f64,
    pub return_ci95: [f64; 2],
    pub return_median: f64,
    pub return_std: f64,
    pub success_rate: f64,
    pub success_ci95: [f64; 2],
    pub config: Config,
}

impl RolloutReport {
    pub fn new(config: &Config, kind: PolicyKind, seed: u64, episodes: &[Episode]) -> Self {
        let lengths: Vec<f64> = episodes.iter().map(|e| f64::from(e.length)).collect();
        let returns: Vec<f64> = episodes.iter().map(|e| e.ret).collect();
        let successes = episodes.iter().filter(|e| e.success).count();
        let length: Summary = summarize(&lengths);
        let ret: Summary = summarize(&returns);
        RolloutReport {
            policy: kind.name(),
            seed,
            episodes: episodes.len(),
            n_pistons: config.n_pistons,
            length_mean: length.mean,
            length_ci95: length.ci95,
            return_mean: ret.mean,
            return_ci95: ret.ci95,
            return_median: ret.median,
            return_std: ret.std,
            success_rate: successes as f64 / episodes.len().max(1) as f64,
            success_ci95: wilson_ci95(successes, episodes.len()),
            config: config.clone(),
        }
    }
}
