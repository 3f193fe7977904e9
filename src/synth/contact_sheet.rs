//! A contact sheet of a written world: the same places at each time of day side by side.
//!
//! Rows are places spread evenly along the route of the first sequence (skipping
//! [`SheetParams::skip`] of its length at each end); columns are the sequences in the order
//! given; each cell is the sequence's frame nearest (x–y) to the row's place, min–max
//! normalised to 8 bits on its own ([`Rescale::MinMax`], the paper's AGC baseline) and
//! downscaled with a Triangle filter. Cells are separated by 4-pixel black gutters. The frames
//! are read through the project's own loader ([`Dataset`]), so any folder in the STheReO
//! layout works. [`SheetParams::reference`] adds a last column of other frames (one per row,
//! in order, normalised the same way): real frames of the camera, for comparison.

use std::path::Path;

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::frame::GrayImage;
use crate::preprocess::{Preprocessor, Rescale};

/// Layout of a contact sheet.
#[derive(Clone, Debug)]
pub struct SheetParams {
    /// Number of places (rows), ≥ 1.
    pub places: usize,
    /// Width of one cell in pixels (the height follows the frames' aspect ratio), ≥ 8.
    pub cell_width: u32,
    /// Share of the route skipped at each end, in [0, 0.5).
    pub skip: f64,
    /// Frames of a last column, one per row (used in order, as many as there are rows).
    pub reference: Vec<std::path::PathBuf>,
}

impl Default for SheetParams {
    fn default() -> Self {
        Self {
            places: 4,
            cell_width: 256,
            skip: 0.08,
            reference: Vec::new(),
        }
    }
}

/// `n` frames spread evenly over the image files (`*.png`, `*.tif`, `*.tiff`) of `dir`, in
/// file-name order.
pub fn reference_frames(dir: &Path, n: usize) -> Result<Vec<std::path::PathBuf>> {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .is_some_and(|x| matches!(x.to_str(), Some("png" | "tif" | "tiff")))
        })
        .collect();
    files.sort();
    if files.len() < n.max(1) {
        return Err(Error::param(
            "reference",
            format!(
                "{} holds {} frames, {n} are needed",
                dir.display(),
                files.len()
            ),
        ));
    }
    Ok((0..n)
        .map(|i| files[(2 * i + 1) * files.len() / (2 * n)].clone())
        .collect())
}

const GUTTER: u32 = 4;

/// Builds the contact sheet of sequences `names` (e.g. `synth_morning`) under `dir`.
pub fn contact_sheet(dir: &Path, names: &[String], params: &SheetParams) -> Result<GrayImage> {
    if names.is_empty() {
        return Err(Error::param("names", "no sequence given"));
    }
    if params.places == 0 || params.cell_width < 8 || !(0.0..0.5).contains(&params.skip) {
        return Err(Error::param(
            "params",
            format!("{params:?}: need places ≥ 1, cell_width ≥ 8, skip in [0, 0.5)"),
        ));
    }
    if !params.reference.is_empty() && params.reference.len() < params.places {
        return Err(Error::param(
            "reference",
            format!(
                "{} reference frames for {} rows",
                params.reference.len(),
                params.places
            ),
        ));
    }
    let data = Dataset::open(dir)?;
    let seqs = names
        .iter()
        .map(|n| data.sequence(n))
        .collect::<Result<Vec<_>>>()?;
    for s in &seqs {
        if s.is_empty() {
            return Err(Error::param(
                "names",
                format!("sequence {} has no frames", s.name),
            ));
        }
    }
    // Arc length along the first sequence.
    let first = seqs[0].positions_xy();
    let mut arc = vec![0.0f64];
    for w in first.windows(2) {
        let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        arc.push(arc.last().unwrap() + d);
    }
    let total = *arc.last().unwrap();
    let mut cells: Vec<Vec<GrayImage>> = Vec::new();
    for r in 0..params.places {
        let f = if params.places == 1 {
            0.5
        } else {
            params.skip + (1.0 - 2.0 * params.skip) * r as f64 / (params.places - 1) as f64
        };
        let target = f * total;
        let i0 = arc.partition_point(|&s| s < target).min(first.len() - 1);
        let place = first[i0];
        let mut row = Vec::new();
        for s in &seqs {
            let xy = s.positions_xy();
            let j = (0..xy.len())
                .min_by(|&a, &b| {
                    let da = (xy[a][0] - place[0]).powi(2) + (xy[a][1] - place[1]).powi(2);
                    let db = (xy[b][0] - place[0]).powi(2) + (xy[b][1] - place[1]).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap();
            row.push(cell(&s.frames[j].load()?, params.cell_width)?);
        }
        if let Some(path) = params.reference.get(r) {
            let frame = crate::frame::ThermalFrame::load(path)?;
            let c = cell(&frame, params.cell_width)?;
            // The reference keeps the row's height (cropped or padded at the bottom).
            let h = row[0].height();
            let mut fitted = GrayImage::new(params.cell_width, h);
            for (x, y, p) in c.enumerate_pixels() {
                if y < h {
                    fitted.put_pixel(x, y, *p);
                }
            }
            row.push(fitted);
        }
        cells.push(row);
    }
    let cell_h = cells[0][0].height();
    let (cols, rows) = (cells[0].len() as u32, params.places as u32);
    let mut sheet = GrayImage::new(
        cols * params.cell_width + (cols - 1) * GUTTER,
        rows * cell_h + (rows - 1) * GUTTER,
    );
    for (r, row) in cells.iter().enumerate() {
        for (c, cell) in row.iter().enumerate() {
            let (x0, y0) = (
                c as u32 * (params.cell_width + GUTTER),
                r as u32 * (cell_h + GUTTER),
            );
            for (x, y, p) in cell.enumerate_pixels() {
                if y < cell_h {
                    sheet.put_pixel(x0 + x, y0 + y, *p);
                }
            }
        }
    }
    Ok(sheet)
}

/// One cell: min–max to 8 bits, resized to `width` (aspect kept).
fn cell(frame: &crate::frame::ThermalFrame, width: u32) -> Result<GrayImage> {
    let g = Rescale::MinMax.apply(frame)?;
    let h = ((width as u64 * g.height() as u64) / g.width().max(1) as u64).max(1) as u32;
    Ok(image::imageops::resize(
        &g,
        width,
        h,
        image::imageops::FilterType::Triangle,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        let d = std::env::temp_dir();
        assert!(contact_sheet(&d, &[], &SheetParams::default()).is_err());
        let p = SheetParams {
            places: 0,
            ..SheetParams::default()
        };
        assert!(contact_sheet(&d, &["x".into()], &p).is_err());
    }
}
