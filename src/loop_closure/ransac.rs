//! Robust estimation of the two-view model of a loop candidate: RANSAC on the fundamental
//! matrix and on the homography, then a choice between them (the homography is the fallback
//! for planar scenes and pure rotations, where the fundamental matrix is not determined).
//!
//! The algorithm and the source of each default are documented on [`RansacParams`].

use serde::{Deserialize, Serialize};

use super::geometry::{self, Point};
use super::linalg::{self, Mat3};
use crate::error::{Error, Result};
use crate::rng::{mix64, SplitMix64};

/// χ² threshold of one degree of freedom at 95 % (F's point-to-line error).
pub const CHI2_1DOF: f64 = 3.841;
/// χ² threshold of two degrees of freedom at 95 % (H's point-to-point error), also the score
/// constant Γ of both models.
pub const CHI2_2DOF: f64 = 5.991;

/// Parameters of the robust estimation of a loop candidate's two-view model: RANSAC on the
/// fundamental matrix and on the homography, then a choice between them (the homography is the
/// fallback for planar scenes and pure rotations, where the fundamental matrix is not
/// determined).
///
/// The algorithm, with its sources:
/// 1. **RANSAC** (Fischler & Bolles 1981) for each model: minimal samples of 8 (F, eight-point)
///    or 4 (H, DLT) correspondences drawn without replacement from a SplitMix64 stream
///    seeded per query (`RansacParams::seed` mixed with the two keyframes' entry ids), so a
///    detection is reproducible; at most `max_iterations` samples (500, DLoopDetector's
///    `max_ransac_iterations`), fewer once the best model's inlier ratio w gives
///    ⌈ln(1 − p)/ln(1 − wˢ)⌉ ≤ the samples drawn, with p = `confidence` (0.99, DLoopDetector's
///    `ransac_probability`).
/// 2. **Scoring** as ORB-SLAM's `Initializer::CheckFundamental` / `CheckHomography`
///    (Mur-Artal et al., "ORB-SLAM", IEEE T-RO 2015, §IV): with σ = `sigma` pixels, each
///    correspondence adds, for each of its two errors e² (F: the distances of each point to the epipolar line of the other; H: the transfer distances both ways)
///    below the χ² threshold T·σ², the amount (Γ − e²/σ²) to the model's score, and is an
///    inlier when both errors are below it; T = 3.841 for F (one degree of freedom: a
///    point-to-line distance), T = 5.991 for H (two: a point-to-point distance), Γ = 5.991 for
///    both, so the scores of the two models compare. With σ = 1 px the F threshold is
///    √3.841 = 1.96 px, DLoopDetector's 2 px `max_reprojection_error`.
/// 3. **Refinement**: the best model is re-estimated by least squares on its inliers (all of
///    them, not a minimal sample) and kept when that raises the score; twice at most.
/// 4. **Model choice** (ORB-SLAM, §IV): R_H = S_H/(S_H + S_F); the homography is chosen when
///    R_H > `homography_ratio` (0.45), the fundamental matrix otherwise; a model qualifies
///    only with at least `min_inliers` inliers (40, ORB-SLAM's acceptance threshold for a
///    loop, see below), and when only one qualifies it is taken whatever R_H.
///
/// **Why 40 inliers.** ORB-SLAM (`LoopClosing::ComputeSim3`) runs its Sim3 RANSAC and
/// optimisation with at least 20 inliers, then projects the matched keyframe's map points
/// into the query and accepts the loop only when **40** matches support the Sim3
/// (`nTotalMatches >= 40`). A detector without map points has no projection step, so the
/// two-view model's inliers take that role and carry the final threshold. With 20, regular
/// repeated structure passes: on the synthetic route of `examples/slam_loop_closure.rs`,
/// facades with the same window grid 115–295 m apart gave five fundamental matrices with 20–24
/// inliers out of 30–57 matches (a grid matched to a shifted grid is geometrically
/// consistent), while every correct loop there had ≥ 103 inliers and every loop of the real
/// drive frames ≥ 180.
///
/// Differences from DLoopDetector's `FSolver::checkFundamentalMat`: it stops at the first
/// model with 12 inliers counted on one image's epipolar distance; here both distances count,
/// the best model is kept, and at least 40 inliers are required. Twelve inliers are too few
/// to separate a true loop from chance: eight of them are the sample itself.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RansacParams {
    /// Largest number of RANSAC samples per model (DLoopDetector: 500).
    pub max_iterations: u32,
    /// Probability of drawing at least one all-inlier sample, which sets the adaptive number
    /// of samples (DLoopDetector: 0.99).
    pub confidence: f64,
    /// Standard deviation of the keypoint positions, pixels (ORB-SLAM's initializer: 1).
    pub sigma: f64,
    /// Least number of inliers for a model to verify a loop (40: ORB-SLAM's acceptance
    /// threshold after its projection search, see the module docs).
    pub min_inliers: usize,
    /// The homography is chosen when S_H/(S_H + S_F) exceeds this (ORB-SLAM: 0.45).
    pub homography_ratio: f64,
    /// Seed of the sample stream, mixed with the keyframes' entry ids per verification.
    pub seed: u64,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            confidence: 0.99,
            sigma: 1.0,
            min_inliers: 40,
            homography_ratio: 0.45,
            seed: 0,
        }
    }
}

