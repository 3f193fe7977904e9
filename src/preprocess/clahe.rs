//! CLAHE — contrast-limited adaptive histogram equalisation (Zuiderveld, "Contrast Limited
//! Adaptive Histogram Equalization", Graphics Gems IV, 1994) — applied to the 8-bit image a
//! [`Rescale`] produces, with OpenCV's `cv::CLAHE` conventions so that results match the
//! STheReO tooling (`createCLAHE(2.0, (8, 8))` after a min-max or percentile stretch).
//!
//! The exact algorithm:
//! 1. If the image size is not a multiple of the tile grid, extend it on the right and bottom
//!    by `tiles − size mod tiles` pixels with reflect-101 borders (`gfedcb|abcdefgh|gfedcba`).
//!    Tile size `tw × th` = extended size / tiles; `A = tw·th`.
//! 2. Per tile, the 256-bin histogram. If `clip_limit > 0`: `limit = max(1, ⌊clip_limit·A/256⌋)`;
//!    every bin is cut at `limit`, the excess `E` is redistributed as `⌊E/256⌋` to every bin,
//!    then the remaining `r = E mod 256` one by one to bins `0, s, 2s, …` with
//!    `s = max(⌊256/r⌋, 1)`.
//! 3. The tile's lookup table is `lut[v] = round(cdf(v) · 255/A)`.
//! 4. Each pixel `(x, y)` of the original image interpolates bilinearly between the four
//!    nearest tiles' tables: `tx = x/tw − ½`, `x₁ = ⌊tx⌋`, `α = tx − x₁`, tiles `max(x₁, 0)` and
//!    `min(x₁ + 1, tiles_x − 1)`; likewise in y; the result is rounded half to even.
//!    (Computed in f32, as OpenCV does.)

use super::rescale::Rescale;
use super::Preprocessor;
use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};

/// CLAHE after a linear rescale.
#[derive(Clone, Debug, PartialEq)]
pub struct Clahe {
    rescale: Rescale,
    clip_limit: f64,
    tiles_x: u32,
    tiles_y: u32,
}

impl Clahe {
    /// CLAHE with OpenCV's default parameters used by STheReO scripts: min-max rescale, clip
    /// limit 2.0, 8 × 8 tiles.
    pub fn default_thermal() -> Self {
        Self {
            rescale: Rescale::MinMax,
            clip_limit: 2.0,
            tiles_x: 8,
            tiles_y: 8,
        }
    }

    /// CLAHE with a given rescale, clip limit (≥ 0; 0 disables clipping, i.e. plain adaptive
    /// equalisation) and tile grid (each side in 1..=256).
    pub fn new(rescale: Rescale, clip_limit: f64, tiles_x: u32, tiles_y: u32) -> Result<Self> {
        if !(clip_limit.is_finite() && clip_limit >= 0.0) {
            return Err(Error::param(
                "clip_limit",
                format!("{clip_limit} is not a finite number ≥ 0"),
            ));
        }
        if !(1..=256).contains(&tiles_x) || !(1..=256).contains(&tiles_y) {
            return Err(Error::param(
                "tiles",
                format!("{tiles_x}x{tiles_y} is outside 1..=256"),
            ));
        }
        Ok(Self {
            rescale,
            clip_limit,
            tiles_x,
            tiles_y,
        })
    }

    /// Applies CLAHE to an 8-bit image.
    pub fn equalise(&self, image: &GrayImage) -> GrayImage {
        clahe_u8(image, self.clip_limit, self.tiles_x, self.tiles_y)
    }
}

impl Preprocessor for Clahe {
    fn name(&self) -> String {
        format!(
            "clahe:{},{}x{}",
            self.clip_limit, self.tiles_x, self.tiles_y
        )
    }

    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        let stretched = self.rescale.apply(frame)?;
        Ok(self.equalise(&stretched))
    }
}

/// Reflect-101 index into `0..n` (n ≥ 1).
fn reflect101(i: i64, n: i64) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n - 1);
    let m = i.rem_euclid(period);
    (if m < n { m } else { period - m }) as usize
}

