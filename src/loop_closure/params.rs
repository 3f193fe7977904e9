//! The detector's parameters: the strategy, the direct-index level and the verification.

use serde::{Deserialize, Serialize};

use super::covisibility::CovisibilityParams;
use super::islands::IslandParams;
use super::matching::MatchingParams;
use super::ransac::RansacParams;
use crate::error::{Error, Result};

/// How loop candidates are chosen among the database's results.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Strategy {
    /// DLoopDetector's islands with temporal consistency and scores normalised by the previous
    /// keyframe (see [`islands`](super::islands)). Needs nothing but the keyframes.
    Islands(IslandParams),
    /// ORB-SLAM's minimum covisible score, group accumulation and covisibility consistency
    /// (see [`covisibility`](super::covisibility)). Uses the caller's covisibility graph, or
    /// derives it from feature tracks.
    Covisibility(CovisibilityParams),
}

impl Default for Strategy {
    /// [`Strategy::Islands`] with DLoopDetector's defaults at 1 Hz.
    fn default() -> Self {
        Strategy::Islands(IslandParams::default())
    }
}

/// Geometric verification of a proposed loop: guided matching, then a two-view model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerificationParams {
    /// The FeatureVector-guided matching ([`matching`](super::matching)).
    pub matching: MatchingParams,
    /// Least number of guided matches to attempt the model (ORB-SLAM's `ComputeSim3`: 20).
    pub min_matches: usize,
    /// The robust estimation of the two-view model (RANSAC on F and H; see [`RansacParams`]).
    pub ransac: RansacParams,
}

impl Default for VerificationParams {
    fn default() -> Self {
        Self {
            matching: MatchingParams::default(),
            min_matches: 20,
            ransac: RansacParams::default(),
        }
    }
}

/// Everything that configures a [`LoopDetector`](super::LoopDetector); the defaults are the
/// sources' (each field's documentation says which).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopDetectorParams {
    /// The candidate-selection strategy (default: islands at 1 Hz).
    pub strategy: Strategy,
    /// Level of the vocabulary tree, counted from the root (level 0), whose nodes group the
    /// features for guided matching (the direct index). Default 2: ORB-SLAM's `levelsup = 4`
    /// on its 6-level ORBvoc is level 6 − 4 = 2; with the same `levelsup` a 5-level
    /// vocabulary would match at level 1 (10 nodes, nearly exhaustive) and a vocabulary of
    /// fewer than 4 levels at the root (raulmur/ORB_SLAM #15), so the level is fixed instead
    /// and `levels_up = depth − level` (clamped at the leaves).
    pub direct_index_level: u32,
    /// The geometric verification.
    pub verification: VerificationParams,
}

impl LoopDetectorParams {
    /// The defaults with the islands strategy at `frequency` keyframes per second.
    pub fn islands(frequency: f64) -> Self {
        Self {
            strategy: Strategy::Islands(IslandParams::at_frequency(frequency)),
            ..Self::default()
        }
    }

    /// The defaults with ORB-SLAM's covisibility strategy.
    pub fn covisibility() -> Self {
        Self {
            strategy: Strategy::Covisibility(CovisibilityParams::default()),
            ..Self::default()
        }
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        match &self.strategy {
            Strategy::Islands(p) => p.validate()?,
            Strategy::Covisibility(p) => p.validate()?,
        }
        self.verification.matching.validate()?;
        self.verification.ransac.validate()?;
        if self.verification.min_matches < 8 {
            return Err(Error::param(
                "verification.min_matches",
                "must be at least 8 (the eight-point sample)",
            ));
        }
        Ok(())
    }
}

impl Default for LoopDetectorParams {
    fn default() -> Self {
        Self {
            strategy: Strategy::default(),
            direct_index_level: 2,
            verification: VerificationParams::default(),
        }
    }
}
