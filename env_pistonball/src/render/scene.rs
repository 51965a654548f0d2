//! How the reference paints a frame (spec section 7), step by step, and the
//! bookkeeping that lets a step repaint only what can have changed.

use std::sync::OnceLock;

use super::palette::{self, BODY_H, HEAD_H};
use super::raster::{Canvas, Rect, Sprite};
use super::{FRAME_HEIGHT, FrameView};

/// Wall thickness and piston width (the reference asserts they are equal).
pub const WALL: i32 = 40;
/// Top row of the white play area (and of the observation crops).
pub const PLAY_TOP: i32 = 40;
/// One past the last row of the play area: 40 + 457.
pub const PLAY_BOTTOM: i32 = 497;
/// Top row of the piston body sprites.
pub const BODY_TOP: i32 = PLAY_BOTTOM;
/// Ball radius in pixels.
pub const BALL_RADIUS: i32 = 40;
/// Thickness of the ball's rotation line.
pub const BALL_LINE_WIDTH: i32 = 3;
/// Length of the ball's rotation line: the radius minus one (the reference:
/// "39 because it kept sticking over by 1 at 40").
pub const BALL_LINE_LENGTH: f64 = (BALL_RADIUS - 1) as f64;

/// What the last paint changed, for consumers that update incrementally.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Changed {
    /// Anything may have changed.
    All,
    /// Only pixels inside these rectangles (clipped to the frame) changed.
    Rects(Vec<Rect>),
}

fn head_sprite() -> &'static Sprite {
    static HEAD: OnceLock<Sprite> = OnceLock::new();
    HEAD.get_or_init(palette::head_sprite)
}

fn body_sprite() -> &'static Sprite {
    static BODY: OnceLock<Sprite> = OnceLock::new();
    BODY.get_or_init(palette::body_sprite)
}

/// Python's `int(v)` and pygame's `(int)` casts: truncation toward zero.
fn trunc(v: f64) -> i32 {
    v as i32
}

/// x of piston i's body (pymunk position); its head spans [x - 5, x + 35].
fn piston_body_x(i: usize) -> f64 {
    45.0 + 40.0 * i as f64
}

/// The white play area: (40, 40), (W - 80) x 457.
pub fn play_rect(width: usize) -> Rect {
    Rect::xywh(
        WALL,
        PLAY_TOP,
        width as i32 - 2 * WALL,
        PLAY_BOTTOM - PLAY_TOP,
    )
}

/// The reference repaints the background only when the ball centre leaves
/// x in [80, W - 80), y in [80, 457) (`valid_ball_position_rect`, tested on
/// the int-truncated centre as pygame's collidepoint does).
pub fn ball_in_valid_rect(width: usize, view: &FrameView) -> bool {
    let x = trunc(view.ball_x as f64);
    let y = trunc(view.ball_y as f64);
    (2 * WALL..width as i32 - 2 * WALL).contains(&x) && (2 * WALL..457).contains(&y)
}

/// Where the last paint put its moving parts, so the next one can erase them.
#[derive(Clone, Copy, Debug)]
pub struct Painted {
    /// Box of the ball and its line.
    pub ball: Rect,
    /// Band holding every piston head, shaft and body.
    pub pistons: Rect,
}

/// Paints the reference's background routine (`draw_background`): the outer
/// fill, the inner rect at (20, 20), then `draw_pistons` (bodies and shafts).
pub fn paint_background(canvas: &mut Canvas, view: &FrameView) {
    let (w, h) = (canvas.width as i32, canvas.height as i32);
    canvas.fill_rect(Rect::xywh(0, 0, w, h), palette::WALL_OUTER);
    canvas.fill_rect(
        Rect::xywh(WALL / 2, WALL / 2, w - WALL, h - WALL),
        palette::WALL_INNER,
    );
    paint_bodies_and_shafts(canvas, view);
}

/// Paints what `draw()` paints after the optional background: the ball, its
/// rotation line, the heads, then the bodies and shafts. The caller has
/// already filled the play area white. Returns where things went.
pub fn paint_moving_parts(canvas: &mut Canvas, view: &FrameView) -> Painted {
    let ball = paint_ball(canvas, view);
    let head = head_sprite();
    let mut top = BODY_TOP;
    for (i, &y) in view.piston_y.iter().enumerate() {
        let hx = trunc(piston_body_x(i) - 5.0);
        let hy = trunc(y as f64 - 5.0);
        canvas.blit(head, hx, hy);
        top = top.min(hy);
    }
    let bottom = paint_bodies_and_shafts(canvas, view);
    let pistons = Rect {
        x0: WALL,
        y0: top,
        x1: canvas.width as i32 - WALL,
        y1: bottom.max(top + HEAD_H as i32),
    };
    Painted { ball, pistons }
}

/// The ball: a filled circle of radius 40 at the int-truncated centre, then
/// the 3-px line from the centre to centre + 39 (cos a, sin a).
fn paint_ball(canvas: &mut Canvas, view: &FrameView) -> Rect {
    let bx = trunc(view.ball_x as f64);
    let by = trunc(view.ball_y as f64);
    let disc = canvas.fill_circle(bx, by, BALL_RADIUS, palette::BALL);
    let angle = view.ball_angle as f64;
    let end = (
        trunc(bx as f64 + BALL_LINE_LENGTH * angle.cos()),
        trunc(by as f64 + BALL_LINE_LENGTH * angle.sin()),
    );
    let line = canvas.thick_line((bx, by), end, BALL_LINE_WIDTH, palette::BALL_LINE);
    disc.union(&line)
}

/// The reference's `draw_pistons`: for each piston the body sprite at
/// (40 + 40 i, 497), then the shaft rect at (x + 6, y + 6), 18 wide and
/// 509 - y tall (each value truncated as `pygame.Rect` does). Returns one
/// past the lowest row painted.
fn paint_bodies_and_shafts(canvas: &mut Canvas, view: &FrameView) -> i32 {
    let body = body_sprite();
    let mut bottom = BODY_TOP + BODY_H as i32;
    for (i, &y) in view.piston_y.iter().enumerate() {
        canvas.blit(body, WALL + WALL * i as i32, BODY_TOP);
        let y = y as f64;
        let shaft_height = FRAME_HEIGHT as f64 - 40.0 - 23.0 - (y + 5.0) + (23.0 - 6.0);
        let shaft = Rect::xywh(
            trunc(piston_body_x(i) + 6.0),
            trunc(y + 6.0),
            18,
            trunc(shaft_height),
        );
        canvas.fill_rect(shaft, palette::SHAFT);
        bottom = bottom.max(shaft.y1);
    }
    bottom
}
