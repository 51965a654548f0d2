//! `env-multiwalker render` and `record`: the frame after some steps to a
//! PNG, whole episodes to an animated GIF.
//!
//! Both play the episodes `rollout --envs 1` plays on the same seed and
//! policy (the same resets, the same policy stream), so a recording shows an
//! episode that the statistics count.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use env_multiwalker::config::Config;
use env_multiwalker::consts::{ACT_DIM, FPS, OBS_DIM};
use env_multiwalker::render::{self, Frame, GifRecorder, Lidar};
use env_multiwalker::{Game, StepStatus};

use super::policy::{self, PolicyKind};
use crate::ConfigArgs;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The PNG file to write.
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Steps to play before drawing; 0 draws the reset frame. An episode
    /// that ends sooner is drawn at its last step.
    #[arg(long, default_value_t = 0)]
    steps: u32,
    #[arg(long, value_enum, default_value = "random")]
    policy: PolicyKind,
    /// Which lidar rays to draw: the reference's sweep (one ray per walker,
    /// on 20 of every 100 steps), all ten, or none.
    #[arg(long, value_enum, default_value = "sweep")]
    lidar: Lidar,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args, Debug)]
pub struct RecordArgs {
    #[arg(long, value_enum)]
    policy: PolicyKind,
    /// The GIF file to write.
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episodes to record, one after the other, into the one GIF.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Keep one frame every K steps (and each episode's last); the GIF
    /// plays at the reference's 50 fps divided by K.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    every: u32,
    #[arg(long, value_enum, default_value = "sweep")]
    lidar: Lidar,
    #[command(flatten)]
    config: ConfigArgs,
}

/// One environment stepped by a built-in policy, as `rollout` steps it.
struct Player {
    game: Game,
    kind: PolicyKind,
    rng: env_multiwalker::rng::NumpyRng,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    actions: Vec<f32>,
}

impl Player {
    fn new(config: &Config, kind: PolicyKind, seed: u64) -> anyhow::Result<Player> {
        config.validate()?;
        let n = config.n_walkers;
        Ok(Player {
            game: Game::new(config, seed),
            kind,
            rng: policy::stream(seed),
            obs: vec![0.0; n * OBS_DIM],
            rewards: vec![0.0; n],
            actions: vec![0.0; n * ACT_DIM],
        })
    }

    /// Starts the next episode. The first one is the game's second reset,
    /// as in `rollout` (its batch resets once after building the games).
    fn reset(&mut self) {
        self.game.reset(&mut self.obs);
    }

    fn step(&mut self) -> anyhow::Result<StepStatus> {
        let (obs, t) = (&self.obs, self.game.frames());
        policy::act(self.kind, &mut self.rng, &mut self.actions, |agent| {
            let mut one = [0.0f32; OBS_DIM];
            one.copy_from_slice(&obs[agent * OBS_DIM..(agent + 1) * OBS_DIM]);
            (one, t)
        });
        Ok(self
            .game
            .step(&self.actions, &mut self.obs, &mut self.rewards)?)
    }
}

pub fn render(args: RenderArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut player = Player::new(&config, args.policy, args.seed)?;
    player.reset();
    while player.game.frames() < args.steps {
        if player.step()?.ended() {
            eprintln!(
                "the episode ended at step {}; drawing that step",
                player.game.frames()
            );
            break;
        }
    }
    let frame = render::frame_of(&player.game, args.lidar);
    frame.save_png(&args.out)?;
    println!(
        "wrote {} ({}x{}, step {}, seed {})",
        args.out.display(),
        frame.width,
        frame.height,
        player.game.frames(),
        args.seed
    );
    Ok(())
}

pub fn record(args: RecordArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut player = Player::new(&config, args.policy, args.seed)?;
    // Before any episode is played, so a bad path fails at once.
    let mut gif = GifRecorder::create(&args.out, render::WIDTH, render::HEIGHT, args.every)?;
    let mut frame = Frame::new();
    let mut lengths = Vec::new();
    for _ in 0..args.episodes {
        player.reset();
        frame.draw(&player.game.view(), args.lidar);
        gif.push(&frame)?;
        loop {
            let ended = player.step()?.ended();
            if ended || player.game.frames() % args.every == 0 {
                frame.draw(&player.game.view(), args.lidar);
                gif.push(&frame)?;
            }
            if ended {
                break;
            }
        }
        lengths.push(player.game.frames().to_string());
    }
    let frames = gif.len();
    gif.finish()
        .with_context(|| format!("cannot write GIF file {}", args.out.display()))?;
    println!(
        "wrote {} ({frames} frames, one every {} steps at {:.3} fps; episode lengths {})",
        args.out.display(),
        args.every,
        FPS / f64::from(args.every),
        lengths.join(" ")
    );
    Ok(())
}
