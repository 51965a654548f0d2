//! `host`: cliplab's trainer and plugin tools.
//!
//! Training is the default command: `host --objective plugins/libalr.so` is the
//! same as `host train --objective plugins/libalr.so`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "host",
    version,
    about = "cliplab: compare PPO clipping objectives on Pistonball"
)]
#[command(args_conflicts_with_subcommands = true)]
#[command(after_help = "Examples:\n  \
    host --objective plugins/libalr.so          train (the default command)\n  \
    host config keys                            every --set key, default, range, meaning\n  \
    host eval runs/20261214-101500-alr          evaluate a trained run\n  \
    host compare --objectives plugins/libppo.so,plugins/libalr.so --seeds 0..3 --out study")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Training arguments, used when no subcommand is given.
    #[command(flatten)]
    train: host::train::args::TrainArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy with one objective plugin (the default command).
    Train(host::train::args::TrainArgs),
    /// The training settings (`host config keys`: every --set key).
    #[command(subcommand)]
    Config(host::train::config::keys::ConfigCmd),
    /// Evaluate a trained run's policy.
    Eval(host::train::eval::EvalArgs),
    /// Inspect, check, evaluate and plot clip-objective plugins.
    #[command(subcommand)]
    Objective(host::objective::cli::ObjectiveCmd),
    /// Run a study: objectives x parameters x piston counts x seeds.
    Compare(host::compare::cluster_cli::CompareCmd),
    /// Rebuild a study's report from its stored metrics.
    Report(host::compare::cli::ReportArgs),
    /// Pack a study's finished cells into one compact file for committing.
    Pack(host::compare::pack_cli::PackArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// Remove the shared memory and iceoryx2 folders of this user's dead runs.
    Clean(host::cleanup::CleanArgs),
    /// Copy the built objective plugins from the target folder into plugins/.
    InstallPlugins(host::objective::install::InstallArgs),
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Samples/s of a plugin's eval versus the same formula compiled inline.
    Objective(host::objective::bench::BenchArgs),
    /// Environment round trips through the shared-memory pool versus a Unix socket.
    Transport(host::bench::transport::BenchArgs),
    /// Training throughput and where the time goes.
    Train(host::bench::train::BenchArgs),
    /// The networks' training step and inference on each compiled-in burn backend.
    Backend(host::bench::backend::BenchArgs),
    /// The MLP learner's minibatch step per seed: the fused learner beside burn's.
    Learner(host::bench::learner::BenchArgs),
    /// Rollout collection in lock step versus double buffered (two worker groups).
    DoubleBuffer(host::bench::double_buffer::BenchArgs),
}

fn main() -> ExitCode {
    host::logging::init();
    let cli = Cli::parse();
    let result = match cli.command {
        None => host::train::cli::run_train(cli.train),
        Some(Command::Train(args)) => host::train::cli::run_train(args),
        Some(Command::Eval(args)) => host::train::eval::run(args),
        Some(Command::Config(cmd)) => host::train::config::keys::run(cmd),
        Some(Command::Objective(cmd)) => host::objective::cli::run(cmd),
        Some(Command::Compare(cmd)) => host::compare::cluster_cli::run(cmd),
        Some(Command::Report(args)) => host::compare::cli::run_report(args),
        Some(Command::Pack(args)) => host::compare::pack_cli::run_pack(args),
        Some(Command::Bench(BenchCmd::Objective(args))) => host::objective::bench::run(args),
        Some(Command::Bench(BenchCmd::Transport(args))) => host::bench::transport::run(args),
        Some(Command::Bench(BenchCmd::Train(args))) => host::bench::train::run(args),
        Some(Command::Bench(BenchCmd::Backend(args))) => host::bench::backend::run(args),
        Some(Command::Bench(BenchCmd::Learner(args))) => host::bench::learner::run(args),
        Some(Command::Bench(BenchCmd::DoubleBuffer(args))) => host::bench::double_buffer::run(args),
        Some(Command::Clean(args)) => host::cleanup::run_clean(args),
        Some(Command::InstallPlugins(args)) => host::objective::install::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
