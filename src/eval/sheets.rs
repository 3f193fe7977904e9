//! The report's picture sheets (feature `plot`), drawn from a row's
//! [`RowPictures`](super::pictures::RowPictures):
//!
//! - the **retrieval sheet** (`sheets/<row>-retrievals.png`): one line per example query,
//!   three cells — the query, its top-1 database frame and the nearest database frame (the
//!   true place), each as the row's preprocessing gave it — with the top-1 framed green when
//!   it is within the main radius (correct) and red otherwise, and a caption with the query
//!   index and both distances;
//! - the **translation sheet** (`sheets/<row>-translations.png`, translator rows): the
//!   paper's Fig. 5, one line per example — the night frame (min-max), its translation, the
//!   day frame at the same place (min-max).
//!
//! Every image is scaled to [`CELL_WIDTH`] pixels wide (triangle filter); cells of a sheet
//! share the tallest scaled height, images are top-aligned in them. The images are composed
//! with `image`, the text drawn over them with plotters and the vendored font, as `plot.rs`
//! draws.

use plotters::prelude::*;

use super::pictures::RowPictures;
use super::plot::{encode_rgb_png, plot_error, register_font, FONT_FAMILY};
use crate::error::Result;
use crate::frame::GrayImage;

/// Width of one image cell, pixels.
pub const CELL_WIDTH: u32 = 256;

const MARGIN: u32 = 10;
const GAP: u32 = 8;
const HEADER: u32 = 56;
const CAPTION: u32 = 20;
const BORDER: u32 = 4;
const GREEN: [u8; 3] = [20, 160, 60];
const RED: [u8; 3] = [210, 40, 40];

/// One cell of a sheet: an image and the colour of its frame, if framed.
type Cell<'a> = (&'a GrayImage, Option<[u8; 3]>);

/// One line of a sheet: a caption and up to three cells (an empty one stays blank).
struct Line<'a> {
    caption: String,
    caption_colour: RGBColor,
    cells: Vec<Option<Cell<'a>>>,
}

fn scaled_height(img: &GrayImage) -> u32 {
    ((f64::from(img.height()) * f64::from(CELL_WIDTH) / f64::from(img.width().max(1))).round()
        as u32)
        .max(1)
}

