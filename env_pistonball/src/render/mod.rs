//! Software renderer of the Pistonball frame (reference colours and shapes),
//! the per-piston crops, the paper's 64x64 grayscale frame stack, PNG and GIF.
//!
//! API contract (bodies in progress).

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
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Frame {
    pub fn new(n_pistons: usize) -> Self {
        let width = 80 + 40 * n_pistons;
        Frame { width, height: FRAME_HEIGHT, rgb: vec![0; width * FRAME_HEIGHT * 3] }
    }
    /// Paints the frame for a reset (the full background first).
    pub fn draw_reset(&mut self, _view: &FrameView) {
        todo!()
    }
    /// Paints the frame after a step, as the reference does.
    pub fn draw(&mut self, _view: &FrameView) {
        todo!()
    }
    /// Writes piston i's 457 x 120 x 3 crop into `out` (CROP_BYTES long).
    pub fn write_crop(&self, _piston: usize, _out: &mut [u8]) {
        todo!()
    }
}

/// The paper's preprocessing: grayscale, 64 x 64, last 4 frames, per piston.
pub struct GrayStack64 {}

impl GrayStack64 {
    pub fn new(_n_pistons: usize) -> Self {
        todo!()
    }
    /// Fills every slot of the stack with this frame (episode start).
    pub fn reset(&mut self, _frame: &Frame) {
        todo!()
    }
    /// Pushes a new frame, dropping the oldest.
    pub fn push(&mut self, _frame: &Frame) {
        todo!()
    }
    /// Writes piston i's 4 x 64 x 64 stack (oldest frame first) into `out`.
    pub fn write(&self, _piston: usize, _out: &mut [u8]) {
        todo!()
    }
}
