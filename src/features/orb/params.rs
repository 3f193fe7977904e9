//! The parameters of the native ORB: [`OrbParams`], the [`KeypointSelection`] modes and the
//! OpenCV-mode [`ScoreType`], with their defaults and validation.

use crate::error::{Error, Result};

/// How FAST corners are ranked in [`KeypointSelection::OpenCv`] mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ScoreType {
    /// The Harris response over a 7 × 7 block (OpenCV's `ORB::HARRIS_SCORE`, its default).
    Harris,
    /// The FAST score itself (`ORB::FAST_SCORE`).
    Fast,
}

/// How keypoints are chosen on each level; see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum KeypointSelection {
    /// OpenCV's ORB: FAST with one threshold over the level, the best corners by score.
    /// OpenCV's default: `fast_threshold = 20`, `score = Harris`.
    OpenCv {
        /// FAST threshold (OpenCV `fastThreshold`).
        fast_threshold: u8,
        /// Ranking score (OpenCV `scoreType`).
        score: ScoreType,
    },
    /// ORB-SLAM2's extractor: FAST per grid cell with a fallback threshold, quadtree
    /// distribution. ORB-SLAM2's defaults: `ini_threshold = 20`, `min_threshold = 7`,
    /// `cell_size = 30`.
    OrbSlam {
        /// FAST threshold tried first in every cell (`iniThFAST`).
        ini_threshold: u8,
        /// FAST threshold for cells where the first finds nothing (`minThFAST`); at most
        /// `ini_threshold`.
        min_threshold: u8,
        /// Nominal side of a grid cell in level pixels (ORB-SLAM's `W`); at least 8.
        cell_size: usize,
    },
}

/// Parameters of [`OrbExtractor`](super::OrbExtractor). Build them from [`OrbParams::opencv_defaults`] or
/// [`OrbParams::orbslam_defaults`] and adjust with the `with_*` setters;
/// [`OrbExtractor::new`](super::OrbExtractor::new) validates them.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbParams {
    /// Total number of features wanted, spread over the levels in proportion to their area
    /// (OpenCV `nfeatures`); at least 1.
    pub n_features: usize,
    /// Ratio between the sides of consecutive pyramid levels (OpenCV `scaleFactor`); in
    /// `(1, 8]`.
    pub scale_factor: f32,
    /// Number of pyramid levels (OpenCV `nlevels`); in `1..=32`.
    pub n_levels: usize,
    /// Keypoints closer than this to a level's border are not detected (OpenCV
    /// `edgeThreshold`; ORB-SLAM's `EDGE_THRESHOLD`); in `3..=255`.
    pub edge_threshold: usize,
    /// How keypoints are chosen.
    pub selection: KeypointSelection,
}

impl Default for OrbParams {
    /// [`OrbParams::orbslam_defaults`], the selection thermal images need.
    fn default() -> Self {
        Self::orbslam_defaults()
    }
}

impl OrbParams {
    /// OpenCV's `cv::ORB::create()` defaults: 500 features, scale 1.2, 8 levels, edge
    /// threshold 31, first level 0, `WTA_K` 2, Harris score, patch 31, FAST threshold 20.
    pub fn opencv_defaults() -> Self {
        Self {
            n_features: 500,
            scale_factor: 1.2,
            n_levels: 8,
            edge_threshold: 31,
            selection: KeypointSelection::OpenCv {
                fast_threshold: 20,
                score: ScoreType::Harris,
            },
        }
    }

    /// ORB-SLAM2's defaults (its `TUM1.yaml` settings and `ORBextractor.cc` constants): 1000
    /// features, scale 1.2, 8 levels, `EDGE_THRESHOLD` 19, `iniThFAST` 20, `minThFAST` 7,
    /// 30-pixel cells, quadtree distribution.
    pub fn orbslam_defaults() -> Self {
        Self {
            n_features: 1000,
            scale_factor: 1.2,
            n_levels: 8,
            edge_threshold: 19,
            selection: KeypointSelection::OrbSlam {
                ini_threshold: 20,
                min_threshold: 7,
                cell_size: 30,
            },
        }
    }

    /// Sets [`n_features`](Self::n_features).
    pub fn with_n_features(mut self, n: usize) -> Self {
        self.n_features = n;
        self
    }

    /// Sets [`scale_factor`](Self::scale_factor).
    pub fn with_scale_factor(mut self, s: f32) -> Self {
        self.scale_factor = s;
        self
    }

    /// Sets [`n_levels`](Self::n_levels).
    pub fn with_n_levels(mut self, n: usize) -> Self {
        self.n_levels = n;
        self
    }

    /// Sets [`edge_threshold`](Self::edge_threshold).
    pub fn with_edge_threshold(mut self, e: usize) -> Self {
        self.edge_threshold = e;
        self
    }

    /// Sets [`selection`](Self::selection).
    pub fn with_selection(mut self, selection: KeypointSelection) -> Self {
        self.selection = selection;
        self
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        if self.n_features == 0 || self.n_features > 10_000_000 {
            return Err(Error::param(
                "n_features",
                format!("{} is not in 1..=10^7", self.n_features),
            ));
        }
        if !(self.scale_factor > 1.0 && self.scale_factor <= 8.0) {
            return Err(Error::param(
                "scale_factor",
                format!("{} is not in (1, 8]", self.scale_factor),
            ));
        }
        if !(1..=32).contains(&self.n_levels) {
            return Err(Error::param(
                "n_levels",
                format!("{} is not in 1..=32", self.n_levels),
            ));
        }
        if !(3..=255).contains(&self.edge_threshold) {
            return Err(Error::param(
                "edge_threshold",
                format!("{} is not in 3..=255", self.edge_threshold),
            ));
        }
        if let KeypointSelection::OrbSlam {
            ini_threshold,
            min_threshold,
            cell_size,
        } = self.selection
        {
            if min_threshold > ini_threshold {
                return Err(Error::param(
                    "min_threshold",
                    format!("{min_threshold} exceeds ini_threshold {ini_threshold}"),
                ));
            }
            if !(8..=4096).contains(&cell_size) {
                return Err(Error::param(
                    "cell_size",
                    format!("{cell_size} is not in 8..=4096"),
                ));
            }
        }
        Ok(())
    }
}
