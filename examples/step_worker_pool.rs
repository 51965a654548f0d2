//! Step environments in `env-pistonball` worker processes through the
//! shared-memory pool the trainer uses, reading the results in place.
//!
//! `cargo run --release -p cliplab-examples --example step_worker_pool`
//! (needs the built `env-pistonball` binary in target/release/).

use env_pistonball::config::Config;
use host::pool::{Pool, PoolConfig};
use host::vecenv::VecEnv;

fn main() -> anyhow::Result<()> {
    let config = Config::paper();
    let seeds: Vec<u64> = (0..4).collect();
    // Each run name gets its own iceoryx2 services and /dev/shm files.
    let run = format!("example-pool-{}", std::process::id());
    // 4 environments on 2 worker processes; dropping the pool stops them.
    let mut pool = Pool::start(PoolConfig::pistonball(run, &config, seeds, 2)?)?;
    let spec = pool.spec().clone();
    println!(
        "{} environments x {} pistons on 2 workers",
        spec.n_envs, spec.n_agents
    );

    pool.reset()?;
    // Every piston moves up (action 2.0); actions are env-major.
    let actions = vec![2.0f32; spec.n_envs * spec.n_agents];
    let mut total_reward = 0.0f32;
    let mut episodes = 0;
    for _ in 0..200 {
        let view = pool.step(&actions)?;
        // Each chunk is one worker's shared-memory sample, read without copying.
        for chunk in &view.chunks {
            total_reward += chunk.rewards.iter().sum::<f32>();
        }
        episodes += view.episodes.len();
    }
    println!("200 steps: {episodes} episodes ended, summed reward {total_reward:.2}");
    // With max_cycles = 125, every environment has ended at least one episode.
    anyhow::ensure!(
        episodes >= spec.n_envs,
        "each environment ends an episode in 125 steps"
    );
    Ok(())
}
