//! Keypoint orientation by the intensity centroid.
//!
//! Rosin, "Measuring corner properties", CVIU 1999, as used by ORB (Rublee et al., ICCV 2011,
//! section 3.2): over the circular patch of radius `r = 15` around the keypoint, the moments
//! `m10 = Σ u·I(u, v)` and `m01 = Σ v·I(u, v)` (integers) give the angle
//! `θ = atan2(m01, m10)` of the vector from the keypoint to the patch's intensity centroid.
//! The circle is OpenCV's: row `v` spans `|u| ≤ umax[v]` with the table built by
//! [`circle_extents`], and the angle is OpenCV's `fastAtan2` polynomial ([`fast_atan2`]), in
//! degrees in `[0, 360)`, so that angles and hence steered descriptors agree with OpenCV's.

use super::plane::Plane;
use crate::features::simd::Avx2Token;

/// Half the patch size (patch 31 × 31).
pub(crate) const HALF_PATCH: usize = 15;

/// [`circle_extents`]`(15)`, spelled out for the vector path (a test checks they agree).
const UMAX_15: [usize; 16] = [15, 15, 15, 15, 14, 14, 14, 13, 13, 12, 11, 10, 9, 8, 6, 3];

/// `umax[v]`: the half-width of row `v` of the circular patch of radius `half`, for
/// `v = 0..=half` (OpenCV `computeKeyPoints`): `round(√(half² − v²))` for
/// `v ≤ ⌊half·√2/2 + 1⌋`, then filled from the top so that the circle is symmetric under
/// swapping rows and columns.
pub(crate) fn circle_extents(half: usize) -> Vec<usize> {
    let mut umax = vec![0usize; half + 2];
    let sqrt2_half = std::f32::consts::SQRT_2 / 2.0;
    let vmax = (half as f32 * sqrt2_half + 1.0).floor() as usize;
    let vmin = (half as f32 * sqrt2_half).ceil() as usize;
    let hh = (half * half) as f64;
    for (v, u) in umax.iter_mut().enumerate().take(vmax + 1) {
        *u = (hh - (v * v) as f64).sqrt().round_ties_even() as usize;
    }
    let mut v0 = 0;
    for v in (vmin..=half).rev() {
        while umax[v0] == umax[v0 + 1] {
            v0 += 1;
        }
        umax[v] = v0;
        v0 += 1;
    }
    umax.truncate(half + 1);
    umax
}

/// OpenCV's `fastAtan2(y, x)`: a degree-7 odd polynomial in `min/max(|x|, |y|)`, in degrees,
/// in `[0, 360]`, absolute error about 0.01°; `(0, 0)` gives 0.
#[allow(clippy::excessive_precision)]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    // OpenCV's coefficients, written as it writes them (single-precision literals).
    const DEG: f32 = (180.0 / std::f64::consts::PI) as f32;
    let p1 = 0.9997878412794807_f32 * DEG;
    let p3 = -0.3258083974640975_f32 * DEG;
    let p5 = 0.1555786518463281_f32 * DEG;
    let p7 = -0.04432655554792128_f32 * DEG;
    let eps = f64::EPSILON as f32;
    let (ax, ay) = (x.abs(), y.abs());
    let mut a = if ax >= ay {
        let c = ay / (ax + eps);
        let c2 = c * c;
        (((p7 * c2 + p5) * c2 + p3) * c2 + p1) * c
    } else {
        let c = ax / (ay + eps);
        let c2 = c * c;
        90.0 - (((p7 * c2 + p5) * c2 + p3) * c2 + p1) * c
    };
    if x < 0.0 {
        a = 180.0 - a;
    }
    if y < 0.0 {
        a = 360.0 - a;
    }
    a
}