impl RansacParams {
    /// Checks the ranges: at least one iteration, confidence in (0, 1), σ finite and > 0,
    /// at least 8 inliers (the eight-point sample), ratio in [0, 1].
    pub fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(Error::param("ransac.max_iterations", "must be at least 1"));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(Error::param("ransac.confidence", "must be in (0, 1)"));
        }
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return Err(Error::param("ransac.sigma", "must be finite and positive"));
        }
        if self.min_inliers < 8 {
            return Err(Error::param(
                "ransac.min_inliers",
                "must be at least 8 (the eight-point sample)",
            ));
        }
        if !(0.0..=1.0).contains(&self.homography_ratio) {
            return Err(Error::param("ransac.homography_ratio", "must be in [0, 1]"));
        }
        Ok(())
    }
}

/// The two-view model that verified a loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum GeometricModel {
    /// A fundamental matrix F (unit Frobenius norm, rank 2) with x₂ᵀ F x₁ = 0, x₁ in the
    /// query keyframe, x₂ in the matched keyframe: a general scene seen with translation.
    Fundamental(Mat3),
    /// A homography H (unit Frobenius norm) with x₂ ~ H x₁: a planar scene or a pure
    /// rotation, where F is not determined.
    Homography(Mat3),
}

impl GeometricModel {
    /// The 3×3 matrix, row-major.
    pub fn matrix(&self) -> &Mat3 {
        match self {
            GeometricModel::Fundamental(m) | GeometricModel::Homography(m) => m,
        }
    }
}

/// The outcome of a successful estimation.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometricFit {
    /// The chosen model.
    pub model: GeometricModel,
    /// Per correspondence, whether it is an inlier of the model.
    pub inliers: Vec<bool>,
    /// Number of `true` in `inliers`.
    pub inlier_count: usize,
    /// S_H/(S_H + S_F), 0 when neither model scored.
    pub homography_ratio: f64,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Fundamental,
    Homography,
}

impl Kind {
    fn sample_size(self) -> usize {
        match self {
            Kind::Fundamental => 8,
            Kind::Homography => 4,
        }
    }

    fn fit(self, p1: &[Point], p2: &[Point], idx: &[usize]) -> Option<Mat3> {
        match self {
            Kind::Fundamental => geometry::fundamental_eight_point(p1, p2, idx),
            Kind::Homography => geometry::homography_dlt(p1, p2, idx),
        }
    }
}

struct Scored {
    model: Mat3,
    score: f64,
    inliers: usize,
}

