//! `heatmap.png` of the condition study: top-1 recall per cell, hour × condition, one panel
//! per row (feature `plot`).
//!
//! Columns: `october-dry` clear and overcast, `sthereo-august` clear and overcast, then
//! `sthereo-august` fog and wet after rain (at 23:00 only; the other hours are blank). Rows:
//! the query hours in [`GRID_HOURS`] order. Each cell is coloured on a linear scale from 0
//! (dark blue) to 1 (yellow) and carries its value. Drawn as `plot.rs` draws, with the
//! vendored font.

use std::path::Path;

use plotters::prelude::*;

use super::condition_grid::{Condition, GridResult, GRID_HOURS};
use super::plot::{encode_rgb_png, plot_error, register_font, FONT_FAMILY};
use crate::atomic::write_bytes_atomic;
use crate::error::Result;
use crate::synth::ClimateName;

/// The columns: (climate, condition, header).
const COLUMNS: [(ClimateName, Condition, &str); 6] = [
    (ClimateName::OctoberDry, Condition::Clear, "Oct clear"),
    (ClimateName::OctoberDry, Condition::Overcast, "Oct overcast"),
    (ClimateName::SthereoAugust, Condition::Clear, "Aug clear"),
    (
        ClimateName::SthereoAugust,
        Condition::Overcast,
        "Aug overcast",
    ),
    (ClimateName::SthereoAugust, Condition::Fog, "Aug fog"),
    (
        ClimateName::SthereoAugust,
        Condition::WetAfterRain,
        "Aug wet",
    ),
];

/// A colour for `v` in [0, 1]: dark blue → teal → yellow (piecewise linear).
fn colour(v: f64) -> RGBColor {
    let v = v.clamp(0.0, 1.0);
    let stops = [
        (0.0, (30, 30, 110)),
        (0.5, (30, 150, 140)),
        (1.0, (250, 230, 60)),
    ];
    let (a, b) = if v <= 0.5 {
        (stops[0], stops[1])
    } else {
        (stops[1], stops[2])
    };
    let f = (v - a.0) / (b.0 - a.0);
    let l = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
    RGBColor(l(a.1 .0, b.1 .0), l(a.1 .1, b.1 .1), l(a.1 .2, b.1 .2))
}

/// Renders the heat map as PNG bytes.
pub fn render_heat_map_png(g: &GridResult) -> Result<Vec<u8>> {
    register_font()?;
    let (cell_w, cell_h) = (92i32, 34i32);
    let (left, top) = (64i32, 70i32);
    let panel_w = left + cell_w * COLUMNS.len() as i32 + 24;
    let panel_h = top + cell_h * GRID_HOURS.len() as i32 + 16;
    let cols = 2usize;
    let rows = g.rows.len().div_ceil(cols);
    let (w, h) = (
        (panel_w * cols as i32) as u32,
        (panel_h * rows as i32 + 40) as u32,
    );
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let title = format!(
            "Top-1 recall (25 m), town seed {}: queries on day 3 against 08:30 d1 + 15:00 d2",
            g.seeds.0
        );
        root.draw(&Text::new(title, (12, 10), (FONT_FAMILY, 18)))
            .map_err(plot_error)?;
        for (ri, row) in g.rows.iter().enumerate() {
            let ox = panel_w * (ri % cols) as i32;
            let oy = 40 + panel_h * (ri / cols) as i32;
            root.draw(&Text::new(
                row.clone(),
                (ox + left, oy + 6),
                (FONT_FAMILY, 17).into_font().style(FontStyle::Bold),
            ))
            .map_err(plot_error)?;
            for (ci, (_, _, head)) in COLUMNS.iter().enumerate() {
                root.draw(&Text::new(
                    head.to_string(),
                    (ox + left + ci as i32 * cell_w + 4, oy + top - 22),
                    (FONT_FAMILY, 13),
                ))
                .map_err(plot_error)?;
            }
            for (hi, &hour) in GRID_HOURS.iter().enumerate() {
                let y0 = oy + top + hi as i32 * cell_h;
                let m = (hour * 60.0).round() as i64;
                root.draw(&Text::new(
                    format!("{:02}:{:02}", m / 60, m % 60),
                    (ox + 10, y0 + 9),
                    (FONT_FAMILY, 14),
                ))
                .map_err(plot_error)?;
                for (ci, (climate, cond, _)) in COLUMNS.iter().enumerate() {
                    let x0 = ox + left + ci as i32 * cell_w;
                    let value = g
                        .cells
                        .iter()
                        .find(|c| {
                            c.cell.climate == *climate
                                && c.cell.condition == *cond
                                && c.cell.hour == hour
                        })
                        .and_then(|c| c.measures.iter().find(|m| &m.row == row))
                        .map(|m| m.top1);
                    let rect = [(x0, y0), (x0 + cell_w - 2, y0 + cell_h - 2)];
                    match value {
                        Some(v) => {
                            root.draw(&Rectangle::new(rect, colour(v).filled()))
                                .map_err(plot_error)?;
                            let ink = if v > 0.55 { BLACK } else { WHITE };
                            root.draw(&Text::new(
                                format!("{v:.2}"),
                                (x0 + cell_w / 2 - 16, y0 + 9),
                                (FONT_FAMILY, 15).into_font().color(&ink),
                            ))
                            .map_err(plot_error)?;
                        }
                        None => {
                            root.draw(&Rectangle::new(rect, RGBColor(235, 235, 235).filled()))
                                .map_err(plot_error)?;
                        }
                    }
                }
            }
        }
        root.present().map_err(plot_error)?;
    }
    encode_rgb_png(w, h, rgb)
}

/// Writes [`render_heat_map_png`] to `path` atomically.
pub fn write_heat_map(g: &GridResult, path: &Path) -> Result<()> {
    write_bytes_atomic(path, &render_heat_map_png(g)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heat_map_has_one_panel_per_row_and_decodes() {
        use crate::eval::condition_grid::{grid_cells, CellMeasure, CellResult};
        let rows = vec![
            "minmax".to_string(),
            "clahe".to_string(),
            "shin".to_string(),
        ];
        let cells = grid_cells()
            .into_iter()
            .map(|cell| CellResult {
                time: cell.time(),
                cell,
                sequence: "s".into(),
                queries: 10,
                database: 20,
                same_drive_as: None,
                measures: rows
                    .iter()
                    .map(|r| CellMeasure {
                        row: r.clone(),
                        top1: cell.hour / 24.0,
                        top5: 0.5,
                        top10: 0.6,
                        pr_auc: 0.3,
                        mean_query_features: 100.0,
                    })
                    .collect(),
            })
            .collect();
        let g = GridResult {
            cells,
            rows,
            database: Vec::new(),
            training: Vec::new(),
            seeds: (1, 2),
            version: "test".into(),
        };
        let png = render_heat_map_png(&g).unwrap();
        let img = image::load_from_memory(&png).unwrap();
        // Two panels side by side, two rows of panels for three rows.
        assert!(
            img.width() > 1000 && img.height() > 600,
            "{}x{}",
            img.width(),
            img.height()
        );
    }

    #[test]
    fn colours_run_from_blue_to_yellow() {
        assert_eq!(colour(0.0), RGBColor(30, 30, 110));
        assert_eq!(colour(1.0), RGBColor(250, 230, 60));
        assert_eq!(colour(2.0), colour(1.0));
    }
}
