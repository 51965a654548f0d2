//! The colours of the frame and the stand-ins for the reference's two piston
//! sprites.
//!
//! The reference blits `piston.png` (40 x 11, the head) and `piston_body.png`
//! (40 x 23, the base below the play area). Those image files are not part
//! of this project, so this module draws stand-ins with the same size,
//! outline and main tones (read off the PettingZoo 1.28 sprites; no pixel
//! data copied):
//! - head: a capsule filling the 40 x 11 box (the physical shape: a 30-px
//!   segment with rounded ends), transparent outside it like the sprite's
//!   alpha; three concentric tones by distance from the segment: a dark core
//!   (the wall colour), a mid grey-teal ring and a light grey-teal rim. The
//!   real sprite is anti-aliased with about 50 shades of these.
//! - body: opaque, near-white, with a grey-teal trapezoid base in its bottom
//!   6 rows (the reference's code calls them "the piston base height (the
//!   gray part at the bottom)"); the blue shaft rect is drawn over it.
//!
//! Only the heads are visible in the observations (the bodies lie below row
//! 497). Everything else is the reference's own colour, and outside the
//! sprite boxes frames match the reference pixel for pixel.

use super::raster::{Rgb, Run, Sprite};

/// Outer wall fill, and the ball's rotation line.
pub const WALL_OUTER: Rgb = [58, 64, 65];
/// Inner wall rect at (20, 20).
pub const WALL_INNER: Rgb = [68, 76, 77];
/// The play area.
pub const PLAY_AREA: Rgb = [255, 255, 255];
/// The ball and the piston shafts (the same colour in the reference).
pub const BALL: Rgb = [65, 159, 221];
/// The ball's rotation line.
pub const BALL_LINE: Rgb = WALL_OUTER;
/// The piston shaft rect.
pub const SHAFT: Rgb = BALL;
/// Stand-in head sprite: the rim (outermost ring).
pub const PISTON_HEAD: Rgb = [167, 186, 186];
/// Stand-in head sprite: the middle ring.
pub const PISTON_HEAD_RING: Rgb = [135, 150, 150];
/// Stand-in head sprite: the core.
pub const PISTON_HEAD_CORE: Rgb = WALL_INNER;
/// Stand-in body sprite: the background.
pub const PISTON_BODY: Rgb = [252, 252, 252];
/// Stand-in body sprite: the base.
pub const PISTON_BASE: Rgb = [165, 184, 184];

/// Every colour a frame can hold (black only before the first paint).
pub const ALL_COLORS: [Rgb; 9] = [
    [0, 0, 0],
    WALL_OUTER,
    WALL_INNER,
    PLAY_AREA,
    BALL,
    PISTON_HEAD,
    PISTON_HEAD_RING,
    PISTON_BODY,
    PISTON_BASE,
];

/// Head sprite size (the reference's `piston.png`).
pub const HEAD_W: usize = 40;
pub const HEAD_H: usize = 11;
/// Body sprite size (the reference's `piston_body.png`).
pub const BODY_W: usize = 40;
pub const BODY_H: usize = 23;
/// Rows at the bottom of the body sprite drawn in the base colour.
const BODY_BASE_ROWS: usize = 6;

/// The head stand-in: a pixel is opaque when its centre lies within 5.5 px of
/// the segment from (5.5, 5.5) to (34.5, 5.5), i.e. the capsule that fills
/// the 40 x 11 box; its tone goes by that distance (core, ring, rim).
pub fn head_sprite() -> Sprite {
    let radius = HEAD_H as f32 / 2.0;
    let tone = |distance: f32| match distance {
        d if d <= 2.5 => Some(PISTON_HEAD_CORE),
        d if d <= 4.25 => Some(PISTON_HEAD_RING),
        d if d <= radius => Some(PISTON_HEAD),
        _ => None,
    };
    let mut runs: Vec<Run> = Vec::new();
    for row in 0..HEAD_H {
        let dy = row as f32 + 0.5 - radius;
        for col in 0..HEAD_W {
            let cx = col as f32 + 0.5;
            let dx = cx - cx.clamp(radius, HEAD_W as f32 - radius);
            let Some(color) = tone((dx * dx + dy * dy).sqrt()) else {
                continue;
            };
            match runs.last_mut() {
                Some(run)
                    if run.row as usize == row
                        && run.col1 as usize == col
                        && run.color == color =>
                {
                    run.col1 += 1
                }
                _ => runs.push(Run {
                    row: row as u16,
                    col0: col as u16,
                    col1: col as u16 + 1,
                    color,
                }),
            }
        }
    }
    Sprite {
        width: HEAD_W,
        height: HEAD_H,
        runs,
    }
}

/// The body stand-in: opaque `PISTON_BODY`, with a `PISTON_BASE` trapezoid
/// in the bottom 6 rows (18 px wide on its top row, under the shaft, and 28
/// px wide below).
pub fn body_sprite() -> Sprite {
    let mut runs = Vec::new();
    for row in 0..BODY_H {
        let base = if row + BODY_BASE_ROWS == BODY_H {
            Some((11u16, 29u16))
        } else if row + BODY_BASE_ROWS > BODY_H {
            Some((6, 34))
        } else {
            None
        };
        let row16 = row as u16;
        match base {
            None => runs.push(Run {
                row: row16,
                col0: 0,
                col1: BODY_W as u16,
                color: PISTON_BODY,
            }),
            Some((c0, c1)) => {
                runs.push(Run {
                    row: row16,
                    col0: 0,
                    col1: c0,
                    color: PISTON_BODY,
                });
                runs.push(Run {
                    row: row16,
                    col0: c0,
                    col1: c1,
                    color: PISTON_BASE,
                });
                runs.push(Run {
                    row: row16,
                    col0: c1,
                    col1: BODY_W as u16,
                    color: PISTON_BODY,
                });
            }
        }
    }
    Sprite {
        width: BODY_W,
        height: BODY_H,
        runs,
    }
}
