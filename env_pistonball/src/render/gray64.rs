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
//!   moves the stack axis first: 4 x 64 x 64).
//!
//! Only the 128 source rows and the columns that bilinear sampling reads are
//! converted to grey, and the vertical blend of a frame row is shared by all
//! pistons (their crops overlap by 80 columns and use the same row weights).

use super::scene::PLAY_TOP;
use super::{CROP_COLS, CROP_ROWS, Frame, SMALL_SIDE, STACK};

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

/// Per piston, the last 4 preprocessed frames.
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

    /// Fills every slot with this frame.
    pub fn reset(&mut self, frame: &Frame) {
        self.push(frame);
        for piston in 0..self.n_pistons {
            let at = piston * STACK * SMALL_PIXELS;
            let piston_slots = &mut self.slots[at..at + STACK * SMALL_PIXELS];
            let src = self.newest * SMALL_PIXELS;
            for slot in 0..STACK {
                if slot != self.newest {
                    piston_slots.copy_within(src..src + SMALL_PIXELS, slot * SMALL_PIXELS);
                }
            }
        }
    }

    /// SuperSuit's reset: the older slots hold zeros, the newest this frame.
    pub fn reset_zeroed(&mut self, frame: &Frame) {
        self.slots.fill(0);
        self.push(frame);
    }

    /// Pushes a new frame, dropping the oldest.
    pub fn push(&mut self, frame: &Frame) {
        self.check_frame(frame);
        self.blend_rows(frame);
        let slot = (self.newest + 1) % STACK;
        for piston in 0..self.n_pistons {
            self.resample_columns(piston, slot);
        }
        self.newest = slot;
    }

    /// Converts the source rows each output row reads to normalised grey and
    /// blends them vertically, for the whole frame width.
    fn blend_rows(&mut self, frame: &Frame) {
        let width = self.frame_width;
        for (oy, tap) in self.row_taps.iter().enumerate() {
            let row = PLAY_TOP as usize + tap.index;
            for (dst, src_row) in [(&mut self.upper, row), (&mut self.lower, row + 1)] {
                let rgb = &frame.rgb[src_row * width * 3..(src_row + 1) * width * 3];
                for (value, px) in dst.iter_mut().zip(rgb.chunks_exact(3)) {
                    *value = self.normalized[gray([px[0], px[1], px[2]]) as usize];
                }
            }
            let out = &mut self.blended[oy * width..(oy + 1) * width];
            for ((o, &a), &b) in out.iter_mut().zip(&self.upper).zip(&self.lower) {
                *o = a * tap.weight_low + b * tap.weight_high;
            }
        }
    }

    /// Blends piston `piston`'s columns horizontally into `slot`.
    fn resample_columns(&mut self, piston: usize, slot: usize) {
        let width = self.frame_width;
        let x0 = piston * super::PISTON_STRIDE;
        let at = (piston * STACK + slot) * SMALL_PIXELS;
        let out = &mut self.slots[at..at + SMALL_PIXELS];
        for (oy, out_row) in out.chunks_exact_mut(SMALL_SIDE).enumerate() {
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
