//! Steered BRIEF: the 256 binary tests of [`BIT_PATTERN_31`] rotated by the keypoint angle.
//!
//! Calonder et al., "BRIEF: binary robust independent elementary features", ECCV 2010, and
//! its steered, learned variant of Rublee et al., ICCV 2011, section 4. For a keypoint at
//! `(x, y)` with angle `θ`, test `i` with points `p, q` of the pattern compares the smoothed
//! level at `x + round(R_θ p)` and `x + round(R_θ q)`; bit `i` is 1 when the first is smaller.
//! As in OpenCV's `computeOrbDescriptors`: `θ` in radians is the single-precision product of
//! the angle in degrees and `(f32) (π / 180)`, `cos θ` and `sin θ` are rounded to single
//! precision, the rotated point is `(px·cos − py·sin, px·sin + py·cos)` in single precision
//! (no fused operations) and coordinates are rounded half to even. Bit `i` lands in bit
//! `i mod 8` of byte `i / 8` (OpenCV's layout, which [`Descriptor`] documents).

use super::pattern::BIT_PATTERN_31;
use super::plane::Plane;
use crate::features::simd::Avx2Token;
use crate::features::Descriptor;

/// Cosine and sine of an angle in degrees, computed as OpenCV's ORB does.
#[inline]
pub(crate) fn rotation(angle_deg: f32) -> (f32, f32) {
    let rad = angle_deg * (std::f64::consts::PI / 180.0) as f32;
    ((f64::from(rad)).cos() as f32, (f64::from(rad)).sin() as f32)
}

/// A bound on each coordinate of a rotated test point: the pattern's coordinates lie in
/// `-13..=12` and `|cos θ|, |sin θ| ≤ 1`, so `|px·cos θ − py·sin θ| ≤ 26`, and rounding to
/// single precision and then to an integer cannot leave `[−26, 26]` (26 is representable).
/// (The true reach, `round(13·√2) = 18`, needs the rotation to be a rotation; this bound does
/// not, so the vector path's bound check is a local fact.)
const ROTATED_REACH: usize = 26;

