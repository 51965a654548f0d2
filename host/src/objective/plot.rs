//! `L(r)` for A = +1 and A = -1, several plugins overlaid (the PPO-ALR
//! paper's Fig. 1 and 2), with dL/dr below each (the gradient the update
//! follows, where clipping shows as a flat zero), as SVG, PNG and CSV.

mod style;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::Objective;
use crate::plotting::{FONT_FAMILY, ensure_font};

/// The plotted ratio range and resolution.
const R_MAX: f64 = 2.5;
const POINTS: usize = 501;
const SIGNS: [f32; 2] = [1.0, -1.0];

/// One plugin's curves: `values[s][i]` is L(r_i, SIGNS[s]) and
/// `slopes[s][i]` its dL/dr there.
pub(crate) struct Curve {
    pub label: String,
    pub values: [Vec<f64>; 2],
    pub slopes: [Vec<f64>; 2],
}

/// Draws L(r) for A = +1 and A = -1, r in [0, 2.5], for several plugins
/// overlaid; writes `<stem>.svg`, `<stem>.png` and `<stem>.csv`. Used by
/// `host objective plot` and by the study reports.
pub fn plot_objectives(curves: &[(&Objective, Vec<f64>)], out_stem: &Path) -> anyhow::Result<()> {
    let ratios = ratio_grid();
    let ratios_f32: Vec<f32> = ratios.iter().map(|&r| r as f32).collect();
    let mut drawn = Vec::with_capacity(curves.len());
    for (objective, params) in curves {
        let mut values: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let mut slopes: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        for (s, sign) in SIGNS.into_iter().enumerate() {
            let adv = vec![sign; ratios.len()];
            let mut loss = vec![0.0f32; ratios.len()];
            let mut dloss = vec![0.0f32; ratios.len()];
            objective.eval(&ratios_f32, &adv, params, &mut loss, &mut dloss, None)?;
            values[s] = loss.iter().map(|&l| f64::from(l)).collect();
            slopes[s] = dloss.iter().map(|&d| f64::from(d)).collect();
        }
        drawn.push(Curve {
            label: objective.params_label(params),
            values,
            slopes,
        });
    }
    draw_curves(&ratios, &drawn, out_stem)
}

fn ratio_grid() -> Vec<f64> {
    (0..POINTS)
        .map(|i| R_MAX * i as f64 / (POINTS - 1) as f64)
        .collect()
}

fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push(".");
    name.push(ext);
    PathBuf::from(name)
}

/// Two columns (A = +1, A = -1), two rows (L, dL/dr).
const FIGURE_SIZE: (u32, u32) = (1200, 960);

/// Writes the three files for already computed curves.
pub(crate) fn draw_curves(ratios: &[f64], curves: &[Curve], out_stem: &Path) -> anyhow::Result<()> {
    if let Some(dir) = out_stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    ensure_font();
    let size = FIGURE_SIZE;
    let svg = with_extension(out_stem, "svg");
    draw(
        SVGBackend::new(&svg, size).into_drawing_area(),
        ratios,
        curves,
    )
    .with_context(|| format!("cannot draw {}", svg.display()))?;
    let png = with_extension(out_stem, "png");
    draw(
        BitMapBackend::new(&png, size).into_drawing_area(),
        ratios,
        curves,
    )
    .with_context(|| format!("cannot draw {}", png.display()))?;
    let csv = with_extension(out_stem, "csv");
    std::fs::write(&csv, csv_text(ratios, curves))
        .with_context(|| format!("cannot write {}", csv.display()))?;
    Ok(())
}

fn csv_text(ratios: &[f64], curves: &[Curve]) -> String {
    let mut out = String::from("r");
    // L columns first (as before the slopes were added), then dL/dr.
    for (what, _) in QUANTITIES {
        for curve in curves {
            for sign in SIGNS {
                // Labels hold ", " between parameters: keep the CSV unquoted.
                let _ = write!(out, ",{} {what}A={sign:+}", curve.label.replace(", ", " "));
            }
        }
    }
    out.push('\n');
    for (i, r) in ratios.iter().enumerate() {
        let _ = write!(out, "{r}");
        for (_, pick) in QUANTITIES {
            for curve in curves {
                for series in pick(curve) {
                    let _ = write!(out, ",{}", series[i]);
                }
            }
        }
        out.push('\n');
    }
    out
}

