//! The rendered frame: what the reference's scene puts where (sky, ground,
//! bodies, lidar, viewport), its clouds and scroll against the real
//! multiwalker_v9's, and determinism.

use env_multiwalker::config::Config;
use env_multiwalker::consts::{N_LIDAR, OBS_DIM, TERRAIN_STEP};
use env_multiwalker::render::palette::{GROUND, HULL_FILL, LEG_FILL, LIDAR, PACKAGE_FILL, SKY};
use env_multiwalker::render::{Frame, HEIGHT, Lidar, Part, Rgb, View, WIDTH, frame_of};
use env_multiwalker::{Game, terrain};

fn reset_game(seed: u64) -> Game {
    let config = Config::default();
    let mut game = Game::new(&config, seed);
    let mut obs = vec![0.0; config.n_walkers * OBS_DIM];
    game.reset_with_seed(seed, &mut obs);
    game
}

fn step_zero(game: &mut Game, steps: u32) {
    let n = game.n_walkers();
    let (mut obs, mut rewards) = (vec![0.0; n * OBS_DIM], vec![0.0; n]);
    for _ in 0..steps {
        let status = game
            .step(&vec![0.0; n * 4], &mut obs, &mut rewards)
            .expect("valid action");
        assert!(!status.ended(), "the zero policy stands for these steps");
    }
}

/// The pixel holding a world point.
fn pixel_at(frame: &Frame, view: &View<'_>, p: (f64, f64)) -> Option<Rgb> {
    let (x, y) = view.to_screen(p);
    if x < 0.0 || y < 0.0 {
        return None;
    }
    frame.pixel(x as usize, y as usize)
}

fn count(frame: &Frame, color: Rgb) -> usize {
    frame
        .rgb
        .chunks_exact(3)
        .filter(|px| px[..] == color[..])
        .count()
}

fn centre(outline: &[(f64, f64)]) -> (f64, f64) {
    let n = outline.len() as f64;
    let (sx, sy) = outline
        .iter()
        .fold((0.0, 0.0), |(sx, sy), p| (sx + p.0, sy + p.1));
    (sx / n, sy / n)
}

#[test]
fn clouds_and_scroll_are_the_references() {
    // The real multiwalker_v9 after reset(seed=7) with the defaults:
    // cloud_poly[0] and [9], and self.scroll (scripts' venv, printed with repr).
    let first = [
        (62.247872762253266, 14.576485304385066),
        (69.27531025553381, 12.18802189181784),
        (67.13623731305313, 8.543117928227556),
        (57.573020598353914, 9.069881863205943),
        (56.65218467149252, 12.617566597942032),
    ];
    let last = [
        (85.22485746992858, 13.048291351482675),
        (93.19582371757411, 12.16894130312726),
        (89.15499760639358, 9.12860729858365),
        (82.55544052751881, 8.985548648089416),
        (79.59245824310611, 10.94126707921299),
    ];
    let game = reset_game(7);
    let view = game.view();
    assert_eq!(view.clouds.len(), 10, "one cloud per 20 terrain points");
    for (got, want) in [(&view.clouds[0], &first), (&view.clouds[9], &last)] {
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                "{g:?} vs {w:?}"
            );
        }
    }
    assert!(
        (view.scroll - -4.000000158945721).abs() < 1e-5,
        "scroll {}",
        view.scroll
    );
    // 30 / package_scale / 0.75 with package_scale = 3 / 1.75.
    assert!((view.scale - 70.0 / 3.0).abs() < 1e-12, "{}", view.scale);
}

#[test]
fn the_viewport_scrolls_with_the_team() {
    let mut game = reset_game(0);
    let before = game.view().scroll;
    // The reference's formula on the hulls, at every step.
    for _ in 0..5 {
        step_zero(&mut game, 1);
        let xs: Vec<f64> = (0..3)
            .map(|i| game.hull_position(i).expect("present").0)
            .collect();
        let expected =
            xs.iter().sum::<f64>() / 3.0 - 600.0 / 30.0 / 5.0 - 2.0 * 10.0 * TERRAIN_STEP;
        assert!((game.view().scroll - expected).abs() < 1e-9);
    }
    assert!((before - -4.0).abs() < 1e-3, "{before}");
}

