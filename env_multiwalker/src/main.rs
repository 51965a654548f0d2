//! `env-multiwalker`: serve the host over shared memory, roll out a
//! policy, measure environment steps per second, trace a walker, or draw
//! frames (`render` to PNG, `record` to GIF).

use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use env_multiwalker::config::Config;

mod cli;

#[derive(Parser, Debug)]
#[command(
    name = "env-multiwalker",
    version,
    about = "Multiwalker (multiwalker_v9) on rapier2d"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Serve one worker slot of a host's run.
    Serve(env_worker::ServeArgs),
    /// Roll out a policy; print episode length, return and fall rate.
    Rollout(cli::rollout::RolloutArgs),
    /// Environment steps per second on this one thread, random policy.
    Bench(cli::rollout::BenchArgs),
    /// A walker's bodies and joints over the first steps under a constant
    /// action (as scripts/multiwalker_probe/startup.py prints the reference's).
    Trace(cli::trace::TraceArgs),
    /// Draw the frame after some steps of a policy to a PNG.
    Render(cli::media::RenderArgs),
    /// Record episodes of a policy to an animated GIF.
    Record(cli::media::RecordArgs),
}

#[derive(Args, Debug)]
pub struct ConfigArgs {
    /// A TOML file with Config fields (missing ones take the reference defaults).
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Any Config field, e.g. --set n_walkers=4 (repeatable).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
}

impl ConfigArgs {
    fn build(&self) -> anyhow::Result<Config> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read config file {}", path.display()))?;
                Config::from_toml_str(&text)
                    .with_context(|| format!("in config file {}", path.display()))?
            }
            None => Config::default(),
        };
        for item in &self.set {
            let (key, value) = item
                .split_once('=')
                .with_context(|| format!("--set {item}: expected FIELD=VALUE"))?;
            config
                .set(key, value)
                .with_context(|| format!("--set {item}"))?;
        }
        Ok(config)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Serve(args) => env_worker::serve(args, env_multiwalker::serve::Worker::new),
        Command::Rollout(args) => cli::rollout::rollout(args),
        Command::Bench(args) => cli::rollout::bench(args),
        Command::Trace(args) => cli::trace::trace(args),
        Command::Render(args) => cli::media::render(args),
        Command::Record(args) => cli::media::record(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
