//! Software renderer of the Pistonball frame (reference colours and shapes),
//! the per-piston crops, the paper's 64x64 grayscale frame stack, PNG and GIF.
//!
//! The frame is painted as `pistonball_v6` paints it with
//! `render_mode="rgb_array"` (spec section 7), in the same order and with the
//! same integer truncation; circles, lines and rects follow pygame's own
//! rasterisation (no anti-aliasing). The two piston sprites the reference
//! loads from PNG files are replaced by documented stand-ins (see
//! [`palette`]). Each step repaints only what the reference's paint can
//! change: the ball and the pistons (the white play area under them), and the
//! whole background only when the reference repaints it.
//!
//! Checked against the real reference (PettingZoo 1.28.0 with pygame-ce
//! 2.5.8): every pixel outside the sprite boxes is identical, frame after
//! frame, and the 64 x 64 stacks equal SuperSuit's bytes; see
//! `reference_check/README.md` and `tests/render_reference.rs`.
//!
//! Submodules: [`raster`] (pygame-exact primitives), [`palette`] (colours and
//! sprite stand-ins), [`scene`] (the paint order), [`gray64`] (the paper's
//! preprocessing), `export` (PNG and GIF, with the `media` feature), [`timing`] (a per-stage timing
//! hook for bench subcommands).

#[cfg(feature = "media")]
pub mod export;
pub mod gray64;
pub mod palette;
pub mod raster;
pub mod scene;
pub mod timing;

#[cfg(feature = "media")]
pub use export::{GifRecorder, RENDER_FPS};
pub use gray64::GrayStack64;
use raster::{Canvas, Rect};
use scene::{Changed, Painted};

/// Frame height in pixels (all piston counts).
pub const FRAME_HEIGHT: usize = 560;
/// Rows of a per-piston crop: 457 (rows [40, 497)).
pub const CROP_ROWS: usize = 457;
/// Columns of a per-piston crop: 120 (columns [40 i, 40 i + 120)).
pub const CROP_COLS: usize = 120;
/// Bytes of one `pixels` observation: 457 x 120 x 3.
pub const CROP_BYTES: usize = CROP_ROWS * CROP_COLS * 3;
/// Side of the paper's resized grayscale frame.
pub const SMALL_SIDE: usize = 64;
/// Frames in the paper's stack.
pub const STACK: usize = 4;
/// Bytes of one `pixels64` observation: 4 x 64 x 64.
pub const STACK_BYTES: usize = STACK * SMALL_SIDE * SMALL_SIDE;
/// First frame row of every crop.
pub const CROP_TOP: usize = 40;
/// Columns between the crops of neighbouring pistons (one piston width).
pub const PISTON_STRIDE: usize = 40;

/// What the renderer needs of the game state, in screen pixels (y down).
#[derive(Clone, Copy, Debug)]
pub struct FrameView<'a> {
    pub n_pistons: usize,
    /// Ball centre.
    pub ball_x: f32,
    pub ball_y: f32,
    /// Ball rotation in radians (pymunk's body.angle).
    pub ball_angle: f32,
    /// y of each piston body (pymunk body position; its top surface is y - 5).
    pub piston_y: &'a [f32],
}

/// The full RGB frame, H x W x 3, row-major.
///
/// `rgb` is public for reading. If you write it directly between draws, call
/// [`Frame::mark_all_changed`] so that incremental consumers see the change.
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
    /// Unique per `Frame` value, so a consumer can tell frames apart.
    id: u64,
    /// Incremented by every paint.
    generation: u64,
    /// Where the last paint put the ball and the pistons; `None` before the
    /// first paint.
    painted: Option<Painted>,
    /// What the last paint changed.
    changed: Changed,
}

fn next_frame_id() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

impl Frame {
    pub fn new(n_pistons: usize) -> Self {
        let width = Self::width_for(n_pistons);
        Frame {
            width,
            height: FRAME_HEIGHT,
            rgb: vec![0; width * FRAME_HEIGHT * 3],
            id: next_frame_id(),
            generation: 0,
            painted: None,
            changed: Changed::All,
        }
    }

