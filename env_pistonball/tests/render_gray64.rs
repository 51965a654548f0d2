//! The paper's preprocessing: grey, 64 x 64 bilinear, 4-frame stack.

use env_pistonball::render::palette::{BALL, PLAY_AREA, WALL_INNER, WALL_OUTER};
use env_pistonball::render::{Frame, FrameView, GrayStack64, STACK_BYTES};

const PLANE: usize = 64 * 64;

/// A frame holding a deterministic pseudo-random picture.
fn noise_frame(n: usize, seed: u64) -> Frame {
    let mut f = Frame::new(n);
    let mut s = seed;
    for b in f.rgb.iter_mut() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *b = (s >> 56) as u8;
    }
    f.mark_all_changed();
    f
}

fn uniform_frame(n: usize, color: [u8; 3]) -> Frame {
    let mut f = Frame::new(n);
    for px in f.rgb.chunks_exact_mut(3) {
        px.copy_from_slice(&color);
    }
    f.mark_all_changed();
    f
}

/// SuperSuit color_reduction "full" then tinyscaler bilinear, written out
/// directly from their definitions for one piston.
fn expected_small(frame: &Frame, piston: usize) -> Vec<u8> {
    let grey_at = |row: usize, col: usize| -> f32 {
        let at = ((40 + row) * frame.width + 40 * piston + col) * 3;
        let (r, g, b) = (
            frame.rgb[at] as f32,
            frame.rgb[at + 1] as f32,
            frame.rgb[at + 2] as f32,
        );
        let grey = (r * 0.299f32 + g * 0.587f32 + b * 0.114f32) as u8;
        grey as f32 * (1.0f64 / 255.0) as f32
    };
    let (src_h, src_w) = (457usize, 120usize);
    let ratio_y = (src_h - 1) as f32 / 64.0;
    let ratio_x = (src_w - 1) as f32 / 64.0;
    let mut out = vec![0u8; PLANE];
    for oy in 0..64 {
        let fy = (oy as f32 + 0.5) * ratio_y;
        let sy = fy as usize;
        let wy = fy - sy as f32;
        for ox in 0..64 {
            let fx = (ox as f32 + 0.5) * ratio_x;
            let sx = fx as usize;
            let wx = fx - sx as f32;
            let left = grey_at(sy, sx) * (1.0 - wy) + grey_at(sy + 1, sx) * wy;
            let right = grey_at(sy, sx + 1) * (1.0 - wy) + grey_at(sy + 1, sx + 1) * wy;
            let v = left * (1.0 - wx) + right * wx;
            out[oy * 64 + ox] = (v * 255.0) as u8;
        }
    }
    out
}

fn stack_of(stack: &GrayStack64, piston: usize) -> Vec<u8> {
    let mut out = vec![0u8; STACK_BYTES];
    stack.write(piston, &mut out);
    out
}

#[test]
fn grey_and_resize_match_the_reference_formulas() {
    for n in [2usize, 5] {
        let frame = noise_frame(n, 9 + n as u64);
        let mut stack = GrayStack64::new(n);
        stack.reset(&frame);
        for piston in 0..n {
            let expected = expected_small(&frame, piston);
            let got = stack_of(&stack, piston);
            assert_eq!(&got[3 * PLANE..], &expected[..], "n {n} piston {piston}");
        }
    }
}

#[test]
fn reference_colours_have_numpys_grey_levels() {
    // numpy 2.4.6: (np.array(c, float32) @ float32 weights).astype(uint8).
    // The reference's RGB values are written out (not taken from the
    // palette), and the palette must hold them: a palette colour changed to
    // another of the same grey level fails here.
    let cases = [
        (PLAY_AREA, [255, 255, 255], 255u8),
        (WALL_OUTER, [58, 64, 65], 62),
        (WALL_INNER, [68, 76, 77], 73),
        (BALL, [65, 159, 221], 137),
        ([0, 0, 0], [0, 0, 0], 0),
    ];
    for (palette, reference, _) in cases {
        assert_eq!(palette, reference, "palette colour");
    }
    let cases = cases.map(|(_, color, grey)| (color, grey));
    for (color, grey) in cases {
        assert_eq!(
            env_pistonball::render::gray64::gray(color),
            grey,
            "{color:?}"
        );
        let frame = uniform_frame(3, color);
        let mut stack = GrayStack64::new(3);
        stack.reset(&frame);
        let got = stack_of(&stack, 1);
        assert!(got.iter().all(|&v| v == grey), "{color:?} -> {grey}");
    }
}

