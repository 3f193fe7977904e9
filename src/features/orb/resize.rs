//! Bilinear down-scaling, bit-exact with OpenCV's `resize(.., INTER_LINEAR_EXACT)` on 8-bit
//! images (the interpolation ORB 4.x uses to build its pyramid).
//!
//! The algorithm (OpenCV `imgproc/src/resize.cpp`, `resize_bitExact` with
//! `interpolationLinear` and the `ufixedpoint16` type):
//!
//! * for destination column `dx` the source coordinate is
//!   `f = (dx + 0.5) · (src_w / dst_w) − 0.5`, computed in IEEE double precision, where the
//!   ratio is `1 / (dst_w / src_w)`; with `i = ⌊f⌋`, the weights are
//!   `c1 = round_half_even((f − i) · 256)` and `c0 = 256 − c1` (8 fractional bits);
//!   destinations left of the first source pixel (`i < 0`) or right of the last
//!   (`i ≥ src_w − 1`) take the edge pixel (`c0 = 256`, `c1 = 0`); rows work the same way;
//! * a horizontal pass gives `h = c0 · p[i] + c1 · p[i+1]` exactly (8.8 fixed point), the
//!   vertical pass `out = (r0 · h[j] + r1 · h[j+1] + 2^15) >> 16`.
//!
//! All of it is exact integer arithmetic, so the result does not depend on the evaluation
//! order, which lets the AVX2 path use 16-bit multiply-adds.

use super::plane::Plane;
use crate::features::simd::Avx2Token;

/// Interpolation weights along one axis: for destination index `d`, the source index `ofs[d]`
/// and the weights `c0[d]`, `c1[d]` of `ofs[d]` and `ofs[d] + 1` (`c0 + c1 = 256`).
#[derive(Clone, Debug, Default)]
struct Axis {
    /// The `(src_len, dst_len)` the tables were computed for.
    lengths: (usize, usize),
    ofs: Vec<u32>,
    c0: Vec<u16>,
    c1: Vec<u16>,
}

impl Axis {
    /// Computes the tables for `src_len → dst_len`; returns false (and does nothing) when
    /// they are already those.
    fn compute(&mut self, src_len: usize, dst_len: usize) -> bool {
        if self.lengths == (src_len, dst_len) && self.ofs.len() == dst_len {
            return false;
        }
        self.lengths = (src_len, dst_len);
        self.ofs.clear();
        self.c0.clear();
        self.c1.clear();
        let inv_scale = dst_len as f64 / src_len as f64;
        let scale = 1.0 / inv_scale;
        for d in 0..dst_len {
            let f = scale * (d as f64 + 0.5) - 0.5;
            let i = f.floor();
            let (ofs, c1) = if i >= 0.0 && src_len > 1 && (i as usize) < src_len - 1 {
                let c1 = ((f - i) * 256.0).round_ties_even() as u16;
                (i as u32, c1)
            } else if i >= 0.0 && src_len > 1 {
                ((src_len - 1) as u32, 0)
            } else {
                (0, 0)
            };
            self.ofs.push(ofs);
            self.c1.push(c1);
            self.c0.push(256u16.saturating_sub(c1));
        }
        true
    }
}

/// Reusable coefficient tables and row buffers for [`resize_linear_exact`]; the tables are
/// recomputed only when the sizes change, so keep one per pyramid level.
#[derive(Clone, Debug, Default)]
pub(crate) struct ResizeScratch {
    x: Axis,
    y: Axis,
    /// Two horizontally resized source rows (`dst_w` values each) and the source row each holds.
    rows: [Vec<u16>; 2],
    row_src: [usize; 2],
    #[cfg(target_arch = "x86_64")]
    shuffle: avx2::Shuffle,
}

