//! Native pure-Rust ORB: oriented FAST keypoints and rotated BRIEF descriptors.
//!
//! E. Rublee, V. Rabaud, K. Konolige, G. Bradski, "ORB: an efficient alternative to SIFT or
//! SURF", ICCV 2011. The pipeline, per [`OrbExtractor::extract`](crate::Extractor::extract):
//!
//! 1. a scale pyramid (`pyramid.rs`): level `k` shrunk by `s^k`, bit-exact with OpenCV's
//!    `INTER_LINEAR_EXACT` resize, each level with a BORDER_REFLECT_101 margin;
//! 2. FAST-9 corners with OpenCV's score and 3 × 3 non-maximum suppression (`fast.rs`);
//! 3. keypoint selection, one of two [`KeypointSelection`]s:
//!    * [`KeypointSelection::OpenCv`] — OpenCV 4.x `ORB_Impl::detectAndCompute`
//!      (`select_opencv.rs`): a per-level budget proportional to the level's area
//!      (`selection.rs`), corners within `edge_threshold` of the border dropped, the best
//!      `2 × budget` by FAST score kept, then the best `budget` by Harris response
//!      (`harris.rs`) (or directly by FAST score);
//!    * [`KeypointSelection::OrbSlam`] — ORB-SLAM2's `ComputeKeyPointsOctTree`
//!      (`select_orbslam.rs`): FAST in grid cells with an initial threshold, falling back to a
//!      lower one in cells that find nothing, then a quadtree that keeps the strongest corner
//!      of each of ~`budget` regions (`distribution.rs`); on low-contrast thermal images this
//!      is what delivers the requested number of well-spread features;
//! 4. the intensity-centroid orientation (`orientation.rs`);
//! 5. a 7 × 7 Gaussian blur (σ = 2) of each level (`blur.rs`) and the 256 steered binary tests
//!    of the learned pattern (`brief.rs`, `pattern.rs`) → 32-byte
//!    [`Descriptor`](crate::features::Descriptor)s.
//!
//! The parameters live in `params.rs`, the orchestration ([`OrbExtractor`]) in
//! `extractor.rs`, each level's working state in `level.rs`; the levels are stored as
//! `plane.rs`'s bordered `Plane`s. The vector kernels take the CPU-feature
//! tokens the extractor detects once, and check their read footprint once per call.
//!
//! Each level is handed to rayon as soon as it is built, so levels are processed in parallel
//! and the large levels overlap the building of the small ones. In OpenCV mode the
//! keypoints, angles and descriptors reproduce OpenCV 4.6's ORB (same integer and
//! floating-point arithmetic); `tests/orb_parity.rs` measures the agreement on real frames.
//! Keypoints are reported in level-0 pixels as OpenCV reports them (level coordinates
//! multiplied by the level scale), `size = 31 · scale`, `octave = level`, ordered by level and
//! within a level by decreasing response.
//!
//! Fixed choices: patch size 31 (the learned pattern exists only for it), `WTA_K = 2`
//! (256 binary tests, Hamming distance), first level 0. An image too small for any level to
//! hold a keypoint beyond the edge threshold — including every image with a zero side —
//! gives an empty [`Features`](crate::features::Features); so does an image with nothing to
//! find (flat).

pub(crate) mod blur;
pub(crate) mod brief;
pub(crate) mod distribution;
mod extractor;
pub(crate) mod fast;
pub(crate) mod harris;
mod level;
pub(crate) mod orientation;
mod params;
pub(crate) mod pattern;
pub(crate) mod plane;
pub(crate) mod pyramid;
pub(crate) mod resize;
mod select_opencv;
mod select_orbslam;
pub(crate) mod selection;

#[cfg(feature = "opencv")]
pub(crate) use extractor::level_count;
pub use extractor::OrbExtractor;
pub use params::{KeypointSelection, OrbParams, ScoreType};

/// Side of the square patch the descriptor and the orientation use.
pub const PATCH_SIZE: usize = 31;

#[cfg(test)]
mod tests;
