//! The paper's image preprocessing, as the PettingZoo CleanRL tutorial wraps
//! Pistonball with SuperSuit 3.11:
//! `color_reduction_v0(env)` then `resize_v1(env, 64, 64)` then
//! `frame_stack_v1(env, 4)`, applied to each piston's 457 x 120 crop.
//!
//! - `color_reduction_v0` defaults to mode "full":
//!   `(obs.astype(float32) @ [0.299, 0.587, 0.114]).astype(uint8)`, i.e. a
//!   float32 weighted sum truncated to u8. Computed here as
//!   `(r * 0.299 + g * 0.587) + b * 0.114` in f32, which gives numpy's result
//!   for all 2^24 colours (checked with numpy 2.4.6).
//! - `resize_v1` defaults to `linear_interp=True`, which calls
//!   `tinyscaler.scale(obs, (64, 64), mode="bilinear")` (SuperSuit's docs
//!   still say "area", but the code says bilinear). tinyscaler converts u8
//!   to f32 times `1/255`, samples output pixel d at source coordinate
//!   `(d + 0.5) * (src - 1) / dst`, truncated to an index s with fraction f,
//!   blends rows s and s + 1 first and then columns s and s + 1, multiplies
//!   by 255 and truncates to u8. This module does the same f32 operations in
//!   the same order, so it matches tinyscaler 1.2.8 bit for bit (checked on
//!   random and on palette images).
//! - `frame_stack_v1` keeps the last 4 frames, oldest first (the tutorial then
//!   moves the stack axis first: 4 x 64 x 64). At reset SuperSuit starts from
//!   zeros, so the first observation of an episode is [0, 0, 0, frame]:
//!   that is [`GrayStack64::reset_zeroed`]. [`GrayStack64::reset`] (the
//!   renderer's contract) instead repeats the first frame in all 4 slots.
//!
//! Only the 128 source rows and the columns that bilinear sampling reads are
//! converted to grey, and the vertical blend of a frame row is shared by all
//! pistons (their crops overlap by 80 columns and use the same row weights).

use super::raster::Rect;
use super::scene::{Changed, PLAY_TOP};
use super::{CROP_COLS, CROP_ROWS, Frame, PISTON_STRIDE, SMALL_SIDE, STACK};

const SMALL_PIXELS: usize = SMALL_SIDE * SMALL_SIDE;

/// SuperSuit's `GRAYSCALE_WEIGHTS` as float32.
const GRAY_WEIGHTS: [f32; 3] = [0.299, 0.587, 0.114];

/// color_reduction "full" for one pixel.
pub fn gray(rgb: [u8; 3]) -> u8 {
    let [r, g, b] = rgb.map(f32::from);
    (r * GRAY_WEIGHTS[0] + g * GRAY_WEIGHTS[1] + b * GRAY_WEIGHTS[2]) as u8
}

/// One bilinear tap: source index s and the weights of s and s + 1.
#[derive(Clone, Copy, Debug)]
struct Tap {
    index: usize,
    weight_low: f32,
    weight_high: f32,
}

/// tinyscaler's sample positions for `src` -> `dst` pixels along one axis.
fn taps(src: usize, dst: usize) -> Vec<Tap> {
    let ratio = (src - 1) as f32 / dst as f32;
    (0..dst)
        .map(|d| {
            let at = (d as f32 + 0.5) * ratio;
            let index = at as usize;
            let frac = at - index as f32;
            Tap {
                index,
                weight_low: 1.0 - frac,
                weight_high: frac,
            }
        })
        .collect()
}

/// u8 -> f32 in tinyscaler's scale: `v as f32 * float32(1.0 / 255.0)`.
fn normalized_table() -> [f32; 256] {
    let scale = (1.0f64 / 255.0) as f32;
    std::array::from_fn(|v| v as f32 * scale)
}

/// Converts one RGB row to tinyscaler-normalised grey. Frames are made of
/// long runs of one colour, so the last colour's value is reused.
fn grey_row(rgb: &[u8], out: &mut [f32], normalized: &[f32; 256]) {
    let mut last = [rgb[0], rgb[1], rgb[2]];
    let mut value = normalized[gray(last) as usize];
    for (o, px) in out.iter_mut().zip(rgb.chunks_exact(3)) {
        let color = [px[0], px[1], px[2]];
        if color != last {
            last = color;
            value = normalized[gray(color) as usize];
        }
        *o = value;
    }
}

