//! `env-pistonball render` and `record`: a frame to PNG, an episode to a GIF.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use env_pistonball::game::Game;
use env_pistonball::policy::{Policy, PolicyKind};
use env_pistonball::render::{Frame, GifRecorder};

use super::ConfigArgs;

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Cycles to play (with --policy) before drawing; 0 draws the reset frame.
    #[arg(long, default_value_t = 0)]
    steps: u32,
    #[arg(long, value_enum, default_value = "heuristic")]
    policy: PolicyKind,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args, Debug)]
pub struct RecordArgs {
    #[arg(long, value_enum)]
    policy: PolicyKind,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Plays `steps` cycles (or to the episode's end) and calls `on_frame` with each frame,
/// the reset frame first.
fn play(
    config: &env_pistonball::config::Config,
    kind: PolicyKind,
    seed: u64,
    steps: Option<u32>,
    mut on_frame: impl FnMut(&Frame) -> anyhow::Result<()>,
) -> anyhow::Result<Frame> {
    let n = config.n_pistons;
    let mut game = Game::new(config, seed);
    let mut policy = Policy::new(kind, seed ^ 0x9e37_79b9_7f4a_7c15);
    let mut frame = Frame::new(n);
    frame.draw_reset(&game.frame_view());
    on_frame(&frame)?;
    let mut actions = vec![0.0; n];
    let mut rewards = vec![0.0; n];
    let mut done = 0;
    while steps.is_none_or(|s| done < s) {
        policy.act(&game, &mut actions);
        let outcome = game.step(&actions, &mut rewards);
        frame.draw(&game.frame_view());
        on_frame(&frame)?;
        done += 1;
        if outcome.terminated || outcome.truncated {
            break;
        }
    }
    Ok(frame)
}

pub fn render(args: RenderArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let frame = play(
        &config,
        args.policy,
        args.seed,
        Some(args.steps),
        |_| Ok(()),
    )?;
    frame
        .save_png(&args.out)
        .with_context(|| format!("cannot write PNG {}", args.out.display()))?;
    println!(
        "wrote {} ({}x{})",
        args.out.display(),
        frame.width,
        frame.height
    );
    Ok(())
}

pub fn record(args: RecordArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let width = env_pistonball::render::Frame::width_for(config.n_pistons);
    let mut recorder = GifRecorder::new(width, env_pistonball::render::FRAME_HEIGHT)?;
    play(&config, args.policy, args.seed, None, |frame| {
        Ok(recorder.push(frame)?)
    })?;
    let count = recorder.len();
    recorder
        .finish(&args.out)
        .with_context(|| format!("cannot write GIF {}", args.out.display()))?;
    println!("wrote {} ({count} frames at 20 fps)", args.out.display());
    Ok(())
}
