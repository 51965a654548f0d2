//! The paint order of the reference's `render`: sky, clouds, the ground
//! under the terrain, the lidar, the terrain line, the bodies (filled, then
//! outlined) and the start flag.

use super::Lidar;
use super::palette::{self, body_colors};
use super::raster::Canvas;
use super::view::View;
use crate::consts::{N_LIDAR, SCALE, TERRAIN_HEIGHT, TERRAIN_STEP};
use crate::terrain;

/// The ray the reference draws for every walker at this frame, if any.
///
/// Its `lidar_render` counter starts at 0 at the reset and steps (mod 100)
/// at each render; rays 0..=9 and then 9..=0 are drawn at counts 0..20,
/// none at 20..100. Counted as if `render()` ran after the reset and after
/// every step, so a frame after `frames` steps is render `frames + 1`.
pub fn sweep_ray(frames: u32) -> Option<usize> {
    let count = (frames as usize + 1) % 100;
    match count {
        c if c < N_LIDAR => Some(c),
        c if c < 2 * N_LIDAR => Some(2 * N_LIDAR - 1 - c),
        _ => None,
    }
}

/// Paints `view` over the whole canvas.
pub fn paint(canvas: &mut Canvas<'_>, view: &View<'_>, lidar: Lidar) {
    let width = canvas.width as f64;
    let on_screen = |x0: f64, x1: f64| x1 >= 0.0 && x0 <= width;

    canvas.fill(palette::SKY);
    for cloud in view.clouds {
        let points: Vec<(f64, f64)> = cloud.iter().map(|&p| view.cloud_to_screen(p)).collect();
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
        if on_screen(lo, hi) {
            canvas.fill_polygon(&points, palette::CLOUD);
        }
    }

    // Segment i of the terrain line, from point i to point i + 1, on screen.
    let segments = || {
        view.terrain_y.windows(2).enumerate().filter_map(|(i, ys)| {
            let a = view.to_screen((terrain::x(i), ys[0]));
            let b = view.to_screen((terrain::x(i + 1), ys[1]));
            on_screen(a.0, b.0).then_some((i, a, b))
        })
    };
    let ground = view.to_screen((0.0, 0.0)).1;
    for (_, a, b) in segments() {
        canvas.fill_polygon(&[a, b, (b.0, ground), (a.0, ground)], palette::GROUND);
    }

    let rays = match lidar {
        Lidar::Sweep => sweep_ray(view.frames).map_or(0..0, |k| k..k + 1),
        Lidar::All => 0..N_LIDAR,
        Lidar::Off => 0..0,
    };
    for scan in view.scans {
        for k in rays.clone() {
            let from = view.to_screen(scan.origin);
            canvas.line(from, view.to_screen(scan.end(k)), palette::LIDAR);
        }
    }

    for (i, a, b) in segments() {
        canvas.line(a, b, palette::TERRAIN_EDGE[i % 2]);
    }

    for body in &view.bodies {
        let points: Vec<(f64, f64)> = body.outline.iter().map(|&p| view.to_screen(p)).collect();
        let (fill, outline) = body_colors(body.part);
        canvas.fill_polygon(&points, fill);
        canvas.outline(&points, outline);
    }

    paint_flag(canvas, view);
}

/// The start flag: a pole 50 px (reference pixels, 1/30 m) high at three
/// terrain steps, its pennant a triangle at the pole's top.
fn paint_flag(canvas: &mut Canvas<'_>, view: &View<'_>) {
    let x = 3.0 * TERRAIN_STEP;
    let bottom = TERRAIN_HEIGHT;
    let top = bottom + 50.0 / SCALE;
    canvas.line(
        view.to_screen((x, bottom)),
        view.to_screen((x, top)),
        palette::FLAG_LINE,
    );
    let pennant = [
        (x, top),
        (x, top - 10.0 / SCALE),
        (x + 25.0 / SCALE, top - 5.0 / SCALE),
    ]
    .map(|p| view.to_screen(p));
    canvas.fill_polygon(&pennant, palette::FLAG);
    canvas.outline(&pennant, palette::FLAG_LINE);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_goes_out_and_back_then_rests() {
        let seen: Vec<Option<usize>> = (0..22).map(sweep_ray).collect();
        let mut expected: Vec<Option<usize>> = (1..10).map(Some).collect();
        expected.extend((0..10).rev().map(Some));
        expected.extend([None, None, None]);
        assert_eq!(seen, expected);
        assert_eq!(sweep_ray(98), None);
        assert_eq!(sweep_ray(99), Some(0), "the counter wraps at 100");
    }
}
