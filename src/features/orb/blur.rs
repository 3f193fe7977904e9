//! The 7 × 7 Gaussian smoothing (σ = 2) applied to each level before the binary tests.
//!
//! ORB smooths the patch before comparing pixel pairs (Rublee et al. 2011, section 4.1);
//! OpenCV calls `GaussianBlur(level, level, Size(7, 7), 2, 2, BORDER_REFLECT_101)` on each
//! pyramid level in place. Because the level is a sub-matrix of the pyramid buffer and the
//! border flag lacks `BORDER_ISOLATED`, OpenCV 4.x takes its generic floating-point separable
//! filter, not its fixed-point Gaussian: a row pass `r = Σ_k g_k · p[x + k − 3]` accumulated
//! in single precision with fused multiply-adds from `k = 0`, then a column pass
//! `s = g_3 · r[y] + Σ_{k=1..3} g_{3+k} · (r[y + k] + r[y − k])`, also fused, rounded half to
//! even and saturated to 8 bits. The kernel is `g_k = e^{−(k−3)²/8} / Σ_j e^{−(j−3)²/8}`
//! computed in double precision and rounded to single (OpenCV's `getGaussianKernel`). We
//! reproduce that arithmetic so that the blurred values, and therefore the descriptor bits
//! that compare equal pixels, agree with OpenCV's; pixels outside the level come from the
//! plane's reflected margin, as in OpenCV.

use super::plane::Plane;
use crate::features::simd::Avx2FmaToken;

/// Kernel half-width.
pub(crate) const RADIUS: usize = 3;

/// The 7-tap Gaussian kernel with σ = 2 (OpenCV `getGaussianKernel(7, 2, CV_32F)`).
pub(crate) fn kernel() -> [f32; 7] {
    let scale2 = -0.125 / (2.0f64 * 2.0);
    let t: [f64; 3] = std::array::from_fn(|i| {
        let x = (2 * i) as f64 - 6.0;
        (x * x * scale2).exp()
    });
    let sum = (t[0] + t[1] + t[2]) * 2.0 + 1.0;
    let mul = 1.0 / sum;
    let side: [f32; 3] = std::array::from_fn(|i| (t[i] * mul) as f32);
    [
        side[0], side[1], side[2], mul as f32, side[2], side[1], side[0],
    ]
}

/// A rectangle `x0..x1 × y0..y1` in level coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rect {
    /// First column.
    pub x0: isize,
    /// First row.
    pub y0: isize,
    /// One past the last column.
    pub x1: isize,
    /// One past the last row.
    pub y1: isize,
}

/// Reusable buffers: the row-filtered lines of the current window.
#[derive(Clone, Debug, Default)]
pub(crate) struct BlurScratch {
    lines: Vec<f32>,
    source: Vec<f32>,
}

