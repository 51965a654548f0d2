//! Built-in baseline policies with exact rules.
//!
//! * `random`: discrete, each piston draws 0, 1 or 2 uniformly; continuous, each draws
//!   uniformly from [-1, 1). Drawn from the policy's own PCG64 stream.
//! * `hold`: every piston holds (discrete 1, continuous 0.0).
//! * `heuristic`: reads the ball's true centre x. Piston i (centre x = 60 + 40 i)
//!   moves down (discrete 0, continuous -1.0) if its centre is left of the ball's
//!   centre, and up (discrete 2, continuous +1.0) otherwise. It never holds.
//!   Pistons left of the ball drop, the ones under and right of it rise, so the ball
//!   rolls down the slope towards the left wall.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::game::{Game, piston_centre_x};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum PolicyKind {
    Random,
    Hold,
    Heuristic,
}

impl PolicyKind {
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Random => "random",
            PolicyKind::Hold => "hold",
            PolicyKind::Heuristic => "heuristic",
        }
    }
}

pub struct Policy {
    kind: PolicyKind,
    rng: Pcg64,
}

impl Policy {
    /// `seed` seeds the random policy's stream (unused by the others).
    pub fn new(kind: PolicyKind, seed: u64) -> Policy {
        Policy {
            kind,
            rng: Pcg64::seed_from_u64(seed),
        }
    }

    pub fn kind(&self) -> PolicyKind {
        self.kind
    }

    /// Writes one action per piston of `game` into `actions`.
    pub fn act(&mut self, game: &Game, actions: &mut [f32]) {
        let continuous = game.config().continuous;
        match self.kind {
            PolicyKind::Random => {
                for a in actions.iter_mut() {
                    *a = if continuous {
                        self.rng.random_range(-1.0f32..1.0)
                    } else {
                        self.rng.random_range(0..3u32) as f32
                    };
                }
            }
            PolicyKind::Hold => actions.fill(if continuous { 0.0 } else { 1.0 }),
            PolicyKind::Heuristic => {
                let (ball_x, _) = game.ball_position();
                for (i, a) in actions.iter_mut().enumerate() {
                    let down = piston_centre_x(i) < ball_x;
                    *a = match (down, continuous) {
                        (true, false) => 0.0,
                        (false, false) => 2.0,
                        (true, true) => -1.0,
                        (false, true) => 1.0,
                    };
                }
            }
        }
    }
}
