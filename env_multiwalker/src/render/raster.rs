//! The three primitives the scene needs, on an RGB canvas in pixel
//! coordinates (x right, y down, pixel (c, r) covering [c, c + 1) x
//! [r, r + 1)): a whole-canvas fill, a filled polygon (a pixel is inside
//! when its centre is, even-odd rule) and a one-pixel line. No
//! anti-aliasing, so a frame holds only the colours painted (which the GIF
//! palette relies on). Anything outside the canvas is clipped; a shape with
//! a non-finite point is skipped rather than painted somewhere arbitrary.

pub type Rgb = [u8; 3];

/// Borrowed RGB bytes, `height` rows of `width` pixels.
pub struct Canvas<'a> {
    pub rgb: &'a mut [u8],
    pub width: usize,
    pub height: usize,
}

/// Lines longer than this (in pixels) are not drawn: no segment of the
/// scene is a hundredth of it, so one would come from a body flung off to
/// nowhere, and walking it pixel by pixel would only waste time.
const MAX_LINE_PX: f64 = 1.0e5;

impl Canvas<'_> {
    pub fn fill(&mut self, color: Rgb) {
        for px in self.rgb.chunks_exact_mut(3) {
            px.copy_from_slice(&color);
        }
    }

    fn put(&mut self, x: i64, y: i64, color: Rgb) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let at = (y as usize * self.width + x as usize) * 3;
        self.rgb[at..at + 3].copy_from_slice(&color);
    }

    /// The first index whose pixel centre `i + 0.5` is at or after `v`,
    /// clamped to [0, limit] (before the cast, so any finite `v` is safe).
    fn first_centre_at_or_after(v: f64, limit: usize) -> usize {
        (v - 0.5).ceil().clamp(0.0, limit as f64) as usize
    }

    /// Fills the polygon through `points` (in order, closed).
    pub fn fill_polygon(&mut self, points: &[(f64, f64)], color: Rgb) {
        if points.len() < 3 || points.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return;
        }
        let (y_min, y_max) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        let first_row = Self::first_centre_at_or_after(y_min, self.height);
        let end_row = Self::first_centre_at_or_after(y_max, self.height);
        let mut crossings = Vec::with_capacity(points.len());
        for row in first_row..end_row {
            let yc = row as f64 + 0.5;
            crossings.clear();
            for (i, &(ax, ay)) in points.iter().enumerate() {
                let (bx, by) = points[(i + 1) % points.len()];
                // Half-open in y, so a vertex on the scan line counts once.
                if (ay <= yc) != (by <= yc) {
                    crossings.push(ax + (yc - ay) * (bx - ax) / (by - ay));
                }
            }
            crossings.sort_by(f64::total_cmp);
            for pair in crossings.chunks_exact(2) {
                let from = Self::first_centre_at_or_after(pair[0], self.width);
                let to = Self::first_centre_at_or_after(pair[1], self.width);
                let row_start = row * self.width * 3;
                for px in self.rgb[row_start + from * 3..row_start + to * 3].chunks_exact_mut(3) {
                    px.copy_from_slice(&color);
                }
            }
        }
    }

    /// A one-pixel line from `a` to `b`, both ends included: the pixels a
    /// Bresenham walk between the pixels holding the ends visits.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), color: Rgb) {
        let finite = [a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite());
        if !finite || (b.0 - a.0).abs().max((b.1 - a.1).abs()) > MAX_LINE_PX {
            return;
        }
        // A line is at most MAX_LINE_PX long, so an end this far out makes
        // it lie wholly off the canvas; nearer ends cast to i64 safely.
        let far = MAX_LINE_PX + (self.width + self.height) as f64;
        if [a.0, a.1, b.0, b.1].iter().any(|v| v.abs() > far) {
            return;
        }
        let (mut x, mut y) = (a.0.floor() as i64, a.1.floor() as i64);
        let (x1, y1) = (b.0.floor() as i64, b.1.floor() as i64);
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
        let mut err = dx + dy;
        loop {
            self.put(x, y, color);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// The closed outline through `points`.
    pub fn outline(&mut self, points: &[(f64, f64)], color: Rgb) {
        for (i, &a) in points.iter().enumerate() {
            self.line(a, points[(i + 1) % points.len()], color);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canvas(rgb: &mut [u8], width: usize, height: usize) -> Canvas<'_> {
        Canvas { rgb, width, height }
    }

    fn at(rgb: &[u8], width: usize, x: usize, y: usize) -> Rgb {
        let i = (y * width + x) * 3;
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    }

    const INK: Rgb = [9, 8, 7];

    #[test]
    fn a_polygon_covers_the_pixels_whose_centres_it_holds() {
        let mut rgb = vec![0; 10 * 10 * 3];
        // The square [2, 6) x [3, 5): columns 2..=5, rows 3..=4.
        canvas(&mut rgb, 10, 10)
            .fill_polygon(&[(2.0, 3.0), (6.0, 3.0), (6.0, 5.0), (2.0, 5.0)], INK);
        let painted: Vec<(usize, usize)> = (0..10)
            .flat_map(|y| (0..10).map(move |x| (x, y)))
            .filter(|&(x, y)| at(&rgb, 10, x, y) == INK)
            .collect();
        let expected: Vec<(usize, usize)> =
            (3..5).flat_map(|y| (2..6).map(move |x| (x, y))).collect();
        assert_eq!(painted, expected);
    }

    #[test]
    fn shapes_off_the_canvas_or_not_finite_paint_nothing_and_do_not_panic() {
        let mut rgb = vec![0; 4 * 4 * 3];
        let mut c = canvas(&mut rgb, 4, 4);
        c.fill_polygon(&[(-50.0, -50.0), (-40.0, -50.0), (-40.0, -40.0)], INK);
        c.fill_polygon(&[(1.0, 1.0), (f64::NAN, 2.0), (3.0, 3.0)], INK);
        c.line((-1e9, 0.0), (1e9, 0.0), INK);
        c.line((f64::INFINITY, 0.0), (1.0, 1.0), INK);
        c.line((-30.0, -30.0), (-20.0, -25.0), INK);
        assert!(rgb.iter().all(|&b| b == 0));
    }

    #[test]
    fn a_line_visits_both_ends_and_every_column_between() {
        let mut rgb = vec![0; 10 * 10 * 3];
        canvas(&mut rgb, 10, 10).line((0.5, 0.5), (8.5, 4.5), INK);
        assert_eq!(at(&rgb, 10, 0, 0), INK);
        assert_eq!(at(&rgb, 10, 8, 4), INK);
        for x in 0..=8 {
            let rows = (0..10).filter(|&y| at(&rgb, 10, x, y) == INK).count();
            assert_eq!(rows, 1, "column {x}");
        }
    }
}
