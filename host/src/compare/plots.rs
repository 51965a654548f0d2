//! Learning-curve figures in the shape of the paper's Figs. 5-10: one panel
//! per piston count, one line per objective (mean over seeds) with a shaded
//! confidence band, written as SVG and PNG.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::analysis::{CurveMetric, CurvePanel};
use super::stats::{ROLLING_WINDOW, mean};
use crate::plotting::{FONT_FAMILY, ensure_font};

const PANEL_SIZE: (u32, u32) = (640, 460);

/// Tableau 10, then darker variants: distinct colours for up to 20 rows.
const COLOURS: [RGBColor; 20] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(16, 60, 90),
    RGBColor(128, 64, 7),
    RGBColor(22, 80, 22),
    RGBColor(107, 20, 20),
    RGBColor(74, 52, 95),
    RGBColor(70, 43, 38),
    RGBColor(114, 60, 97),
    RGBColor(64, 64, 64),
    RGBColor(94, 95, 17),
    RGBColor(12, 95, 104),
];

/// Colour of the i-th row, the same in every figure.
pub fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Writes `<stem>.svg` and `<stem>.png`; returns the two paths.
pub fn write_curve_figure(
    panels: &[CurvePanel],
    metric: CurveMetric,
    stem: &Path,
) -> anyhow::Result<(PathBuf, PathBuf)> {
    ensure_font();
    let size = (PANEL_SIZE.0 * panels.len().max(1) as u32, PANEL_SIZE.1);
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw(&root, panels, metric)?;
        root.present()
            .map_err(|e| anyhow!("cannot write {}: {e:?}", svg.display()))?;
    }
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw(&root, panels, metric)?;
        root.present()
            .map_err(|e| anyhow!("cannot write {}: {e:?}", png.display()))?;
    }
    Ok((svg, png))
}

fn y_range(panels: &[CurvePanel], metric: CurveMetric) -> (f64, f64) {
    if metric == CurveMetric::Success {
        return (0.0, 1.0);
    }
    let values = panels
        .iter()
        .flat_map(|p| &p.curves)
        .flat_map(|c| &c.points)
        .flat_map(|(_, i)| [i.lo, i.hi]);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let lo = if metric.from_zero() { 0.0 } else { lo };
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (if lo == 0.0 { 0.0 } else { lo - pad }, hi + pad)
}

/// The right-hand corner the curves leave free: the legend goes to the
/// bottom when the curves end in the upper half of the panel, else the top.
fn legend_position(panel: &CurvePanel, (y_lo, y_hi): (f64, f64)) -> SeriesLabelPosition {
    let ends: Vec<f64> = panel
        .curves
        .iter()
        .filter_map(|c| c.points.last())
        .map(|(_, v)| v.estimate)
        .collect();
    if mean(&ends).is_some_and(|end| end > (y_lo + y_hi) / 2.0) {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::UpperRight
    }
}

/// The x axis's text: what each point averages, and that the window is
/// shorter at the start (the curves' kink at the window's end is expected).
pub fn x_axis_description() -> String {
    format!(
        "episode (each point: mean of the last {ROLLING_WINDOW} episodes, of all so far before episode {ROLLING_WINDOW})"
    )
}

/// The captions' sentence on the same: why the curves bend at the window's end.
pub fn window_note() -> String {
    format!(
        "Before episode {ROLLING_WINDOW} a point is the mean of all episodes so far (a window still filling), \
         so the curves may bend at episode {ROLLING_WINDOW}, marked by a grey line."
    )
}

