//! Pixel primitives on a row-major RGB u8 canvas that reproduce pygame's
//! rasterisation (pygame 2 `draw.c`): no anti-aliasing, integer coordinates,
//! everything clipped to the canvas.

/// An RGB colour.
pub type Rgb = [u8; 3];

/// A half-open pixel rectangle `[x0, x1) x [y0, y1)`; may lie partly or
/// wholly outside the canvas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    /// The rectangle at (x, y) of size w x h, as `pygame.Rect(x, y, w, h)`.
    pub const fn xywh(x: i32, y: i32, w: i32, h: i32) -> Rect {
        Rect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// The overlap of two rectangles (possibly empty).
    pub fn intersect(&self, other: &Rect) -> Rect {
        Rect {
            x0: self.x0.max(other.x0),
            y0: self.y0.max(other.y0),
            x1: self.x1.min(other.x1),
            y1: self.y1.min(other.y1),
        }
    }

    /// The smallest rectangle holding both (an empty side is ignored).
    pub fn union(&self, other: &Rect) -> Rect {
        if self.is_empty() {
            return *other;
        }
        if other.is_empty() {
            return *self;
        }
        Rect {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }
}

/// A mutable view of an RGB frame buffer.
pub struct Canvas<'a> {
    pub rgb: &'a mut [u8],
    pub width: usize,
    pub height: usize,
}

