//! Exact `floor` without a library call.
//!
//! On the x86-64 baseline (SSE2, no SSE4.1 `roundss`), `f32::floor` and `f64::floor` compile
//! to calls into libm's `floorf`/`floor`; the renderer's per-pixel texture noise calls them
//! millions of times per frame (5–6 % of a frame's time in a profile). These functions give the
//! same value, bit for bit, for every input, inline:
//!
//! - a value of magnitude ≥ 2²³ (f32) or ≥ 2⁵² (f64) is already an integer, and NaN and ±∞ are
//!   their own floor: returned as they are;
//! - otherwise truncation toward zero through the integer type is exact, and one is subtracted
//!   where it rounded a negative value up;
//! - the floor of x always has the sign of x (−0 → −0, (0, 1) → +0, negative → negative), so the
//!   result takes the sign of x, which keeps −0.0 as std does.

/// `x.floor()`, bit-identical, without a libm call.
#[inline(always)]
pub(crate) fn floor_f32(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        let f = if t > x { t - 1.0 } else { t };
        f.copysign(x)
    } else {
        x // |x| ≥ 2^23, ±∞ or NaN
    }
}

/// `x.floor()`, bit-identical, without a libm call.
#[inline(always)]
pub(crate) fn floor_f64(x: f64) -> f64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64 as f64;
        let f = if t > x { t - 1.0 } else { t };
        f.copysign(x)
    } else {
        x // |x| ≥ 2^52, ±∞ or NaN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same32(x: f32) {
        let (a, b) = (floor_f32(x), x.floor());
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "floor_f32({x:e}) = {a:e}, std {b:e}"
        );
    }

    fn same64(x: f64) {
        let (a, b) = (floor_f64(x), x.floor());
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "floor_f64({x:e}) = {a:e}, std {b:e}"
        );
    }

    #[test]
    fn edge_values_match_std() {
        for x in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            0.999_999_94,
            -0.999_999_94,
            1.5,
            -1.5,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_608.0,
            16_777_217.0,
            2.0e9,
            -2.0e9,
            3.0e9,
            -3.0e9,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1.0e-45,
            -1.0e-45,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            same32(x);
            same64(x as f64);
        }
        for x in [
            4_503_599_627_370_495.5f64,
            -4_503_599_627_370_495.5,
            9.3e18,
            -9.3e18,
            1e300,
        ] {
            same64(x);
        }
    }

    #[test]
    fn every_bit_pattern_stride_matches_std() {
        // A stride through the 2^32 f32 bit patterns (every exponent, both signs), and as many
        // f64 patterns from an LCG over the whole range.
        let mut bits = 0u32;
        for _ in 0..2_000_000 {
            same32(f32::from_bits(bits));
            bits = bits.wrapping_add(2_147); // 2_000_000 × 2_147 ≈ 2^32
        }
        let mut b64 = 0x0123_4567_89ab_cdefu64;
        for _ in 0..2_000_000 {
            same64(f64::from_bits(b64));
            b64 = b64
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
        }
    }

    #[test]
    fn dense_values_near_small_integers_match_std() {
        for i in -300_000..300_000 {
            let x = i as f32 / 1024.0;
            same32(x);
            same32(f32::from_bits(x.to_bits().wrapping_add(1)));
            same32(f32::from_bits(x.to_bits().wrapping_sub(1)));
            same64(x as f64 + 1e-12);
        }
    }
}