/// The legend entry of the vertical line where the window becomes full.
pub fn window_full_label() -> String {
    format!("episode {ROLLING_WINDOW}: window full from here")
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[CurvePanel],
    metric: CurveMetric,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| {
        anyhow!("cannot draw the {} curves: {e:?}", metric.slug())
    };
    root.fill(&WHITE).map_err(err)?;
    let (y_lo, y_hi) = y_range(panels, metric);
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (panel, area) in panels.iter().zip(&areas) {
        if panel.curves.iter().all(|c| c.points.is_empty()) {
            let (w, h) = area.dim_in_pixel();
            area.titled(&panel.title(), (FONT_FAMILY, 20))
                .map_err(err)?
                .draw(&Text::new(
                    "no finished cells yet",
                    (w as i32 / 2 - 70, h as i32 / 2),
                    (FONT_FAMILY, 16),
                ))
                .map_err(err)?;
            continue;
        }
        let x_hi = panel
            .curves
            .iter()
            .flat_map(|c| c.points.last())
            .map(|(x, _)| *x)
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title(), (FONT_FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_hi, y_lo..y_hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_axis_description())
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(metric.axis())
            .label_style((FONT_FAMILY, 13))
            .axis_desc_style((FONT_FAMILY, 14))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for (i, curve) in panel.curves.iter().enumerate() {
            let c = colour(i);
            if curve.points.is_empty() {
                continue;
            }
            let band: Vec<(f64, f64)> = curve
                .points
                .iter()
                .map(|(x, v)| (*x, v.hi))
                .chain(curve.points.iter().rev().map(|(x, v)| (*x, v.lo)))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    curve.points.iter().map(|(x, v)| (*x, v.estimate)),
                    c.stroke_width(2),
                ))
                .map_err(err)?
                .label(curve.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        // Where the trailing window stops growing: the curves may kink there.
        let full = ROLLING_WINDOW as f64;
        if x_hi > full {
            let grey = BLACK.mix(0.45);
            chart
                .draw_series(LineSeries::new(
                    [(full, y_lo), (full, y_hi)],
                    grey.stroke_width(1),
                ))
                .map_err(err)?
                .label(window_full_label())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
        }
        chart
            .configure_series_labels()
            .position(legend_position(panel, (y_lo, y_hi)))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT_FAMILY, 12))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::analysis::Curve;
    use crate::compare::stats::Interval;

    fn panel_ending_at(n_pistons: u32, end: f64) -> CurvePanel {
        let point = |x: f64, v: f64| {
            (
                x,
                Interval {
                    estimate: v,
                    lo: v - 0.01,
                    hi: v + 0.01,
                },
            )
        };
        CurvePanel {
            n_pistons,
            agents: "pistons".into(),
            curves: vec![Curve {
                label: "MAPPO".into(),
                points: vec![point(1.0, 0.5), point(100.0, end)],
            }],
        }
    }

    #[test]
    fn the_legend_goes_to_the_corner_the_curves_leave_free() {
        let rising = panel_ending_at(15, 0.9);
        let falling = panel_ending_at(15, 0.1);
        assert!(matches!(
            legend_position(&rising, (0.0, 1.0)),
            SeriesLabelPosition::LowerRight
        ));
        assert!(matches!(
            legend_position(&falling, (0.0, 1.0)),
            SeriesLabelPosition::UpperRight
        ));
    }

    #[test]
    fn a_curve_past_the_window_marks_where_the_window_is_full() {
        let dir = std::env::temp_dir().join(format!("cliplab-plots-w-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut long = panel_ending_at(15, 0.9);
        long.curves[0].points.push((
            250.0,
            Interval {
                estimate: 0.95,
                lo: 0.9,
                hi: 1.0,
            },
        ));
        let (svg, _) =
            write_curve_figure(&[long], CurveMetric::Success, &dir.join("curves")).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("episode 100: window full from here"),
            "{text}"
        );
        assert!(text.contains("mean of the last 100 episodes"), "{text}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_panel_without_finished_cells_says_so() {
        let dir = std::env::temp_dir().join(format!("cliplab-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let empty = CurvePanel {
            n_pistons: 20,
            agents: "pistons".into(),
            curves: vec![Curve {
                label: "MAPPO".into(),
                points: vec![],
            }],
        };
        let panels = [panel_ending_at(15, 0.9), empty];
        let (svg, png) =
            write_curve_figure(&panels, CurveMetric::Success, &dir.join("curves")).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert_eq!(text.matches("no finished cells yet").count(), 1, "{text}");
        assert!(text.contains("20 pistons") && text.contains("15 pistons"));
        // The panel ends at episode 100, so no line marks the full window;
        // the axis still says what a point averages.
        assert!(text.contains("of all so far before episode 100"), "{text}");
        assert!(!text.contains(&window_full_label()), "{text}");
        assert!(std::fs::metadata(png).unwrap().len() > 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
