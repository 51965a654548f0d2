//! `env-multiwalker rollout` and `bench`: a policy's episode statistics
//! (means with 95% intervals, as scripts/multiwalker_probe/compare_stats.py
//! prints the reference's) and steps per second on one thread.

use std::time::Instant;

use clap::Args;
use env_multiwalker::batch::{BatchEnv, EpisodeStats, StepBuffers};
use env_multiwalker::config::Config;
use env_multiwalker::consts::{ACT_DIM, OBS_DIM};
use env_multiwalker::rng::NumpyRng;

use super::policy::{self, PolicyKind};
use crate::ConfigArgs;

#[derive(Args, Debug)]
pub struct RolloutArgs {
    #[arg(long, value_enum, default_value = "random")]
    policy: PolicyKind,
    /// Episodes to finish.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Environment i runs on seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 1)]
    envs: usize,
    /// Print one JSON object (means with 95% intervals) instead of a line.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Environment steps to time (all environments together).
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
    #[arg(long, default_value_t = 4)]
    envs: usize,
    #[command(flatten)]
    config: ConfigArgs,
}

/// A batch with its buffers, stepped by a policy.
struct Runner {
    batch: BatchEnv,
    obs: Vec<u8>,
    final_obs: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
    actions: Vec<f32>,
    rng: NumpyRng,
    /// Each environment's step within its episode (for the gait).
    t: Vec<u32>,
    n_walkers: usize,
}

impl Runner {
    fn new(config: &Config, seed: u64, envs: usize) -> anyhow::Result<Runner> {
        anyhow::ensure!(envs >= 1, "--envs must be at least 1");
        let seeds: Vec<u64> = (0..envs as u64).map(|i| seed.wrapping_add(i)).collect();
        let batch = BatchEnv::new(config, &seeds)?;
        let agents = envs * config.n_walkers;
        let mut r = Runner {
            batch,
            obs: vec![0; agents * OBS_DIM * 4],
            final_obs: vec![0; agents * OBS_DIM * 4],
            rewards: vec![0.0; agents],
            terminated: vec![0; envs],
            truncated: vec![0; envs],
            actions: vec![0.0; agents * ACT_DIM],
            rng: policy::stream(seed),
            t: vec![0; envs],
            n_walkers: config.n_walkers,
        };
        let (batch, out, _) = r.split();
        batch.reset(out)?;
        Ok(r)
    }

    /// The batch, its buffers and the actions, borrowed apart.
    fn split(&mut self) -> (&mut BatchEnv, StepBuffers<'_>, &[f32]) {
        let out = StepBuffers {
            obs: &mut self.obs,
            final_obs: &mut self.final_obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
        };
        (&mut self.batch, out, &self.actions)
    }

    fn step(&mut self, kind: PolicyKind, ended: &mut Vec<EpisodeStats>) -> anyhow::Result<()> {
        let (obs, t, n) = (&self.obs, &self.t, self.n_walkers);
        policy::act(kind, &mut self.rng, &mut self.actions, |agent| {
            let mut one = [0.0f32; OBS_DIM];
            let bytes = &obs[agent * OBS_DIM * 4..(agent + 1) * OBS_DIM * 4];
            for (o, b) in one.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            (one, t[agent / n])
        });
        let (batch, out, actions) = self.split();
        batch.step(actions, out, ended)?;
        for (e, t) in self.t.iter_mut().enumerate() {
            let ended = self.terminated[e] != 0 || self.truncated[e] != 0;
            *t = if ended { 0 } else { *t + 1 };
        }
        Ok(())
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

/// `"name": {"mean": m, "sd": s, "ci95": [lo, hi]}` with the normal
/// interval of the mean (as compare_stats.py prints).
fn json_mean(name: &str, v: &[f64]) -> String {
    let (m, sd) = mean_sd(v);
    let half = 1.96 * sd / (v.len().max(1) as f64).sqrt();
    format!(
        "\"{name}\": {{\"mean\": {m:.4}, \"sd\": {sd:.4}, \"ci95\": [{:.4}, {:.4}]}}",
        m - half,
        m + half
    )
}

/// `"name": {"rate": p, "ci95": [lo, hi]}` with the Wilson interval.
fn json_rate(name: &str, k: usize, n: usize) -> String {
    let n = n.max(1) as f64;
    let p = k as f64 / n;
    let z2 = 1.96f64 * 1.96;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = 1.96 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    format!(
        "\"{name}\": {{\"rate\": {p:.4}, \"ci95\": [{:.4}, {:.4}]}}",
        (centre - half).max(0.0),
        (centre + half).min(1.0)
    )
}

pub fn rollout(args: RolloutArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut runner = Runner::new(&config, args.seed, args.envs)?;
    let mut done: Vec<EpisodeStats> = Vec::new();
    while done.len() < args.episodes {
        runner.step(args.policy, &mut done)?;
    }
    done.truncate(args.episodes);
    let lengths: Vec<f64> = done.iter().map(|e| f64::from(e.length)).collect();
    let returns: Vec<f64> = done.iter().map(|e| f64::from(e.ret)).collect();
    let travel: Vec<f64> = done.iter().map(|e| f64::from(e.package_travel)).collect();
    let falls = done.iter().filter(|e| e.fell).count();
    let package_falls = done.iter().filter(|e| e.package_fell).count();
    let successes = done.iter().filter(|e| e.success).count();
    let capped = done
        .iter()
        .filter(|e| e.length == config.max_cycles)
        .count();
    if args.json {
        let n = done.len();
        let fields = [
            format!(
                "\"side\": \"rapier\", \"policy\": \"{:?}\", \"episodes\": {n}, \"n_walkers\": {}",
                args.policy, config.n_walkers
            ),
            json_mean("length", &lengths),
            json_mean("return_per_walker", &returns),
            json_mean("package_travel", &travel),
            json_rate("walker_fell", falls, n),
            json_rate("package_fell", package_falls, n),
            json_rate("at_max_cycles", capped, n),
            json_rate("success", successes, n),
        ];
        println!("{{{}}}", fields.join(", "));
        return Ok(());
    }
    let (lm, ls) = mean_sd(&lengths);
    let (rm, rs) = mean_sd(&returns);
    let (tm, ts) = mean_sd(&travel);
    println!(
        "policy {:?}, {} episodes, n_walkers {}: length {lm:.1} ± {ls:.1} [{}, {}], return {rm:.2} ± {rs:.2} [{:.2}, {:.2}], package travel {tm:.2} ± {ts:.2} m, fall rate {:.3}, package fell {package_falls}, success {successes}, at max_cycles {capped}",
        args.policy,
        done.len(),
        config.n_walkers,
        lengths.iter().copied().fold(f64::INFINITY, f64::min),
        lengths.iter().copied().fold(0.0, f64::max),
        returns.iter().copied().fold(f64::INFINITY, f64::min),
        returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        falls as f64 / done.len().max(1) as f64,
    );
    Ok(())
}

pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut runner = Runner::new(&config, 0, args.envs)?;
    let mut ended = Vec::new();
    let batches = args.steps.div_ceil(args.envs).max(1);
    let start = Instant::now();
    for _ in 0..batches {
        runner.step(PolicyKind::Random, &mut ended)?;
    }
    let secs = start.elapsed().as_secs_f64();
    let steps = batches * args.envs;
    println!(
        "{steps} env steps ({} envs, n_walkers {}, random policy, auto-resets included: {}) in {secs:.2} s: {:.0} env steps/s",
        args.envs,
        config.n_walkers,
        ended.len(),
        steps as f64 / secs
    );
    Ok(())
}
