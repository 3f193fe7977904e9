//! The Shin affine transform: an affine illumination model between thermal frames, after
//! Shin & Kim, "Sparse Depth Enhanced Direct Thermal-Infrared SLAM Beyond the Visible
//! Spectrum" (RA-L 2019), followed by a fixed-window rescale to 8 bits.
//!
//! The query's counts are mapped towards a reference appearance, `Ĩ = a·I + b`, then rescaled
//! with a fixed window `[lo, hi]`: `I8 = round(255 · clip((Ĩ − lo)/(hi − lo), 0, 1))`.
//! Three ways to estimate `a` and `b` ([`AffineEstimator`]):
//!
//! - **Shin slope** (pixel correspondences `I_r ↔ I_q`, as in Shin's direct-tracking code):
//!   `a = Σ I_r·I_q / Σ I_q²`, `b = mean(I_r − a·I_q)` — a no-intercept slope followed by a
//!   mean offset, not a joint least-squares fit;
//! - **least squares** (same correspondences): `a = cov(I_q, I_r)/var(I_q)`,
//!   `b = μ_r − a·μ_q`;
//! - **moment matching** (no correspondences, usable for retrieval): `a = σ_ref/σ_q`,
//!   `b = μ_ref − a·μ_q`, with the reference statistics taken from the database (e.g. the
//!   pooled daytime frames, [`ReferenceStats::from_frames`]).
//!
//! Pixel correspondences here are same-position pixels of a reference frame of the same size
//! (a frame of the same place from another time, or a registered region).
//!
//! **Caveat.** Per-image min-max AGC is invariant to any affine change with `a > 0`: if the
//! result were rescaled by its own min and max, the transform would cancel out. That is why
//! this preprocessor always ends in a *fixed* window (by default the reference's own range),
//! and why it only changes anything when (i) the window is fixed, (ii) the fit uses a
//! sub-region, or (iii) the fit comes from correspondences.
//!
//! Degenerate inputs have defined results: when the query has no spread (`Σ I_q² = 0`,
//! `var(I_q) = 0` or `σ_q = 0`), `a = 1` and `b` is the mean offset, so a flat frame stays
//! flat and maps to one grey level.

use std::sync::Arc;

use super::rescale::affine_to_u8;
use super::Preprocessor;
use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};
use crate::stats::{mean_std, Histogram};

/// Mean and standard deviation of a reference appearance, in counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceStats {
    /// Mean count μ_ref.
    pub mean: f64,
    /// Standard deviation σ_ref (population).
    pub std: f64,
}

impl ReferenceStats {
    /// Pooled statistics of several frames (every pixel of every frame counts once).
    /// Fails with [`Error::Empty`] for no frames.
    pub fn from_frames<'a>(frames: impl IntoIterator<Item = &'a ThermalFrame>) -> Result<Self> {
        let (mut n, mut s, mut s2) = (0f64, 0f64, 0f64);
        for f in frames {
            let (m, sd) = mean_std(f.counts());
            let k = f.counts().len() as f64;
            n += k;
            s += m * k;
            s2 += (sd * sd + m * m) * k;
        }
        if n == 0.0 {
            return Err(Error::Empty(
                "no reference frames for moment matching".into(),
            ));
        }
        let mean = s / n;
        Ok(Self {
            mean,
            std: (s2 / n - mean * mean).max(0.0).sqrt(),
        })
    }
}

/// How `a` and `b` are estimated (see the module docs for the formulas).
#[derive(Clone, Debug)]
pub enum AffineEstimator {
    /// A given map `Ĩ = a·I + b`.
    Fixed {
        /// Gain.
        a: f64,
        /// Offset, in counts.
        b: f64,
    },
    /// Shin's slope from same-position pixels of a reference frame.
    ShinSlope(Arc<ThermalFrame>),
    /// Least squares from same-position pixels of a reference frame.
    LeastSquares(Arc<ThermalFrame>),
    /// Moment matching to reference statistics.
    Moments(ReferenceStats),
}