/// The intensity-centroid angle (degrees) of the patch around `(x, y)`; the patch must lie
/// inside the plane buffer. With `avx2` and the radius-15 circle, keypoints whose rows
/// `x−16 ..= x+15` lie in the buffer take the vector path, the others the scalar one (same
/// moments).
pub(crate) fn ic_angle(
    plane: &Plane,
    x: usize,
    y: usize,
    umax: &[usize],
    avx2: Option<Avx2Token>,
) -> f32 {
    let (m01, m10) = moments(plane, x, y, umax, avx2);
    fast_atan2(m01 as f32, m10 as f32)
}

/// The moments `(m01, m10)` of the circular patch around `(x, y)`.
fn moments(
    plane: &Plane,
    x: usize,
    y: usize,
    umax: &[usize],
    avx2: Option<Avx2Token>,
) -> (i32, i32) {
    #[cfg(target_arch = "x86_64")]
    if let Some(token) = avx2 {
        if umax == UMAX_15 && plane.holds(x, y, 16, 15, 15, 15) {
            // SAFETY: `token` proves AVX2, and the check just made is `avx2::moments`'s bound.
            return unsafe { avx2::moments(token, plane, x, y) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    moments_scalar(plane, x, y, umax)
}

fn moments_scalar(plane: &Plane, x: usize, y: usize, umax: &[usize]) -> (i32, i32) {
    let half = umax.len() - 1;
    let stride = plane.stride() as isize;
    let center = plane.index(x as isize, y as isize) as isize;
    let d = &plane.data();
    let px = |o: isize| i32::from(d[(center + o) as usize]);
    let (mut m01, mut m10) = (0i32, 0i32);
    for u in -(half as isize)..=half as isize {
        m10 += u as i32 * px(u);
    }
    for v in 1..=half as isize {
        let w = umax[v as usize] as isize;
        let mut v_sum = 0i32;
        for u in -w..=w {
            let plus = px(u + v * stride);
            let minus = px(u - v * stride);
            v_sum += plus - minus;
            m10 += u as i32 * (plus + minus);
        }
        m01 += v as i32 * v_sum;
    }
    (m01, m10)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Plane;
    use crate::features::simd::Avx2Token;
    use std::arch::x86_64::*;

    /// Per row `v` of the radius-15 patch: weights `u` (for `m10`) and `v` (for `m01`) on
    /// the 32 columns `u = −16..=15`, zero outside `|u| ≤ umax[v]`.
    const WEIGHTS: ([[i8; 32]; 16], [[i8; 32]; 16]) = {
        let mut wu = [[0i8; 32]; 16];
        let mut wv = [[0i8; 32]; 16];
        let mut v = 0;
        while v < 16 {
            let mut j = 0;
            while j < 32 {
                let u = j as i32 - 16;
                if u.unsigned_abs() as usize <= super::UMAX_15[v] {
                    wu[v][j] = u as i8;
                    wv[v][j] = v as i8;
                }
                j += 1;
            }
            v += 1;
        }
        (wu, wv)
    };

    /// The moments with byte multiply-adds: each row pair `±v` is one 32-byte load per row.
    ///
    /// # Safety
    /// `plane.holds(x, y, 16, 15, 15, 15)`: the 32-byte loads read bytes `x−16 ..= x+15` of
    /// rows `y−15 ..= y+15`. (AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn moments(_: Avx2Token, plane: &Plane, x: usize, y: usize) -> (i32, i32) {
        let (wu, wv) = &WEIGHTS;
        let stride = plane.stride() as isize;
        let base = plane
            .data()
            .as_ptr()
            .add(plane.index(x as isize - 16, y as isize));
        let ones = _mm256_set1_epi16(1);
        let row = |o: isize| _mm256_loadu_si256(base.offset(o) as *const __m256i);
        let w = |t: &[i8; 32]| _mm256_loadu_si256(t.as_ptr() as *const __m256i);
        let mut acc10 = _mm256_madd_epi16(_mm256_maddubs_epi16(row(0), w(&wu[0])), ones);
        let mut acc01 = _mm256_setzero_si256();
        for v in 1..16 {
            let (plus, minus) = (row(v as isize * stride), row(-(v as isize) * stride));
            let (u, vv) = (w(&wu[v]), w(&wv[v]));
            let a10 = _mm256_add_epi16(
                _mm256_maddubs_epi16(plus, u),
                _mm256_maddubs_epi16(minus, u),
            );
            let a01 = _mm256_sub_epi16(
                _mm256_maddubs_epi16(plus, vv),
                _mm256_maddubs_epi16(minus, vv),
            );
            acc10 = _mm256_add_epi32(acc10, _mm256_madd_epi16(a10, ones));
            acc01 = _mm256_add_epi32(acc01, _mm256_madd_epi16(a01, ones));
        }
        (hsum(acc01), hsum(acc10))
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn hsum(v: __m256i) -> i32 {
        let s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
        _mm_cvtsi128_si32(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_of_radius_15_is_opencvs() {
        assert_eq!(
            circle_extents(15),
            [15, 15, 15, 15, 14, 14, 14, 13, 13, 12, 11, 10, 9, 8, 6, 3]
        );
        assert_eq!(circle_extents(15), UMAX_15);
    }

    #[test]
    fn fast_atan2_is_accurate_and_in_range() {
        for i in 0..3600 {
            let t = (i as f64 / 10.0).to_radians();
            let (y, x) = (t.sin() as f32 * 77.0, t.cos() as f32 * 77.0);
            let a = f64::from(fast_atan2(y, x));
            let mut err = (a - i as f64 / 10.0).abs();
            err = err.min(360.0 - err);
            assert!(err < 0.02, "{} → {a}", i as f64 / 10.0);
            assert!((0.0..=360.0).contains(&a));
        }
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        assert_eq!(fast_atan2(0.0, -5.0), 180.0);
        assert!((fast_atan2(1.0, 0.0) - 90.0).abs() < 1e-4);
    }

    #[test]
    fn vector_and_scalar_moments_agree() {
        let (w, h) = (70, 60);
        let px: Vec<u8> = (0..w * h)
            .map(|i| ((i * 7919 + i / w * 131) % 256) as u8)
            .collect();
        let mut p = Plane::default();
        p.load(&px, w, h, 24, 24);
        let umax = circle_extents(HALF_PATCH);
        for (x, y) in [(35, 30), (3, 3), (66, 56), (20, 44)] {
            assert_eq!(
                moments(&p, x, y, &umax, Avx2Token::detect()),
                moments_scalar(&p, x, y, &umax),
                "({x},{y})"
            );
        }
        let white = vec![255u8; w * h];
        p.load(&white, w, h, 24, 24);
        assert_eq!(
            moments(&p, 35, 30, &umax, Avx2Token::detect()),
            moments_scalar(&p, 35, 30, &umax)
        );
    }

    #[test]
    fn angle_points_up_the_gradient() {
        // Intensity increasing with x (to the right): the centroid lies at +x, angle 0°;
        // increasing with y (downwards in the image): 90°.
        let (w, h) = (64, 64);
        let ramp_x: Vec<u8> = (0..w * h).map(|i| (i % w * 3) as u8).collect();
        let ramp_y: Vec<u8> = (0..w * h).map(|i| (i / w * 3) as u8).collect();
        let umax = circle_extents(HALF_PATCH);
        let mut p = Plane::default();
        p.load(&ramp_x, w, h, 16, 16);
        let a = ic_angle(&p, 32, 32, &umax, Avx2Token::detect());
        assert!(a.min(360.0 - a) < 0.05, "{a}");
        p.load(&ramp_y, w, h, 16, 16);
        assert!((ic_angle(&p, 32, 32, &umax, Avx2Token::detect()) - 90.0).abs() < 0.05);
        // A diagonal ramp towards the upper left: 225°.
        let diag: Vec<u8> = (0..w * h)
            .map(|i| (255 - (i % w + i / w) * 2) as u8)
            .collect();
        p.load(&diag, w, h, 16, 16);
        assert!((ic_angle(&p, 32, 32, &umax, Avx2Token::detect()) - 225.0).abs() < 0.05);
    }
}