impl Canvas<'_> {
    fn bounds(&self) -> Rect {
        Rect::xywh(0, 0, self.width as i32, self.height as i32)
    }

    /// Fills the part of `rect` that lies on the canvas (`pygame.draw.rect`
    /// with width 0).
    pub fn fill_rect(&mut self, rect: Rect, color: Rgb) {
        let r = rect.intersect(&self.bounds());
        if r.is_empty() {
            return;
        }
        let (x0, x1) = (r.x0 as usize * 3, r.x1 as usize * 3);
        let pitch = self.width * 3;
        let first = r.y0 as usize * pitch;
        self.fill_span(r.x0 as usize, r.x1 as usize, r.y0 as usize, color);
        // The other rows are copies of the first one.
        for y in r.y0 as usize + 1..r.y1 as usize {
            self.rgb.copy_within(first + x0..first + x1, y * pitch + x0);
        }
    }

    /// Fills pixels [x0, x1) of row y; the caller has clipped.
    fn fill_span(&mut self, x0: usize, x1: usize, y: usize, color: Rgb) {
        let row = y * self.width * 3;
        let span = &mut self.rgb[row + x0 * 3..row + x1 * 3];
        if color[0] == color[1] && color[1] == color[2] {
            // Grey levels (white above all) fill as a plain memset.
            span.fill(color[0]);
        } else if span.len() <= 48 {
            for px in span.chunks_exact_mut(3) {
                px.copy_from_slice(&color);
            }
        } else {
            // Long spans: one pixel, then copies doubling the filled part.
            span[..3].copy_from_slice(&color);
            let mut filled = 3;
            while filled < span.len() {
                let n = filled.min(span.len() - filled);
                span.copy_within(..n, filled);
                filled += n;
            }
        }
    }

    /// pygame's `drawhorzlineclip`: the inclusive span [x1, x2] of row y.
    fn hline_inclusive(&mut self, x1: i32, x2: i32, y: i32, color: Rgb) {
        if y < 0 || y >= self.height as i32 {
            return;
        }
        let (lo, hi) = if x2 < x1 { (x2, x1) } else { (x1, x2) };
        let lo = lo.max(0);
        let hi = hi.min(self.width as i32 - 1);
        if lo > hi {
            return;
        }
        self.fill_span(lo as usize, hi as usize + 1, y as usize, color);
    }

    fn set_pixel(&mut self, x: i32, y: i32, color: Rgb) {
        if x < 0 || y < 0 || x >= self.width as i32 || y >= self.height as i32 {
            return;
        }
        let at = (y as usize * self.width + x as usize) * 3;
        self.rgb[at..at + 3].copy_from_slice(&color);
    }

    /// `pygame.draw.circle(surface, color, (x0, y0), radius)` (filled): the
    /// midpoint algorithm of pygame's `draw_circle_filled`. It covers
    /// x in [x0 - r, x0 + r - 1] and y in [y0 - r, y0 + r - 1], so the disc is
    /// 2r pixels across, centred on (x0 - 0.5, y0 - 0.5). Returns that box.
    pub fn fill_circle(&mut self, x0: i32, y0: i32, radius: i32, color: Rgb) -> Rect {
        let mut f = 1 - radius;
        let mut dd_f_x = 0;
        let mut dd_f_y = -2 * radius;
        let mut x = 0;
        let mut y = radius;
        while x < y {
            if f >= 0 {
                y -= 1;
                dd_f_y += 2;
                f += dd_f_y;
            }
            x += 1;
            dd_f_x += 2;
            f += dd_f_x + 1;
            // As in pygame: the outer rows are drawn only when y is about to
            // step, the inner rows on every iteration.
            if f >= 0 {
                self.hline_inclusive(x0 - x, x0 + x - 1, y0 + y - 1, color);
                self.hline_inclusive(x0 - x, x0 + x - 1, y0 - y, color);
            }
            self.hline_inclusive(x0 - y, x0 + y - 1, y0 + x - 1, color);
            self.hline_inclusive(x0 - y, x0 + y - 1, y0 - x, color);
        }
        Rect {
            x0: x0 - radius,
            y0: y0 - radius,
            x1: x0 + radius,
            y1: y0 + radius,
        }
    }

    /// `pygame.draw.line(surface, color, start, end, width)` for width > 1:
    /// pygame's `draw_line_width`. A Bresenham walk from start to end, both
    /// included; at every step a `width`-pixel span perpendicular to the
    /// major axis, from `-(width - 1) / 2` to `+width / 2` around the point.
    /// Pixels off the canvas are dropped one by one (pygame first clips the
    /// line to the surface; the visible pixels are the same). Returns a box
    /// holding every pixel it may have set.
    pub fn thick_line(
        &mut self,
        (mut x1, mut y1): (i32, i32),
        (x2, y2): (i32, i32),
        width: i32,
        color: Rgb,
    ) -> Rect {
        // Thickness grows along x when the line is at least as tall as wide.
        let grow_x = (x1 - x2).abs() <= (y1 - y2).abs();
        let dx = (x2 - x1).abs();
        let sx = if x1 < x2 { 1 } else { -1 };
        let dy = (y2 - y1).abs();
        let sy = if y1 < y2 { 1 } else { -1 };
        // C integer division truncates toward zero, as Rust's `/` does.
        let mut err = if dx > dy { dx } else { -dy } / 2;
        let below = (width - 1) / 2;
        let above = width / 2;
        let bbox = Rect {
            x0: x1.min(x2) - below,
            y0: y1.min(y2) - below,
            x1: x1.max(x2) + above + 1,
            y1: y1.max(y2) + above + 1,
        };
        let span = |canvas: &mut Self, x: i32, y: i32| {
            if grow_x {
                canvas.hline_inclusive(x - below, x + above, y, color);
            } else {
                for yy in y - below..=y + above {
                    canvas.set_pixel(x, yy, color);
                }
            }
        };
        while sign_or(x1 - x2, sx) != sx || sign_or(y1 - y2, sy) != sy {
            span(self, x1, y1);
            let e2 = err;
            if e2 > -dx {
                err -= dy;
                x1 += sx;
            }
            if e2 < dy {
                err += dx;
                y1 += sy;
            }
        }
        span(self, x1, y1);
        bbox
    }

    /// Draws a sprite with its top-left corner at (x, y) (`Surface.blit`;
    /// transparent pixels keep what is below).
    pub fn blit(&mut self, sprite: &Sprite, x: i32, y: i32) {
        for run in sprite.runs.iter().filter(|run| run.col1 > run.col0) {
            self.hline_inclusive(
                x + run.col0 as i32,
                x + run.col1 as i32 - 1,
                y + run.row as i32,
                run.color,
            );
        }
    }
}

/// pygame's `sign(x, y)`: the sign of x, or y when x is 0.
fn sign_or(x: i32, otherwise: i32) -> i32 {
    match x {
        x if x > 0 => 1,
        x if x < 0 => -1,
        _ => otherwise,
    }
}

/// One horizontal run of opaque pixels of a sprite: columns [col0, col1).
#[derive(Clone, Copy, Debug)]
pub struct Run {
    pub row: u16,
    pub col0: u16,
    pub col1: u16,
    pub color: Rgb,
}

/// A small image stored as its opaque runs (everything else transparent).
#[derive(Clone, Debug)]
pub struct Sprite {
    pub width: usize,
    pub height: usize,
    pub runs: Vec<Run>,
}
