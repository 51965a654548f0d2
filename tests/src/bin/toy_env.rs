//! A toy environment served through the worker protocol: the proof that the
//! trainer knows no Pistonball. Each agent sees a cue, one-hot over
//! `n_actions`, and is rewarded 1 for the action the cue names; an episode
//! lasts `length` steps and succeeds when every agent earned at least 3/4
//! of its steps. Cues follow the environment's seed alone. With
//! `continuous = true` the action is a point of the box [-1, 1]^n_actions,
//! and the action taken is its largest coordinate: the same task for a
//! Gaussian policy of `n_actions` dimensions.
//!
//! Config (`[worker.config]`): `n_agents` (default 2), `n_actions` (3),
//! `length` (8), `continuous` (false).

use abi::ObsDtype;
use abi::wire::{AnnouncedActions, Announcement, StepPartsMut};
use anyhow::Context;
use env_worker::{ConfigInput, Environment, EpisodeEnded};

struct Cues {
    config_toml: String,
    n_envs: usize,
    n_agents: usize,
    n_actions: usize,
    continuous: bool,
    length: u32,
    rng: Vec<u64>,
    cue: Vec<usize>,
    step: Vec<u32>,
    earned: Vec<f32>,
}

fn key(table: &toml::Table, name: &str, default: i64) -> anyhow::Result<usize> {
    let v = table
        .get(name)
        .map_or(Some(default), toml::Value::as_integer);
    let v = v.with_context(|| format!("{name} must be an integer"))?;
    usize::try_from(v)
        .ok()
        .filter(|&v| v > 0)
        .with_context(|| format!("{name} must be positive"))
}

impl Cues {
    fn new(input: &ConfigInput, n_envs: usize) -> anyhow::Result<Cues> {
        let table: toml::Table = input.toml.parse().context("the toy's config")?;
        let (n_agents, n_actions) = (key(&table, "n_agents", 2)?, key(&table, "n_actions", 3)?);
        Ok(Cues {
            config_toml: input.toml.clone(),
            n_envs,
            n_agents,
            n_actions,
            continuous: match table.get("continuous") {
                None => false,
                Some(v) => v.as_bool().context("continuous must be true or false")?,
            },
            length: key(&table, "length", 8)? as u32,
            rng: vec![0; n_envs],
            cue: vec![0; n_envs * n_agents],
            step: vec![0; n_envs],
            earned: vec![0.0; n_envs * n_agents],
        })
    }

    /// New cues for environment `env` (splitmix64 of its stream), written as one-hot rows.
    fn draw(&mut self, env: usize, obs: &mut [u8]) {
        for a in env * self.n_agents..(env + 1) * self.n_agents {
            self.rng[env] = self.rng[env].wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.rng[env];
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            self.cue[a] = ((z ^ (z >> 31)) % self.n_actions as u64) as usize;
            for i in 0..self.n_actions {
                let one = if i == self.cue[a] { 1.0f32 } else { 0.0 };
                let at = (a * self.n_actions + i) * 4;
                obs[at..at + 4].copy_from_slice(&one.to_le_bytes());
            }
        }
    }
}

impl Environment for Cues {
    fn announcement(&self) -> Announcement {
        let actions = if self.continuous {
            let (low, high) = (vec![-1.0; self.n_actions], vec![1.0; self.n_actions]);
            AnnouncedActions::Continuous { low, high }
        } else {
            AnnouncedActions::Discrete { n: self.n_actions }
        };
        let shape = [self.n_actions];
        Announcement::new(
            "toy-cues",
            self.n_agents,
            &shape,
            ObsDtype::F32,
            &actions,
            self.length as usize,
        )
        .expect("the toy's announcement fits the wire")
    }

    fn config_toml(&self) -> String {
        self.config_toml.clone()
    }

    fn reset(&mut self, seeds: &[u64], out: StepPartsMut<'_>) -> anyhow::Result<()> {
        self.rng.copy_from_slice(seeds);
        self.step.fill(0);
        for env in 0..self.n_envs {
            self.draw(env, out.obs);
        }
        self.earned.fill(0.0);
        Ok(())
    }

    fn step(
        &mut self,
        actions: &[f32],
        out: StepPartsMut<'_>,
        ended: &mut Vec<EpisodeEnded>,
    ) -> anyhow::Result<()> {
        let floats = if self.continuous { self.n_actions } else { 1 };
        for (a, action) in actions.chunks_exact(floats).enumerate() {
            let chosen = if self.continuous {
                let largest = |i: &usize, j: &usize| action[*i].total_cmp(&action[*j]);
                (0..floats).max_by(largest).unwrap_or(0)
            } else {
                action[0] as usize
            };
            out.rewards[a] = f32::from(chosen == self.cue[a]);
            self.earned[a] += out.rewards[a];
        }
        for env in 0..self.n_envs {
            self.step[env] += 1;
            let over = self.step[env] == self.length;
            (out.terminated[env], out.truncated[env]) = (0, u8::from(over));
            if over {
                self.draw(env, out.final_obs);
                let earned = &mut self.earned[env * self.n_agents..(env + 1) * self.n_agents];
                let ret = earned.iter().sum::<f32>() / self.n_agents as f32;
                let success = earned.iter().all(|&e| e >= 0.75 * self.length as f32);
                ended.push(EpisodeEnded {
                    env,
                    length: self.length,
                    ret,
                    success,
                });
                earned.fill(0.0);
                self.step[env] = 0;
            }
            self.draw(env, out.obs);
        }
        Ok(())
    }
}

fn main() -> std::process::ExitCode {
    env_worker::main(Cues::new)
}