#[test]
fn each_part_of_the_scene_has_its_colour_where_it_is() {
    let mut game = reset_game(0);
    step_zero(&mut game, 10);
    let view = game.view();
    let frame = {
        let mut f = Frame::new();
        f.draw(&view, Lidar::All);
        f
    };
    assert_eq!((frame.width, frame.height), (WIDTH, HEIGHT));

    // Nothing reaches the top rows: the clouds' tops are below 14.7 m.
    for y in 0..10 {
        for x in 0..WIDTH {
            assert_eq!(frame.pixel(x, y), Some(SKY), "({x}, {y})");
        }
    }

    // Each body's colour at its centre (hulls and lower legs are drawn over
    // the package and the upper legs, but never over each other's centres).
    let mut seen = [0; 3];
    for body in &view.bodies {
        let c = centre(&body.outline);
        let want = match body.part {
            Part::Package => PACKAGE_FILL,
            Part::Hull => HULL_FILL,
            Part::Leg { side } => LEG_FILL[side],
        };
        let got = pixel_at(&frame, &view, c);
        if body.part == Part::Package {
            // The package's centre lies between hulls, over nothing else.
            assert_eq!(got, Some(want), "package centre {c:?}");
            seen[0] += 1;
        } else if body.part == Part::Hull {
            assert_eq!(got, Some(want), "hull centre {c:?}");
            seen[1] += 1;
        } else {
            seen[2] += 1;
        }
    }
    assert_eq!(seen, [1, 3, 12]);
    // A walker's last leg (side 1's lower leg, just before its hull in the
    // draw order) is drawn over its other legs: its colour at its centre.
    // Side 0's legs, drawn first, show where side 1's do not cover them.
    for pair in view.bodies.windows(2) {
        if pair[1].part == Part::Hull {
            assert_eq!(pair[0].part, Part::Leg { side: 1 });
            let c = centre(&pair[0].outline);
            assert_eq!(pixel_at(&frame, &view, c), Some(LEG_FILL[1]), "leg {c:?}");
        }
    }
    assert!(count(&frame, LEG_FILL[0]) > 0);

    // Ground under the terrain line, sky left of the terrain's start (x < 0).
    for x in (0..WIDTH).step_by(7) {
        let world_x = view.scroll + (x as f64 + 0.5) / view.scale;
        let bottom = frame.pixel(x, HEIGHT - 1);
        if world_x < -0.05 {
            assert_eq!(bottom, Some(SKY), "column {x} (x = {world_x:.2} m)");
            continue;
        }
        if world_x < 0.05 {
            continue;
        }
        let line = view
            .to_screen((world_x, terrain::height_at(view.terrain_y, world_x)))
            .1;
        for y in (line as usize + 3)..HEIGHT {
            assert_eq!(
                frame.pixel(x, y),
                Some(GROUND),
                "({x}, {y}), line at {line:.1}"
            );
        }
    }

    // Walker 0's flattest ray (k = 9) is red between 30% and 60% of its
    // length, where it is clear of the walkers' bodies.
    let scan = &view.scans[0];
    let (from, to) = (scan.origin, scan.end(N_LIDAR - 1));
    for i in 0..=10 {
        let t = 0.3 + 0.03 * f64::from(i);
        let p = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
        let (sx, sy) = view.to_screen(p);
        let near = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
            .any(|(dx, dy)| {
                frame.pixel((sx as i64 + dx) as usize, (sy as i64 + dy) as usize) == Some(LIDAR)
            });
        assert!(near, "no lidar pixel near {p:?} (t = {t:.2})");
    }
}

#[test]
fn the_lidar_sweeps_as_the_references_and_can_be_shown_whole_or_hidden() {
    let game = reset_game(0);
    let mut view = game.view();
    let red = |view: &View<'_>, lidar: Lidar| {
        let mut f = Frame::new();
        f.draw(view, lidar);
        count(&f, LIDAR)
    };
    assert_eq!(red(&view, Lidar::Off), 0);
    // Frame 8 is render 9: ray 9, the flattest, clear of the walker's legs
    // (at frame 0 the sweep's ray 1 points down through them).
    view.frames = 8;
    let one_ray = red(&view, Lidar::Sweep);
    let all = red(&view, Lidar::All);
    assert!(
        one_ray > 0 && all > 5 * one_ray,
        "sweep {one_ray}, all {all}"
    );
    // Frames 19..99 (counts 20..100) draw no ray at all.
    view.frames = 50;
    assert_eq!(red(&view, Lidar::Sweep), 0);
    assert_eq!(red(&view, Lidar::All), all);
}

#[test]
fn the_same_seed_and_steps_give_the_same_bytes_and_another_seed_does_not() {
    let draw = |seed: u64| {
        let mut game = reset_game(seed);
        step_zero(&mut game, 20);
        frame_of(&game, Lidar::All)
    };
    // assert! rather than assert_eq!: a failure would print 720 kB of pixels.
    let a = draw(3);
    assert!(a == draw(3), "seed 3 drew two different frames");
    assert!(a.rgb != draw(4).rgb, "seeds 3 and 4 drew the same frame");
}