/// Per piston, the last 4 preprocessed frames.
///
/// Pushing the next paint of the same [`Frame`] recomputes only the output
/// rows and pistons that the paint's changed rectangles reach; any other
/// frame is processed in full. Both give the same bytes.
pub struct GrayStack64 {
    n_pistons: usize,
    frame_width: usize,
    row_taps: Vec<Tap>,
    col_taps: Vec<Tap>,
    normalized: [f32; 256],
    /// Scratch: the two normalised grey source rows of one output row.
    upper: Vec<f32>,
    lower: Vec<f32>,
    /// The vertical blend of every output row over the full frame width
    /// (64 x W), shared by the overlapping crops.
    blended: Vec<f32>,
    /// `n_pistons * STACK` slots of 64 x 64, piston-major.
    slots: Vec<u8>,
    /// Slot index (0..STACK) of the newest frame.
    newest: usize,
    /// Per piston, a bit per output row to recompute in this push.
    dirty_rows: Vec<u64>,
    /// (frame id, generation) that `blended` and the newest slot describe.
    source: Option<(u64, u64)>,
}

impl GrayStack64 {
    pub fn new(n_pistons: usize) -> Self {
        let frame_width = Frame::width_for(n_pistons);
        GrayStack64 {
            n_pistons,
            frame_width,
            row_taps: taps(CROP_ROWS, SMALL_SIDE),
            col_taps: taps(CROP_COLS, SMALL_SIDE),
            normalized: normalized_table(),
            upper: vec![0.0; frame_width],
            lower: vec![0.0; frame_width],
            blended: vec![0.0; SMALL_SIDE * frame_width],
            slots: vec![0; n_pistons * STACK * SMALL_PIXELS],
            newest: STACK - 1,
            dirty_rows: vec![0; n_pistons],
            source: None,
        }
    }

    pub fn n_pistons(&self) -> usize {
        self.n_pistons
    }

    fn check_frame(&self, frame: &Frame) {
        assert_eq!(
            frame.width, self.frame_width,
            "GrayStack64 for {} pistons was given a frame {} px wide (expected {}): \
             build both for the same n_pistons",
            self.n_pistons, frame.width, self.frame_width
        );
    }

    /// Sets every slot of every piston other than the newest with `fill`
    /// (None: a copy of the newest).
    fn fill_older_slots(&mut self, fill: Option<u8>) {
        for piston in 0..self.n_pistons {
            let at = piston * STACK * SMALL_PIXELS;
            let piston_slots = &mut self.slots[at..at + STACK * SMALL_PIXELS];
            let src = self.newest * SMALL_PIXELS;
            for slot in (0..STACK).filter(|&s| s != self.newest) {
                let dst = slot * SMALL_PIXELS;
                match fill {
                    Some(v) => piston_slots[dst..dst + SMALL_PIXELS].fill(v),
                    None => piston_slots.copy_within(src..src + SMALL_PIXELS, dst),
                }
            }
        }
    }

    /// Fills every slot with this frame.
    pub fn reset(&mut self, frame: &Frame) {
        self.push(frame);
        self.fill_older_slots(None);
    }

    /// SuperSuit's reset (`frame_stack_v1` starts from zeros): the older
    /// slots hold zeros, the newest this frame.
    pub fn reset_zeroed(&mut self, frame: &Frame) {
        self.push(frame);
        self.fill_older_slots(Some(0));
    }

    /// Pushes a new frame, dropping the oldest.
    pub fn push(&mut self, frame: &Frame) {
        self.check_frame(frame);
        // Incremental only when `blended` holds this frame's previous paint
        // (or this very paint, pushed again).
        let follows: Option<&[Rect]> = match (self.source, &frame.changed) {
            (Some((id, generation)), Changed::Rects(rects))
                if id == frame.id && generation + 1 == frame.generation =>
            {
                Some(rects)
            }
            (Some((id, generation)), _) if id == frame.id && generation == frame.generation => {
                Some(&[])
            }
            _ => None,
        };
        self.dirty_rows.fill(0);
        match follows {
            Some(rects) => {
                for rect in rects {
                    self.update_rect(frame, rect);
                }
            }
            None => {
                let all = Rect::xywh(0, 0, frame.width as i32, frame.height as i32);
                self.update_rect(frame, &all);
            }
        }
        let previous = self.newest;
        let slot = (previous + 1) % STACK;
        for piston in 0..self.n_pistons {
            let base = piston * STACK * SMALL_PIXELS;
            self.slots.copy_within(
                base + previous * SMALL_PIXELS..base + (previous + 1) * SMALL_PIXELS,
                base + slot * SMALL_PIXELS,
            );
            self.resample_columns(piston, slot);
        }
        self.newest = slot;
        self.source = Some((frame.id, frame.generation));
    }

