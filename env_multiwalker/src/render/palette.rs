//! The reference's colours (`multiwalker_base.py`: `color1` fills a body,
//! `color2` outlines it), and the fixed list a GIF's palette is made of.

use super::raster::Rgb;
use super::view::Part;

/// The sky, filling the viewport first.
pub const SKY: Rgb = [215, 215, 255];
/// The parallax clouds.
pub const CLOUD: Rgb = [255, 255, 255];
/// The ground under the terrain line.
pub const GROUND: Rgb = [102, 153, 76];
/// The terrain line's segments alternate these (even, odd segment index).
pub const TERRAIN_EDGE: [Rgb; 2] = [[76, 255, 76], [76, 204, 76]];
/// A lidar ray.
pub const LIDAR: Rgb = [255, 0, 0];
pub const HULL_FILL: Rgb = [127, 51, 229];
pub const HULL_OUTLINE: Rgb = [76, 76, 127];
pub const PACKAGE_FILL: Rgb = [127, 102, 229];
pub const PACKAGE_OUTLINE: Rgb = [76, 76, 127];
/// The legs of each side: side 0 (the reference's i = -1) is
/// `(153, 76, 127) + 25`, side 1 (i = +1) is `- 25`.
pub const LEG_FILL: [Rgb; 2] = [[178, 101, 152], [128, 51, 102]];
pub const LEG_OUTLINE: [Rgb; 2] = [[127, 76, 101], [77, 26, 51]];
/// The start flag and its pole's and outline's black.
pub const FLAG: Rgb = [230, 51, 0];
pub const FLAG_LINE: Rgb = [0, 0, 0];

/// Every colour the scene paints (the raster does not blend, so a frame
/// holds no other): a GIF's global palette. The hull's and the package's
/// outlines are one colour, listed once.
pub const ALL_COLORS: [Rgb; 15] = [
    SKY,
    CLOUD,
    GROUND,
    TERRAIN_EDGE[0],
    TERRAIN_EDGE[1],
    LIDAR,
    HULL_FILL,
    HULL_OUTLINE,
    PACKAGE_FILL,
    LEG_FILL[0],
    LEG_FILL[1],
    LEG_OUTLINE[0],
    LEG_OUTLINE[1],
    FLAG,
    FLAG_LINE,
];

/// A body's fill and outline.
pub fn body_colors(part: Part) -> (Rgb, Rgb) {
    match part {
        Part::Package => (PACKAGE_FILL, PACKAGE_OUTLINE),
        Part::Hull => (HULL_FILL, HULL_OUTLINE),
        Part::Leg { side } => {
            let side = side.min(1);
            (LEG_FILL[side], LEG_OUTLINE[side])
        }
    }
}
