//! The native ORB extractor: builds the pyramid, hands each level to rayon as soon as it is
//! built, and runs on every level the chosen keypoint selection, the orientation, the blur and
//! the descriptors (the pipeline of the [module documentation](super)); then gathers the
//! levels' keypoints in level-0 pixels.

use std::sync::Mutex;

use super::blur::{self, Rect};
use super::level::{LevelInput, LevelScratch};
use super::params::{KeypointSelection, OrbParams};
use super::plane::Plane;
use super::pyramid;
use super::resize::ResizeScratch;
use super::{brief, harris, orientation, select_opencv, select_orbslam, selection, PATCH_SIZE};
use crate::error::Result;
use crate::features::simd::{Avx2FmaToken, Avx2Token};
use crate::features::{Extractor, Features, KeyPoint};
use crate::frame::GrayImage;

/// The largest distance, in level pixels, of a rotated test point from its keypoint
/// (`round(13·√2) = 18`).
pub(super) const PATTERN_RADIUS: isize = 18;

/// How many pyramid levels of a `width × height` image are non-empty under `params` (at most
/// `params.n_levels`).
#[cfg_attr(not(feature = "opencv"), allow(dead_code))]
pub(crate) fn level_count(width: usize, height: usize, params: &OrbParams) -> usize {
    pyramid::geometry(width, height, params.scale_factor, params.n_levels).len()
}

/// Buffers one extraction needs, reused across images.
#[derive(Debug, Default)]
struct Scratch {
    planes: Vec<Plane>,
    resize: Vec<ResizeScratch>,
    levels: Vec<LevelScratch>,
}

/// The native ORB extractor. Cheap to share: `extract` takes `&self`, and the working buffers
/// of finished extractions are kept for the next ones.
#[derive(Debug)]
pub struct OrbExtractor {
    params: OrbParams,
    umax: Vec<usize>,
    budgets: Vec<usize>,
    /// The CPU features the vector kernels need, detected once in [`OrbExtractor::new`].
    avx2: Option<Avx2Token>,
    avx2_fma: Option<Avx2FmaToken>,
    pool: Mutex<Vec<Scratch>>,
}

impl Clone for OrbExtractor {
    fn clone(&self) -> Self {
        Self {
            params: self.params,
            umax: self.umax.clone(),
            budgets: self.budgets.clone(),
            avx2: self.avx2,
            avx2_fma: self.avx2_fma,
            pool: Mutex::new(Vec::new()),
        }
    }
}

impl OrbExtractor {
    /// An extractor with validated `params`; [`Error::InvalidParameter`](crate::error::Error::InvalidParameter) names the first
    /// field out of range.
    pub fn new(params: OrbParams) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            params,
            umax: orientation::circle_extents(orientation::HALF_PATCH),
            budgets: selection::features_per_level(
                params.n_features,
                params.scale_factor,
                params.n_levels,
            ),
            avx2: Avx2Token::detect(),
            avx2_fma: Avx2FmaToken::detect(),
            pool: Mutex::new(Vec::new()),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &OrbParams {
        &self.params
    }

    /// The margin every level is stored with: enough for the descriptor's rotated patch and
    /// the Harris block beyond the edge threshold (OpenCV's rule), and for vector loads.
    fn border(&self) -> usize {
        let desc_patch =
            (orientation::HALF_PATCH as f64 * std::f64::consts::SQRT_2).ceil() as usize;
        (self
            .params
            .edge_threshold
            .max(desc_patch)
            .max(harris::BLOCK_SIZE / 2 + 1)
            + 1)
        .max(16)
    }

    /// How far outside a level any stage reads meaningful pixels, hence how much of the margin
    /// must be filled: the blur of the farthest test point, `edge − 18 − 3`, and one more.
    fn reach(&self) -> usize {
        (PATTERN_RADIUS as usize + blur::RADIUS + 1).saturating_sub(self.params.edge_threshold)
    }