/// Score and inlier count of `model` (module docs, step 2); with `mask`, the inlier flags.
fn evaluate(
    kind: Kind,
    model: &Mat3,
    p1: &[Point],
    p2: &[Point],
    inv_sigma2: f64,
    mut mask: Option<&mut Vec<bool>>,
) -> Option<(f64, usize)> {
    let threshold = match kind {
        Kind::Fundamental => CHI2_1DOF,
        Kind::Homography => CHI2_2DOF,
    };
    let h_inv = match kind {
        Kind::Homography => Some(linalg::inverse(model)?),
        Kind::Fundamental => None,
    };
    if let Some(m) = mask.as_deref_mut() {
        m.clear();
    }
    let mut score = 0.0;
    let mut count = 0;
    for (x1, x2) in p1.iter().zip(p2) {
        let (a, b) = match &h_inv {
            None => geometry::epipolar_distances_sq(model, x1, x2),
            Some(hi) => geometry::transfer_errors_sq(model, hi, x1, x2),
        };
        let (ca, cb) = (a * inv_sigma2, b * inv_sigma2);
        let mut inlier = true;
        if ca > threshold || ca.is_nan() {
            inlier = false;
        } else {
            score += CHI2_2DOF - ca;
        }
        if cb > threshold || cb.is_nan() {
            inlier = false;
        } else {
            score += CHI2_2DOF - cb;
        }
        count += inlier as usize;
        if let Some(m) = mask.as_deref_mut() {
            m.push(inlier);
        }
    }
    Some((score, count))
}

/// Number of samples after which an all-inlier sample has been drawn with probability p,
/// for an inlier ratio w and sample size s.
fn required_iterations(w: f64, s: usize, p: f64) -> f64 {
    let ws = w.powi(s as i32);
    if ws >= 1.0 {
        return 1.0;
    }
    if ws <= 0.0 {
        return f64::INFINITY;
    }
    ((1.0 - p).ln() / (1.0 - ws).ln()).ceil()
}

fn ransac(
    kind: Kind,
    p1: &[Point],
    p2: &[Point],
    params: &RansacParams,
    rng: &mut SplitMix64,
) -> Option<Scored> {
    let n = p1.len();
    let s = kind.sample_size();
    if n < s {
        return None;
    }
    let inv_sigma2 = 1.0 / (params.sigma * params.sigma);
    let mut best: Option<Scored> = None;
    let mut limit = params.max_iterations as f64;
    let mut sample = [0usize; 8];
    let mut drawn = 0u32;
    while (drawn as f64) < limit {
        drawn += 1;
        let mut k = 0;
        while k < s {
            let i = rng.below(n as u64) as usize;
            if !sample[..k].contains(&i) {
                sample[k] = i;
                k += 1;
            }
        }
        let Some(model) = kind.fit(p1, p2, &sample[..s]) else {
            continue;
        };
        let Some((score, inliers)) = evaluate(kind, &model, p1, p2, inv_sigma2, None) else {
            continue;
        };
        if best.as_ref().is_none_or(|b| score > b.score) {
            best = Some(Scored {
                model,
                score,
                inliers,
            });
            let w = inliers as f64 / n as f64;
            limit = limit.min(required_iterations(w, s, params.confidence));
        }
    }
    let mut best = best?;
    let mut mask = Vec::with_capacity(n);
    for _ in 0..2 {
        evaluate(kind, &best.model, p1, p2, inv_sigma2, Some(&mut mask))?;
        let idx: Vec<usize> = (0..n).filter(|&i| mask[i]).collect();
        if idx.len() <= s {
            break;
        }
        let Some(model) = kind.fit(p1, p2, &idx) else {
            break;
        };
        match evaluate(kind, &model, p1, p2, inv_sigma2, None) {
            Some((score, inliers)) if score > best.score => {
                best = Scored {
                    model,
                    score,
                    inliers,
                }
            }
            _ => break,
        }
    }
    Some(best)
}

