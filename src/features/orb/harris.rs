//! The Harris corner response ORB uses to rank FAST corners.
//!
//! Harris & Stephens, "A combined corner and edge detector", Alvey Vision Conference 1988.
//! As in OpenCV's `HarrisResponses` (`features2d/src/orb.cpp`): over the 7 × 7 block centred
//! on the keypoint, the 3 × 3 Sobel derivatives
//! `Ix = 2(p[x+1] − p[x−1]) + (p[x+1,y−1] − p[x−1,y−1]) + (p[x+1,y+1] − p[x−1,y+1])` (and `Iy`
//! transposed) are accumulated in integers into `a = ΣIx²`, `b = ΣIy²`, `c = ΣIxIy`; the
//! response is `(a·b − c² − k·(a + b)²) · s⁴` in single precision with `k = 0.04` and
//! `s = 1 / (4 · 7 · 255)`, evaluated in OpenCV's order so that ties and rankings agree.

use super::plane::Plane;
use crate::features::simd::Avx2Token;

/// Harris `k`.
pub(crate) const HARRIS_K: f32 = 0.04;
/// Side of the summation block.
pub(crate) const BLOCK_SIZE: usize = 7;

/// The Harris response at `(x, y)`; the block and its Sobel neighbourhood (radius 4) must lie
/// inside the plane buffer. With `avx2`, keypoints whose neighbourhood and the 7 bytes after
/// its rows lie in the buffer take the vector path, the others the scalar one (same sums).
pub(crate) fn response(plane: &Plane, x: usize, y: usize, avx2: Option<Avx2Token>) -> f32 {
    let (a, b, c) = sums(plane, x, y, avx2);
    let scale = 1.0f32 / ((1 << 2) as f32 * BLOCK_SIZE as f32 * 255.0);
    let scale_sq_sq = scale * scale * scale * scale;
    let (a, b, c) = (a as f32, b as f32, c as f32);
    (a * b - c * c - HARRIS_K * (a + b) * (a + b)) * scale_sq_sq
}