    fn extract_with(&self, image: &GrayImage, scratch: &mut Scratch) -> Features {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let levels = pyramid::geometry(w, h, self.params.scale_factor, self.params.n_levels);
        if levels.is_empty() {
            return Features::default();
        }
        // Each level is handed to the pool as soon as it is built, so that with several
        // threads the detection on the large levels overlaps the building of the small ones.
        let n = levels.len();
        scratch.planes.resize_with(n, Plane::default);
        scratch.resize.resize_with(n, ResizeScratch::default);
        scratch.levels.resize_with(n, LevelScratch::default);
        let (border, reach) = (self.border(), self.reach());
        let work = scratch
            .planes
            .iter_mut()
            .zip(scratch.resize.iter_mut())
            .zip(scratch.levels.iter_mut())
            .zip(levels.iter().zip(&self.budgets));
        rayon::scope(|s| {
            let mut previous: Option<&Plane> = None;
            for (((plane, resize), ls), (geom, &budget)) in work {
                match previous {
                    None => plane.load(image.as_raw(), w, h, border, reach),
                    Some(src) => {
                        pyramid::next_level(src, plane, geom, border, reach, resize, self.avx2)
                    }
                }
                let plane: &Plane = plane;
                s.spawn(move |_| self.process_level(plane, budget, ls));
                previous = Some(plane);
            }
        });

        let total: usize = scratch.levels[..levels.len()]
            .iter()
            .map(|l| l.keypoints.len())
            .sum();
        let mut features = Features {
            keypoints: Vec::with_capacity(total),
            descriptors: Vec::with_capacity(total),
        };
        for (k, (ls, geom)) in scratch.levels.iter().zip(&levels).enumerate() {
            let size = PATCH_SIZE as f32 * geom.scale;
            for kp in &ls.keypoints {
                features.keypoints.push(KeyPoint {
                    x: kp.x as f32 * geom.scale,
                    y: kp.y as f32 * geom.scale,
                    size,
                    angle: kp.angle,
                    response: kp.response,
                    octave: k as u8,
                });
            }
            features.descriptors.extend_from_slice(&ls.descriptors);
        }
        features
    }

    /// Detection, orientation and description on one level; leaves the results in
    /// `ls.keypoints` and `ls.descriptors`.
    fn process_level(&self, plane: &Plane, budget: usize, ls: &mut LevelScratch) {
        ls.keypoints.clear();
        ls.descriptors.clear();
        let level = LevelInput {
            plane,
            edge_threshold: self.params.edge_threshold,
            budget,
            avx2: self.avx2,
        };
        match self.params.selection {
            KeypointSelection::OpenCv {
                fast_threshold,
                score,
            } => select_opencv::select(level, fast_threshold, score, ls),
            KeypointSelection::OrbSlam {
                ini_threshold,
                min_threshold,
                cell_size,
            } => select_orbslam::select(level, ini_threshold, min_threshold, cell_size, ls),
        }
        if ls.keypoints.is_empty() {
            return;
        }
        for kp in &mut ls.keypoints {
            kp.angle =
                orientation::ic_angle(plane, kp.x as usize, kp.y as usize, &self.umax, self.avx2);
        }
        ls.keypoints.sort_by(|a, b| {
            b.response
                .total_cmp(&a.response)
                .then(a.y.cmp(&b.y))
                .then(a.x.cmp(&b.x))
        });
        // Smooth only the part of the level the tests can reach.
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
        for kp in &ls.keypoints {
            x0 = x0.min(kp.x);
            y0 = y0.min(kp.y);
            x1 = x1.max(kp.x);
            y1 = y1.max(kp.y);
        }
        let rect = Rect {
            x0: x0 as isize - PATTERN_RADIUS,
            y0: y0 as isize - PATTERN_RADIUS,
            x1: x1 as isize + PATTERN_RADIUS + 1,
            y1: y1 as isize + PATTERN_RADIUS + 1,
        };
        blur::blur_region(plane, &mut ls.blurred, rect, &mut ls.blur, self.avx2_fma);
        for kp in &ls.keypoints {
            ls.descriptors.push(brief::describe(
                &ls.blurred,
                kp.x as usize,
                kp.y as usize,
                kp.angle,
                self.avx2,
            ));
        }
    }
}

impl Extractor for OrbExtractor {
    fn name(&self) -> &str {
        "native-orb"
    }

    fn extract(&self, image: &GrayImage) -> Result<Features> {
        let mut scratch = self
            .pool
            .lock()
            .map(|mut pool| pool.pop())
            .unwrap_or(None)
            .unwrap_or_default();
        let features = self.extract_with(image, &mut scratch);
        if let Ok(mut pool) = self.pool.lock() {
            pool.push(scratch);
        }
        Ok(features)
    }
}