/// A plotted quantity: its CSV column prefix and its series per sign.
type Quantity = (&'static str, fn(&Curve) -> &[Vec<f64>; 2]);

/// L(r) (no prefix, as the CSV always named it) and dL/dr.
const QUANTITIES: [Quantity; 2] = [("", |c| &c.values), ("dL/dr ", |c| &c.slopes)];

fn draw<DB>(root: DrawingArea<DB, Shift>, ratios: &[f64], curves: &[Curve]) -> anyhow::Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 2));
    for (q, (_, pick)) in QUANTITIES.into_iter().enumerate() {
        for (s, sign) in SIGNS.into_iter().enumerate() {
            let panel = &panels[q * 2 + s];
            let series: Vec<&[f64]> = curves.iter().map(|c| pick(c)[s].as_slice()).collect();
            let (lo, hi) = series
                .iter()
                .flat_map(|v| v.iter().copied())
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            let (lo, hi) = if lo.is_finite() {
                (lo, hi)
            } else {
                (-1.0, 1.0)
            };
            let pad = ((hi - lo) * 0.08).max(0.05);
            let (caption, y_desc) = if q == 0 {
                (format!("L(r, A) for A = {sign:+}"), "L")
            } else {
                (format!("dL/dr for A = {sign:+}"), "dL/dr")
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, (FONT_FAMILY, 24))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..R_MAX, (lo - pad)..(hi + pad))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("r = pi_new / pi_old")
                .y_desc(y_desc)
                .label_style((FONT_FAMILY, 15))
                .axis_desc_style((FONT_FAMILY, 16))
                .draw()
                .map_err(err)?;
            for (i, (curve, values)) in curves.iter().zip(&series).enumerate() {
                let look = style::line_style(i);
                let stroke = look.colour.stroke_width(look.width);
                let points: Vec<(f64, f64)> =
                    ratios.iter().copied().zip(values.iter().copied()).collect();
                let drawn = match look.dash {
                    None => chart.draw_series(LineSeries::new(points, stroke)),
                    Some((dash, gap)) => {
                        chart.draw_series(DashedLineSeries::new(points, dash, gap, stroke))
                    }
                }
                .map_err(err)?;
                drawn.label(curve.label.clone()).legend(move |(x, y)| {
                    let sample = vec![(x, y), (x + 26, y)];
                    match look.dash {
                        None => PathElement::new(sample, stroke).into_dyn(),
                        Some((dash, gap)) => {
                            DashedPathElement::new(sample, dash, gap, stroke).into_dyn()
                        }
                    }
                });
            }
            chart
                .configure_series_labels()
                .label_font((FONT_FAMILY, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                // Where clipped objectives leave room: below L's rise for
                // A = +1, above the slopes (which fall past the clip range).
                .position(if sign > 0.0 && q == 0 {
                    SeriesLabelPosition::LowerRight
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Text is drawn with the bundled font through plotters' ab_glyph backend,
    /// which never looks at system fonts: if the font were missing, drawing
    /// the caption would fail. The caption band must hold dark text pixels.
    #[test]
    fn renders_text_with_the_bundled_font() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("sub").join("fig");
        let ratios = ratio_grid();
        let curve = Curve {
            label: "identity (eps=0.2)".into(),
            values: [ratios.clone(), ratios.iter().map(|r| -r).collect()],
            slopes: [vec![1.0; ratios.len()], vec![-1.0; ratios.len()]],
        };
        draw_curves(&ratios, &[curve], &stem).unwrap();
        let svg = std::fs::read_to_string(with_extension(&stem, "svg")).unwrap();
        assert!(
            svg.contains("L(r, A) for A = +1"),
            "caption missing from the SVG"
        );
        let csv = std::fs::read_to_string(with_extension(&stem, "csv")).unwrap();
        assert!(
            csv.starts_with(
                "r,identity (eps=0.2) A=+1,identity (eps=0.2) A=-1,\
                 identity (eps=0.2) dL/dr A=+1,identity (eps=0.2) dL/dr A=-1\n0,0,-0,1,-1\n"
            ),
            "{}",
            &csv[..120]
        );
        assert!(
            svg.contains("dL/dr for A = -1"),
            "no slope panel in the SVG"
        );
        assert_eq!(csv.lines().count(), POINTS + 1);

        assert!(
            std::fs::metadata(with_extension(&stem, "png"))
                .unwrap()
                .len()
                > 1000
        );

        // The same drawing into memory, to look at the pixels.
        let (width, height) = (FIGURE_SIZE.0 as usize, FIGURE_SIZE.1 as usize);
        let mut pixels = vec![0u8; width * height * 3];
        let curve = Curve {
            label: "identity".into(),
            values: [ratios.clone(), ratios.clone()],
            slopes: [vec![1.0; ratios.len()], vec![1.0; ratios.len()]],
        };
        let area = BitMapBackend::with_buffer(&mut pixels, (width as u32, height as u32))
            .into_drawing_area();
        draw(area, &ratios, &[curve]).unwrap();
        let caption_band = 12 * width..40 * width;
        let dark = caption_band
            .filter(|&p| pixels[p * 3..p * 3 + 3].iter().all(|&c| c < 128))
            .count();
        assert!(
            dark > 200,
            "only {dark} dark pixels where the captions are: text did not render"
        );
    }
}