impl AffineEstimator {
    /// Estimates `(a, b)` for `query`. Fails if a reference frame's size differs from the
    /// query's.
    pub fn estimate(&self, query: &ThermalFrame) -> Result<(f64, f64)> {
        let q = query.counts();
        match self {
            AffineEstimator::Fixed { a, b } => Ok((*a, *b)),
            AffineEstimator::Moments(r) => {
                let (mq, sq) = mean_std(q);
                let a = if sq > 0.0 { r.std / sq } else { 1.0 };
                Ok((a, r.mean - a * mq))
            }
            AffineEstimator::ShinSlope(reference) | AffineEstimator::LeastSquares(reference) => {
                if reference.width() != query.width() || reference.height() != query.height() {
                    return Err(Error::InvalidImage(format!(
                        "Shin affine: reference is {}x{}, query is {}x{}",
                        reference.width(),
                        reference.height(),
                        query.width(),
                        query.height()
                    )));
                }
                let r = reference.counts();
                let n = q.len() as f64;
                let (mut sq, mut sr, mut sqq, mut sqr) = (0f64, 0f64, 0f64, 0f64);
                for (&iq, &ir) in q.iter().zip(r) {
                    let (iq, ir) = (f64::from(iq), f64::from(ir));
                    sq += iq;
                    sr += ir;
                    sqq += iq * iq;
                    sqr += iq * ir;
                }
                let (mq, mr) = (sq / n, sr / n);
                let a = match self {
                    AffineEstimator::ShinSlope(_) if sqq > 0.0 => sqr / sqq,
                    AffineEstimator::LeastSquares(_) => {
                        let var = sqq / n - mq * mq;
                        if var > 0.0 {
                            (sqr / n - mq * mr) / var
                        } else {
                            1.0
                        }
                    }
                    _ => 1.0,
                };
                Ok((a, mr - a * mq))
            }
        }
    }
}

/// The Shin affine preprocessor: affine map towards a reference, then a fixed window.
#[derive(Clone, Debug)]
pub struct ShinAffine {
    estimator: AffineEstimator,
    lo: f64,
    hi: f64,
}

impl ShinAffine {
    /// An affine map with an explicit window `[lo, hi]` (counts after the map).
    pub fn new(estimator: AffineEstimator, lo: f64, hi: f64) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::param(
                "shin window",
                format!("need finite lo < hi, got {lo},{hi}"),
            ));
        }
        Ok(Self { estimator, lo, hi })
    }

    /// Moment matching to `stats`, with the window `μ_ref ± k·σ_ref` (k = 2.5 covers about
    /// 99 % of a normal histogram). A zero σ_ref falls back to a one-count window.
    ///
    /// The reference cancels out here: with `a = σ_ref/σ_q` and that window the output is
    /// `255·((I − μ_q)/σ_q + k)/(2k)`, a per-frame z-score stretch of ±k standard deviations,
    /// whatever the reference (as long as `k·σ_ref ≥ 0.5`). The reference matters with an
    /// explicit window ([`ShinAffine::new`]) or with correspondences (the other estimators).
    ///
    /// Fails with [`Error::InvalidParameter`] unless the mean is finite, σ_ref finite and
    /// ≥ 0, and `k` finite and > 0.
    pub fn moments(stats: ReferenceStats, k: f64) -> Result<Self> {
        if !(stats.mean.is_finite() && stats.std.is_finite() && stats.std >= 0.0) {
            return Err(Error::param(
                "shin reference",
                format!(
                    "need a finite mean and a finite σ ≥ 0, got {} and {}",
                    stats.mean, stats.std
                ),
            ));
        }
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::param(
                "shin k",
                format!("need a finite k > 0, got {k}"),
            ));
        }
        let half = (k * stats.std).max(0.5);
        Self::new(
            AffineEstimator::Moments(stats),
            stats.mean - half,
            stats.mean + half,
        )
    }

    /// Shin's slope against a reference frame, with the window set to the reference's 1st
    /// and 99th percentiles (so the reference itself gets a percentile AGC).
    pub fn shin_slope(reference: Arc<ThermalFrame>) -> Result<Self> {
        let (lo, hi) = percentile_window(&reference);
        Self::new(AffineEstimator::ShinSlope(reference), lo, hi)
    }

    /// Least squares against a reference frame; window as [`ShinAffine::shin_slope`].
    pub fn least_squares(reference: Arc<ThermalFrame>) -> Result<Self> {
        let (lo, hi) = percentile_window(&reference);
        Self::new(AffineEstimator::LeastSquares(reference), lo, hi)
    }

    /// The estimator.
    pub fn estimator(&self) -> &AffineEstimator {
        &self.estimator
    }

    /// The fixed window `[lo, hi]`.
    pub fn window(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }
}

