//! A software renderer of the Multiwalker frame as `multiwalker_v9`'s
//! `render()` draws it: a 600 x 400 viewport that scrolls with the team
//! (the reference's `self.scroll`, the left edge, set at each scroll from
//! the walkers' mean x), at `render_scale = SCALE / package_scale / 0.75`
//! pixels per metre; the sky, the clouds at half the scroll speed, the
//! ground filled under the terrain line, the lidar, the terrain line's
//! alternating greens, each body filled with its `color1` and outlined with
//! its `color2` (package, then each walker's legs and hull), and the start
//! flag.
//!
//! The scene is the reference's (shapes at their poses, its colours, its
//! viewport and draw order) but not its pixels: pygame's anti-aliased
//! `gfxdraw`/`aaline` edges are drawn here as hard one-pixel edges, and
//! polygons are filled by pixel centre, so edges can differ by a pixel and
//! carry none of the blended shades. Nothing checks frames against pygame.
//!
//! The lidar is drawn as the reference does by default ([`Lidar::Sweep`]:
//! one ray per walker, sweeping out and back over 20 of every 100 frames),
//! or every ray, or none. Rays come from each walker's last scan (the
//! observation's), so a removed walker's last rays stay, as in the
//! reference.
//!
//! Submodules: [`view`] (what a frame shows, and the world-to-pixel map),
//! [`raster`] (polygon, line and fill), [`palette`] (colours), [`scene`]
//! (the paint order), `export` (PNG and GIF, with the `media` feature).

#[cfg(feature = "media")]
pub mod export;
pub mod palette;
pub mod raster;
pub mod scene;
pub mod view;

#[cfg(feature = "media")]
pub use export::GifRecorder;
pub use raster::Rgb;
pub use view::{Body, Part, View};

use crate::consts::{SCALE, VIEWPORT_H, VIEWPORT_W};

/// Frame width in pixels (the reference's `VIEWPORT_W`).
pub const WIDTH: usize = VIEWPORT_W as usize;
/// Frame height in pixels (`VIEWPORT_H`).
pub const HEIGHT: usize = VIEWPORT_H as usize;

/// The reference's `render_scale`: pixels per metre, smaller for a longer
/// package so the whole team stays in view.
pub fn scale(package_scale: f64) -> f64 {
    SCALE / package_scale / 0.75
}

/// Which lidar rays a frame shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "worker", derive(clap::ValueEnum))]
pub enum Lidar {
    /// The reference's sweep: one ray per walker on 20 of every 100 frames
    /// (see [`scene::sweep_ray`]).
    #[default]
    Sweep,
    /// All ten rays of every walker, every frame.
    All,
    /// No rays.
    Off,
}

/// An RGB frame, `height` rows of `width` pixels, 3 bytes each.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Default for Frame {
    fn default() -> Self {
        Frame::new()
    }
}

impl Frame {
    /// A black 600 x 400 frame.
    pub fn new() -> Frame {
        Frame {
            width: WIDTH,
            height: HEIGHT,
            rgb: vec![0; WIDTH * HEIGHT * 3],
        }
    }

    /// Paints `view` over the whole frame.
    pub fn draw(&mut self, view: &View<'_>, lidar: Lidar) {
        let mut canvas = raster::Canvas {
            rgb: &mut self.rgb,
            width: self.width,
            height: self.height,
        };
        scene::paint(&mut canvas, view, lidar);
    }

    /// The pixel at (x, y); `None` outside the frame.
    pub fn pixel(&self, x: usize, y: usize) -> Option<Rgb> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let at = (y * self.width + x) * 3;
        Some([self.rgb[at], self.rgb[at + 1], self.rgb[at + 2]])
    }
}

/// The frame of a game's present state.
pub fn frame_of(game: &crate::Game, lidar: Lidar) -> Frame {
    let mut frame = Frame::new();
    frame.draw(&game.view(), lidar);
    frame
}