/// Resizes the interior of `src` into the interior of `dst` (whose geometry is already set),
/// bit-exactly as OpenCV's `INTER_LINEAR_EXACT`. Both planes must be non-empty and have a
/// margin of at least 16 pixels (vector loads read up to 15 bytes past a row's end). With
/// `avx2` the vector passes run where their bound checks hold (same pixels).
pub(crate) fn resize_linear_exact(
    src: &Plane,
    dst: &mut Plane,
    scratch: &mut ResizeScratch,
    avx2: Option<Avx2Token>,
) {
    let (sw, sh, dw, dh) = (src.width(), src.height(), dst.width(), dst.height());
    debug_assert!(sw > 0 && sh > 0 && dw > 0 && dh > 0);
    debug_assert!(src.border() >= 16);
    let new_x = scratch.x.compute(sw, dw);
    scratch.y.compute(sh, dh);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (avx2, new_x);
    #[cfg(target_arch = "x86_64")]
    if avx2.is_some() && (new_x || scratch.shuffle.is_empty()) {
        scratch.shuffle.prepare(&scratch.x);
    }
    for r in &mut scratch.rows {
        r.resize(dw, 0);
    }
    scratch.row_src = [usize::MAX; 2];

    for dy in 0..dh {
        let sy = scratch.y.ofs[dy] as usize;
        let (r0, r1) = (scratch.y.c0[dy], scratch.y.c1[dy]);
        // Make sure rows sy and sy + 1 (when weighted) are resized horizontally.
        let needed = if r1 == 0 { [sy, sy] } else { [sy, sy + 1] };
        for &s in &needed {
            if scratch.row_src.contains(&s) {
                continue;
            }
            // Evict the buffer that holds neither needed row.
            let slot = if scratch.row_src[0] != needed[0] && scratch.row_src[0] != needed[1] {
                0
            } else {
                1
            };
            let line = &src.data()[src.index(0, s as isize)..];
            let out = &mut scratch.rows[slot];
            #[cfg(target_arch = "x86_64")]
            if let Some(token) = avx2 {
                avx2::horizontal(token, line, &scratch.x, &scratch.shuffle, out);
                scratch.row_src[slot] = s;
                continue;
            }
            horizontal_scalar(line, &scratch.x, out, 0);
            scratch.row_src[slot] = s;
        }
        let i0 = if scratch.row_src[0] == sy { 0 } else { 1 };
        let h0 = &scratch.rows[i0];
        let h1 = if r1 == 0 { h0 } else { &scratch.rows[1 - i0] };
        let start = dst.index(0, dy as isize);
        let out = &mut dst.data_mut()[start..start + dw];
        #[cfg(target_arch = "x86_64")]
        if let Some(token) = avx2 {
            avx2::vertical(token, h0, h1, r0, r1, out);
            continue;
        }
        vertical_scalar(h0, h1, r0, r1, out, 0);
    }
}

/// `out[d] = c0[d] · line[ofs[d]] + c1[d] · line[ofs[d] + 1]` for `d ≥ from`.
fn horizontal_scalar(line: &[u8], x: &Axis, out: &mut [u16], from: usize) {
    for (d, slot) in out.iter_mut().enumerate().skip(from) {
        let o = x.ofs[d] as usize;
        *slot = x.c0[d] * u16::from(line[o]) + x.c1[d] * u16::from(line[o + 1]);
    }
}

