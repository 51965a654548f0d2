//! The RGB frame: paint rules, shapes, crops.

use env_pistonball::render::palette::{BALL, BALL_LINE, PLAY_AREA, WALL_INNER, WALL_OUTER};
use env_pistonball::render::{CROP_BYTES, CROP_COLS, CROP_ROWS, Frame, FrameView};

const N: usize = 20;

fn view(ball: (f32, f32), angle: f32, pistons: &[f32]) -> FrameView<'_> {
    FrameView {
        n_pistons: pistons.len(),
        ball_x: ball.0,
        ball_y: ball.1,
        ball_angle: angle,
        piston_y: pistons,
    }
}

fn pistons(n: usize, seed: u32) -> Vec<f32> {
    (0..n)
        .map(|i| 491.0 - 4.0 * ((i as u32 * 7 + seed * 13) % 17) as f32)
        .collect()
}

fn crop_by_slicing(frame: &Frame, i: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for row in 40..497 {
        let at = (row * frame.width + 40 * i) * 3;
        out.extend_from_slice(&frame.rgb[at..at + 120 * 3]);
    }
    out
}

#[test]
fn frame_size_follows_piston_count() {
    for (n, w) in [(20, 880), (15, 680), (2, 160)] {
        let f = Frame::new(n);
        assert_eq!((f.width, f.height, f.rgb.len()), (w, 560, w * 560 * 3));
    }
}

#[test]
fn crop_of_each_piston_is_the_frame_slice() {
    let ys = pistons(N, 1);
    let mut f = Frame::new(N);
    f.draw_reset(&view((437.6, 350.2), 0.7, &ys));
    let mut crop = vec![0; CROP_BYTES];
    for i in 0..N {
        crop.fill(7);
        f.write_crop(i, &mut crop);
        assert_eq!(crop, crop_by_slicing(&f, i), "piston {i}");
    }
    assert_eq!(CROP_BYTES, CROP_ROWS * CROP_COLS * 3);
}

#[test]
fn ball_is_visible_in_the_crop_of_the_piston_under_it() {
    let ys = pistons(N, 2);
    let k = 9; // piston 9, centre x = 60 + 40 * 9 = 420
    let (bx, by) = (420.0, 300.0);
    let mut f = Frame::new(N);
    f.draw_reset(&view((bx, by), std::f32::consts::FRAC_PI_2, &ys));
    let mut crop = vec![0; CROP_BYTES];
    f.write_crop(k, &mut crop);
    let at = |row: usize, col: usize| {
        let i = (row * CROP_COLS + col) * 3;
        [crop[i], crop[i + 1], crop[i + 2]]
    };
    // Frame row 300 is crop row 260; frame column 420 is crop column 60.
    assert_eq!(at(260, 60 - 20), BALL);
    assert_eq!(at(260, 60 + 20), BALL);
    // The disc spans 2r = 80 px: columns [bx - 40, bx + 39] of its middle row.
    assert_eq!(at(260, 20), BALL);
    assert_eq!(at(260, 19), PLAY_AREA);
    assert_eq!(at(260, 99), BALL);
    assert_eq!(at(260, 100), PLAY_AREA);
    // Rows [by - 40, by + 39] on the centre column (the line points down).
    assert_eq!(at(260 - 40, 60), BALL);
    assert_eq!(at(260 - 41, 60), PLAY_AREA);
    // Two pistons away the ball is out of sight on that row.
    let mut far = vec![0; CROP_BYTES];
    f.write_crop(k + 3, &mut far);
    let row = &far[260 * CROP_COLS * 3..261 * CROP_COLS * 3];
    assert!(
        row.chunks_exact(3).all(|p| p == PLAY_AREA),
        "no ball in piston {}'s crop",
        k + 3
    );
}

#[test]
fn rotation_line_points_along_the_angle() {
    let ys = pistons(N, 3);
    let (bx, by) = (500usize, 250usize);
    let cases = [
        (0.0f32, (bx + 20, by), (bx - 20, by)),
        (std::f32::consts::FRAC_PI_2, (bx, by + 20), (bx, by - 20)), // y points down
        (std::f32::consts::PI, (bx - 20, by), (bx + 20, by)),
        (-std::f32::consts::FRAC_PI_2, (bx, by - 20), (bx, by + 20)),
    ];
    for (angle, on, off) in cases {
        let mut f = Frame::new(N);
        f.draw_reset(&view((bx as f32 + 0.7, by as f32 + 0.2), angle, &ys));
        assert_eq!(
            f.pixel(on.0, on.1),
            BALL_LINE,
            "angle {angle}: line at {on:?}"
        );
        assert_eq!(
            f.pixel(off.0, off.1),
            BALL,
            "angle {angle}: no line at {off:?}"
        );
        // 3 px thick, across the line: for a horizontal line rows by-1..=by+1.
        if angle == 0.0 {
            assert_eq!(f.pixel(bx + 20, by - 1), BALL_LINE);
            assert_eq!(f.pixel(bx + 20, by + 1), BALL_LINE);
            assert_eq!(f.pixel(bx + 20, by + 2), BALL);
            // It ends 39 px from the centre.
            assert_eq!(f.pixel(bx + 39, by), BALL_LINE);
        }
    }
}

