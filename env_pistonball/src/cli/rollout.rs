//! `env-pistonball rollout`.

use clap::Args;
use env_pistonball::policy::PolicyKind;
use env_pistonball::rollout::{RolloutReport, run as run_episodes};

use super::ConfigArgs;

#[derive(Args, Debug)]
pub struct RolloutArgs {
    #[arg(long, value_enum)]
    policy: PolicyKind,
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn run(args: RolloutArgs) -> anyhow::Result<()> {
    if args.episodes == 0 {
        anyhow::bail!("--episodes 0: give at least one episode");
    }
    let config = args.config.build()?;
    let episodes = run_episodes(&config, args.policy, args.episodes, args.seed);
    let report = RolloutReport::new(&config, args.policy, args.seed, &episodes);
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    let ci = |c: [f64; 2]| format!("[{:.3}, {:.3}]", c[0], c[1]);
    println!(
        "policy {} | {} episodes | seed {} | n_pistons {} | continuous {} | random_drop {} | random_rotate {}",
        report.policy,
        report.episodes,
        report.seed,
        config.n_pistons,
        config.continuous,
        config.random_drop,
        config.random_rotate
    );
    println!(
        "episode length    mean {:8.3}  95% CI {}",
        report.length_mean,
        ci(report.length_ci95)
    );
    println!(
        "per-agent return  mean {:8.3}  95% CI {}  (median {:.3}, std {:.3})",
        report.return_mean,
        ci(report.return_ci95),
        report.return_median,
        report.return_std
    );
    println!(
        "success rate      {:8.3}       95% CI {}",
        report.success_rate,
        ci(report.success_ci95)
    );
    Ok(())
}
