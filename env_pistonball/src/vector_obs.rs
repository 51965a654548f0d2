//! Compact per-piston features for fast CPU training (`obs_mode = "vector"`).
//!
//! Piston i sees, each roughly in [-1, 1] (f32, little-endian in the byte buffers):
//!
//! | # | feature | normalisation |
//! |---|---|---|
//! | 0 | own height | (491 - y) / 32 - 1: -1 lowest, +1 highest |
//! | 1 | left neighbour's height (own height at the left end) | same |
//! | 2 | right neighbour's height (own height at the right end) | same |
//! | 3 | height of the piston two to the left (nearest existing one) | same |
//! | 4 | height of the piston two to the right (nearest existing one) | same |
//! | 5 | ball centre x minus piston centre x (60 + 40 i), local | / 80, clipped to [-1, 1] |
//! | 6 | ball centre x minus piston centre x, global | / (40 n) |
//! | 7 | ball centre x in the play area | (x - 40) / (20 n) - 1 |
//! | 8 | ball centre y | (y - 410) / 100 (0 at the start height) |
//! | 9 | ball velocity x | / 200 px/s, clipped to [-1, 1] |
//! | 10 | ball velocity y | / 200 px/s, clipped to [-1, 1] (a ball falling off a high piston onto a low one reaches about 300) |
//! | 11 | ball angular velocity | / (6 pi) rad/s (the random start range) |
//! | 12 | time: cycles done / max_cycles | * 2 - 1 |
//! | 13 | is the leftmost piston | 1 or 0 |
//! | 14 | is the rightmost piston | 1 or 0 |
//!
//! Feature 5 is the one a good policy keys on (the heuristic moves down when it is
//! positive); 6 and 7 tell a piston how far the ball is; 0-4 describe the slope under
//! and around it.

use crate::game::{Game, PISTON_Y_MAX, PISTON_Y_MIN, piston_centre_x};

/// Features per piston.
pub const N_FEATURES: usize = 15;
/// Bytes per piston (f32).
pub const BYTES_PER_AGENT: usize = N_FEATURES * 4;

fn height(y: f32) -> f32 {
    (PISTON_Y_MAX - y) / ((PISTON_Y_MAX - PISTON_Y_MIN) / 2.0) - 1.0
}

/// Piston i's features.
pub fn features(game: &Game, i: usize) -> [f32; N_FEATURES] {
    let n = game.n_pistons();
    let ys = game.piston_y();
    let h = |j: isize| height(ys[j.clamp(0, n as isize - 1) as usize]);
    let ii = i as isize;
    let (bx, by) = game.ball_position();
    let (vx, vy) = game.ball_velocity();
    let play = 40.0 * n as f32;
    let dx = bx - piston_centre_x(i);
    let max_cycles = game.config().max_cycles as f32;
    [
        h(ii),
        h(ii - 1),
        h(ii + 1),
        h(ii - 2),
        h(ii + 2),
        (dx / 80.0).clamp(-1.0, 1.0),
        dx / play,
        (bx - 40.0) / (play / 2.0) - 1.0,
        (by - 410.0) / 100.0,
        (vx / 200.0).clamp(-1.0, 1.0),
        (vy / 200.0).clamp(-1.0, 1.0),
        game.ball_angvel() / (6.0 * std::f32::consts::PI),
        game.frames() as f32 / max_cycles * 2.0 - 1.0,
        f32::from(u8::from(i == 0)),
        f32::from(u8::from(i + 1 == n)),
    ]
}

/// Writes every piston's features, piston-major, into `out` (n * BYTES_PER_AGENT).
pub fn write(game: &Game, out: &mut [u8]) {
    for (i, agent) in out.chunks_exact_mut(BYTES_PER_AGENT).enumerate() {
        for (value, bytes) in features(game, i).iter().zip(agent.chunks_exact_mut(4)) {
            bytes.copy_from_slice(&value.to_le_bytes());
        }
    }
}
