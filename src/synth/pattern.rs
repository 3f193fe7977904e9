//! Procedural material layout shared by the ground and the facades: what family covers a
//! surface point and at which texture value, box-filtered over the pixel's footprint so that
//! fine patterns (lane markings, brick courses, paver joints) average out at a distance
//! instead of aliasing.
//!
//! A [`Sample`] is a base family with a texture value in [0, 1] and an optional overlay
//! family (paint on asphalt, glass in a wall) with its coverage of the footprint; the renderer
//! blends the two radiances by coverage. Filtering uses exact box integrals: a periodic
//! square wave of period P and duty cycle δ has the antiderivative
//! W(x) = P·δ·⌊x/P⌋ + min(frac(x/P)·P, δP), so its mean over [x − w/2, x + w/2] is
//! (W(x + w/2) − W(x − w/2))/w.

use super::floor::floor_f64;
use super::materials::Family;

/// What covers one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Base family.
    pub base: Family,
    /// Base texture value (0 = first variant, 1 = second).
    pub base_mix: f32,
    /// Overlay family.
    pub over: Family,
    /// Overlay texture value.
    pub over_mix: f32,
    /// Overlay coverage of the footprint, 0..1.
    pub cover: f32,
    /// A tag (window id) for per-item variation; 0 = none.
    pub tag: u32,
}

impl Sample {
    /// A sample of one family.
    pub fn plain(base: Family, mix: f32) -> Self {
        Self {
            base,
            base_mix: mix.clamp(0.0, 1.0),
            over: base,
            over_mix: 0.0,
            cover: 0.0,
            tag: 0,
        }
    }

    /// Adds (or strengthens) an overlay: combined coverage 1 − (1 − a)(1 − b) if the family is
    /// the same, otherwise the stronger one wins.
    pub fn overlay(mut self, family: Family, mix: f32, cover: f32) -> Self {
        let cover = cover.clamp(0.0, 1.0);
        if cover <= 0.0 {
            return self;
        }
        if self.cover > 0.0 && self.over == family {
            self.cover = 1.0 - (1.0 - self.cover) * (1.0 - cover);
        } else if cover > self.cover {
            self.over = family;
            self.over_mix = mix.clamp(0.0, 1.0);
            self.cover = cover;
        }
        self
    }
}

#[inline]
fn square_integral(x: f64, period: f64, duty: f64) -> f64 {
    let q = x / period;
    let fl = floor_f64(q);
    period * duty * fl + ((q - fl) * period).min(duty * period)
}

/// Mean coverage of a periodic stripe pattern (stripes of width `duty·period` starting at
/// multiples of `period` after `phase`) over a box of width `w` centred at `x`.
#[inline]
pub fn stripes(x: f64, period: f64, duty: f64, phase: f64, w: f64) -> f32 {
    let x = x - phase;
    if w <= 1e-6 {
        let f = (x / period).rem_euclid(1.0);
        return if f < duty { 1.0 } else { 0.0 };
    }
    if w > 4.0 * period {
        return duty as f32;
    }
    let h = 0.5 * w;
    ((square_integral(x + h, period, duty) - square_integral(x - h, period, duty)) / w)
        .clamp(0.0, 1.0) as f32
}

/// Mean coverage of the interval [a, b] over a box of width `w` centred at `x`.
#[inline]
pub fn band(x: f64, a: f64, b: f64, w: f64) -> f32 {
    if w <= 1e-6 {
        return if x >= a && x <= b { 1.0 } else { 0.0 };
    }
    let h = 0.5 * w;
    let lo = (x - h).max(a);
    let hi = (x + h).min(b);
    ((hi - lo).max(0.0) / w) as f32
}

/// The amplitude left for a texture of feature size `scale` seen through a footprint `w`:
/// 1 when the footprint is small, fading to 0 when it covers the feature.
#[inline]
pub fn detail(scale: f64, w: f64) -> f32 {
    (1.0 - w / scale).clamp(0.0, 1.0) as f32
}

/// `term(detail(scale, w))`, with `term` not called where the detail is zero (the footprint
/// covers the feature): a texture term multiplied by a zero detail is ±0, which leaves the sum
/// it is added to unchanged, so skipping its noise evaluation gives the same value, bit for bit.
#[inline]
pub fn with_detail(scale: f64, w: f64, term: impl FnOnce(f32) -> f32) -> f32 {
    let d = detail(scale, w);
    if d > 0.0 {
        term(d)
    } else {
        0.0
    }
}

/// Coverage of a disc of radius `r` at distance `d` from its centre, footprint `w`.
#[inline]
pub fn disc(d: f64, r: f64, w: f64) -> f32 {
    let w = w.max(1e-3);
    (((r - d) / w) + 0.5).clamp(0.0, 1.0) as f32 * ((r * 2.0 / w).min(1.0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stripes_average_to_duty_and_match_point_samples() {
        for &w in &[0.0, 0.05, 0.3, 1.0, 2.5, 10.0] {
            let n = 4000;
            let mean: f32 = (0..n)
                .map(|i| stripes(i as f64 * 0.0137, 1.0, 0.3, 0.2, w))
                .sum::<f32>()
                / n as f32;
            assert!((mean - 0.3).abs() < 0.02, "w {w}: {mean}");
        }
        assert_eq!(stripes(0.25, 1.0, 0.3, 0.0, 0.0), 1.0);
        assert_eq!(stripes(0.5, 1.0, 0.3, 0.0, 0.0), 0.0);
        let near = stripes(0.15, 1.0, 0.3, 0.0, 0.01);
        assert!((near - 1.0).abs() < 1e-6);
    }

    #[test]
    fn band_and_disc_coverages() {
        assert_eq!(band(0.5, 0.0, 1.0, 0.0), 1.0);
        assert!((band(0.0, 0.0, 1.0, 0.2) - 0.5).abs() < 1e-6);
        assert!((band(5.0, 0.0, 0.1, 10.0) - 0.01).abs() < 1e-6);
        assert_eq!(disc(0.0, 0.35, 0.01), 1.0);
        assert_eq!(disc(1.0, 0.35, 0.01), 0.0);
        assert!(disc(0.0, 0.35, 5.0) < 0.2);
    }

    #[test]
    fn overlays_combine() {
        let s = Sample::plain(Family::Asphalt, 0.5)
            .overlay(Family::Paint, 0.0, 0.5)
            .overlay(Family::Paint, 0.0, 0.5);
        assert!((s.cover - 0.75).abs() < 1e-6);
        let s = s.overlay(Family::Iron, 0.0, 0.9);
        assert_eq!(s.over, Family::Iron);
    }
}