/// Writes into `dst` (given `src`'s geometry) the smoothed pixels of `src` inside `rect`, and
/// `src`'s own pixels where `rect` reaches into the margin (OpenCV blurs the level only). Other
/// pixels of `dst` are left unspecified. With `avx2_fma` the vector path runs (same pixels).
pub(crate) fn blur_region(
    src: &Plane,
    dst: &mut Plane,
    rect: Rect,
    scratch: &mut BlurScratch,
    avx2_fma: Option<Avx2FmaToken>,
) {
    dst.reshape(src.width(), src.height(), src.border());
    let b = src.border() as isize;
    let (w, h) = (src.width() as isize, src.height() as isize);
    let rect = Rect {
        x0: rect.x0.max(-b),
        y0: rect.y0.max(-b),
        x1: rect.x1.min(w + b),
        y1: rect.y1.min(h + b),
    };
    if rect.x0 >= rect.x1 || rect.y0 >= rect.y1 {
        return;
    }
    let inner = Rect {
        x0: rect.x0.max(0),
        y0: rect.y0.max(0),
        x1: rect.x1.min(w),
        y1: rect.y1.min(h),
    };
    if inner != rect {
        for y in rect.y0..rect.y1 {
            let (i, j) = (src.index(rect.x0, y), src.index(rect.x1, y));
            dst.data_mut()[i..j].copy_from_slice(&src.data()[i..j]);
        }
    }
    if inner.x0 >= inner.x1 || inner.y0 >= inner.y1 {
        return;
    }
    debug_assert!(src.border() >= RADIUS);
    let g = kernel();
    #[cfg(target_arch = "x86_64")]
    if let Some(token) = avx2_fma {
        // SAFETY: `token` proves AVX2 and FMA; `dst` was given `src`'s geometry at the top of
        // this function and `inner` is non-empty (checked just above) and clamped to
        // `0..width × 0..height`: `avx2::blur`'s bound.
        unsafe { avx2::blur(token, src, dst, inner, &g, scratch) };
        return;
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2_fma;
    blur_scalar(src, dst, inner, &g, scratch);
}

/// Single-precision fused multiply-add `a · b + c` with one rounding, computed exactly in
/// double precision (the product of two floats is exact there, the sum is rounded once
/// before the final rounding; this equals the fused result except in astronomically rare
/// double-rounding cases).
#[inline(always)]
fn fma(a: f32, b: f32, c: f32) -> f32 {
    (f64::from(a) * f64::from(b) + f64::from(c)) as f32
}

fn blur_scalar(src: &Plane, dst: &mut Plane, r: Rect, g: &[f32; 7], scratch: &mut BlurScratch) {
    let width = (r.x1 - r.x0) as usize;
    let rows = (r.y1 - r.y0) as usize + 2 * RADIUS;
    scratch.lines.resize(rows * width, 0.0);
    for j in 0..rows {
        let y = r.y0 - RADIUS as isize + j as isize;
        let base = src.index(r.x0 - RADIUS as isize, y);
        let line = &mut scratch.lines[j * width..(j + 1) * width];
        for (x, out) in line.iter_mut().enumerate() {
            let mut s = 0.0f32;
            for (k, &gk) in g.iter().enumerate() {
                s = fma(f32::from(src.data()[base + x + k]), gk, s);
            }
            *out = s;
        }
    }
    for y in 0..(r.y1 - r.y0) as usize {
        let line = |k: usize| &scratch.lines[(y + k) * width..(y + k + 1) * width];
        let out = dst.index(r.x0, r.y0 + y as isize);
        for x in 0..width {
            let mut s = g[3] * line(3)[x];
            for k in 1..=RADIUS {
                s = fma(g[3 + k], line(3 + k)[x] + line(3 - k)[x], s);
            }
            dst.data_mut()[out + x] = s.round_ties_even().clamp(0.0, 255.0) as u8;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{BlurScratch, Plane};
    use super::{Rect, RADIUS};
    use crate::features::simd::Avx2FmaToken;
    use std::arch::x86_64::*;

    /// The vector version of `blur_scalar`: 8 pixels per step (32 in the column pass), a ring
    /// of 7 row-filtered lines.
    ///
    /// # Safety
    /// `r` is non-empty and inside the interior of `dst`
    /// (`0 ≤ r.x0 < r.x1 ≤ dst.width()`, `0 ≤ r.y0 < r.y1 ≤ dst.height()`): the unchecked
    /// 8- and 32-byte stores write the pixels of `r` only. The reads of `src` (the window plus the
    /// radius) go through checked slices, and the unchecked loads from `scratch` stay inside
    /// the lengths it is resized to here. (AVX2 and FMA are proven by the token.)
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn blur(
        _: Avx2FmaToken,
        src: &Plane,
        dst: &mut Plane,
        r: Rect,
        g: &[f32; 7],
        scratch: &mut BlurScratch,
    ) {
        let width = (r.x1 - r.x0) as usize;
        let padded = width.div_ceil(8) * 8;
        scratch.lines.resize(7 * padded, 0.0);
        scratch.source.resize(padded + 2 * RADIUS + 8, 0.0);
        let gv: [__m256; 7] = [
            _mm256_set1_ps(g[0]),
            _mm256_set1_ps(g[1]),
            _mm256_set1_ps(g[2]),
            _mm256_set1_ps(g[3]),
            _mm256_set1_ps(g[4]),
            _mm256_set1_ps(g[5]),
            _mm256_set1_ps(g[6]),
        ];
        let rows = (r.y1 - r.y0) as usize;
        for j in 0..rows + 2 * RADIUS {
            // Row-filter source row y into ring slot j % 7.
            let y = r.y0 - RADIUS as isize + j as isize;
            let base = src.index(r.x0 - RADIUS as isize, y);
            let n = width + 2 * RADIUS;
            let s = &mut scratch.source;
            let px = &src.data()[base..base + n];
            let mut x = 0;
            while x + 8 <= n {
                let bytes = _mm_loadl_epi64(px.as_ptr().add(x) as *const __m128i);
                _mm256_storeu_ps(
                    s.as_mut_ptr().add(x),
                    _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(bytes)),
                );
                x += 8;
            }
            for (k, &v) in px.iter().enumerate().skip(x) {
                s[k] = f32::from(v);
            }
            let slot = &mut scratch.lines[(j % 7) * padded..(j % 7 + 1) * padded];
            let mut x = 0;
            while x < width {
                // Lanes past `width` read stale floats and are never stored to the image.
                let mut acc = _mm256_setzero_ps();
                for (k, gk) in gv.iter().enumerate() {
                    acc = _mm256_fmadd_ps(_mm256_loadu_ps(s.as_ptr().add(x + k)), *gk, acc);
                }
                _mm256_storeu_ps(slot.as_mut_ptr().add(x), acc);
                x += 8;
            }
            if j < 2 * RADIUS {
                continue;
            }
            // Column pass for output row y - 3, from ring slots (j-6..=j) % 7.
            let yo = j - 2 * RADIUS;
            let line = |k: usize| scratch.lines.as_ptr().add(((yo + k) % 7) * padded);
            let out = dst.index(r.x0, r.y0 + yo as isize);
            let column = |x: usize| {
                let v = |k: usize| _mm256_loadu_ps(line(k).add(x));
                let mut acc = _mm256_mul_ps(gv[3], v(3));
                acc = _mm256_fmadd_ps(gv[4], _mm256_add_ps(v(4), v(2)), acc);
                acc = _mm256_fmadd_ps(gv[5], _mm256_add_ps(v(5), v(1)), acc);
                acc = _mm256_fmadd_ps(gv[6], _mm256_add_ps(v(6), v(0)), acc);
                _mm256_cvtps_epi32(acc)
            };
            let mut x = 0;
            // 32 pixels per step: four blocks of 8, packed with saturation (the clamp to
            // 0..=255) and put back in order.
            let order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
            while x + 32 <= width {
                let ab = _mm256_packs_epi32(column(x), column(x + 8));
                let cd = _mm256_packs_epi32(column(x + 16), column(x + 24));
                let bytes = _mm256_permutevar8x32_epi32(_mm256_packus_epi16(ab, cd), order);
                _mm256_storeu_si256(
                    dst.data_mut().as_mut_ptr().add(out + x) as *mut __m256i,
                    bytes,
                );
                x += 32;
            }
            // Then blocks of 8; the last overlaps the previous one when the width is not a
            // multiple of 8 (the overlapped pixels get the same values again); narrower
            // windows are scalar.
            while width >= 8 && x < width {
                if x + 8 > width {
                    x = width - 8;
                }
                let i = column(x);
                let w16 = _mm256_packs_epi32(i, i); // lanes 0-3 | 4-7 duplicated per half
                let b8 = _mm256_packus_epi16(w16, w16);
                let lo = _mm256_castsi256_si128(b8);
                let hi = _mm256_extracti128_si256::<1>(b8);
                let bytes = _mm_unpacklo_epi32(lo, hi);
                _mm_storel_epi64(
                    dst.data_mut().as_mut_ptr().add(out + x) as *mut __m128i,
                    bytes,
                );
                x += 8;
            }
            while x < width {
                let v = |k: usize| *line(k).add(x);
                let mut s = g[3] * v(3);
                for k in 1..=RADIUS {
                    s = g[3 + k].mul_add(v(3 + k) + v(3 - k), s);
                }
                dst.data_mut()[out + x] = s.round_ties_even().clamp(0.0, 255.0) as u8;
                x += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised_and_symmetric() {
        let g = kernel();
        let sum: f32 = g.iter().sum();
        assert!((sum - 1.0).abs() < 1e-6);
        assert_eq!(g[0], g[6]);
        // 1 / (1 + 2(e^-1/8 + e^-1/2 + e^-9/8)).
        assert!((g[3] - 0.216_106).abs() < 1e-5, "{}", g[3]);
        assert!(g[0] < g[1] && g[1] < g[2] && g[2] < g[3]);
    }

    fn plane(pixels: &[u8], w: usize, h: usize) -> Plane {
        let mut p = Plane::default();
        p.load(pixels, w, h, 8, 8);
        p
    }

    #[test]
    fn flat_stays_flat_and_vector_equals_scalar() {
        let p = plane(&[77; 40 * 30], 40, 30);
        let mut out = Plane::default();
        let all = Rect {
            x0: 0,
            y0: 0,
            x1: 40,
            y1: 30,
        };
        blur_region(
            &p,
            &mut out,
            all,
            &mut BlurScratch::default(),
            Avx2FmaToken::detect(),
        );
        assert!((0..30).all(|y| out.row(y).iter().all(|&v| v == 77)));

        let (w, h) = (61, 37);
        let px: Vec<u8> = (0..w * h)
            .map(|i| ((i * 97 + i / w * 13) % 256) as u8)
            .collect();
        let p = plane(&px, w, h);
        let r = Rect {
            x0: 2,
            y0: 1,
            x1: 59,
            y1: 35,
        };
        let mut b = Plane::default();
        b.reshape(w, h, 8);
        blur_scalar(&p, &mut b, r, &kernel(), &mut BlurScratch::default());
        let mut results = vec![("dispatch", {
            let mut a = Plane::default();
            blur_region(
                &p,
                &mut a,
                r,
                &mut BlurScratch::default(),
                Avx2FmaToken::detect(),
            );
            a
        })];
        #[cfg(target_arch = "x86_64")]
        if let Some(token) = Avx2FmaToken::detect() {
            let mut a = Plane::default();
            a.reshape(w, h, 8);
            // SAFETY: `token` proves the features; `r` is non-empty and inside `a`'s interior.
            unsafe { avx2::blur(token, &p, &mut a, r, &kernel(), &mut BlurScratch::default()) };
            results.push(("avx2", a));
        }
        for (name, a) in &results {
            for y in 1..35 {
                assert_eq!(&a.row(y)[2..59], &b.row(y)[2..59], "{name} row {y}");
            }
        }
    }

    #[test]
    fn blur_matches_a_double_precision_reference_within_rounding() {
        let (w, h) = (24, 24);
        let px: Vec<u8> = (0..w * h).map(|i| ((i * 31) % 256) as u8).collect();
        let p = plane(&px, w, h);
        let mut out = Plane::default();
        let all = Rect {
            x0: 0,
            y0: 0,
            x1: 24,
            y1: 24,
        };
        blur_region(
            &p,
            &mut out,
            all,
            &mut BlurScratch::default(),
            Avx2FmaToken::detect(),
        );
        let g = kernel();
        for (x, y) in [(0isize, 0isize), (5, 7), (23, 23), (12, 1)] {
            let mut s = 0.0f64;
            for dy in -3..=3isize {
                for dx in -3..=3isize {
                    s += f64::from(g[(dx + 3) as usize])
                        * f64::from(g[(dy + 3) as usize])
                        * f64::from(p.at(x + dx, y + dy));
                }
            }
            let got = f64::from(out.at(x, y));
            assert!((got - s).abs() <= 0.5 + 1e-3, "({x},{y}): {got} vs {s}");
        }
    }

    #[test]
    fn margin_pixels_inside_the_rectangle_are_copied() {
        let (w, h) = (30, 30);
        let px: Vec<u8> = (0..w * h).map(|i| (i % 256) as u8).collect();
        let p = plane(&px, w, h);
        let mut out = Plane::default();
        let r = Rect {
            x0: -5,
            y0: -5,
            x1: 35,
            y1: 35,
        };
        blur_region(
            &p,
            &mut out,
            r,
            &mut BlurScratch::default(),
            Avx2FmaToken::detect(),
        );
        assert_eq!(out.at(-3, 4), p.at(-3, 4));
        assert_eq!(out.at(4, 32), p.at(4, 32));
    }
}
