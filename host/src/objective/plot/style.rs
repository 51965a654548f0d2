//! How the objective plots tell their lines apart: colours that stay
//! readable on white and for colour-blind readers, and dash patterns and
//! widths so a line drawn later does not hide one drawn earlier.

use plotters::style::RGBColor;

/// Okabe and Ito's colour-blind-safe palette without its yellow (1.3:1 on
/// white, too faint to read), darkest first.
pub const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(0, 0, 0),       // black
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
];

/// Dash patterns (dash, gap) in pixels; `None` is a solid line. Seven
/// colours x four patterns: 28 lines before a style repeats.
const DASHES: [Option<(u32, u32)>; 4] = [None, Some((12, 6)), Some((3, 4)), Some((18, 5))];

/// The look of the i-th line of a plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineStyle {
    pub colour: RGBColor,
    /// Earlier lines are wider, so a later one drawn over them leaves their
    /// edges showing where two objectives coincide (PPO and ALR inside the
    /// clip range).
    pub width: u32,
    pub dash: Option<(u32, u32)>,
}

/// The style of line `i`: the colour steps every line, the dash pattern
/// every line too (on another cycle), the width falls from 4 to 2 px.
pub fn line_style(i: usize) -> LineStyle {
    LineStyle {
        colour: COLOURS[i % COLOURS.len()],
        width: 4u32.saturating_sub(i as u32).max(2),
        dash: DASHES[i % DASHES.len()],
    }
}

/// WCAG contrast ratio of `c` against white (1 to 21), by which the
/// palette was chosen (checked in the tests).
#[cfg(test)]
fn contrast_on_white(c: RGBColor) -> f64 {
    let linear = |v: u8| {
        let s = f64::from(v) / 255.0;
        if s <= 0.03928 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let luminance = 0.2126 * linear(c.0) + 0.7152 * linear(c.1) + 0.0722 * linear(c.2);
    1.05 / (luminance + 0.05)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_colour_reads_on_white_and_yellow_is_out() {
        for c in COLOURS {
            assert!(
                contrast_on_white(c) >= 2.0,
                "{c:?}: {}",
                contrast_on_white(c)
            );
        }
        // Okabe-Ito's yellow, and plotters' Palette99 yellow, fail it.
        assert!(contrast_on_white(RGBColor(240, 228, 66)) < 2.0);
        assert!(contrast_on_white(RGBColor(255, 255, 0)) < 2.0);
    }

    #[test]
    fn no_two_of_the_first_28_lines_look_alike() {
        let styles: Vec<LineStyle> = (0..28).map(line_style).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert!(
                    (a.colour, a.dash) != (b.colour, b.dash),
                    "{a:?} repeats within 28 lines"
                );
            }
        }
        // Consecutive lines differ in colour and in dash pattern.
        for w in styles.windows(2) {
            assert!(
                w[0].colour != w[1].colour && w[0].dash != w[1].dash,
                "{w:?}"
            );
        }
        assert!(line_style(0).width > line_style(3).width);
    }
}