fn clahe_u8(image: &GrayImage, clip_limit: f64, tiles_x: u32, tiles_y: u32) -> GrayImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let src = image.as_raw();
    let (tx_n, ty_n) = (tiles_x as usize, tiles_y as usize);
    // OpenCV's padding (`CLAHE_Impl::apply`): when either side is not a multiple of its tile
    // count, *both* sides grow by `tiles − side % tiles` (reflect-101), so a side that was a
    // multiple gains a whole tile count of pixels.
    let (ext_w, ext_h) = if w % tx_n == 0 && h % ty_n == 0 {
        (w, h)
    } else {
        (w + tx_n - w % tx_n, h + ty_n - h % ty_n)
    };
    let (tw, th) = (ext_w / tx_n, ext_h / ty_n);
    let area = tw * th;
    let limit = if clip_limit > 0.0 {
        ((clip_limit * area as f64 / 256.0) as usize).max(1)
    } else {
        0
    };
    let lut_scale = 255.0f32 / area as f32;

    // Step 1–3: one lookup table per tile.
    let mut luts = vec![0u8; tx_n * ty_n * 256];
    for ty in 0..ty_n {
        for tx in 0..tx_n {
            let mut hist = [0usize; 256];
            for y in ty * th..(ty + 1) * th {
                let sy = reflect101(y as i64, h as i64);
                let row = &src[sy * w..sy * w + w];
                for x in tx * tw..(tx + 1) * tw {
                    let sx = if x < w {
                        x
                    } else {
                        reflect101(x as i64, w as i64)
                    };
                    hist[row[sx] as usize] += 1;
                }
            }
            if limit > 0 {
                let mut clipped = 0usize;
                for b in hist.iter_mut() {
                    if *b > limit {
                        clipped += *b - limit;
                        *b = limit;
                    }
                }
                let batch = clipped / 256;
                let mut residual = clipped - batch * 256;
                for b in hist.iter_mut() {
                    *b += batch;
                }
                if let Some(step) = 256usize.checked_div(residual) {
                    let step = step.max(1);
                    let mut i = 0;
                    while i < 256 && residual > 0 {
                        hist[i] += 1;
                        i += step;
                        residual -= 1;
                    }
                }
            }
            let lut = &mut luts[(ty * tx_n + tx) * 256..][..256];
            let mut sum = 0usize;
            for (v, out) in lut.iter_mut().enumerate() {
                sum += hist[v];
                *out = (sum as f32 * lut_scale).round_ties_even().clamp(0.0, 255.0) as u8;
            }
        }
    }

    // Step 4: bilinear interpolation between the tables of the four nearest tiles.
    let (inv_tw, inv_th) = (1.0f32 / tw as f32, 1.0f32 / th as f32);
    let columns: Vec<(usize, usize, f32)> = (0..w)
        .map(|x| {
            let txf = x as f32 * inv_tw - 0.5;
            let x1 = txf.floor();
            let a = txf - x1;
            let x1 = x1 as i64;
            let t1 = x1.max(0) as usize;
            let t2 = ((x1 + 1) as usize).min(tx_n - 1);
            (t1, t2, a)
        })
        .collect();
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        let tyf = y as f32 * inv_th - 0.5;
        let y1 = tyf.floor();
        let b = tyf - y1;
        let y1 = y1 as i64;
        let r1 = y1.max(0) as usize;
        let r2 = ((y1 + 1) as usize).min(ty_n - 1);
        let row = &src[y * w..y * w + w];
        let dst = &mut out[y * w..y * w + w];
        for x in 0..w {
            let (c1, c2, a) = columns[x];
            let v = row[x] as usize;
            let l = |r: usize, c: usize| f32::from(luts[(r * tx_n + c) * 256 + v]);
            let res = (l(r1, c1) * (1.0 - a) + l(r1, c2) * a) * (1.0 - b)
                + (l(r2, c1) * (1.0 - a) + l(r2, c2) * a) * b;
            dst[x] = res.round_ties_even().clamp(0.0, 255.0) as u8;
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).expect("one byte per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv() {
        let idx: Vec<usize> = (-3..9).map(|i| reflect101(i, 5)).collect();
        assert_eq!(idx, vec![3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0]);
    }

    #[test]
    fn single_tile_without_clip_is_global_equalisation() {
        // With one tile and no clipping, lut[v] = round(cdf(v)·255/N).
        let data: Vec<u8> = (0..64).map(|i| (i / 16) as u8 * 10).collect();
        let img = GrayImage::from_raw(8, 8, data).unwrap();
        let c = Clahe::new(Rescale::MinMax, 0.0, 1, 1).unwrap();
        let out = c.equalise(&img);
        let mut values: Vec<u8> = out.as_raw().clone();
        values.dedup();
        assert_eq!(values, vec![64, 128, 191, 255]);
    }

    #[test]
    fn flat_image_gives_a_flat_image() {
        let img = GrayImage::from_pixel(37, 23, image::Luma([90]));
        let out = Clahe::default_thermal().equalise(&img);
        assert!(out.as_raw().iter().all(|&v| v == out.as_raw()[0]));
        assert_eq!(out.dimensions(), (37, 23));
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(Clahe::new(Rescale::MinMax, -1.0, 8, 8).is_err());
        assert!(Clahe::new(Rescale::MinMax, 2.0, 0, 8).is_err());
        assert!(Clahe::new(Rescale::MinMax, f64::NAN, 8, 8).is_err());
    }
}