/// `out[d] = (r0 · h0[d] + r1 · h1[d] + 2^15) >> 16` for `d ≥ from`.
fn vertical_scalar(h0: &[u16], h1: &[u16], r0: u16, r1: u16, out: &mut [u8], from: usize) {
    for ((o, &a), &b) in out.iter_mut().zip(h0).zip(h1).skip(from) {
        let v = u32::from(r0) * u32::from(a) + u32::from(r1) * u32::from(b) + (1 << 15);
        *o = (v >> 16).min(255) as u8;
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{horizontal_scalar, vertical_scalar, Axis};
    use crate::features::simd::Avx2Token;
    use std::arch::x86_64::*;

    /// Per block of 8 destination columns: the first source column it reads, a byte shuffle
    /// that gathers the 8 source pairs from the 16 bytes starting there, and the weights.
    #[derive(Clone, Debug, Default)]
    pub(super) struct Shuffle {
        base: Vec<u32>,
        mask: Vec<[u8; 16]>,
        coef: Vec<[i16; 16]>,
        /// Number of leading destination columns covered by blocks (a multiple of 8); the
        /// rest, and everything when a block spans more than 16 source bytes, is scalar.
        covered: usize,
        /// One past the last source byte the blocks' 16-byte loads read: `max(base) + 16`
        /// (0 with no blocks).
        reach: usize,
    }

    impl Shuffle {
        pub(super) fn is_empty(&self) -> bool {
            self.covered == 0 && self.base.is_empty()
        }

        pub(super) fn prepare(&mut self, x: &Axis) {
            self.base.clear();
            self.mask.clear();
            self.coef.clear();
            self.reach = 0;
            let n = x.ofs.len() / 8;
            for b in 0..n {
                let base = x.ofs[8 * b];
                let mut mask = [0u8; 16];
                let mut coef = [0i16; 16];
                for k in 0..8 {
                    let d = 8 * b + k;
                    let rel = x.ofs[d] - base;
                    if rel + 1 > 15 {
                        self.covered = 8 * b;
                        return;
                    }
                    mask[2 * k] = rel as u8;
                    mask[2 * k + 1] = rel as u8 + 1;
                    coef[2 * k] = x.c0[d] as i16;
                    coef[2 * k + 1] = x.c1[d] as i16;
                }
                self.reach = self.reach.max(base as usize + 16);
                self.base.push(base);
                self.mask.push(mask);
                self.coef.push(coef);
            }
            self.covered = 8 * n;
        }
    }

    /// The horizontal pass (`horizontal_scalar` from 0): the vector blocks when `line` holds
    /// every byte their loads read and `out` every column they store, else all scalar. One
    /// check per row.
    #[inline]
    pub(super) fn horizontal(
        token: Avx2Token,
        line: &[u8],
        x: &Axis,
        s: &Shuffle,
        out: &mut [u16],
    ) {
        if s.reach <= line.len() && s.covered <= out.len() {
            // SAFETY: `token` proves AVX2, and the check just made is `horizontal_blocks`'s
            // bound.
            unsafe { horizontal_blocks(token, line, x, s, out) }
        } else {
            horizontal_scalar(line, x, out, 0);
        }
    }

    /// AVX2 horizontal pass, two 8-column blocks per iteration, then the scalar rest.
    ///
    /// # Safety
    /// `s.reach ≤ line.len()` and `s.covered ≤ out.len()`: each block's 16-byte load starts at
    /// `s.base[b]` with `s.base[b] + 16 ≤ s.reach` (`prepare` keeps `reach` so), and the
    /// blocks store columns `0 .. s.covered` only. (`s.base`, `s.mask` and `s.coef` are read
    /// with checked indexing; AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    unsafe fn horizontal_blocks(_: Avx2Token, line: &[u8], x: &Axis, s: &Shuffle, out: &mut [u16]) {
        let blocks = s.covered / 8;
        let zero = _mm256_setzero_si256();
        let mut b = 0;
        let p = line.as_ptr();
        while b + 2 <= blocks {
            let (o0, o1) = (s.base[b] as usize, s.base[b + 1] as usize);
            debug_assert!(o1 + 16 <= line.len());
            let v = _mm256_loadu2_m128i(p.add(o1) as *const __m128i, p.add(o0) as *const __m128i);
            let m = _mm256_loadu2_m128i(
                s.mask[b + 1].as_ptr() as *const __m128i,
                s.mask[b].as_ptr() as *const __m128i,
            );
            let g = _mm256_shuffle_epi8(v, m);
            let lo = _mm256_unpacklo_epi8(g, zero);
            let hi = _mm256_unpackhi_epi8(g, zero);
            // Weights for columns 0-3 | 8-11 and 4-7 | 12-15 of the two blocks.
            let c0 = _mm256_loadu2_m128i(
                s.coef[b + 1].as_ptr() as *const __m128i,
                s.coef[b].as_ptr() as *const __m128i,
            );
            let c1 = _mm256_loadu2_m128i(
                s.coef[b + 1].as_ptr().add(8) as *const __m128i,
                s.coef[b].as_ptr().add(8) as *const __m128i,
            );
            let r = _mm256_packus_epi32(_mm256_madd_epi16(lo, c0), _mm256_madd_epi16(hi, c1));
            _mm256_storeu_si256(out.as_mut_ptr().add(8 * b) as *mut __m256i, r);
            b += 2;
        }
        horizontal_scalar(line, x, out, 8 * b);
    }

    /// The vertical pass (`vertical_scalar` from 0): the vector blocks when `h0` and `h1`
    /// hold a value for every column of `out`, else all scalar. One check per row.
    #[inline]
    pub(super) fn vertical(
        token: Avx2Token,
        h0: &[u16],
        h1: &[u16],
        r0: u16,
        r1: u16,
        out: &mut [u8],
    ) {
        if h0.len() >= out.len() && h1.len() >= out.len() {
            // SAFETY: `token` proves AVX2, and the check just made is `vertical_blocks`'s
            // bound.
            unsafe { vertical_blocks(token, h0, h1, r0, r1, out) }
        } else {
            vertical_scalar(h0, h1, r0, r1, out, 0);
        }
    }

    /// AVX2 vertical pass, 32 columns per iteration, then the scalar rest.
    ///
    /// # Safety
    /// `h0.len() ≥ out.len()` and `h1.len() ≥ out.len()`: the blocks load and store columns
    /// `d .. d + 32 ≤ out.len()` only. (AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    unsafe fn vertical_blocks(
        _: Avx2Token,
        h0: &[u16],
        h1: &[u16],
        r0: u16,
        r1: u16,
        out: &mut [u8],
    ) {
        let n = out.len();
        let flip = _mm256_set1_epi16(i16::MIN);
        let w = _mm256_set1_epi32((i32::from(r1) << 16) | i32::from(r0));
        // r0 + r1 = 256, so the signed bias is 2^15 · 256; add it back with the rounding term.
        let bias = _mm256_set1_epi32((1 << 23) + (1 << 15));
        let mut d = 0;
        while d + 32 <= n {
            let a = vertical_block(h0, h1, d, w, flip, bias);
            let b = vertical_block(h0, h1, d + 16, w, flip, bias);
            let bytes = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi16(a, b));
            _mm256_storeu_si256(out.as_mut_ptr().add(d) as *mut __m256i, bytes);
            d += 32;
        }
        vertical_scalar(h0, h1, r0, r1, out, d);
    }

    /// Columns `d..d + 16` of the vertical pass, as `i16` in order.
    ///
    /// # Safety
    /// `d + 16 ≤ h0.len()` and `d + 16 ≤ h1.len()`; AVX2 available.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn vertical_block(
        h0: &[u16],
        h1: &[u16],
        d: usize,
        w: __m256i,
        flip: __m256i,
        bias: __m256i,
    ) -> __m256i {
        debug_assert!(d + 16 <= h0.len() && d + 16 <= h1.len());
        let a = _mm256_xor_si256(
            _mm256_loadu_si256(h0.as_ptr().add(d) as *const __m256i),
            flip,
        );
        let b = _mm256_xor_si256(
            _mm256_loadu_si256(h1.as_ptr().add(d) as *const __m256i),
            flip,
        );
        let lo = _mm256_madd_epi16(_mm256_unpacklo_epi16(a, b), w);
        let hi = _mm256_madd_epi16(_mm256_unpackhi_epi16(a, b), w);
        let lo = _mm256_srai_epi32::<16>(_mm256_add_epi32(lo, bias));
        let hi = _mm256_srai_epi32::<16>(_mm256_add_epi32(hi, bias));
        _mm256_packs_epi32(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_from(pixels: &[u8], w: usize, h: usize) -> Plane {
        let mut p = Plane::default();
        p.load(pixels, w, h, 32, 32);
        p
    }

    /// The same arithmetic, pixel by pixel, straight from the definition.
    fn reference(src: &Plane, dw: usize, dh: usize) -> Vec<u8> {
        let (mut ax, mut ay) = (Axis::default(), Axis::default());
        ax.compute(src.width(), dw);
        ay.compute(src.height(), dh);
        let mut out = Vec::new();
        for dy in 0..dh {
            for dx in 0..dw {
                let h = |sy: usize| {
                    let o = ax.ofs[dx] as isize;
                    u32::from(ax.c0[dx]) * u32::from(src.at(o, sy as isize))
                        + u32::from(ax.c1[dx]) * u32::from(src.at(o + 1, sy as isize))
                };
                let sy = ay.ofs[dy] as usize;
                let v = u32::from(ay.c0[dy]) * h(sy) + u32::from(ay.c1[dy]) * h(sy + 1);
                out.push(((v + (1 << 15)) >> 16) as u8);
            }
        }
        out
    }

    #[test]
    fn coefficients_follow_the_half_pixel_rule() {
        let mut a = Axis::default();
        a.compute(6, 5); // scale 1.2
                         // d = 0: f = 0.1 → 26/256 on pixel 1.
        assert_eq!((a.ofs[0], a.c0[0], a.c1[0]), (0, 230, 26));
        // d = 4: f = 4.9 → 230/256 on pixel 5.
        assert_eq!((a.ofs[4], a.c0[4], a.c1[4]), (4, 26, 230));
        a.compute(2, 4); // up-scaling: the first destination falls left of pixel 0
        assert_eq!((a.ofs[0], a.c0[0], a.c1[0]), (0, 256, 0));
        assert_eq!((a.ofs[3], a.c0[3], a.c1[3]), (1, 256, 0));
    }

    #[test]
    fn fast_paths_equal_the_definition() {
        let (w, h) = (203, 77);
        let pixels: Vec<u8> = (0..w * h)
            .map(|i| ((i * 7919 + (i / w) * 31) % 256) as u8)
            .collect();
        let src = plane_from(&pixels, w, h);
        for (dw, dh) in [(169, 64), (141, 53), (102, 39), (203, 77), (17, 9), (1, 1)] {
            for avx2 in [None, Avx2Token::detect()] {
                let mut dst = Plane::default();
                dst.reshape(dw, dh, 32);
                resize_linear_exact(&src, &mut dst, &mut ResizeScratch::default(), avx2);
                let got: Vec<u8> = (0..dh).flat_map(|y| dst.row(y).to_vec()).collect();
                assert_eq!(got, reference(&src, dw, dh), "{dw}x{dh} {avx2:?}");
            }
        }
    }

    #[test]
    fn flat_stays_flat_and_same_size_is_a_copy() {
        let src = plane_from(&[93; 50 * 40], 50, 40);
        let mut dst = Plane::default();
        dst.reshape(42, 33, 32);
        resize_linear_exact(
            &src,
            &mut dst,
            &mut ResizeScratch::default(),
            Avx2Token::detect(),
        );
        assert!((0..33).all(|y| dst.row(y).iter().all(|&v| v == 93)));
        let pixels: Vec<u8> = (0..50 * 40).map(|i| (i % 251) as u8).collect();
        let src = plane_from(&pixels, 50, 40);
        dst.reshape(50, 40, 32);
        resize_linear_exact(
            &src,
            &mut dst,
            &mut ResizeScratch::default(),
            Avx2Token::detect(),
        );
        assert!((0..40).all(|y| dst.row(y) == src.row(y)));
    }
}
