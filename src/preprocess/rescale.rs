//! Linear rescaling of raw counts to 8 bits: per-image min-max AGC (optionally with
//! percentile clipping) and a fixed window.
//!
//! Every variant computes, for a window `[lo, hi]` of counts,
//!
//! ```text
//! I8 = round(255 · clip((I − lo) / (hi − lo), 0, 1))
//! ```
//!
//! (round half away from zero). The window is the frame's own `[min, max]` for
//! [`Rescale::MinMax`] (the paper's "min-max AGC" baseline, as `cv::normalize(...,
//! NORM_MINMAX, CV_8U)` in the STheReO tooling), its `[p_lo, p_hi]` nearest-rank percentiles
//! for [`Rescale::Percentile`], and a fixed `[lo, hi]` for [`Rescale::Fixed`] (one window for a
//! whole dataset, so that absolute temperature differences between frames survive).
//!
//! A flat frame (`hi == lo`) maps to all zeros, as OpenCV's `normalize` does.

use super::Preprocessor;
use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};
use crate::stats::{min_max, Histogram};

/// A linear rescale of counts to 8 bits (see the module docs for the formula).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rescale {
    /// Window = the frame's own minimum and maximum.
    MinMax,
    /// Window = the frame's `lo` and `hi` percentiles (nearest rank), e.g. 1 and 99.
    Percentile {
        /// Lower percentile in [0, 100).
        lo: f64,
        /// Upper percentile in (lo, 100].
        hi: f64,
    },
    /// A fixed window in counts, the same for every frame.
    Fixed {
        /// Count mapped to 0.
        lo: f64,
        /// Count mapped to 255.
        hi: f64,
    },
}

impl Rescale {
    /// Per-image min-max AGC.
    pub fn min_max() -> Self {
        Rescale::MinMax
    }

    /// Min-max with percentile clipping; fails unless `0 ≤ lo < hi ≤ 100`.
    pub fn percentile(lo: f64, hi: f64) -> Result<Self> {
        if !(lo >= 0.0 && lo < hi && hi <= 100.0) {
            return Err(Error::param(
                "percentile",
                format!("need 0 <= lo < hi <= 100, got {lo},{hi}"),
            ));
        }
        Ok(Rescale::Percentile { lo, hi })
    }

    /// A fixed window; fails unless both are finite and `lo < hi`.
    pub fn fixed(lo: f64, hi: f64) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::param(
                "fixed",
                format!("need finite lo < hi, got {lo},{hi}"),
            ));
        }
        Ok(Rescale::Fixed { lo, hi })
    }

    /// The window `[lo, hi]` this rescale uses for `counts`.
    pub fn window(&self, counts: &[u16]) -> (f64, f64) {
        match *self {
            Rescale::MinMax => {
                let (lo, hi) = min_max(counts);
                (f64::from(lo), f64::from(hi))
            }
            Rescale::Percentile { lo, hi } => {
                let h = Histogram::of(counts);
                let a = h.percentile(lo).unwrap_or(0);
                let b = h.percentile(hi).unwrap_or(0);
                (f64::from(a), f64::from(b))
            }
            Rescale::Fixed { lo, hi } => (lo, hi),
        }
    }
}

impl Preprocessor for Rescale {
    fn name(&self) -> String {
        match *self {
            Rescale::MinMax => "minmax".into(),
            Rescale::Percentile { lo, hi } => format!("percentile:{lo},{hi}"),
            Rescale::Fixed { lo, hi } => format!("fixed:{lo},{hi}"),
        }
    }

    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        if *self == Rescale::MinMax {
            let (lo, hi) = frame.min_max();
            let (l, h) = (f64::from(lo), f64::from(hi));
            return Ok(affine_to_u8(frame, 1.0, 0.0, l, h, Some((lo, hi))));
        }
        let (lo, hi) = self.window(frame.counts());
        Ok(affine_to_u8(frame, 1.0, 0.0, lo, hi, None))
    }
}

/// Maps every count `I` of `frame` to `round(255 · clip((a·I + b − lo)/(hi − lo), 0, 1))`;
/// all zeros when `hi ≤ lo` or any parameter is not finite. `range` is the frame's
/// `(min, max)` when the caller already knows it.
///
/// Implemented with a lookup table indexed by the count over `0..=max` (entries below the
/// frame's minimum are never read and left at 0), so the per-pixel cost is one load.
pub(crate) fn affine_to_u8(
    frame: &ThermalFrame,
    a: f64,
    b: f64,
    lo: f64,
    hi: f64,
    range: Option<(u16, u16)>,
) -> GrayImage {
    let (w, h) = (frame.width(), frame.height());
    let counts = frame.counts();
    let valid = hi > lo && a.is_finite() && b.is_finite() && lo.is_finite() && hi.is_finite();
    if !valid {
        return GrayImage::new(w, h);
    }
    let (min, max) = range.unwrap_or_else(|| min_max(counts));
    let scale = 255.0 / (hi - lo);
    let mut lut = vec![0u8; max as usize + 1];
    for v in min..=max {
        let x = (a * f64::from(v) + b - lo) * scale;
        lut[v as usize] = x.clamp(0.0, 255.0).round() as u8;
    }
    let lut = &lut[..];
    let data: Vec<u8> = counts.iter().map(|&v| lut[v as usize]).collect();
    GrayImage::from_raw(w, h, data).expect("one byte per count")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(data: Vec<u16>) -> ThermalFrame {
        let n = data.len() as u32;
        ThermalFrame::new(n, 1, 16, data).unwrap()
    }

    #[test]
    fn min_max_hits_both_ends_and_rounds() {
        let img = Rescale::MinMax
            .apply(&frame(vec![100, 101, 102, 300]))
            .unwrap();
        // (101-100)/200*255 = 1.275 → 1; (102-100)/200*255 = 2.55 → 3.
        assert_eq!(img.as_raw(), &[0, 1, 3, 255]);
    }

    #[test]
    fn fixed_window_saturates() {
        let r = Rescale::fixed(1000.0, 2000.0).unwrap();
        let img = r.apply(&frame(vec![0, 1000, 1500, 2000, 9000])).unwrap();
        assert_eq!(img.as_raw(), &[0, 0, 128, 255, 255]);
        assert!(Rescale::fixed(5.0, 5.0).is_err());
        assert!(Rescale::fixed(f64::NAN, 5.0).is_err());
    }

    #[test]
    fn percentile_clips_outliers() {
        let mut data: Vec<u16> = (0..100).map(|i| 1000 + i).collect();
        data[0] = 0;
        data[99] = 60000;
        let r = Rescale::percentile(1.0, 99.0).unwrap();
        assert_eq!(r.window(&data), (0.0, 1098.0));
        let r = Rescale::percentile(2.0, 98.0).unwrap();
        assert_eq!(r.window(&data), (1001.0, 1097.0));
        assert!(Rescale::percentile(50.0, 10.0).is_err());
    }

    #[test]
    fn flat_frame_is_all_zero() {
        for r in [Rescale::MinMax, Rescale::percentile(1.0, 99.0).unwrap()] {
            let img = r.apply(&frame(vec![777; 10])).unwrap();
            assert!(img.as_raw().iter().all(|&v| v == 0));
        }
    }
}
