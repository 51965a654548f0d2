//! Command-line interface: argument types and dispatch.

mod bench;
mod media;
mod replay;
mod rollout;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Parser, Subcommand, ValueEnum};
use env_pistonball::config::Config;

#[derive(Parser, Debug)]
#[command(
    name = "env-pistonball",
    version,
    about = "Pistonball (pistonball_v6) on Chipmunk's contact model"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Roll out a built-in policy and print length, return and success with 95% CIs.
    Rollout(rollout::RolloutArgs),
    /// Environment steps per second on one core, per observation mode and piston count.
    Bench(bench::BenchArgs),
    /// Replay reference episodes (a trace file) open loop and compare the ball's path.
    Replay(replay::ReplayArgs),
    /// Render one frame to PNG.
    Render(media::RenderArgs),
    /// Record one episode of a policy to an animated GIF.
    Record(media::RecordArgs),
    /// Serve the host over shared memory.
    Serve(env_pistonball::serve::ServeArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Rollout(args) => rollout::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Render(args) => media::render(args),
        Command::Record(args) => media::record(args),
        Command::Serve(args) => env_pistonball::serve::run(args),
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Preset {
    /// Config::paper(): 15 pistons, discrete, no random drop, random rotation.
    Paper,
    /// Config::default(): the reference defaults (20 pistons, continuous, random drop).
    Reference,
}

/// How a command builds its `Config`: a preset or a TOML file, then `--n-pistons`, then
/// each `--set` in order.
#[derive(Args, Debug, Clone)]
pub struct ConfigArgs {
    /// Starting point when no --config is given.
    #[arg(long, value_enum, default_value = "paper")]
    preset: Preset,
    /// A TOML file with Config fields (missing ones take the reference defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Number of pistons (same as --set n_pistons=N).
    #[arg(long)]
    n_pistons: Option<usize>,
    /// Any Config field, e.g. --set random_rotate=false (repeatable).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
}

impl ConfigArgs {
    pub fn build(&self) -> anyhow::Result<Config> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read config file {}", path.display()))?;
                Config::from_toml_str(&text)
                    .with_context(|| format!("in config file {}", path.display()))?
            }
            None => match self.preset {
                Preset::Paper => Config::paper(),
                Preset::Reference => Config::default(),
            },
        };
        if let Some(n) = self.n_pistons {
            config.set("n_pistons", &n.to_string())?;
        }
        for item in &self.set {
            let Some((key, value)) = item.split_once('=') else {
                anyhow::bail!("--set {item}: expected FIELD=VALUE, e.g. --set random_rotate=false");
            };
            config
                .set(key, value)
                .with_context(|| format!("--set {item}"))?;
        }
        config.validate()?;
        Ok(config)
    }
}
