//! `env-pistonball replay`: reference episodes replayed open loop.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use env_pistonball::replay::{ErrorRow, Replayed, TraceFile, error_table, replay_file};
use serde::Serialize;

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A trace file (JSON) as the reference harness writes it.
    #[arg(long)]
    traces: PathBuf,
    /// Print the replayed episodes as one JSON object instead of the error summary.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct ReplayReport<'a> {
    episodes: &'a [Replayed],
}

/// Cycles the summary reports.
const CYCLES: [usize; 5] = [1, 3, 5, 10, 20];

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&args.traces)
        .with_context(|| format!("cannot read trace file {}", args.traces.display()))?;
    let file = TraceFile::parse(&text).with_context(|| format!("in {}", args.traces.display()))?;
    let replayed = replay_file(&file)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&ReplayReport {
                episodes: &replayed
            })?
        );
        return Ok(());
    }
    let with_ball = file.episodes.iter().filter(|e| !e.ball.is_empty()).count();
    println!(
        "{} episodes replayed open loop (n_pistons {}, random_rotate {}); {} with reference ball states",
        replayed.len(),
        file.n_pistons,
        file.random_rotate,
        with_ball
    );
    let x = error_table(&file, &replayed, 0, &CYCLES);
    let y = error_table(&file, &replayed, 1, &CYCLES);
    let w = error_table(&file, &replayed, 5, &CYCLES);
    println!(
        "after cycle | episodes | |x error| median (p90), px | |y error| median (p90), px | |angvel error| median (p90), rad/s"
    );
    let cell = |r: &ErrorRow| format!("{:.3} ({:.2})", r.median, r.p90);
    for ((rx, ry), rw) in x.iter().zip(&y).zip(&w) {
        println!(
            "{:11} | {:8} | {:28} | {:28} | {}",
            rx.cycle,
            rx.episodes,
            cell(rx),
            cell(ry),
            cell(rw)
        );
    }
    let pairs: Vec<_> = file
        .episodes
        .iter()
        .zip(&replayed)
        .filter(|(r, _)| !r.ball.is_empty())
        .collect();
    if !pairs.is_empty() {
        let n = pairs.len() as f64;
        let ref_len = pairs.iter().map(|(r, _)| r.ball.len() as f64).sum::<f64>() / n;
        let our_len = pairs.iter().map(|(_, o)| o.length as f64).sum::<f64>() / n;
        let same_end = pairs
            .iter()
            .filter(|(r, o)| r.ball.len() == o.length)
            .count();
        println!(
            "mean length: reference {ref_len:.2}, replay {our_len:.2}; same final cycle in {same_end} of {} episodes",
            pairs.len()
        );
    }
    Ok(())
}
