//! The colours of the frame and the stand-ins for the reference's two piston
//! sprites.
//!
//! The reference blits `piston.png` (40 x 11, the head) and `piston_body.png`
//! (40 x 23, the base below the play area). Those image files are not
//! available here, so this module draws documented stand-ins:
//! - head: a capsule of the exact physical shape (a 30-px segment with
//!   5.5-px rounded ends, filling the 40 x 11 box), in `PISTON_HEAD`, with
//!   transparent corners that show the white play area as a sprite with
//!   alpha would;
//! - body: an opaque 40 x 23 block in `PISTON_BODY` with a 6-px base in
//!   `PISTON_BASE` (the reference's code calls the bottom 6 px "the piston
//!   base height (the gray part at the bottom)").
//!
//! Only the head is visible in the observations (the body lies below row 497).
//! Everything else is the reference's own colour.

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
/// Stand-in colour of the piston head sprite.
pub const PISTON_HEAD: Rgb = [170, 170, 170];
/// Stand-in colour of the piston body sprite.
pub const PISTON_BODY: Rgb = [120, 126, 127];
/// Stand-in colour of the 6-px base of the piston body sprite.
pub const PISTON_BASE: Rgb = [90, 96, 97];

/// Every colour a frame can hold (black only before the first paint).
pub const ALL_COLORS: [Rgb; 9] = [
    [0, 0, 0],
    WALL_OUTER,
    WALL_INNER,
    PLAY_AREA,
    BALL,
    PISTON_HEAD,
    PISTON_BODY,
    PISTON_BASE,
    // Spare entry so the GIF palette has a power-of-two-friendly size.
    [255, 0, 255],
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
/// the 40 x 11 box.
pub fn head_sprite() -> Sprite {
    let radius = HEAD_H as f32 / 2.0;
    let mut runs = Vec::new();
    for row in 0..HEAD_H {
        let dy = row as f32 + 0.5 - radius;
        let inside = |col: usize| {
            let cx = col as f32 + 0.5;
            let nearest = cx.clamp(radius, HEAD_W as f32 - radius);
            let dx = cx - nearest;
            dx * dx + dy * dy <= radius * radius
        };
        let cols: Vec<usize> = (0..HEAD_W).filter(|&c| inside(c)).collect();
        if let (Some(&first), Some(&last)) = (cols.first(), cols.last()) {
            runs.push(Run {
                row: row as u16,
                col0: first as u16,
                col1: last as u16 + 1,
                color: PISTON_HEAD,
            });
        }
    }
    Sprite {
        width: HEAD_W,
        height: HEAD_H,
        runs,
    }
}

/// The body stand-in: opaque, `PISTON_BODY` above a `PISTON_BASE` base.
pub fn body_sprite() -> Sprite {
    let runs = (0..BODY_H)
        .map(|row| Run {
            row: row as u16,
            col0: 0,
            col1: BODY_W as u16,
            color: if row >= BODY_H - BODY_BASE_ROWS {
                PISTON_BASE
            } else {
                PISTON_BODY
            },
        })
        .collect();
    Sprite {
        width: BODY_W,
        height: BODY_H,
        runs,
    }
}
