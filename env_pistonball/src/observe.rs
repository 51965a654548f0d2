//! Turns a game's state into observations for the configured mode, keeping the
//! per-environment render state (the frame, the 64 x 64 stack) between steps.

use crate::config::{Config, ObsDtype, ObsLayout, ObsMode};
use crate::game::Game;
use crate::local_obs;
use crate::render::{
    CROP_BYTES, CROP_COLS, CROP_ROWS, Frame, GrayStack64, SMALL_SIDE, STACK, STACK_BYTES,
};
use crate::vector_obs;

// The layout lives here rather than in `config`, so that `config` depends on nothing
// else in the crate (the game and the observation modules depend on it).
impl Config {
    /// Shape, element type and size of one agent's observation in this config's mode.
    pub fn obs_layout(&self) -> ObsLayout {
        let (dtype, shape) = match self.obs_mode {
            ObsMode::Vector => (ObsDtype::F32, vec![vector_obs::N_FEATURES]),
            ObsMode::Local => (ObsDtype::F32, vec![local_obs::N_FEATURES]),
            ObsMode::Pixels => (ObsDtype::U8, vec![CROP_ROWS, CROP_COLS, 3]),
            ObsMode::Pixels64 => (ObsDtype::U8, vec![STACK, SMALL_SIDE, SMALL_SIDE]),
        };
        let bytes_per_agent = shape.iter().product::<usize>() * dtype.size();
        ObsLayout {
            dtype,
            shape,
            bytes_per_agent,
        }
    }
}

/// Render state of one environment for its observation mode.
pub enum Observer {
    Vector,
    Local,
    Pixels(Frame),
    Pixels64 {
        frame: Frame,
        // Boxed: the stack is much larger than the other variants.
        stack: Box<GrayStack64>,
    },
}

impl Observer {
    pub fn new(config: &Config) -> Observer {
        let n = config.n_pistons;
        match config.obs_mode {
            ObsMode::Vector => Observer::Vector,
            ObsMode::Local => Observer::Local,
            ObsMode::Pixels => Observer::Pixels(Frame::new(n)),
            ObsMode::Pixels64 => Observer::Pixels64 {
                frame: Frame::new(n),
                stack: Box::new(GrayStack64::new(n)),
            },
        }
    }

    /// Bytes of one agent's observation.
    pub fn bytes_per_agent(&self) -> usize {
        match self {
            Observer::Vector => vector_obs::BYTES_PER_AGENT,
            Observer::Local => local_obs::BYTES_PER_AGENT,
            Observer::Pixels(_) => CROP_BYTES,
            Observer::Pixels64 { .. } => STACK_BYTES,
        }
    }

    /// After a reset: paints the full frame (background included), fills the stack.
    pub fn on_reset(&mut self, game: &Game) {
        match self {
            Observer::Vector | Observer::Local => {}
            Observer::Pixels(frame) => frame.draw_reset(&game.frame_view()),
            Observer::Pixels64 { frame, stack } => {
                frame.draw_reset(&game.frame_view());
                stack.reset(frame);
            }
        }
    }

    /// After a cycle: paints the frame as the reference does, pushes it on the stack.
    pub fn on_step(&mut self, game: &Game) {
        match self {
            Observer::Vector | Observer::Local => {}
            Observer::Pixels(frame) => frame.draw(&game.frame_view()),
            Observer::Pixels64 { frame, stack } => {
                frame.draw(&game.frame_view());
                stack.push(frame);
            }
        }
    }

    /// Writes every agent's observation, agent-major, into `out`
    /// (n_pistons * bytes_per_agent bytes).
    pub fn write(&self, game: &Game, out: &mut [u8]) {
        let per_agent = self.bytes_per_agent();
        debug_assert_eq!(out.len(), per_agent * game.n_pistons());
        match self {
            Observer::Vector => vector_obs::write(game, out),
            Observer::Local => local_obs::write(game, out),
            Observer::Pixels(frame) => {
                for (i, agent) in out.chunks_exact_mut(per_agent).enumerate() {
                    frame.write_crop(i, agent);
                }
            }
            Observer::Pixels64 { stack, .. } => {
                for (i, agent) in out.chunks_exact_mut(per_agent).enumerate() {
                    stack.write(i, agent);
                }
            }
        }
    }

    /// The current full frame, in pixel modes.
    pub fn frame(&self) -> Option<&Frame> {
        match self {
            Observer::Vector | Observer::Local => None,
            Observer::Pixels(frame) | Observer::Pixels64 { frame, .. } => Some(frame),
        }
    }
}
