//! A timing hook for the renderer alone (no physics), for a `bench`
//! subcommand to print beside the whole-step figures.
//!
//! It replays a deterministic synthetic trajectory (pistons random-walking
//! over the 17 levels, the ball wandering inside the valid rect and leaving
//! it now and then, so a few background repaints happen as in play) and
//! reports the median per-step time of each stage.

use std::time::{Duration, Instant};

use super::{CROP_BYTES, Frame, FrameView, GrayStack64, STACK_BYTES};

/// Median per-step cost of each rendering stage, for one environment.
#[derive(Clone, Copy, Debug)]
pub struct RenderTimings {
    pub n_pistons: usize,
    pub steps: usize,
    /// `Frame::draw`.
    pub draw: Duration,
    /// `Frame::write_crop` for every piston (the `pixels` observation).
    pub crops: Duration,
    /// `GrayStack64::push` (all pistons).
    pub gray_push: Duration,
    /// `GrayStack64::write` for every piston (the `pixels64` observation).
    pub gray_write: Duration,
    /// For comparison: `Frame::draw_reset` (everything repainted) of the
    /// same state.
    pub draw_full: Duration,
    /// For comparison: `GrayStack64::push` of a frame that is not the next
    /// paint of the last one pushed (everything recomputed).
    pub gray_push_full: Duration,
}

/// A small deterministic generator (PCG-style LCG), enough for a trajectory.
struct Lcg(u64);

impl Lcg {
    fn next_unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn median(mut samples: Vec<Duration>) -> Duration {
    samples.sort_unstable();
    samples.get(samples.len() / 2).copied().unwrap_or_default()
}

/// What the renderer draws: the pistons at `piston_y` and the ball at
/// (x, y), turned by `angle`.
fn view(piston_y: &[f32], (ball_x, ball_y, ball_angle): (f32, f32, f32)) -> FrameView<'_> {
    FrameView {
        n_pistons: piston_y.len(),
        ball_x,
        ball_y,
        ball_angle,
        piston_y,
    }
}

/// Times `steps` rendering steps for `n_pistons` pistons (both at least 1).
pub fn measure(n_pistons: usize, steps: usize) -> RenderTimings {
    let steps = steps.max(1);
    let n = n_pistons.max(2);
    let mut rng = Lcg(0x5eed);
    let mut frame = Frame::new(n);
    let mut stack = GrayStack64::new(n);
    let mut crop = vec![0u8; CROP_BYTES];
    let mut small = vec![0u8; STACK_BYTES];
    let mut ys: Vec<f32> = (0..n).map(|i| 491.0 - 4.0 * (i % 8) as f32).collect();
    let width = frame.width as f32;
    let (mut bx, mut by, mut angle) = (width - 110.0, 410.0f32, 0.0f32);
    frame.draw_reset(&view(&ys, (bx, by, angle)));
    stack.reset(&frame);
    let mut full_frame = Frame::new(n);
    let mut full_stack = GrayStack64::new(n);
    let mut samples: [Vec<Duration>; 6] = Default::default();
    for _ in 0..steps {
        for y in ys.iter_mut() {
            let action = (rng.next_unit() * 3.0).floor() - 1.0;
            *y = (*y + 4.0 * action).clamp(427.0, 491.0);
        }
        // Mostly inside [80, W - 80) x [80, 457); about 1 step in 20 outside.
        bx = (bx + rng.next_unit() * 24.0 - 12.0).clamp(70.0, width - 70.0);
        by = (by + rng.next_unit() * 12.0 - 6.0).clamp(300.0, 450.0);
        angle += 0.3;
        let state = view(&ys, (bx, by, angle));
        let t0 = Instant::now();
        frame.draw(&state);
        let t1 = Instant::now();
        for piston in 0..n {
            frame.write_crop(piston, &mut crop);
        }
        let t2 = Instant::now();
        stack.push(&frame);
        let t3 = Instant::now();
        for piston in 0..n {
            stack.write(piston, &mut small);
        }
        let t4 = Instant::now();
        full_frame.draw_reset(&state);
        let t5 = Instant::now();
        full_frame.mark_all_changed();
        full_stack.push(&full_frame);
        let t6 = Instant::now();
        let stages = [t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5];
        for (s, d) in samples.iter_mut().zip(stages) {
            s.push(d);
        }
        std::hint::black_box((&crop, &small));
    }
    let [
        draw,
        crops,
        gray_push,
        gray_write,
        draw_full,
        gray_push_full,
    ] = samples.map(median);
    RenderTimings {
        n_pistons: n,
        steps,
        draw,
        crops,
        gray_push,
        gray_write,
        draw_full,
        gray_push_full,
    }
}