/// Off the axes too: the line runs from the centre toward the truncated end
/// point centre + 39 (cos a, sin a) (y down), 3 px thick, and nowhere else.
/// Catches swapped or sign-flipped cos/sin and a wrong line walk, which the
/// axis-aligned cases above cannot tell apart for some angles.
#[test]
fn rotation_line_follows_non_axis_angles() {
    let ys = pistons(N, 3);
    let (cx, cy) = (500i32, 250i32);
    for angle in [0.5f32, std::f32::consts::FRAC_PI_4, 2.2, -0.9, -2.6, 3.9] {
        let mut f = Frame::new(N);
        f.draw_reset(&view((cx as f32 + 0.7, cy as f32 + 0.2), angle, &ys));
        let a = angle as f64;
        let end = (
            (cx as f64 + 39.0 * a.cos()).trunc(),
            (cy as f64 + 39.0 * a.sin()).trunc(),
        );
        // A point `along` of the way from the centre to the end, moved
        // `side` px across the line.
        let at = |along: f64, side: f64| {
            let (dx, dy) = (end.0 - cx as f64, end.1 - cy as f64);
            let len = dx.hypot(dy);
            let x = cx as f64 + along * dx - side * dy / len;
            let y = cy as f64 + along * dy + side * dx / len;
            (x.round() as usize, y.round() as usize)
        };
        for along in [0.25, 0.5, 0.75, 0.95] {
            let (x, y) = at(along, 0.0);
            assert_eq!(
                f.pixel(x, y),
                BALL_LINE,
                "angle {angle}: on the line at {along}"
            );
            for side in [-4.0, 4.0] {
                let (x, y) = at(along, side);
                assert_eq!(
                    f.pixel(x, y),
                    BALL,
                    "angle {angle}: {side} px beside the line at {along}"
                );
            }
            let (x, y) = at(-along, 0.0);
            assert_eq!(f.pixel(x, y), BALL, "angle {angle}: behind the centre");
        }
        // Nowhere else near the ball: about 3 px per step along the longer
        // axis (the walls share the colour but lie outside this box).
        let major = (end.0 - cx as f64).abs().max((end.1 - cy as f64).abs()) as usize;
        let line_pixels = (cy - 42..=cy + 42)
            .flat_map(|y| (cx - 42..=cx + 42).map(move |x| (x as usize, y as usize)))
            .filter(|&(x, y)| f.pixel(x, y) == BALL_LINE)
            .count();
        assert!(
            (2 * major..=4 * (major + 2)).contains(&line_pixels),
            "angle {angle}: {line_pixels} line pixels for a line of {major} steps"
        );
    }
}

/// The frame's colours are the reference's RGB values, written out here
/// rather than taken from the palette: a colour change that keeps the grey
/// level (and so passes the 64 x 64 tests) fails this.
#[test]
fn colours_are_the_references_rgb_values() {
    let ys = pistons(N, 4);
    let mut f = Frame::new(N);
    f.draw_reset(&view((500.7, 250.2), 0.0, &ys));
    // pistonball.py: outer walls (58, 64, 65), inner walls (68, 76, 77),
    // the play area white, the ball and the shafts (65, 159, 221), the
    // ball's line (58, 64, 65).
    assert_eq!(f.pixel(5, 5), [58, 64, 65], "outer wall");
    assert_eq!(f.pixel(25, 25), [68, 76, 77], "inner wall");
    assert_eq!(f.pixel(200, 100), [255, 255, 255], "play area");
    assert_eq!(f.pixel(500, 230), [65, 159, 221], "ball");
    assert_eq!(f.pixel(520, 250), [58, 64, 65], "ball line");
    let shaft_x = 40 + 40 * 5 + 6 + 9;
    let shaft_y = ys[5] as usize + 20;
    assert_eq!(f.pixel(shaft_x, shaft_y), [65, 159, 221], "shaft");
    // And the palette names the same values.
    assert_eq!(
        (BALL, WALL_OUTER, WALL_INNER, PLAY_AREA),
        ([65, 159, 221], [58, 64, 65], [68, 76, 77], [255, 255, 255])
    );
}