/// Draws `title`, the column `heads` and the `lines` into PNG bytes.
fn render(title: &str, heads: &[&str], lines: &[Line<'_>]) -> Result<Vec<u8>> {
    register_font()?;
    let columns = heads.len() as u32;
    let cell_h = lines
        .iter()
        .flat_map(|l| l.cells.iter().flatten())
        .map(|(img, _)| scaled_height(img))
        .max()
        .unwrap_or(1);
    let line_h = CAPTION + cell_h + GAP;
    let width = 2 * MARGIN + columns * CELL_WIDTH + (columns - 1) * GAP;
    let height = HEADER + lines.len() as u32 * line_h + MARGIN;
    let mut canvas = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    let cell_x = |c: u32| MARGIN + c * (CELL_WIDTH + GAP);
    let line_y = |i: u32| HEADER + i * line_h + CAPTION;
    for (i, line) in lines.iter().enumerate() {
        for (c, cell) in line.cells.iter().enumerate() {
            let Some((img, border)) = cell else { continue };
            let (x0, y0) = (cell_x(c as u32), line_y(i as u32));
            let small = image::imageops::resize(
                *img,
                CELL_WIDTH,
                scaled_height(img),
                image::imageops::FilterType::Triangle,
            );
            for (x, y, p) in small.enumerate_pixels() {
                canvas.put_pixel(x0 + x, y0 + y, image::Rgb([p[0]; 3]));
            }
            if let Some(colour) = border {
                let (w, h) = small.dimensions();
                for y in 0..h {
                    for x in 0..w {
                        if x < BORDER || y < BORDER || x + BORDER >= w || y + BORDER >= h {
                            canvas.put_pixel(x0 + x, y0 + y, image::Rgb(*colour));
                        }
                    }
                }
            }
        }
    }
    let mut rgb = canvas.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.draw(&Text::new(
            title.to_string(),
            (MARGIN as i32, 8),
            (FONT_FAMILY, 17).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_error)?;
        for (c, head) in heads.iter().enumerate() {
            root.draw(&Text::new(
                head.to_string(),
                (cell_x(c as u32) as i32, 34),
                (FONT_FAMILY, 14),
            ))
            .map_err(plot_error)?;
        }
        for (i, line) in lines.iter().enumerate() {
            root.draw(&Text::new(
                line.caption.clone(),
                (MARGIN as i32, (line_y(i as u32) - CAPTION + 3) as i32),
                (FONT_FAMILY, 13).into_font().color(&line.caption_colour),
            ))
            .map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    encode_rgb_png(width, height, rgb)
}

/// The retrieval sheet of row `label` as PNG bytes; `None` when the row kept no examples.
pub fn render_retrieval_sheet(label: &str, p: &RowPictures) -> Result<Option<Vec<u8>>> {
    if p.retrievals.is_empty() {
        return Ok(None);
    }
    let correct = p.retrievals.iter().filter(|e| e.correct).count();
    let title = format!(
        "{label}: {} queries evenly spread, {correct} with a correct top-1 (within {} m)",
        p.retrievals.len(),
        p.radius_m
    );
    let lines: Vec<Line<'_>> = p
        .retrievals
        .iter()
        .map(|e| {
            let colour = if e.correct { GREEN } else { RED };
            let verdict = if e.correct { "correct" } else { "wrong" };
            let caption = match &e.top1 {
                Some((d, dist, _)) => format!(
                    "query {}: top-1 = database frame {d}, {dist:.1} m away, {verdict}; nearest \
                     frame {} at {:.1} m",
                    e.query, e.nearest.0, e.nearest.1
                ),
                None => format!(
                    "query {}: nothing retrieved (no features); nearest frame {} at {:.1} m",
                    e.query, e.nearest.0, e.nearest.1
                ),
            };
            Line {
                caption,
                caption_colour: RGBColor(colour[0], colour[1], colour[2]),
                cells: vec![
                    Some((&e.query_image, None)),
                    e.top1.as_ref().map(|(_, _, img)| (img, Some(colour))),
                    Some((&e.nearest.2, None)),
                ],
            }
        })
        .collect();
    render(
        &title,
        &[
            "query",
            "top-1 (green: correct, red: wrong)",
            "nearest true place",
        ],
        &lines,
    )
    .map(Some)
}

/// The translation sheet (the paper's Fig. 5) of row `label` as PNG bytes; `None` for a row
/// without translation examples.
pub fn render_translation_sheet(label: &str, p: &RowPictures) -> Result<Option<Vec<u8>>> {
    if p.translations.is_empty() {
        return Ok(None);
    }
    let lines: Vec<Line<'_>> = p
        .translations
        .iter()
        .map(|e| Line {
            caption: format!(
                "query {}; day frame {:.1} m from it",
                e.query, e.day_distance_m
            ),
            caption_colour: RGBColor(40, 40, 40),
            cells: vec![
                Some((&e.night, None)),
                Some((&e.translated, None)),
                Some((&e.day, None)),
            ],
        })
        .collect();
    render(
        &format!("{label}: night frames, their translations, the day frames of the same places"),
        &["night (min-max)", "translated", "day, same place (min-max)"],
        &lines,
    )
    .map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::pictures::{RetrievalExample, TranslationExample};

    fn img(w: u32, h: u32, v: u8) -> GrayImage {
        GrayImage::from_pixel(w, h, image::Luma([v]))
    }

    #[test]
    fn sheets_have_one_line_per_example_and_mark_the_top1() {
        let example = |q: usize, correct: bool| RetrievalExample {
            query: q,
            query_image: img(640, 400, 90),
            top1: Some((q + 1, 3.0, img(640, 512, 128))),
            nearest: (q, 1.0, img(640, 512, 200)),
            correct,
        };
        let p = RowPictures {
            radius_m: 25.0,
            retrievals: vec![example(0, true), example(7, false)],
            translations: vec![TranslationExample {
                query: 0,
                night: img(640, 400, 10),
                translated: img(640, 400, 100),
                day: img(640, 400, 250),
                day_distance_m: 1.5,
            }],
        };
        let png = render_retrieval_sheet("minmax", &p).unwrap().unwrap();
        let sheet = image::load_from_memory(&png).unwrap().to_rgb8();
        // 640×512 scales to 256×205, the tallest cell; two lines.
        let line_h = CAPTION + 205 + GAP;
        assert_eq!(sheet.height(), HEADER + 2 * line_h + MARGIN);
        assert_eq!(sheet.width(), 2 * MARGIN + 3 * CELL_WIDTH + 2 * GAP);
        // The top-1 cell's border: green on the correct line, red on the wrong one.
        let x = MARGIN + CELL_WIDTH + GAP + 1;
        let y0 = HEADER + CAPTION + 1;
        assert_eq!(sheet.get_pixel(x, y0).0, GREEN);
        assert_eq!(sheet.get_pixel(x, y0 + line_h).0, RED);
        // Inside the cells: the images' grey values.
        assert_eq!(sheet.get_pixel(x + 100, y0 + 100).0, [128; 3]);
        assert_eq!(sheet.get_pixel(MARGIN + 100, y0 + 100).0, [90; 3]);
        let png = render_translation_sheet("t", &p).unwrap().unwrap();
        let sheet = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(sheet.height(), HEADER + (CAPTION + 160 + GAP) + MARGIN);
        let empty = RowPictures::default();
        assert!(render_retrieval_sheet("x", &empty).unwrap().is_none());
        assert!(render_translation_sheet("x", &empty).unwrap().is_none());
    }
}
