//! APCE — average precision of corresponding edges — the geometric-consistency measure of
//! Luo et al. (PearlGAN, IEEE T-ITS 2022, `APCE_eval/batch_eval_CE_KAIST_single.m`) used by the
//! paper to score translators.
//!
//! For thresholds `t_j = j/100`, `j = 1 … 99`, with `E_t(I)` MATLAB's
//! `edge(I, 'canny', [0.5·t, t])` ([`super::canny`]):
//!
//! ```text
//! P_i(t) = |E_t(translated_i) ∧ E_t(source_i)| / |E_t(source_i)|   (only if |E_t(source_i)| > 0)
//! P(t)   = Σ_i P_i(t) / #{i : |E_t(source_i)| > 0}
//! APCE   = mean over the t_j where P(t_j) is defined of P(t_j)
//! ```
//!
//! Edges must coincide pixel for pixel (no spatial tolerance). Although called a precision, it
//! is the fraction of the *source* edges that the translation reproduces. The source is the
//! original (min-max 8-bit) night image. Thresholds at which no source image has an edge are
//! skipped (the original script would produce NaN there).

use rayon::prelude::*;

use super::canny::{CannyGradient, HysteresisScratch};
use crate::error::{Error, Result};
use crate::frame::GrayImage;

/// Number of thresholds (t = 0.01 … 0.99).
pub const APCE_THRESHOLDS: usize = 99;

/// APCE over a set of image pairs, with the per-threshold curve.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Apce {
    /// The average over the thresholds where `P(t)` is defined.
    pub value: f64,
    /// `P(t_j)` for j = 1..=99 (`None` where no source image has an edge).
    pub curve: Vec<Option<f64>>,
    /// Number of image pairs.
    pub pairs: usize,
}

/// Per-threshold sums for one or more pairs: (Σ P_i(t), #{i : |E_t(src_i)| > 0}).
type Sums = Vec<(f64, u64)>;

fn pair_sums(source: &GrayImage, translated: &GrayImage) -> Sums {
    let gs = CannyGradient::new(source);
    let gt = CannyGradient::new(translated);
    let (mut scratch_s, mut scratch_t) =
        (HysteresisScratch::default(), HysteresisScratch::default());
    (1..=APCE_THRESHOLDS)
        .map(|j| {
            let t = j as f64 / 100.0;
            let es = gs.edge_pixels(0.5 * t, t, &mut scratch_s);
            if es.is_empty() {
                return (0.0, 0);
            }
            let et = gt.edge_pixels(0.5 * t, t, &mut scratch_t);
            (sorted_intersection(&es, &et) as f64 / es.len() as f64, 1)
        })
        .collect()
}

/// Size of the intersection of two ascending lists.
fn sorted_intersection(a: &[u32], b: &[u32]) -> usize {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                n += 1;
                i += 1;
                j += 1;
            }
        }
    }
    n
}

/// Computes APCE over `(source, translated)` pairs, in parallel. Fails if the list is empty or
/// a pair's sizes differ.
pub fn apce(pairs: &[(GrayImage, GrayImage)]) -> Result<Apce> {
    if pairs.is_empty() {
        return Err(Error::Empty("APCE needs at least one image pair".into()));
    }
    for (i, (s, t)) in pairs.iter().enumerate() {
        if s.width() == 0 || s.height() == 0 {
            return Err(Error::InvalidImage(format!(
                "APCE pair {i}: the source is empty ({:?})",
                s.dimensions()
            )));
        }
        if s.dimensions() != t.dimensions() {
            return Err(Error::InvalidImage(format!(
                "APCE pair {i}: source is {:?}, translation is {:?}",
                s.dimensions(),
                t.dimensions()
            )));
        }
    }
    let total = pairs.par_iter().map(|(s, t)| pair_sums(s, t)).reduce(
        || vec![(0.0, 0); APCE_THRESHOLDS],
        |a, b| {
            a.iter()
                .zip(&b)
                .map(|(x, y)| (x.0 + y.0, x.1 + y.1))
                .collect()
        },
    );
    let curve: Vec<Option<f64>> = total
        .iter()
        .map(|&(s, n)| (n > 0).then(|| s / n as f64))
        .collect();
    let defined: Vec<f64> = curve.iter().flatten().copied().collect();
    let value = if defined.is_empty() {
        0.0
    } else {
        defined.iter().sum::<f64>() / defined.len() as f64
    };
    Ok(Apce {
        value,
        curve,
        pairs: pairs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bars(w: u32, h: u32, columns: &[u32]) -> GrayImage {
        GrayImage::from_fn(w, h, |x, _| {
            let bright = columns.iter().filter(|&&c| x >= c).count() % 2 == 1;
            image::Luma([if bright { 200 } else { 40 }])
        })
    }

    #[test]
    fn identical_images_score_one() {
        let a = bars(48, 32, &[12, 30]);
        let r = apce(&[(a.clone(), a)]).unwrap();
        assert!((r.value - 1.0).abs() < 1e-12, "{}", r.value);
    }

    #[test]
    fn blank_translation_scores_zero() {
        let a = bars(48, 32, &[12, 30]);
        let blank = GrayImage::from_pixel(48, 32, image::Luma([0]));
        assert_eq!(apce(&[(a, blank)]).unwrap().value, 0.0);
    }

    #[test]
    fn keeping_one_of_two_equal_edges_scores_one_half() {
        // Source: two steps of equal strength; translation keeps only the first.
        let src = bars(64, 32, &[16, 44]);
        let half = bars(64, 32, &[16]);
        let r = apce(&[(src, half)]).unwrap();
        assert!((r.value - 0.5).abs() < 0.03, "{}", r.value);
    }

    #[test]
    fn a_one_pixel_shift_loses_pixel_exact_edges() {
        let src = bars(64, 32, &[20]);
        let shifted = bars(64, 32, &[23]);
        assert_eq!(apce(&[(src, shifted)]).unwrap().value, 0.0);
    }

    #[test]
    fn thresholds_without_source_edges_are_skipped() {
        let flat = GrayImage::from_pixel(16, 16, image::Luma([9]));
        let r = apce(&[(flat.clone(), flat)]).unwrap();
        assert!(r.curve.iter().all(Option::is_none));
        assert_eq!(r.value, 0.0);
        assert!(apce(&[]).is_err());
    }

    #[test]
    fn empty_images_are_typed_errors_not_panics() {
        for (w, h) in [(0, 8), (8, 0), (0, 0)] {
            let e = GrayImage::new(w, h);
            assert!(matches!(
                apce(&[(e.clone(), e.clone())]),
                Err(Error::InvalidImage(_))
            ));
            let g = super::super::canny::CannyGradient::new(&e);
            drop(g);
        }
    }
}
