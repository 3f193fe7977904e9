//! A Canny edge detector that reproduces MATLAB's `edge(I, 'canny', [low high])`
//! (Image Processing Toolbox `edge.m`, R2012 and later), because APCE is defined with it.
//!
//! The exact algorithm, for an image `I` in [0, 1] (8-bit input divided by 255, as
//! `im2double`):
//! 1. Kernels, σ = √2: `g(x) = exp(−x²/2σ²)` for `x = −⌈4σ⌉ … ⌈4σ⌉` (13 taps), normalised to
//!    sum 1; `g′ = gradient(g)` (central differences inside, one-sided at the two ends), its
//!    positive taps rescaled to sum +1 and its negative taps to sum −1.
//! 2. `GX = (I ⊛_y g) ⊛_x g′`, `GY = (I ⊛_x g) ⊛_y g′`: true convolutions (kernel flipped)
//!    with replicate borders, so `GX > 0` where intensity grows to the right and `GY > 0`
//!    where it grows downwards.
//! 3. `M = hypot(GX, GY) / max(hypot)`: thresholds are relative to the strongest gradient.
//!    (One deviation: when the largest magnitude is below 1e-9, i.e. the image is flat up to
//!    rounding, `M = 0` and there are no edges; MATLAB would normalise the rounding noise.)
//! 4. Non-maximum suppression with linear interpolation along the gradient, in MATLAB's four
//!    direction sectors, border pixels excluded; a pixel survives when `M ≥` both interpolated
//!    neighbours.
//! 5. Hysteresis: weak pixels are survivors with `M > low`; an edge is every 8-connected
//!    component of weak pixels that holds at least one pixel with `M > high`.

use crate::frame::GrayImage;

/// Largest gradient magnitude (per unit intensity in [0, 1]) still considered rounding noise.
const FLAT_GRADIENT: f64 = 1e-9;

/// The gradient, its normalised magnitude and the non-maximum-suppression survivors of an
/// image: everything in Canny that does not depend on the thresholds, so that an edge map for
/// many threshold pairs costs one hysteresis pass each.
#[derive(Clone, Debug)]
pub struct CannyGradient {
    width: usize,
    height: usize,
    /// Normalised gradient magnitude, row-major.
    magnitude: Vec<f64>,
    /// Indices of the local maxima along the gradient with a non-zero magnitude, ascending.
    candidates: Vec<u32>,
}

/// Reusable buffers for [`CannyGradient::edge_pixels`].
#[derive(Clone, Debug, Default)]
pub struct HysteresisScratch {
    stamp: Vec<u32>,
    generation: u32,
}