#[test]
fn background_is_repainted_only_when_the_ball_nears_the_border() {
    let ys = pistons(N, 4);
    let mut f = Frame::new(N);
    f.draw_reset(&view((400.0, 300.0), 0.0, &ys));
    assert_eq!(f.pixel(10, 10), WALL_OUTER);
    assert_eq!(f.pixel(25, 25), WALL_INNER);
    assert_eq!(f.pixel(45, 45), PLAY_AREA);
    let scribble = |f: &mut Frame| {
        let at = (5 * f.width + 5) * 3;
        f.rgb[at..at + 3].copy_from_slice(&[255, 0, 0]);
        f.mark_all_changed();
    };
    scribble(&mut f);
    // Inside x in [80, W - 80), y in [80, 457): no background repaint.
    for ball in [(80.0, 80.0), (799.9, 456.9), (400.0, 200.0)] {
        f.draw(&view(ball, 0.0, &ys));
        assert_eq!(
            f.pixel(5, 5),
            [255, 0, 0],
            "ball at {ball:?} must not repaint"
        );
    }
    // Outside: repainted.
    for ball in [(79.9, 300.0), (800.0, 300.0), (400.0, 79.9), (400.0, 457.0)] {
        scribble(&mut f);
        f.draw(&view(ball, 0.0, &ys));
        assert_eq!(f.pixel(5, 5), WALL_OUTER, "ball at {ball:?} must repaint");
    }
}

#[test]
fn ball_pixels_outside_the_play_area_stay_until_the_next_repaint() {
    // The reference's artefact: the ball drawn over the left wall while it
    // was near the border stays there once the ball is back inside.
    let ys = pistons(N, 5);
    let mut f = Frame::new(N);
    f.draw_reset(&view((70.0, 300.0), 0.0, &ys));
    assert_eq!(f.pixel(35, 300), BALL);
    f.draw(&view((300.0, 300.0), 0.0, &ys));
    assert_eq!(f.pixel(35, 300), BALL);
    assert_eq!(f.pixel(45, 300), PLAY_AREA);
}

#[test]
fn pistons_have_heads_and_shafts_at_their_heights() {
    let ys: Vec<f32> = (0..N).map(|i| 491.0 - 4.0 * (i % 17) as f32).collect();
    let mut f = Frame::new(N);
    f.draw_reset(&view((400.0, 150.0), 0.0, &ys));
    let head = env_pistonball::render::palette::PISTON_HEAD;
    for (i, &y) in ys.iter().enumerate() {
        let (x, y) = (45 + 40 * i, y as usize);
        // Head: 40 x 11 at (x - 5, y - 5); its middle row is full width.
        assert_eq!(f.pixel(x - 5, y), head, "piston {i} head left end");
        assert_eq!(f.pixel(x + 34, y), head, "piston {i} head right end");
        assert_eq!(f.pixel(x + 15, y - 5), head, "piston {i} head top");
        assert_eq!(f.pixel(x + 15, y - 6), PLAY_AREA, "piston {i} above head");
        // Shaft: 18 wide from x + 6, from y + 6 down to 515.
        assert_eq!(f.pixel(x + 6, y + 6), BALL, "piston {i} shaft top-left");
        assert_eq!(f.pixel(x + 23, 514), BALL, "piston {i} shaft bottom-right");
        assert_ne!(f.pixel(x + 24, y + 8), BALL, "piston {i} shaft is 18 wide");
        assert_ne!(f.pixel(x + 10, 515), BALL, "piston {i} shaft ends at 515");
    }
}

/// A cheap deterministic generator for the trajectories below.
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn incremental_draw_equals_a_full_repaint() {
    // While the ball stays in the valid rect, a step's paint must equal
    // painting the same state from scratch.
    let mut rng = Lcg(42);
    let mut f = Frame::new(N);
    let mut ys = pistons(N, 6);
    let (mut bx, mut by, mut angle) = (600.0f32, 400.0f32, 0.0f32);
    f.draw_reset(&view((bx, by), angle, &ys));
    for step in 0..60 {
        for y in ys.iter_mut() {
            *y = (*y + (rng.unit() * 3.0).floor() * 4.0 - 4.0).clamp(427.0, 491.0);
        }
        bx = (bx + rng.unit() * 60.0 - 30.0).clamp(80.0, 799.0);
        by = (by + rng.unit() * 40.0 - 20.0).clamp(80.0, 456.0);
        angle += rng.unit() * 2.0 - 1.0;
        let v = view((bx, by), angle, &ys);
        f.draw(&v);
        let mut fresh = Frame::new(N);
        fresh.draw_reset(&v);
        assert!(
            f.rgb == fresh.rgb,
            "step {step}: incremental paint differs from a full paint"
        );
    }
}

#[test]
fn fractional_piston_heights_are_truncated() {
    let mut ys = pistons(N, 7);
    ys[3] = 450.75;
    let mut f = Frame::new(N);
    f.draw_reset(&view((400.0, 150.0), 0.0, &ys));
    let x = 45 + 40 * 3;
    // Head top at trunc(450.75 - 5) = 445, shaft top at trunc(456.75) = 456,
    // shaft height trunc(509 - 450.75) = 58, so it ends at row 513.
    assert_eq!(
        f.pixel(x + 15, 445),
        env_pistonball::render::palette::PISTON_HEAD
    );
    assert_eq!(f.pixel(x + 15, 444), PLAY_AREA);
    assert_eq!(f.pixel(x + 10, 456), BALL);
    assert_eq!(f.pixel(x + 10, 513), BALL);
    assert_ne!(f.pixel(x + 10, 514), BALL);
}
