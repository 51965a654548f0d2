//! `env-pistonball render` and `record`: a frame to PNG, an episode to a GIF.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use env_pistonball::game::Game;
use env_pistonball::policy::{Policy, PolicyKind};
use env_pistonball::render::Frame;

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
    save_png(&frame, &args.out)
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
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let width = 80 + 40 * config.n_pistons;
    let mut encoder = gif::Encoder::new(
        std::io::BufWriter::new(file),
        u16::try_from(width)?,
        u16::try_from(env_pistonball::render::FRAME_HEIGHT)?,
        &[],
    )?;
    encoder.set_repeat(gif::Repeat::Infinite)?;
    let mut count = 0;
    play(&config, args.policy, args.seed, None, |frame| {
        let mut gif_frame = gif::Frame::from_rgb_speed(
            u16::try_from(frame.width)?,
            u16::try_from(frame.height)?,
            &frame.rgb,
            10,
        );
        // The reference renders at 20 fps: 5 hundredths of a second per frame.
        gif_frame.delay = 5;
        encoder.write_frame(&gif_frame)?;
        count += 1;
        Ok(())
    })?;
    println!("wrote {} ({count} frames)", args.out.display());
    Ok(())
}

fn save_png(frame: &Frame, path: &PathBuf) -> anyhow::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut encoder = png::Encoder::new(
        std::io::BufWriter::new(file),
        u32::try_from(frame.width)?,
        u32::try_from(frame.height)?,
    );
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&frame.rgb)?;
    Ok(())
}
