//! `RUN/curves.png` and `RUN/curves.svg`: the learning curves of a run.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::metrics::{EpisodeMeans, EpisodeRow, rolling};
use super::write_error::{WriteError, Writing};
use crate::plotting::{FONT_FAMILY, ensure_font};

/// Writes `curves.png` and `curves.svg`: length, return, success (rolling
/// means over 100 episodes, raw points faint) and clip fraction, against episodes.
pub fn draw_curves(
    dir: &Path,
    title: &str,
    episodes: &[EpisodeRow],
    clip: &[(u64, f64)],
) -> anyhow::Result<()> {
    ensure_font();
    let size = (1400, 900);
    // The SVG is drawn into memory and written here, so a failed write is
    // the OS's own error; the PNG backend writes the file itself.
    let svg = dir.join("curves.svg");
    let mut text = String::new();
    draw(
        SVGBackend::with_string(&mut text, size).into_drawing_area(),
        title,
        episodes,
        clip,
    )
    .map_err(|e| plot_error(&svg, &e))?;
    std::fs::write(&svg, text).writing("write", &svg)?;
    let png = dir.join("curves.png");
    draw(
        BitMapBackend::new(&png, size).into_drawing_area(),
        title,
        episodes,
        clip,
    )
    .map_err(|e| plot_error(&png, &e))?;
    Ok(())
}

/// plotters' errors keep only the text of the I/O error behind them (its
/// `Debug` form, such as `IOError(Os { code: 28, kind: StorageFull, .. })`):
/// this is the one place that text becomes a [`WriteError`] with its kind.
fn plot_error(path: &Path, e: &anyhow::Error) -> WriteError {
    WriteError::from_text("draw", path, format!("{e:#}"))
}

fn draw<DB>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    episodes: &[EpisodeRow],
    clip: &[(u64, f64)],
) -> anyhow::Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT_FAMILY, 26)).map_err(err)?;
    let panels = root.split_evenly((2, 2));
    let roll = rolling(episodes, 100);
    let x_max = (episodes.len().max(1) as f64).max(clip.last().map_or(1.0, |c| c.0 as f64));
    type Getter = fn(&EpisodeRow) -> f64;
    type RollGetter = fn(&EpisodeMeans) -> f64;
    let series: [(&str, Getter, RollGetter); 3] = [
        ("episode length", |e| f64::from(e.length), |m| m.length_mean),
        ("episode return", |e| f64::from(e.ret), |m| m.return_mean),
        (
            "success",
            |e| f64::from(u8::from(e.success)),
            |m| m.success_rate,
        ),
    ];
    for (panel, (name, raw, smooth)) in panels.iter().zip(series) {
        let values: Vec<f64> = episodes.iter().map(raw).collect();
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        // No episodes yet: a unit range; a constant series: a unit band around it.
        let (lo, hi) = if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        let pad = (hi - lo) * 0.05;
        let mut chart = panel_chart(
            panel,
            &format!("{name} (points; line: mean of last 100)"),
            x_max,
            (lo - pad)..(hi + pad),
        )?;
        chart
            .draw_series(
                values
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| Circle::new(((i + 1) as f64, v), 1, BLUE.mix(0.25).filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                roll.iter()
                    .enumerate()
                    .map(|(i, m)| ((i + 1) as f64, smooth(m))),
                RED.stroke_width(2),
            ))
            .map_err(err)?;
    }
    let mut chart = panel_chart(
        &panels[3],
        "clip fraction per update (|r - 1| > e)",
        x_max,
        0.0..clip.iter().fold(0.05f64, |m, c| m.max(c.1 * 1.1)),
    )?;
    chart
        .draw_series(LineSeries::new(
            clip.iter().map(|&(e, c)| (e as f64, c)),
            GREEN.stroke_width(2),
        ))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One panel's chart: `caption` above, episodes (0 to `x_max`) across, `y`
/// up, the mesh drawn; every panel of `curves.png` has this frame.
fn panel_chart<'a, DB>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    x_max: f64,
    y: std::ops::Range<f64>,
) -> anyhow::Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT_FAMILY, 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..x_max, y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("episodes")
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 14))
        .draw()
        .map_err(err)?;
    Ok(chart)
}
