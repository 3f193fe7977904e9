//! `pr.png`: the precision–recall curves of every row at the main radius, one line each,
//! with the area in the legend (feature `plot`).
//!
//! Drawn with plotters' bitmap backend into memory, encoded as PNG with `image` and written
//! atomically. Text uses DejaVu Sans, vendored in `assets/` (licence beside it) and registered
//! with plotters' `ab_glyph` font registry under the family name [`FONT_FAMILY`], so no system
//! font or fontconfig is needed. (That registry is plotters' own process-wide table; the font
//! is registered once.)

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::result::StudyResult;
use crate::atomic::write_bytes_atomic;
use crate::error::{Error, Result};

/// The font family name the vendored font is registered under.
pub const FONT_FAMILY: &str = "thermal-vpr-dejavu-sans";

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

pub(crate) fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::param(
            "plot",
            "the vendored font could not be loaded",
        ))
    }
}

pub(crate) fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::param("plot", e.to_string())
}

/// PNG bytes of a `width × height` RGB buffer a drawing was made in (its size is the
/// drawing's by construction).
pub(crate) fn encode_rgb_png(width: u32, height: u32, rgb: Vec<u8>) -> Result<Vec<u8>> {
    let image =
        image::RgbImage::from_raw(width, height, rgb).expect("buffer of the drawing's size");
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(plot_error)?;
    Ok(png)
}

/// Size of the plot, pixels.
pub const PLOT_SIZE: (u32, u32) = (900, 640);

/// Renders the PR curves at the main radius as PNG bytes.
pub fn render_pr_png(result: &StudyResult) -> Result<Vec<u8>> {
    register_font()?;
    let (w, h) = PLOT_SIZE;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let radius = result.settings.radii_m.first().copied().unwrap_or(0.0);
        let caption = format!(
            "Precision-recall over top-1 scores: {} ({} m)",
            result.settings.query, radius
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, (FONT_FAMILY, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..1f64, 0f64..1.02f64)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("Recall")
            .y_desc("Precision")
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 17))
            .draw()
            .map_err(plot_error)?;
        for (i, row) in result.rows.iter().enumerate() {
            let Some(r) = row.radii.first() else { continue };
            let color = Palette99::pick(i).to_rgba();
            let mut points: Vec<(f64, f64)> = Vec::with_capacity(r.pr.points.len() + 1);
            if let Some(p0) = r.pr.points.first() {
                points.push((0.0, p0.precision));
            }
            points.extend(r.pr.points.iter().map(|p| (p.recall, p.precision)));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(plot_error)?
                .label(format!("{} (AUC {:.3})", row.label, r.pr.auc))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    encode_rgb_png(w, h, rgb)
}

/// Writes [`render_pr_png`] to `path` atomically.
pub fn write_pr_plot(result: &StudyResult, path: &Path) -> Result<()> {
    write_bytes_atomic(path, &render_pr_png(result)?)
}