#[test]
fn stack_keeps_the_last_four_oldest_first() {
    let levels = [PLAY_AREA, WALL_OUTER, WALL_INNER, BALL, [0, 0, 0]];
    let greys = [255u8, 62, 73, 137, 0];
    let frames: Vec<Frame> = levels.iter().map(|&c| uniform_frame(2, c)).collect();
    let planes = |s: &GrayStack64| -> Vec<u8> {
        stack_of(s, 0)
            .chunks_exact(PLANE)
            .map(|p| {
                assert!(p.iter().all(|&v| v == p[0]), "each plane is one frame");
                p[0]
            })
            .collect()
    };
    let mut stack = GrayStack64::new(2);
    stack.reset(&frames[0]);
    assert_eq!(planes(&stack), vec![greys[0]; 4], "reset fills every slot");
    stack.push(&frames[1]);
    assert_eq!(planes(&stack), vec![greys[0], greys[0], greys[0], greys[1]]);
    stack.push(&frames[2]);
    stack.push(&frames[3]);
    stack.push(&frames[4]);
    assert_eq!(planes(&stack), greys[1..5].to_vec());
    // SuperSuit's own reset: zeros behind the first frame.
    stack.reset_zeroed(&frames[1]);
    assert_eq!(planes(&stack), vec![0, 0, 0, greys[1]]);
}

#[test]
fn pushing_drawn_frames_matches_a_fresh_stack() {
    // Whatever work is shared or skipped between pushes, the stack must hold
    // the preprocessing of the last four frames, each from scratch.
    let n = 6;
    let mut frame = Frame::new(n);
    let mut ys: Vec<f32> = (0..n).map(|i| 491.0 - 4.0 * (i % 8) as f32).collect();
    let mut stack = GrayStack64::new(n);
    let v = FrameView {
        n_pistons: n,
        ball_x: 150.0,
        ball_y: 300.0,
        ball_angle: 0.0,
        piston_y: &ys,
    };
    frame.draw_reset(&v);
    stack.reset(&frame);
    let first: Vec<Vec<u8>> = (0..n).map(|p| expected_small(&frame, p)).collect();
    let mut history: Vec<Vec<Vec<u8>>> = vec![first.clone(), first.clone(), first.clone(), first];
    for step in 0..40 {
        for (i, y) in ys.iter_mut().enumerate() {
            *y = (*y + [(-4.0f32), 0.0, 4.0][(step + i) % 3]).clamp(427.0, 491.0);
        }
        // Wanders over the whole frame, so some steps repaint the background.
        let bx = 60.0 + (step as f32 * 37.3) % 300.0;
        let by = 70.0 + (step as f32 * 23.9) % 400.0;
        let v = FrameView {
            n_pistons: n,
            ball_x: bx,
            ball_y: by,
            ball_angle: step as f32,
            piston_y: &ys,
        };
        frame.draw(&v);
        if step % 7 == 3 {
            // The same paint pushed twice is a frame that did not change.
            stack.push(&frame);
            history.remove(0);
            history.push((0..n).map(|p| expected_small(&frame, p)).collect());
        }
        stack.push(&frame);
        history.remove(0);
        history.push((0..n).map(|p| expected_small(&frame, p)).collect());
        for piston in 0..n {
            let expected: Vec<u8> = history
                .iter()
                .flat_map(|planes| planes[piston].clone())
                .collect();
            assert!(
                stack_of(&stack, piston) == expected,
                "step {step} piston {piston}"
            );
        }
    }
}