    /// Screen width for n pistons: 2 walls of 40 px plus 40 px per piston.
    pub fn width_for(n_pistons: usize) -> usize {
        80 + 40 * n_pistons
    }

    /// Pistons this frame was made for.
    pub fn n_pistons(&self) -> usize {
        (self.width - 80) / 40
    }

    fn check_view(&self, view: &FrameView) {
        let n = self.n_pistons();
        assert!(
            view.n_pistons == n && view.piston_y.len() == n,
            "frame for {n} pistons was given a view of {} pistons with {} heights: \
             build the Frame with the game's n_pistons",
            view.n_pistons,
            view.piston_y.len()
        );
    }

    fn canvas(&mut self) -> Canvas<'_> {
        Canvas {
            rgb: &mut self.rgb,
            width: self.width,
            height: self.height,
        }
    }

    /// Paints the frame for a reset (the full background first).
    pub fn draw_reset(&mut self, view: &FrameView) {
        self.check_view(view);
        let width = self.width;
        let mut canvas = self.canvas();
        scene::paint_background(&mut canvas, view);
        canvas.fill_rect(scene::play_rect(width), palette::PLAY_AREA);
        let painted = scene::paint_moving_parts(&mut canvas, view);
        self.painted = Some(painted);
        self.changed = Changed::All;
        self.generation += 1;
    }

    /// Paints the frame after a step, as the reference does: the background
    /// only when the ball centre is outside x in [80, W - 80), y in [80, 457),
    /// then the white play area, the ball and the pistons. (The first paint of
    /// a new frame is a full [`Frame::draw_reset`].)
    ///
    /// The reference fills the whole play area white; this fills only what
    /// the previous paint covered inside it (the ball's box and the piston
    /// band), which gives the same pixels because everything else there is
    /// still white. Pixels the ball left outside the play area stay, as they
    /// do in the reference, until the next background repaint.
    pub fn draw(&mut self, view: &FrameView) {
        self.check_view(view);
        let Some(previous) = self.painted else {
            self.draw_reset(view);
            return;
        };
        let width = self.width;
        if !scene::ball_in_valid_rect(width, view) {
            self.draw_reset(view);
            return;
        }
        let play = scene::play_rect(width);
        let bounds = Rect::xywh(0, 0, width as i32, self.height as i32);
        let mut canvas = self.canvas();
        let erased = [
            previous.ball.intersect(&play),
            previous.pistons.intersect(&play),
        ];
        for rect in erased {
            canvas.fill_rect(rect, palette::PLAY_AREA);
        }
        let painted = scene::paint_moving_parts(&mut canvas, view);
        // The old and new boxes of the ball (and of the piston band) overlap
        // almost entirely from one step to the next: report their unions.
        let mut changed = vec![
            erased[0].union(&painted.ball.intersect(&bounds)),
            erased[1].union(&painted.pistons.intersect(&bounds)),
        ];
        changed.retain(|r| !r.is_empty());
        self.painted = Some(painted);
        self.changed = Changed::Rects(changed);
        self.generation += 1;
    }

    /// Declares that anything may have changed (after writing `rgb` directly).
    pub fn mark_all_changed(&mut self) {
        self.changed = Changed::All;
        self.generation += 1;
    }

    /// Writes piston i's 457 x 120 x 3 crop into `out` (CROP_BYTES long).
    pub fn write_crop(&self, piston: usize, out: &mut [u8]) {
        let n = self.n_pistons();
        assert!(
            piston < n,
            "piston {piston} out of range: the frame has {n} pistons"
        );
        assert_eq!(
            out.len(),
            CROP_BYTES,
            "a pixels observation must be CROP_BYTES long"
        );
        let row_bytes = CROP_COLS * 3;
        let x0 = piston * PISTON_STRIDE * 3;
        for (r, dst) in out.chunks_exact_mut(row_bytes).enumerate() {
            let at = (CROP_TOP + r) * self.width * 3 + x0;
            dst.copy_from_slice(&self.rgb[at..at + row_bytes]);
        }
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let at = (y * self.width + x) * 3;
        [self.rgb[at], self.rgb[at + 1], self.rgb[at + 2]]
    }
}
