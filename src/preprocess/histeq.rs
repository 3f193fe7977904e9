//! Plain histogram equalisation of the raw counts straight to 8 bits (the classical
//! "histogram AGC" of thermal cameras), with OpenCV's `equalizeHist` formula generalised to the
//! frame's full count range.
//!
//! With `h` the histogram of the counts, `N` the number of pixels and `v₀` the smallest count:
//! `I8(v) = round(255 · (cdf(v) − h(v₀)) / (N − h(v₀)))`, so the smallest count maps to 0 and
//! the largest to 255. Equalising the raw 14-bit counts, rather than an 8-bit stretch of them,
//! loses nothing to quantisation first. A flat frame maps to all zeros.

use super::Preprocessor;
use crate::error::Result;
use crate::frame::{GrayImage, ThermalFrame};
use crate::stats::Histogram;

/// Histogram equalisation of the raw counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HistogramEqualisation;

impl Preprocessor for HistogramEqualisation {
    fn name(&self) -> String {
        "histeq".into()
    }

    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        let (w, h) = (frame.width(), frame.height());
        let hist = Histogram::of(frame.counts());
        let first = hist.bins.first().copied().unwrap_or(0) as u64;
        let denominator = hist.total - first;
        if denominator == 0 {
            return Ok(GrayImage::new(w, h));
        }
        let scale = 255.0 / denominator as f64;
        let mut sum = 0u64;
        let lut: Vec<u8> = hist
            .bins
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                if i > 0 {
                    sum += u64::from(c);
                }
                (sum as f64 * scale).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let base = hist.offset as usize;
        let data = frame
            .counts()
            .iter()
            .map(|&v| lut[v as usize - base])
            .collect();
        Ok(GrayImage::from_raw(w, h, data).expect("one byte per count"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equalises_uniformly_spaced_levels() {
        let data: Vec<u16> = [1000u16, 1000, 5000, 5000, 5001, 5001, 9000, 9000].to_vec();
        let f = ThermalFrame::new(8, 1, 16, data).unwrap();
        let out = HistogramEqualisation.apply(&f).unwrap();
        // cdf − h(v0) = 0, 2, 4, 6 over N − h(v0) = 6 → 0, 85, 170, 255.
        assert_eq!(out.as_raw(), &[0, 0, 85, 85, 170, 170, 255, 255]);
    }

    #[test]
    fn flat_frame_is_zero() {
        let f = ThermalFrame::new(4, 4, 16, vec![3000; 16]).unwrap();
        assert!(HistogramEqualisation
            .apply(&f)
            .unwrap()
            .as_raw()
            .iter()
            .all(|&v| v == 0));
    }
}