fn kernels(sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let extent = (4.0 * sigma).ceil() as i64;
    let mut g: Vec<f64> = (-extent..=extent)
        .map(|x| (-(x * x) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = g.iter().sum();
    for v in &mut g {
        *v /= s;
    }
    let n = g.len();
    let mut d = vec![0.0; n];
    d[0] = g[1] - g[0];
    d[n - 1] = g[n - 1] - g[n - 2];
    for i in 1..n - 1 {
        d[i] = (g[i + 1] - g[i - 1]) / 2.0;
    }
    let pos: f64 = d.iter().filter(|&&v| v > 0.0).sum();
    let neg: f64 = d.iter().filter(|&&v| v < 0.0).sum::<f64>().abs();
    for v in &mut d {
        if *v > 0.0 {
            *v /= pos;
        } else if *v < 0.0 {
            *v /= neg;
        }
    }
    (g, d)
}

/// 1-D convolution with replicate borders along x (`horizontal`) or y:
/// `out(p) = Σ_j src(p − j·e) k(j + r)`, `j = −r … r`.
fn convolve(src: &[f64], w: usize, h: usize, k: &[f64], horizontal: bool) -> Vec<f64> {
    let r = k.len() / 2;
    let mut out = vec![0.0; w * h];
    if w == 0 || h == 0 {
        return out;
    }
    if horizontal {
        let mut padded = vec![0.0; w + 2 * r];
        for y in 0..h {
            let row = &src[y * w..y * w + w];
            for (i, p) in padded.iter_mut().enumerate() {
                *p = row[(i as i64 - r as i64).clamp(0, w as i64 - 1) as usize];
            }
            let dst = &mut out[y * w..y * w + w];
            for (x, d) in dst.iter_mut().enumerate() {
                // padded[x + r − j] = src(x − j); tap index i = j + r.
                let window = &padded[x..x + 2 * r + 1];
                *d = window.iter().rev().zip(k).map(|(a, b)| a * b).sum();
            }
        }
    } else {
        for (i, &kv) in k.iter().enumerate() {
            let j = i as i64 - r as i64;
            for y in 0..h {
                let sy = (y as i64 - j).clamp(0, h as i64 - 1) as usize;
                let (srow, drow) = (&src[sy * w..sy * w + w], &mut out[y * w..y * w + w]);
                for (d, s) in drow.iter_mut().zip(srow) {
                    *d += s * kv;
                }
            }
        }
    }
    out
}

impl CannyGradient {
    /// Computes steps 1–4 for an 8-bit image with MATLAB's default σ = √2.
    pub fn new(image: &GrayImage) -> Self {
        Self::with_sigma(image, std::f64::consts::SQRT_2)
    }

    /// Computes steps 1–4 with a given σ (> 0).
    pub fn with_sigma(image: &GrayImage, sigma: f64) -> Self {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let img: Vec<f64> = image
            .as_raw()
            .iter()
            .map(|&v| f64::from(v) / 255.0)
            .collect();
        let (g, d) = kernels(sigma);
        let gx = convolve(&convolve(&img, w, h, &g, false), w, h, &d, true);
        let gy = convolve(&convolve(&img, w, h, &g, true), w, h, &d, false);
        let mut magnitude: Vec<f64> = gx.iter().zip(&gy).map(|(a, b)| a.hypot(*b)).collect();
        let max = magnitude.iter().copied().fold(0.0, f64::max);
        // A numerically flat image (rounding noise only) has no edges; MATLAB would
        // normalise that noise to 1 and find edges everywhere.
        if max < FLAT_GRADIENT {
            magnitude.iter_mut().for_each(|m| *m = 0.0);
        } else {
            for m in &mut magnitude {
                *m /= max;
            }
        }
        let mut local_max = vec![false; w * h];
        if w >= 3 && h >= 3 {
            let m = |x: usize, y: usize| magnitude[y * w + x];
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    let i = y * w + x;
                    let (ix, iy) = (gx[i], gy[i]);
                    let mag = magnitude[i];
                    // MATLAB's four sectors (cannyFindLocalMaxima), translated from
                    // column-major indexing: idx±m is x±1, idx±1 is y±1. A pixel on a sector
                    // boundary is tested in both sectors and kept if either keeps it, as
                    // MATLAB ORs the four passes.
                    let mut keep = false;
                    if (iy <= 0.0 && ix > -iy) || (iy >= 0.0 && ix < -iy) {
                        let d = (iy / ix).abs();
                        let n1 = m(x + 1, y) * (1.0 - d) + m(x + 1, y - 1) * d;
                        let n2 = m(x - 1, y) * (1.0 - d) + m(x - 1, y + 1) * d;
                        keep |= mag >= n1 && mag >= n2;
                    }
                    if (ix > 0.0 && -iy >= ix) || (ix < 0.0 && -iy <= ix) {
                        let d = (ix / iy).abs();
                        let n1 = m(x, y - 1) * (1.0 - d) + m(x + 1, y - 1) * d;
                        let n2 = m(x, y + 1) * (1.0 - d) + m(x - 1, y + 1) * d;
                        keep |= mag >= n1 && mag >= n2;
                    }
                    if (ix <= 0.0 && ix > iy) || (ix >= 0.0 && ix < iy) {
                        let d = (ix / iy).abs();
                        let n1 = m(x, y - 1) * (1.0 - d) + m(x - 1, y - 1) * d;
                        let n2 = m(x, y + 1) * (1.0 - d) + m(x + 1, y + 1) * d;
                        keep |= mag >= n1 && mag >= n2;
                    }
                    if (iy < 0.0 && ix <= iy) || (iy > 0.0 && ix >= iy) {
                        let d = (iy / ix).abs();
                        let n1 = m(x - 1, y) * (1.0 - d) + m(x - 1, y - 1) * d;
                        let n2 = m(x + 1, y) * (1.0 - d) + m(x + 1, y + 1) * d;
                        keep |= mag >= n1 && mag >= n2;
                    }
                    // With ix = iy = 0 no sector applies: never a maximum, as in MATLAB.
                    local_max[i] = keep;
                }
            }
        }
        let candidates = (0..w * h)
            .filter(|&i| local_max[i] && magnitude[i] > 0.0)
            .map(|i| i as u32)
            .collect();
        Self {
            width: w,
            height: h,
            magnitude,
            candidates,
        }
    }

    /// Step 5: the edge map for thresholds `low < high` (relative, in [0, 1]), row-major.
    pub fn edges(&self, low: f64, high: f64) -> Vec<bool> {
        let mut map = vec![false; self.width * self.height];
        for i in self.edge_pixels(low, high, &mut HysteresisScratch::default()) {
            map[i as usize] = true;
        }
        map
    }

    /// Step 5 as a sorted list of edge pixel indices, reusing `scratch` between calls so
    /// that many threshold pairs cost time in proportion to the local maxima, not the image.
    pub fn edge_pixels(&self, low: f64, high: f64, scratch: &mut HysteresisScratch) -> Vec<u32> {
        let (w, h) = (self.width, self.height);
        if scratch.stamp.len() != w * h {
            scratch.stamp = vec![0; w * h];
            scratch.generation = 0;
        }
        // Two generations per call: 2g+1 marks weak pixels, 2g+2 marks edge pixels.
        scratch.generation += 1;
        let weak_mark = 2 * scratch.generation - 1;
        let edge_mark = weak_mark + 1;
        let stamp = &mut scratch.stamp;
        for &i in &self.candidates {
            if self.magnitude[i as usize] > low {
                stamp[i as usize] = weak_mark;
            }
        }
        let mut out = Vec::new();
        let mut stack = Vec::new();
        for &start in &self.candidates {
            let s = start as usize;
            if stamp[s] != weak_mark || self.magnitude[s] <= high {
                continue;
            }
            stamp[s] = edge_mark;
            stack.push(s);
            while let Some(i) = stack.pop() {
                out.push(i as u32);
                let (x, y) = (i % w, i / w);
                for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                    for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                        let j = ny * w + nx;
                        if stamp[j] == weak_mark {
                            stamp[j] = edge_mark;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height.
    pub fn height(&self) -> usize {
        self.height
    }
}

/// MATLAB's `edge(I, 'canny', [low high])` for an 8-bit image: a row-major edge map.
pub fn canny(image: &GrayImage, low: f64, high: f64) -> Vec<bool> {
    CannyGradient::new(image).edges(low, high)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_match_matlab() {
        let (g, d) = kernels(std::f64::consts::SQRT_2);
        assert_eq!(g.len(), 13);
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((g[6] - 0.282_095).abs() < 1e-3, "{}", g[6]);
        let pos: f64 = d.iter().filter(|&&v| v > 0.0).sum();
        let neg: f64 = d.iter().filter(|&&v| v < 0.0).sum();
        assert!((pos - 1.0).abs() < 1e-12 && (neg + 1.0).abs() < 1e-12);
        assert!(d[0] > 0.0 && d[12] < 0.0 && d[6] == 0.0);
    }

    #[test]
    fn vertical_step_gives_the_matlab_edge_columns() {
        let (w, h) = (40usize, 30usize);
        let data: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 20 { 50 } else { 200 })
            .collect();
        let img = GrayImage::from_raw(w as u32, h as u32, data).unwrap();
        let e = canny(&img, 0.2, 0.5);
        // The step lies between columns 19 and 20, whose magnitudes are equal; MATLAB's
        // non-maximum test is `≥`, so both survive: a two-pixel-wide edge.
        for y in 0..h {
            let cols: Vec<usize> = (0..w).filter(|&x| e[y * w + x]).collect();
            if y == 0 || y == h - 1 {
                assert!(cols.is_empty(), "border row {y}: {cols:?}");
            } else {
                assert_eq!(cols, vec![19, 20], "row {y}");
            }
        }
        // Nothing above the relative threshold 1.0.
        assert!(canny(&img, 0.99, 1.0).iter().all(|&v| !v));
    }

    #[test]
    fn flat_image_has_no_edges() {
        let img = GrayImage::from_pixel(20, 20, image::Luma([77]));
        assert!(canny(&img, 0.05, 0.1).iter().all(|&v| !v));
    }
}