/// `(ΣIx², ΣIy², ΣIxIy)` over the block.
fn sums(plane: &Plane, x: usize, y: usize, avx2: Option<Avx2Token>) -> (i32, i32, i32) {
    #[cfg(target_arch = "x86_64")]
    if let Some(token) = avx2 {
        if plane.holds(x, y, 4, 4, 11, 4) {
            // SAFETY: `token` proves AVX2, and the check just made is `avx2::sums`'s bound.
            return unsafe { avx2::sums(token, plane, x, y) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    sums_scalar(plane, x, y)
}

fn sums_scalar(plane: &Plane, x: usize, y: usize) -> (i32, i32, i32) {
    let r = (BLOCK_SIZE / 2) as isize;
    let stride = plane.stride() as isize;
    let d = &plane.data();
    let (mut a, mut b, mut c) = (0i32, 0i32, 0i32);
    for dy in -r..=r {
        let row = plane.index(x as isize - r, y as isize + dy) as isize;
        for dx in 0..BLOCK_SIZE as isize {
            let i = row + dx;
            let p = |o: isize| i32::from(d[(i + o) as usize]);
            let ix = (p(1) - p(-1)) * 2
                + (p(-stride + 1) - p(-stride - 1))
                + (p(stride + 1) - p(stride - 1));
            let iy = (p(stride) - p(-stride)) * 2
                + (p(stride - 1) - p(-stride - 1))
                + (p(stride + 1) - p(-stride + 1));
            a += ix * ix;
            b += iy * iy;
            c += ix * iy;
        }
    }
    (a, b, c)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Plane;
    use crate::features::simd::Avx2Token;
    use std::arch::x86_64::*;

    /// The block sums with 16-bit lanes, one lane per block column (lane 7 masked off):
    /// per row, `D = p[c+1] − p[c−1]` and `S = p[c−1] + 2p[c] + p[c+1]`; then
    /// `Ix(r) = D[r−1] + 2D[r] + D[r+1]`, `Iy(r) = S[r+1] − S[r−1]`, squared and summed
    /// pairwise into 32 bits.
    ///
    /// # Safety
    /// `plane.holds(x, y, 4, 4, 11, 4)`: the 16-byte loads read bytes `x−4 ..= x+11` of rows
    /// `y−4 ..= y+4`. (AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sums(_: Avx2Token, plane: &Plane, x: usize, y: usize) -> (i32, i32, i32) {
        let stride = plane.stride() as isize;
        let base = plane
            .data()
            .as_ptr()
            .add(plane.index(x as isize - 4, y as isize - 4));
        let mut d = [_mm_setzero_si128(); 9];
        let mut s = [_mm_setzero_si128(); 9];
        for (r, (dr, sr)) in d.iter_mut().zip(s.iter_mut()).enumerate() {
            let p = base.offset(r as isize * stride);
            let bytes = _mm_loadu_si128(p as *const __m128i);
            let left = _mm_cvtepu8_epi16(bytes);
            let mid = _mm_cvtepu8_epi16(_mm_srli_si128::<1>(bytes));
            let right = _mm_cvtepu8_epi16(_mm_srli_si128::<2>(bytes));
            *dr = _mm_sub_epi16(right, left);
            *sr = _mm_add_epi16(_mm_add_epi16(left, right), _mm_add_epi16(mid, mid));
        }
        let keep = _mm_set_epi16(0, -1, -1, -1, -1, -1, -1, -1);
        let (mut a, mut b, mut c) = (
            _mm_setzero_si128(),
            _mm_setzero_si128(),
            _mm_setzero_si128(),
        );
        for r in 1..8 {
            let ix = _mm_add_epi16(_mm_add_epi16(d[r - 1], d[r + 1]), _mm_add_epi16(d[r], d[r]));
            let ix = _mm_and_si128(ix, keep);
            let iy = _mm_and_si128(_mm_sub_epi16(s[r + 1], s[r - 1]), keep);
            a = _mm_add_epi32(a, _mm_madd_epi16(ix, ix));
            b = _mm_add_epi32(b, _mm_madd_epi16(iy, iy));
            c = _mm_add_epi32(c, _mm_madd_epi16(ix, iy));
        }
        (hsum(a), hsum(b), hsum(c))
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn hsum(v: __m128i) -> i32 {
        let v = _mm_add_epi32(v, _mm_shuffle_epi32::<0b01_00_11_10>(v));
        let v = _mm_add_epi32(v, _mm_shuffle_epi32::<0b10_11_00_01>(v));
        _mm_cvtsi128_si32(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(pixels: &[u8], w: usize, h: usize) -> Plane {
        let mut p = Plane::default();
        p.load(pixels, w, h, 8, 8);
        p
    }

    #[test]
    fn corners_beat_edges_and_flat_is_zero() {
        let (w, h) = (32, 32);
        let mut px = vec![0u8; w * h];
        for y in 16..h {
            for x in 16..w {
                px[y * w + x] = 200;
            }
        }
        let p = plane(&px, w, h);
        let corner = response(&p, 16, 16, Avx2Token::detect());
        let edge = response(&p, 24, 16, Avx2Token::detect());
        let flat = response(&p, 6, 6, Avx2Token::detect());
        assert!(corner > 0.0, "{corner}");
        assert!(edge < 0.0, "{edge}"); // one dominant direction: a·b − c² ≈ 0, −k(a+b)² < 0
        assert_eq!(flat, 0.0);
    }

    #[test]
    fn vector_and_scalar_sums_agree() {
        let (w, h) = (40, 30);
        let px: Vec<u8> = (0..w * h)
            .map(|i| ((i * 7919 + i / w * 31) % 256) as u8)
            .collect();
        let p = plane(&px, w, h);
        for (x, y) in [(4, 4), (20, 15), (35, 25), (10, 22)] {
            assert_eq!(
                sums(&p, x, y, Avx2Token::detect()),
                sums_scalar(&p, x, y),
                "({x},{y})"
            );
        }
        let white = vec![255u8; w * h];
        let q = plane(&white, w, h);
        assert_eq!(sums(&q, 20, 15, Avx2Token::detect()), (0, 0, 0));
    }

    #[test]
    fn response_matches_a_float_reference() {
        let (w, h) = (20, 20);
        let px: Vec<u8> = (0..w * h).map(|i| ((i * 37 + i / 7) % 256) as u8).collect();
        let p = plane(&px, w, h);
        let (x, y) = (9isize, 10isize);
        let (mut a, mut b, mut c) = (0f64, 0f64, 0f64);
        for v in y - 3..=y + 3 {
            for u in x - 3..=x + 3 {
                let q = |du: isize, dv: isize| f64::from(p.at(u + du, v + dv));
                let ix = 2.0 * (q(1, 0) - q(-1, 0)) + q(1, -1) - q(-1, -1) + q(1, 1) - q(-1, 1);
                let iy = 2.0 * (q(0, 1) - q(0, -1)) + q(-1, 1) - q(-1, -1) + q(1, 1) - q(1, -1);
                a += ix * ix;
                b += iy * iy;
                c += ix * iy;
            }
        }
        let s: f64 = 1.0 / (4.0 * 7.0 * 255.0);
        let expected = (a * b - c * c - 0.04 * (a + b) * (a + b)) * s.powi(4);
        let got = f64::from(response(&p, 9, 10, Avx2Token::detect()));
        assert!(
            (got - expected).abs() <= 1e-5 * expected.abs().max(1e-3),
            "{got} vs {expected}"
        );
    }
}