/// Estimates the two-view model of the correspondences `p1[i] ↔ p2[i]` (module docs).
/// `stream` distinguishes verifications (the detector passes the two entry ids); `None`
/// when no model reaches `min_inliers` inliers, or when `p1` and `p2` differ in length
/// (they are not correspondences).
pub fn estimate(
    p1: &[Point],
    p2: &[Point],
    params: &RansacParams,
    stream: u64,
) -> Option<GeometricFit> {
    if p1.len() != p2.len() {
        return None;
    }
    let seed = mix64(params.seed ^ mix64(stream));
    let mut rng_f = SplitMix64::new(seed);
    let mut rng_h = SplitMix64::new(mix64(seed ^ 0x4845_4f4d));
    let f = ransac(Kind::Fundamental, p1, p2, params, &mut rng_f);
    let h = ransac(Kind::Homography, p1, p2, params, &mut rng_h);
    let sf = f.as_ref().map_or(0.0, |f| f.score);
    let sh = h.as_ref().map_or(0.0, |h| h.score);
    let ratio = if sf + sh > 0.0 { sh / (sf + sh) } else { 0.0 };
    let f = f.filter(|f| f.inliers >= params.min_inliers);
    let h = h.filter(|h| h.inliers >= params.min_inliers);
    let (kind, chosen) = match (f, h) {
        (Some(_), Some(h)) if ratio > params.homography_ratio => (Kind::Homography, h),
        (Some(f), _) => (Kind::Fundamental, f),
        (None, Some(h)) => (Kind::Homography, h),
        (None, None) => return None,
    };
    let mut inliers = Vec::with_capacity(p1.len());
    let inv_sigma2 = 1.0 / (params.sigma * params.sigma);
    let (_, inlier_count) = evaluate(kind, &chosen.model, p1, p2, inv_sigma2, Some(&mut inliers))?;
    let model = match kind {
        Kind::Fundamental => GeometricModel::Fundamental(chosen.model),
        Kind::Homography => GeometricModel::Homography(chosen.model),
    };
    Some(GeometricFit {
        model,
        inliers,
        inlier_count,
        homography_ratio: ratio,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mismatched_or_out_of_range_correspondences_give_no_model() {
        let p1: Vec<Point> = (0..10).map(|i| [i as f64, (i * i) as f64]).collect();
        let p2 = p1[..5].to_vec();
        assert!(estimate(&p1, &p2, &RansacParams::default(), 0).is_none());
        let all: Vec<usize> = (0..10).collect();
        assert!(geometry::fundamental_eight_point(&p1, &p2, &all).is_none());
        assert!(geometry::homography_dlt(&p1, &p2, &all).is_none());
    }

    /// A deterministic stream of f64 in [0, 1).
    struct Uniform(SplitMix64);
    impl Uniform {
        fn next(&mut self) -> f64 {
            (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            // Box–Muller.
            let u = self.next().max(1e-300);
            let v = self.next();
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }
    }

    fn rot(ax: f64, ay: f64) -> Mat3 {
        let rx = [
            [1.0, 0.0, 0.0],
            [0.0, ax.cos(), -ax.sin()],
            [0.0, ax.sin(), ax.cos()],
        ];
        let ry = [
            [ay.cos(), 0.0, ay.sin()],
            [0.0, 1.0, 0.0],
            [-ay.sin(), 0.0, ay.cos()],
        ];
        linalg::mul(&rx, &ry)
    }

    fn project(r: &Mat3, t: &[f64; 3], x: &[f64; 3]) -> Option<Point> {
        let c = linalg::mul_vec(r, x);
        let c = [c[0] + t[0], c[1] + t[1], c[2] + t[2]];
        if c[2] < 0.5 {
            return None;
        }
        let p = [450.0 * c[0] / c[2] + 320.0, 450.0 * c[1] / c[2] + 256.0];
        (p[0] >= 0.0 && p[0] < 640.0 && p[1] >= 0.0 && p[1] < 512.0).then_some(p)
    }

    /// Correspondences of world points (`planar`: on the plane z = 12) seen by an identity
    /// camera and a moved one, with 0.5 px noise; then `outliers` random pairs appended.
    /// Returns (p1, p2, true inlier flags).
    fn scene(
        planar: bool,
        inliers: usize,
        outliers: usize,
        seed: u64,
    ) -> (Vec<Point>, Vec<Point>, Vec<bool>) {
        let mut u = Uniform(SplitMix64::new(seed));
        let r = rot(0.02, 0.12);
        let t = [1.2, 0.1, 0.4];
        let (mut p1, mut p2, mut truth) = (Vec::new(), Vec::new(), Vec::new());
        while p1.len() < inliers {
            let z = if planar { 12.0 } else { 6.0 + 30.0 * u.next() };
            let x = [(u.next() - 0.5) * z, (u.next() - 0.5) * z * 0.8, z];
            if let (Some(a), Some(b)) =
                (project(&rot(0.0, 0.0), &[0.0; 3], &x), project(&r, &t, &x))
            {
                p1.push([a[0] + 0.5 * u.gauss(), a[1] + 0.5 * u.gauss()]);
                p2.push([b[0] + 0.5 * u.gauss(), b[1] + 0.5 * u.gauss()]);
                truth.push(true);
            }
        }
        for _ in 0..outliers {
            p1.push([640.0 * u.next(), 512.0 * u.next()]);
            p2.push([640.0 * u.next(), 512.0 * u.next()]);
            truth.push(false);
        }
        (p1, p2, truth)
    }

    #[test]
    fn fundamental_recovered_under_outliers() {
        for seed in 0..5 {
            let (p1, p2, truth) = scene(false, 140, 60, seed);
            let fit = estimate(&p1, &p2, &RansacParams::default(), seed).expect("a model");
            assert!(
                matches!(fit.model, GeometricModel::Fundamental(_)),
                "seed {seed}: {:?}",
                fit.model
            );
            let true_kept = fit
                .inliers
                .iter()
                .zip(&truth)
                .filter(|(a, b)| **a && **b)
                .count();
            let false_kept = fit
                .inliers
                .iter()
                .zip(&truth)
                .filter(|(a, b)| **a && !**b)
                .count();
            assert!(
                true_kept as f64 >= 0.9 * 140.0,
                "seed {seed}: {true_kept} of 140 true inliers"
            );
            // A random pair passes both epipolar tests by chance only rarely.
            assert!(
                false_kept <= 6,
                "seed {seed}: {false_kept} outliers accepted"
            );
            assert!(
                fit.homography_ratio < 0.45,
                "seed {seed}: R_H = {}",
                fit.homography_ratio
            );
        }
    }

    #[test]
    fn plane_takes_the_homography_path() {
        for seed in 0..5 {
            let (p1, p2, truth) = scene(true, 100, 40, 100 + seed);
            let fit = estimate(&p1, &p2, &RansacParams::default(), seed).expect("a model");
            let GeometricModel::Homography(h) = fit.model else {
                panic!(
                    "seed {seed}: expected a homography, got {:?} (R_H {})",
                    fit.model, fit.homography_ratio
                );
            };
            let true_kept = fit
                .inliers
                .iter()
                .zip(&truth)
                .filter(|(a, b)| **a && **b)
                .count();
            assert!(true_kept >= 90, "seed {seed}: {true_kept} of 100");
            let h_inv = linalg::inverse(&h).unwrap();
            for i in 0..100 {
                let (a, _) = geometry::transfer_errors_sq(&h, &h_inv, &p1[i], &p2[i]);
                assert!(a < 9.0, "seed {seed}: transfer error² {a}");
            }
        }
    }

    #[test]
    fn pure_outliers_do_not_verify() {
        for seed in 0..10 {
            let (p1, p2, _) = scene(false, 0, 150, 200 + seed);
            assert!(
                estimate(&p1, &p2, &RansacParams::default(), seed).is_none(),
                "seed {seed}"
            );
        }
    }

    #[test]
    fn deterministic_per_stream() {
        let (p1, p2, _) = scene(false, 80, 40, 9);
        let a = estimate(&p1, &p2, &RansacParams::default(), 3);
        let b = estimate(&p1, &p2, &RansacParams::default(), 3);
        assert_eq!(a, b);
        assert!(RansacParams {
            min_inliers: 7,
            ..RansacParams::default()
        }
        .validate()
        .is_err());
        assert!(RansacParams {
            confidence: 1.0,
            ..RansacParams::default()
        }
        .validate()
        .is_err());
    }
}
