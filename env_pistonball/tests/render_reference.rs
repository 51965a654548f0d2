//! Comparison with dumps of the real reference (see
//! `src/render/reference_check/README.md`). These need Python-made data, so
//! they are ignored by default; they fail with a clear message when run
//! without it.

use std::path::PathBuf;

use env_pistonball::render::{Frame, FrameView, GrayStack64, STACK_BYTES};

fn data_dir(var: &str, script: &str) -> PathBuf {
    match std::env::var_os(var) {
        Some(dir) => PathBuf::from(dir),
        None => panic!(
            "set {var} to a directory made by src/render/reference_check/{script} \
             (see src/render/reference_check/README.md)"
        ),
    }
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

#[test]
#[ignore = "needs PISTONBALL_REFERENCE_FRAMES from dump_frames.py"]
fn frames_match_the_reference_outside_the_sprites() {
    let dir = data_dir("PISTONBALL_REFERENCE_FRAMES", "dump_frames.py");
    let meta = String::from_utf8(read(dir.join("meta.txt"))).expect("meta.txt is text");
    let mut frame: Option<Frame> = None;
    let mut frames = 0;
    for line in meta.lines() {
        let v: Vec<f64> = line
            .split(' ')
            .map(|s| s.parse().expect("number in meta.txt"))
            .collect();
        let t = v[0] as usize;
        let ys: Vec<f32> = v[4..].iter().map(|&y| y as f32).collect();
        let n = ys.len();
        let frame = frame.get_or_insert_with(|| Frame::new(n));
        let view = FrameView {
            n_pistons: n,
            ball_x: v[1] as f32,
            ball_y: v[2] as f32,
            ball_angle: v[3] as f32,
            piston_y: &ys,
        };
        if t == 0 {
            frame.draw_reset(&view);
        } else {
            frame.draw(&view);
        }
        let reference = read(dir.join(format!("frame_{t:04}.bin")));
        assert_eq!(reference.len(), frame.rgb.len(), "frame {t} size");
        let in_sprite_box = |x: usize, y: usize| {
            if !(40..40 + 40 * n).contains(&x) {
                return false;
            }
            let head_top = (v[4 + (x - 40) / 40] - 5.0) as usize;
            (497..520).contains(&y) || (head_top..head_top + 11).contains(&y)
        };
        for y in 0..frame.height {
            for x in 0..frame.width {
                let at = (y * frame.width + x) * 3;
                if frame.rgb[at..at + 3] != reference[at..at + 3] && !in_sprite_box(x, y) {
                    panic!(
                        "frame {t} pixel ({x}, {y}): ours {:?}, reference {:?}",
                        &frame.rgb[at..at + 3],
                        &reference[at..at + 3]
                    );
                }
            }
        }
        frames += 1;
    }
    assert!(frames > 0, "meta.txt lists no frames");
}

#[test]
#[ignore = "needs PISTONBALL_REFERENCE_STACKS from dump_supersuit.py"]
fn stacks_match_supersuit_on_reference_frames() {
    let dir = data_dir("PISTONBALL_REFERENCE_STACKS", "dump_supersuit.py");
    let header = String::from_utf8(read(dir.join("steps.txt"))).expect("steps.txt is text");
    let mut fields = header
        .split_whitespace()
        .map(|s| s.parse::<usize>().expect("number"));
    let (n, steps) = (fields.next().expect("n"), fields.next().expect("steps"));
    let mut frame = Frame::new(n);
    let mut stack = GrayStack64::new(n);
    let mut out = vec![0u8; STACK_BYTES];
    for t in 0..=steps {
        frame
            .rgb
            .copy_from_slice(&read(dir.join(format!("frame_{t:04}.bin"))));
        frame.mark_all_changed();
        if t == 0 {
            stack.reset_zeroed(&frame);
        } else {
            stack.push(&frame);
        }
        let expected = read(dir.join(format!("stack_{t:04}.bin")));
        for piston in 0..n {
            stack.write(piston, &mut out);
            let reference = &expected[piston * STACK_BYTES..(piston + 1) * STACK_BYTES];
            assert!(
                out == reference,
                "step {t} piston {piston}: stack differs from SuperSuit"
            );
        }
    }
}