fn percentile_window(frame: &ThermalFrame) -> (f64, f64) {
    let h = Histogram::of(frame.counts());
    let lo = f64::from(h.percentile(1.0).unwrap_or(0));
    let hi = f64::from(h.percentile(99.0).unwrap_or(0));
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

impl Preprocessor for ShinAffine {
    fn name(&self) -> String {
        "shin".into()
    }

    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        let (a, b) = self.estimator.estimate(frame)?;
        Ok(affine_to_u8(frame, a, b, self.lo, self.hi, None))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(data: Vec<u16>) -> ThermalFrame {
        let n = data.len() as u32;
        ThermalFrame::new(n, 1, 16, data).unwrap()
    }

    #[test]
    fn estimators_recover_an_exact_affine_change() {
        let reference: Vec<u16> = (0..200).map(|i| 3000 + 7 * i).collect();
        // query = (reference - 1000) / 2  ⇒  reference = 2·query + 1000
        let query: Vec<u16> = reference.iter().map(|&v| (v - 1000) / 2).collect();
        let r = Arc::new(frame(reference.clone()));
        let q = frame(query);
        let (a, b) = AffineEstimator::LeastSquares(r.clone())
            .estimate(&q)
            .unwrap();
        assert!(
            (a - 2.0).abs() < 1e-3 && (b - 1000.0).abs() < 1.0,
            "{a} {b}"
        );
        let stats = ReferenceStats::from_frames([r.as_ref()]).unwrap();
        let (a, b) = AffineEstimator::Moments(stats).estimate(&q).unwrap();
        assert!(
            (a - 2.0).abs() < 1e-2 && (b - 1000.0).abs() < 5.0,
            "{a} {b}"
        );
        // Shin's slope has no intercept in the fit: it is biased when b ≠ 0 but still maps
        // the means onto each other.
        let (a, b) = AffineEstimator::ShinSlope(r.clone()).estimate(&q).unwrap();
        let (mq, _) = mean_std(q.counts());
        let (mr, _) = mean_std(r.counts());
        assert!((a * mq + b - mr).abs() < 1e-6);
    }

    #[test]
    fn flat_query_is_defined() {
        let stats = ReferenceStats {
            mean: 4000.0,
            std: 300.0,
        };
        let p = ShinAffine::moments(stats, 2.5).unwrap();
        let img = p.apply(&frame(vec![2000; 16])).unwrap();
        assert!(img.as_raw().iter().all(|&v| v == img.as_raw()[0]));
        let r = Arc::new(frame(vec![0; 16]));
        let p = ShinAffine::shin_slope(r).unwrap();
        assert!(p.apply(&frame(vec![0; 16])).is_ok());
    }

    #[test]
    fn moment_matching_with_its_own_window_does_not_depend_on_the_reference() {
        let q = frame((0..64).map(|i| 1000 + 37 * (i % 11) + 5 * i).collect());
        let out = |mean, std| {
            ShinAffine::moments(ReferenceStats { mean, std }, 2.5)
                .unwrap()
                .apply(&q)
                .unwrap()
        };
        assert_eq!(out(4000.0, 300.0), out(1000.0, 50.0));
        for (mean, std, k) in [(4000.0, -300.0, 2.5), (f64::NAN, 1.0, 2.5), (1.0, 1.0, 0.0)] {
            assert!(ShinAffine::moments(ReferenceStats { mean, std }, k).is_err());
        }
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let p = ShinAffine::least_squares(Arc::new(frame(vec![1, 2, 3]))).unwrap();
        assert!(p.apply(&frame(vec![1, 2])).is_err());
    }
}