    /// Recomputes the vertical blend wherever `rect` (frame pixels) reaches
    /// and marks the output rows of the pistons that see it.
    fn update_rect(&mut self, frame: &Frame, rect: &Rect) {
        let width = self.frame_width as i32;
        let x0 = rect.x0.clamp(0, width) as usize;
        let x1 = rect.x1.clamp(0, width) as usize;
        let r0 = rect.y0 - PLAY_TOP;
        let r1 = rect.y1 - PLAY_TOP;
        if x0 >= x1 || r1 <= 0 || r0 >= CROP_ROWS as i32 {
            return;
        }
        let reads = |row: usize| (r0..r1).contains(&(row as i32));
        let mut rows = 0u64;
        for (oy, tap) in self.row_taps.iter().enumerate() {
            if reads(tap.index) || reads(tap.index + 1) {
                rows |= 1 << oy;
            }
        }
        if rows == 0 {
            return;
        }
        for oy in (0..SMALL_SIDE).filter(|oy| rows >> oy & 1 == 1) {
            self.blend_row(frame, oy, x0, x1);
        }
        for (piston, dirty) in self.dirty_rows.iter_mut().enumerate() {
            let c0 = piston * PISTON_STRIDE;
            if c0 < x1 && x0 < c0 + CROP_COLS {
                *dirty |= rows;
            }
        }
    }

    /// Converts the two source rows of output row `oy` to normalised grey
    /// over columns [x0, x1) and blends them vertically.
    fn blend_row(&mut self, frame: &Frame, oy: usize, x0: usize, x1: usize) {
        let width = self.frame_width;
        let tap = self.row_taps[oy];
        let row = PLAY_TOP as usize + tap.index;
        for (dst, src_row) in [(&mut self.upper, row), (&mut self.lower, row + 1)] {
            let at = src_row * width * 3;
            grey_row(
                &frame.rgb[at + x0 * 3..at + x1 * 3],
                &mut dst[x0..x1],
                &self.normalized,
            );
        }
        let out = &mut self.blended[oy * width + x0..oy * width + x1];
        for ((o, &a), &b) in out
            .iter_mut()
            .zip(&self.upper[x0..x1])
            .zip(&self.lower[x0..x1])
        {
            *o = a * tap.weight_low + b * tap.weight_high;
        }
    }

    /// Blends piston `piston`'s marked rows horizontally into `slot`.
    fn resample_columns(&mut self, piston: usize, slot: usize) {
        let width = self.frame_width;
        let x0 = piston * PISTON_STRIDE;
        let at = (piston * STACK + slot) * SMALL_PIXELS;
        let out = &mut self.slots[at..at + SMALL_PIXELS];
        let rows = self.dirty_rows[piston];
        for (oy, out_row) in out.chunks_exact_mut(SMALL_SIDE).enumerate() {
            if rows >> oy & 1 == 0 {
                continue;
            }
            let row = &self.blended[oy * width + x0..oy * width + x0 + CROP_COLS];
            for (o, tap) in out_row.iter_mut().zip(&self.col_taps) {
                let v = row[tap.index] * tap.weight_low + row[tap.index + 1] * tap.weight_high;
                *o = (v * 255.0) as u8;
            }
        }
    }

    /// Writes piston i's 4 x 64 x 64 stack, oldest first.
    pub fn write(&self, piston: usize, out: &mut [u8]) {
        assert!(
            piston < self.n_pistons,
            "piston {piston} out of range: this stack has {} pistons",
            self.n_pistons
        );
        assert_eq!(
            out.len(),
            super::STACK_BYTES,
            "pixels64 output must be STACK_BYTES long"
        );
        for (k, dst) in out.chunks_exact_mut(SMALL_PIXELS).enumerate() {
            let slot = (self.newest + 1 + k) % STACK;
            let at = (piston * STACK + slot) * SMALL_PIXELS;
            dst.copy_from_slice(&self.slots[at..at + SMALL_PIXELS]);
        }
    }

    /// The newest 64 x 64 frame of piston i.
    pub fn newest(&self, piston: usize) -> &[u8] {
        let at = (piston * STACK + self.newest) * SMALL_PIXELS;
        &self.slots[at..at + SMALL_PIXELS]
    }
}
