//! What a frame shows, in world metres (y up), and where a world point
//! lands in the frame. [`crate::Game::view`] fills it from a game.

use super::HEIGHT;
use crate::lidar::Scan;
use crate::terrain::Cloud;

/// Which body an outline is (it picks the colours).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Package,
    Hull,
    /// An upper or lower leg; `side` 0 for the legs built with the
    /// reference's i = -1, 1 for i = +1.
    Leg {
        side: usize,
    },
}

/// One body's collider outline at its pose.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub part: Part,
    pub outline: Vec<(f64, f64)>,
}

/// A frame's content.
#[derive(Clone, Debug)]
pub struct View<'a> {
    /// The viewport's left edge in metres (the reference's `self.scroll`).
    pub scroll: f64,
    /// Pixels per metre (the reference's `render_scale`, see [`super::scale`]).
    pub scale: f64,
    /// Steps since the reset (picks the reference's lidar sweep).
    pub frames: u32,
    /// The terrain line's heights, point i at x = i `TERRAIN_STEP`.
    pub terrain_y: &'a [f64],
    pub clouds: &'a [Cloud],
    /// Every walker's last scan, removed walkers' included.
    pub scans: &'a [Scan],
    /// In draw order: the package, then each walker's legs and hull.
    pub bodies: Vec<Body>,
}

impl View<'_> {
    /// Where a world point lands in the frame: x right from the viewport's
    /// left edge, y down from the top (the reference draws y up and flips).
    pub fn to_screen(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            (x - self.scroll) * self.scale,
            HEIGHT as f64 - y * self.scale,
        )
    }

    /// Where a cloud's point lands: the clouds scroll at half speed (the
    /// reference adds `scroll * render_scale / 2` to their x).
    pub fn cloud_to_screen(&self, (x, y): (f64, f64)) -> (f64, f64) {
        self.to_screen((x + self.scroll / 2.0, y))
    }
}
