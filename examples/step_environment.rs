//! Step Pistonball as a library: a batch of environments in this process,
//! written into plain buffers, with the built-in heuristic policy.
//!
//! `cargo run --release -p cliplab-examples --example step_environment`

use env_pistonball::batch::{BatchEnv, EpisodeStats, OwnedBuffers};
use env_pistonball::config::Config;
use env_pistonball::policy::{Policy, PolicyKind};

fn main() -> anyhow::Result<()> {
    // The paper's settings (15 pistons, discrete actions), vector observations.
    let mut config = Config::paper();
    config.set("n_pistons", "10")?;
    // Environment i is seeded by seeds[i] alone: the same seeds give the same episodes.
    let seeds = [0u64, 1, 2, 3];
    let mut batch = BatchEnv::new(&config, &seeds)?;
    // The batch writes into caller-provided buffers (the workers pass shared memory).
    let mut buffers = OwnedBuffers::for_batch(&batch);
    batch.reset(buffers.view());
    println!(
        "{} environments x {} pistons, {} observation bytes per piston",
        batch.n_envs(),
        batch.n_agents(),
        batch.bytes_per_agent()
    );

    let mut policies: Vec<Policy> = (0..batch.n_envs())
        .map(|env| Policy::new(PolicyKind::Heuristic, env as u64))
        .collect();
    let mut actions = vec![0.0f32; batch.n_envs() * batch.n_agents()];
    let mut finished: Vec<EpisodeStats> = Vec::new();
    let mut steps = 0;
    // Finished environments reset themselves; step until each has ended one episode.
    while finished.len() < batch.n_envs() {
        let n = batch.n_agents();
        for (env, policy) in policies.iter_mut().enumerate() {
            policy.act(batch.game(env), &mut actions[env * n..(env + 1) * n]);
        }
        batch.step(&actions, buffers.view(), &mut finished);
        steps += 1;
    }
    for episode in &finished {
        println!(
            "env {}: length {}, return {:.2}, success {}",
            episode.env, episode.length, episode.ret, episode.success
        );
    }
    println!("{steps} batch steps");
    // The first observation feature of piston 0 of env 0, as the trainer reads it.
    let first = f32::from_le_bytes(buffers.obs[0..4].try_into()?);
    anyhow::ensure!(
        (-1.0..=1.0).contains(&first),
        "vector features lie in [-1, 1]"
    );
    Ok(())
}
