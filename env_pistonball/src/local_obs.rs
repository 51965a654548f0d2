//! What a piston's 120-px pixel crop shows, as features for an MLP (`obs_mode = "local"`).
//!
//! The paper's agents see only their crop of the frame: columns [40 i, 40 i + 120)
//! (piston i, one neighbour on each side, or the wall where there is none) and rows
//! [40, 497) (the space above them). This mode gives the same information as
//! numbers, and nothing the crop does not show: no global ball position, no time.
//! Piston i sees, as f32 (little-endian in the byte buffers):
//!
//! | # | feature | scaling |
//! |---|---|---|
//! | 0 | own height | (491 - y) / 32 - 1: -1 lowest, +1 highest |
//! | 1 | left neighbour's height; 0 where the crop shows the left wall | same |
//! | 2 | the crop shows the left wall instead (piston 0) | 1 or 0 |
//! | 3 | right neighbour's height; 0 where the crop shows the right wall | same |
//! | 4 | the crop shows the right wall instead (piston n - 1) | 1 or 0 |
//! | 5 | some part of the ball is inside the crop | 1 or 0 |
//! | 6 | ball centre x minus piston centre x (60 + 40 i) | / 100 (visible range (-100, 100)) |
//! | 7 | ball centre y | (y - 410) / 100 (0 at the start height) |
//! | 8 | ball velocity x | / 200 px/s, clipped to [-1, 1] |
//! | 9 | ball velocity y | / 200 px/s, clipped to [-1, 1] |
//! | 10 | ball angular velocity | / (6 pi) rad/s (the random start range) |
//! | 11 | sin of the ball's angle | (the rotation marker the pixels show) |
//! | 12 | cos of the ball's angle | |
//!
//! Features 6-12 are exactly 0 while feature 5 is 0. "Inside the crop" is geometric:
//! the ball's disc (radius 40 around its centre) overlaps the crop rectangle
//! [40 i, 40 i + 120) x [40, 497) in more than a boundary point, i.e. the distance
//! from the centre to the rectangle is below 40. Horizontally that is
//! 40 i - 40 < x < 40 i + 160. The reference draws the disc at the truncated
//! integer centre, so its pixels can differ from this by one column at the edges.
//! Velocities are shown because two consecutive crops show them; the paper's agents
//! get them from their stack of four frames.

use crate::game::{Game, PISTON_WIDTH, PISTON_Y_MAX, PISTON_Y_MIN, piston_centre_x};

/// Features per piston.
pub const N_FEATURES: usize = 13;
/// Bytes per piston (f32).
pub const BYTES_PER_AGENT: usize = N_FEATURES * 4;

/// The crop's rows in screen y: [CROP_TOP, CROP_BOTTOM).
const CROP_TOP: f32 = 40.0;
const CROP_BOTTOM: f32 = 497.0;
/// The crop is three piston widths wide.
const CROP_WIDTH: f32 = 3.0 * PISTON_WIDTH;

fn height(y: f32) -> f32 {
    (PISTON_Y_MAX - y) / ((PISTON_Y_MAX - PISTON_Y_MIN) / 2.0) - 1.0
}

/// Does a disc of radius 40 at (x, y) overlap piston i's crop?
pub fn ball_in_crop(i: usize, x: f32, y: f32) -> bool {
    let left = PISTON_WIDTH * i as f32;
    let right = left + CROP_WIDTH;
    let dx = (left - x).max(x - right).max(0.0);
    let dy = (CROP_TOP - y).max(y - CROP_BOTTOM).max(0.0);
    dx * dx + dy * dy < crate::game::BALL_RADIUS * crate::game::BALL_RADIUS
}

/// Piston i's features.
pub fn features(game: &Game, i: usize) -> [f32; N_FEATURES] {
    let n = game.n_pistons();
    let ys = game.piston_y();
    let (left, left_wall) = if i == 0 {
        (0.0, 1.0)
    } else {
        (height(ys[i - 1]), 0.0)
    };
    let (right, right_wall) = if i + 1 == n {
        (0.0, 1.0)
    } else {
        (height(ys[i + 1]), 0.0)
    };
    let mut out = [0.0f32; N_FEATURES];
    out[..5].copy_from_slice(&[height(ys[i]), left, left_wall, right, right_wall]);
    let ball = game.ball_state();
    if ball_in_crop(i, ball.x, ball.y) {
        out[5..].copy_from_slice(&[
            1.0,
            (ball.x - piston_centre_x(i)) / 100.0,
            (ball.y - 410.0) / 100.0,
            (ball.vx / 200.0).clamp(-1.0, 1.0),
            (ball.vy / 200.0).clamp(-1.0, 1.0),
            ball.angvel / (6.0 * std::f32::consts::PI),
            ball.angle.sin(),
            ball.angle.cos(),
        ]);
    }
    out
}

/// Writes every piston's features, piston-major, into `out` (n * BYTES_PER_AGENT).
pub fn write(game: &Game, out: &mut [u8]) {
    for (i, agent) in out.chunks_exact_mut(BYTES_PER_AGENT).enumerate() {
        for (value, bytes) in features(game, i).iter().zip(agent.chunks_exact_mut(4)) {
            bytes.copy_from_slice(&value.to_le_bytes());
        }
    }
}