/// The descriptor of the keypoint at `(x, y)` with angle `angle_deg` (degrees) on the smoothed
/// level `plane`; every rotated test point (at most 18 pixels away) must lie in the plane.
/// With `avx2`, keypoints whose `ROTATED_REACH` square (and 3 bytes more to the right) lies
/// in the buffer take the vector path, the others the scalar one (same bits).
pub(crate) fn describe(
    plane: &Plane,
    x: usize,
    y: usize,
    angle_deg: f32,
    avx2: Option<Avx2Token>,
) -> Descriptor {
    #[cfg(target_arch = "x86_64")]
    if let Some(token) = avx2 {
        let (a, b) = rotation(angle_deg);
        let r = ROTATED_REACH;
        // `abs() <= 1` also rejects NaN (from an infinite or NaN angle).
        if a.abs() <= 1.0
            && b.abs() <= 1.0
            && plane.stride() <= avx2::MAX_STRIDE
            && plane.holds(x, y, r, r, r + 3, r)
        {
            // SAFETY: `token` proves AVX2, and the conditions just checked are exactly
            // `avx2::describe`'s bound.
            return unsafe { avx2::describe(token, plane, x, y, (a, b)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    describe_scalar(plane, x, y, angle_deg)
}

fn describe_scalar(plane: &Plane, x: usize, y: usize, angle_deg: f32) -> Descriptor {
    let (a, b) = rotation(angle_deg);
    let center = plane.index(x as isize, y as isize) as isize;
    let stride = plane.stride() as isize;
    let value = |px: i8, py: i8| {
        let (px, py) = (f32::from(px), f32::from(py));
        let rx = (px * a - py * b).round_ties_even() as isize;
        let ry = (px * b + py * a).round_ties_even() as isize;
        plane.data()[(center + ry * stride + rx) as usize]
    };
    let mut out = [0u8; 32];
    for (i, t) in BIT_PATTERN_31.iter().enumerate() {
        if value(t[0], t[1]) < value(t[2], t[3]) {
            out[i / 8] |= 1 << (i % 8);
        }
    }
    Descriptor(out)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{BIT_PATTERN_31, ROTATED_REACH};
    use crate::features::orb::plane::Plane;
    use crate::features::simd::Avx2Token;
    use crate::features::Descriptor;
    use std::arch::x86_64::*;

    /// The largest stride for which the 32-bit offsets `iy · stride + ix` (`|ix|, |iy| ≤ 26`)
    /// cannot overflow.
    pub(super) const MAX_STRIDE: usize = (i32::MAX as usize - ROTATED_REACH) / ROTATED_REACH;

    /// The pattern split into the first and second points of each test, as floats.
    struct Split {
        x1: [f32; 256],
        y1: [f32; 256],
        x2: [f32; 256],
        y2: [f32; 256],
    }

    const SPLIT: Split = {
        let mut s = Split {
            x1: [0.0; 256],
            y1: [0.0; 256],
            x2: [0.0; 256],
            y2: [0.0; 256],
        };
        let mut i = 0;
        while i < 256 {
            s.x1[i] = BIT_PATTERN_31[i][0] as f32;
            s.y1[i] = BIT_PATTERN_31[i][1] as f32;
            s.x2[i] = BIT_PATTERN_31[i][2] as f32;
            s.y2[i] = BIT_PATTERN_31[i][3] as f32;
            i += 1;
        }
        s
    };

    /// The offsets of the rotated points eight tests at a time (rotate, round: the default
    /// MXCSR mode is round-half-even), then one byte load per point and a compare per bit.
    ///
    /// `(a, b)` are `rotation(angle)`: `(cos θ, sin θ)`.
    ///
    /// # Safety
    /// `|a| ≤ 1`, `|b| ≤ 1`, `plane.stride() ≤ MAX_STRIDE` and
    /// `plane.holds(x, y, R, R, R + 3, R)` with `R = ROTATED_REACH`: then every rotated test
    /// point lies within `R` of `(x, y)` in both coordinates, its 32-bit offset does not
    /// overflow, and each byte load stays in the buffer (the 3 bytes more to the right that
    /// the bound allows are not needed).
    /// (AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn describe(
        _: Avx2Token,
        plane: &Plane,
        x: usize,
        y: usize,
        (a, b): (f32, f32),
    ) -> Descriptor {
        let (va, vb) = (_mm256_set1_ps(a), _mm256_set1_ps(b));
        let stride = _mm256_set1_epi32(plane.stride() as i32);
        let center = plane
            .data()
            .as_ptr()
            .add(plane.index(x as isize, y as isize));
        let offsets = |px: &[f32; 256], py: &[f32; 256], j: usize| {
            let px = _mm256_loadu_ps(px.as_ptr().add(8 * j));
            let py = _mm256_loadu_ps(py.as_ptr().add(8 * j));
            let rx = _mm256_sub_ps(_mm256_mul_ps(px, va), _mm256_mul_ps(py, vb));
            let ry = _mm256_add_ps(_mm256_mul_ps(px, vb), _mm256_mul_ps(py, va));
            let (ix, iy) = (_mm256_cvtps_epi32(rx), _mm256_cvtps_epi32(ry));
            _mm256_add_epi32(_mm256_mullo_epi32(iy, stride), ix)
        };
        // The offsets of both points of every test, then one byte load per point (scalar
        // loads beat AVX2 gathers of 8 pixels).
        let mut o1 = [0i32; 256];
        let mut o2 = [0i32; 256];
        for j in 0..32 {
            _mm256_storeu_si256(
                o1.as_mut_ptr().add(8 * j) as *mut __m256i,
                offsets(&SPLIT.x1, &SPLIT.y1, j),
            );
            _mm256_storeu_si256(
                o2.as_mut_ptr().add(8 * j) as *mut __m256i,
                offsets(&SPLIT.x2, &SPLIT.y2, j),
            );
        }
        let mut out = [0u8; 32];
        for (j, byte) in out.iter_mut().enumerate() {
            let mut bits = 0u8;
            for k in 0..8 {
                let i = 8 * j + k;
                let v1 = *center.offset(o1[i] as isize);
                let v2 = *center.offset(o2[i] as isize);
                bits |= u8::from(v1 < v2) << k;
            }
            *byte = bits;
        }
        Descriptor(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn textured(w: usize, h: usize) -> Plane {
        let px: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                (128.0 + 60.0 * (x * 0.31).sin() + 50.0 * (y * 0.23 + x * 0.07).cos()) as u8
            })
            .collect();
        let mut p = Plane::default();
        p.load(&px, w, h, 24, 24);
        p
    }

    #[test]
    fn vector_and_scalar_descriptors_agree() {
        let p = textured(80, 80);
        for angle in [0.0f32, 12.5, 45.0, 90.0, 133.3, 200.0, 359.9] {
            for (x, y) in [(40, 40), (20, 25), (60, 59)] {
                assert_eq!(
                    describe(&p, x, y, angle, Avx2Token::detect()),
                    describe_scalar(&p, x, y, angle),
                    "{angle} at ({x},{y})"
                );
            }
        }
    }

    #[test]
    fn steering_makes_descriptors_rotation_invariant() {
        // Rotating the image by 90° (x, y) → (h - 1 - y, x) and adding 90° to the angle
        // samples exactly the same pixel pairs (the rotation of integer offsets by 90° is
        // exact), so the descriptors are identical.
        let (w, h) = (64usize, 64usize);
        let p = textured(w, h);
        let mut rot = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                // The pixel at (x, y) moves to (h-1-y, x).
                rot[x * w + (h - 1 - y)] = p.at(x as isize, y as isize);
            }
        }
        let mut q = Plane::default();
        q.load(&rot, w, h, 24, 24);
        for angle in [0.0f32, 30.0, 77.0] {
            let (x, y) = (31usize, 29usize);
            let d0 = describe(&p, x, y, angle, Avx2Token::detect());
            let d1 = describe(&q, h - 1 - y, x, angle + 90.0, Avx2Token::detect());
            assert!(d0.hamming(&d1) <= 2, "{angle}: {}", d0.hamming(&d1));
        }
        let d0 = describe(&p, 31, 29, 0.0, Avx2Token::detect());
        let d1 = describe(&q, h - 1 - 29, 31, 90.0, Avx2Token::detect());
        assert_eq!(d0, d1);
    }

    #[test]
    fn bit_layout_is_test_order() {
        // A plane whose value grows to the right: test i is set iff its first point lies left
        // of its second (after a zero rotation).
        let (w, h) = (48, 48);
        let px: Vec<u8> = (0..w * h).map(|i| (i % w * 5) as u8).collect();
        let mut p = Plane::default();
        p.load(&px, w, h, 24, 24);
        let d = describe(&p, 24, 24, 0.0, Avx2Token::detect());
        for (i, t) in BIT_PATTERN_31.iter().enumerate() {
            assert_eq!(d.bit(i), t[0] < t[2], "test {i}");
        }
    }
}
