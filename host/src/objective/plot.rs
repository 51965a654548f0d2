//! `L(r)` for A = +1 and A = -1, several plugins overlaid (the PPO-ALR
//! paper's Fig. 1 and 2), as SVG, PNG and CSV.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::Objective;
use crate::plotting::{FONT_FAMILY, ensure_font};

/// The plotted ratio range and resolution.
const R_MAX: f64 = 2.5;
const POINTS: usize = 501;
const SIGNS: [f32; 2] = [1.0, -1.0];

/// One plugin's curves: `values[s][i]` is L(r_i, SIGNS[s]).
pub(crate) struct Curve {
    pub label: String,
    pub values: [Vec<f64>; 2],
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
        for (slot, sign) in values.iter_mut().zip(SIGNS) {
            let adv = vec![sign; ratios.len()];
            let mut loss = vec![0.0f32; ratios.len()];
            let mut dloss = vec![0.0f32; ratios.len()];
            objective.eval(&ratios_f32, &adv, params, &mut loss, &mut dloss, None)?;
            *slot = loss.iter().map(|&l| f64::from(l)).collect();
        }
        drawn.push(Curve {
            label: objective.params_label(params),
            values,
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

/// Writes the three files for already computed curves.
pub(crate) fn draw_curves(ratios: &[f64], curves: &[Curve], out_stem: &Path) -> anyhow::Result<()> {
    if let Some(dir) = out_stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    ensure_font();
    let size = (1200, 520);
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
    for curve in curves {
        for sign in SIGNS {
            // Labels hold ", " between parameters: keep the CSV unquoted.
            let _ = write!(out, ",{} A={sign:+}", curve.label.replace(", ", " "));
        }
    }
    out.push('\n');
    for (i, r) in ratios.iter().enumerate() {
        let _ = write!(out, "{r}");
        for curve in curves {
            for values in &curve.values {
                let _ = write!(out, ",{}", values[i]);
            }
        }
        out.push('\n');
    }
    out
}

fn draw<DB>(root: DrawingArea<DB, Shift>, ratios: &[f64], curves: &[Curve]) -> anyhow::Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((1, 2));
    for (s, (panel, sign)) in panels.iter().zip(SIGNS).enumerate() {
        let (lo, hi) = curves
            .iter()
            .flat_map(|c| c.values[s].iter().copied())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo, hi)
        } else {
            (-1.0, 1.0)
        };
        let pad = ((hi - lo) * 0.08).max(0.05);
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("L(r, A) for A = {sign:+}"), (FONT_FAMILY, 24))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..R_MAX, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("r = pi_new / pi_old")
            .y_desc("L")
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 16))
            .draw()
            .map_err(err)?;
        for (i, curve) in curves.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let points = ratios.iter().copied().zip(curve.values[s].iter().copied());
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(err)?
                .label(curve.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(if sign > 0.0 {
                SeriesLabelPosition::LowerRight
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(err)?;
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
        };
        draw_curves(&ratios, &[curve], &stem).unwrap();
        let svg = std::fs::read_to_string(with_extension(&stem, "svg")).unwrap();
        assert!(
            svg.contains("L(r, A) for A = +1"),
            "caption missing from the SVG"
        );
        let csv = std::fs::read_to_string(with_extension(&stem, "csv")).unwrap();
        assert!(
            csv.starts_with("r,identity (eps=0.2) A=+1,identity (eps=0.2) A=-1\n0,0,-0\n"),
            "{}",
            &csv[..80]
        );
        assert_eq!(csv.lines().count(), POINTS + 1);

        assert!(
            std::fs::metadata(with_extension(&stem, "png"))
                .unwrap()
                .len()
                > 1000
        );

        // The same drawing into memory, to look at the pixels.
        let (width, height) = (1200usize, 520usize);
        let mut pixels = vec![0u8; width * height * 3];
        let curve = Curve {
            label: "identity".into(),
            values: [ratios.clone(), ratios.clone()],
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
