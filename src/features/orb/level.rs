//! The working state of one pyramid level while it is processed: its keypoints in level
//! coordinates and the buffers every stage reuses across images.

use super::blur::BlurScratch;
use super::distribution::{self, Candidate};
use super::fast::{Corner, ScoreMap};
use super::plane::Plane;
use crate::features::simd::Avx2Token;
use crate::features::Descriptor;

/// One level as a keypoint selection sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelInput<'a> {
    /// The level, with its margin.
    pub(super) plane: &'a Plane,
    /// Keypoints closer than this to the level's border are not kept
    /// ([`OrbParams::edge_threshold`](super::OrbParams::edge_threshold)).
    pub(super) edge_threshold: usize,
    /// How many keypoints the level may keep.
    pub(super) budget: usize,
    /// The extractor's AVX2 token, for FAST and Harris.
    pub(super) avx2: Option<Avx2Token>,
}

impl LevelInput<'_> {
    /// `(width, height, edge_threshold)` when the level has room for a keypoint beyond the
    /// edge threshold on every side and a non-zero budget; `None` when there is nothing to
    /// select.
    pub(super) fn area(&self) -> Option<(usize, usize, usize)> {
        let (w, h, e) = (self.plane.width(), self.plane.height(), self.edge_threshold);
        (w > 2 * e && h > 2 * e && self.budget > 0).then_some((w, h, e))
    }
}

/// A keypoint in level coordinates while its level is processed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelKeypoint {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// Ranking score (Harris response or FAST score).
    pub response: f32,
    /// Orientation in degrees, filled after selection.
    pub angle: f32,
}

/// Buffers one level needs, reused across images.
#[derive(Debug, Default)]
pub(crate) struct LevelScratch {
    /// FAST scores of the level (zero between uses).
    pub(super) map: ScoreMap,
    /// OpenCV mode: the FAST corners, row-major.
    pub(super) corners: Vec<Corner>,
    /// OpenCV mode: the corners that survive suppression and the border filter.
    pub(super) kept: Vec<Corner>,
    /// ORB-SLAM mode: each local maximum with its cell id.
    pub(super) cells: Vec<(u32, Corner)>,
    /// ORB-SLAM mode: per column, its cell column and same-cell neighbour flags.
    pub(super) col_cells: Vec<(u32, u8)>,
    /// ORB-SLAM mode: per column, 0xff when its left neighbour lies in its cell, else 0.
    pub(super) col_left: Vec<u8>,
    /// ORB-SLAM mode: per column, 0xff when its right neighbour lies in its cell, else 0.
    pub(super) col_right: Vec<u8>,
    /// ORB-SLAM mode: a row of zeros, the neighbour row across a cell edge.
    pub(super) zero_row: Vec<u8>,
    /// ORB-SLAM mode: per pixel of a row, whether it is a local maximum in its cell (a bit
    /// each).
    pub(super) bits: Vec<u64>,
    /// ORB-SLAM mode: per row, its cell row and same-cell neighbour flags.
    pub(super) row_cells: Vec<(u32, u8)>,
    /// ORB-SLAM mode: start of each cell's corners in `grouped`.
    pub(super) cell_start: Vec<u32>,
    /// ORB-SLAM mode: fill position of each cell while grouping.
    pub(super) cell_fill: Vec<u32>,
    /// ORB-SLAM mode: the maxima grouped by cell.
    pub(super) grouped: Vec<Corner>,
    /// ORB-SLAM mode: the quadtree's buffers.
    pub(super) quadtree: distribution::Quadtree,
    /// ORB-SLAM mode: the quadtree's input.
    pub(super) candidates: Vec<Candidate>,
    /// ORB-SLAM mode: the level position of each candidate.
    pub(super) positions: Vec<(u32, u32)>,
    /// The selected keypoints.
    pub(super) keypoints: Vec<LevelKeypoint>,
    /// The smoothed level the descriptors sample.
    pub(super) blurred: Plane,
    /// The blur's buffers.
    pub(super) blur: BlurScratch,
    /// The descriptors of `keypoints`, in order.
    pub(super) descriptors: Vec<Descriptor>,
}
