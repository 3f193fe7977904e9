//! Loop closure for SLAM: keyframes in (keypoints + ORB descriptors), verified loop
//! candidates out.
//!
//! A [`LoopDetector`] owns the vocabulary (shared through an `Arc`), a keyframe
//! [`Database`] with a direct index, what it needs of each keyframe to verify a loop
//! (keypoint positions and angles, descriptors) and the temporal state of its strategy:
//!
//! - [`Strategy::Islands`]: DLoopDetector's islands with normalised scores and a temporal
//!   window ([`islands`]);
//! - [`Strategy::Covisibility`]: ORB-SLAM's minimum covisible score, covisibility
//!   accumulation and group consistency ([`covisibility`]), with the caller's covisibility
//!   graph or one derived from feature tracks.
//!
//! A proposed loop is verified geometrically: FeatureVector-guided matching with a ratio
//! test and an orientation check ([`matching`], ORB-SLAM's `SearchByBoW`), then RANSAC on
//! the fundamental matrix and on the homography with ORB-SLAM's model choice
//! ([`RansacParams`], [`GeometricModel`]). Every default is the source's and says so.
//!
//! Keyframes can be removed (map culling: [`LoopDetector::remove_keyframe`]; a removed
//! keyframe is never a candidate again) and the whole state saved and loaded
//! ([`LoopDetector::save`], [`LoopDetector::load`]; format in [`state`]).
//!
//! **Threads.** `LoopDetector` is `Send + Sync`: move it to a loop-closing thread, or share it
//! behind an `RwLock` (insertion, detection and removal take `&mut self`; the accessors and
//! [`save`](LoopDetector::save) take `&self`).
//!
//! **Inputs are checked**: keypoint and descriptor counts must agree, coordinates be finite,
//! ids strictly increase, timestamps never decrease, covisible keyframes exist; detections
//! follow insertion order. Violations are [`Error::InvalidParameter`] and leave the detector
//! unchanged.

pub mod covisibility;
mod geometry;
pub mod islands;
mod keyframe;
mod linalg;
pub mod matching;
mod params;
mod ransac;
pub mod state;
mod tracks;

#[cfg(test)]
mod tests;

use std::sync::Arc;

pub use covisibility::CovisibilityParams;
pub use islands::IslandParams;
pub use keyframe::{KeyframeId, KeyframeInput};
pub use linalg::Mat3;
pub use matching::MatchingParams;
pub use params::{LoopDetectorParams, Strategy, VerificationParams};
pub use ransac::{GeometricModel, RansacParams};

use crate::database::{Database, DirectIndex, EntryId};
use crate::error::{Error, Result};
use crate::vocabulary::Vocabulary;
use covisibility::{CovisibilityOutcome, CovisibilityState};
use islands::{IslandOutcome, IslandState};
use keyframe::{KeyframeStore, StoredKeyframe};
use matching::MatchSide;
use tracks::PreviousMatches;

/// A verified loop: the query keyframe, the old keyframe it closes on, and the evidence.
///
/// With the `serde` feature: serialised as a struct of its fields; deserialising refuses
/// `inliers` of another length than `matches` and an `inlier_count` that does not count them.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LoopCandidate {
    /// The keyframe that was queried (the newer one).
    pub query_id: KeyframeId,
    /// The old keyframe matched.
    pub match_id: KeyframeId,
    /// The bag-of-words score s(query, match) under the vocabulary's scoring.
    pub score: f64,
    /// Islands with normalised scores: s / s(query, previous keyframe); `None` otherwise.
    pub normalised_score: Option<f64>,
    /// The island's score (islands) or the accumulated covisibility score (covisibility).
    pub group_score: f64,
    /// The guided feature matches (query feature index, matched feature index), sorted by
    /// query index.
    pub matches: Vec<(u32, u32)>,
    /// Per match, whether it is an inlier of `model`.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub inlier_count: usize,
    /// The two-view model that verified the loop (x₁ in the query, x₂ in the match).
    pub model: GeometricModel,
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for LoopCandidate {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        /// The serialised form (the derived one of `LoopCandidate`), before it is checked.
        #[derive(serde::Deserialize)]
        #[serde(rename = "LoopCandidate", deny_unknown_fields)]
        struct Raw {
            query_id: KeyframeId,
            match_id: KeyframeId,
            score: f64,
            normalised_score: Option<f64>,
            group_score: f64,
            matches: Vec<(u32, u32)>,
            inliers: Vec<bool>,
            inlier_count: usize,
            model: GeometricModel,
        }
        let r = Raw::deserialize(deserializer)?;
        if r.inliers.len() != r.matches.len() {
            return Err(serde::de::Error::custom(format!(
                "LoopCandidate: {} inlier flags for {} matches",
                r.inliers.len(),
                r.matches.len()
            )));
        }
        let counted = r.inliers.iter().filter(|&&i| i).count();
        if counted != r.inlier_count {
            return Err(serde::de::Error::custom(format!(
                "LoopCandidate: inlier_count is {} but {counted} matches are inliers",
                r.inlier_count
            )));
        }
        Ok(LoopCandidate {
            query_id: r.query_id,
            match_id: r.match_id,
            score: r.score,
            normalised_score: r.normalised_score,
            group_score: r.group_score,
            matches: r.matches,
            inliers: r.inliers,
            inlier_count: r.inlier_count,
            model: r.model,
        })
    }
}

impl LoopCandidate {
    /// The inlier matches (query feature index, matched feature index).
    pub fn inlier_matches(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.matches
            .iter()
            .zip(&self.inliers)
            .filter_map(|(&m, &i)| i.then_some(m))
    }
}

/// Why a detection gave a loop or not (DLoopDetector's `DetectionStatus`, extended to the
/// covisibility strategy).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DetectionStatus {
    /// A loop was found and verified.
    LoopDetected,
    /// Too early: entries 0 to `dislocal` inclusive, removed ones counted (islands), or fewer than
    /// `min_keyframes_since_loop` keyframes since the last loop (covisibility).
    TooSoon,
    /// The database had no (old enough, unconnected) entry sharing a word.
    NoDatabaseResults,
    /// Islands: the score against the previous keyframe is below `min_nss_factor`.
    LowNormalisationFactor,
    /// Every result scored below α (islands) or minScore / the common-words cut
    /// (covisibility).
    LowScores,
    /// Islands: no island spans `min_matches_per_group` entries.
    NoGroups,
    /// Not enough consecutive consistent queries yet.
    NoTemporalConsistency,
    /// The proposals failed the guided matching or the two-view model.
    NoGeometricalConsistency,
}

/// The full outcome of a detection.
///
/// With the `serde` feature: serialised as a struct of its fields; deserialising refuses a
/// `candidate` without [`DetectionStatus::LoopDetected`] and that status without one.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Detection {
    /// Why there is or is not a loop.
    pub status: DetectionStatus,
    /// The verified loop, when `status` is [`DetectionStatus::LoopDetected`].
    pub candidate: Option<LoopCandidate>,
    /// The best old keyframe found before the consistency and geometric checks, if any (for
    /// diagnostics).
    pub best_match: Option<KeyframeId>,
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Detection {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        /// The serialised form (the derived one of `Detection`), before it is checked.
        #[derive(serde::Deserialize)]
        #[serde(rename = "Detection", deny_unknown_fields)]
        struct Raw {
            status: DetectionStatus,
            candidate: Option<LoopCandidate>,
            best_match: Option<KeyframeId>,
        }
        let r = Raw::deserialize(deserializer)?;
        if r.candidate.is_some() != (r.status == DetectionStatus::LoopDetected) {
            return Err(serde::de::Error::custom(format!(
                "Detection: status {:?} {} a candidate",
                r.status,
                if r.candidate.is_some() {
                    "with"
                } else {
                    "without"
                }
            )));
        }
        Ok(Detection {
            status: r.status,
            candidate: r.candidate,
            best_match: r.best_match,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum StrategyState {
    Islands(IslandState),
    Covisibility(CovisibilityState),
}

/// The loop detector; see the [module docs](self).
///
/// # Example (the README's "Loop closure for SLAM")
///
/// ```
/// use std::sync::Arc;
/// use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector, LoopDetectorParams};
/// use thermal_vpr::vocabulary::Vocabulary;
/// use thermal_vpr::{Features, Result};
///
/// /// Called by the SLAM back end for every new keyframe.
/// fn on_keyframe(detector: &mut LoopDetector, id: u64, t: f64, features: Features) -> Result<()> {
///     if let Some(lc) = detector.insert_and_detect(KeyframeInput::new(id, t, features))? {
///         println!(
///             "loop {} -> {}: score {:.3}, {} inliers of {} matches, {:?}",
///             lc.query_id, lc.match_id, lc.score, lc.inlier_count, lc.matches.len(), lc.model
///         );
///         // lc.inlier_matches() (query feature, old feature) feed the Sim3 / pose-graph step.
///     }
///     Ok(())
/// }
///
/// # /// The SLAM system's keyframes (here: 40 of random features).
/// # fn slam_keyframes() -> Vec<(u64, f64, Features)> {
/// #     let mut s = 7u64;
/// #     let mut rnd = move || { s ^= s << 13; s ^= s >> 7; s ^= s << 17; s };
/// #     (0..40u64).map(|i| {
/// #         let mut f = Features::default();
/// #         for _ in 0..300 {
/// #             f.descriptors.push(thermal_vpr::Descriptor(std::array::from_fn(|_| rnd() as u8)));
/// #             f.keypoints.push(thermal_vpr::KeyPoint {
/// #                 x: (rnd() % 640) as f32, y: (rnd() % 512) as f32, ..Default::default() });
/// #         }
/// #         (i, i as f64, f)
/// #     }).collect()
/// # }
/// fn main() -> Result<()> {
///     let vocabulary = Arc::new(Vocabulary::load_any("vocab/thermal-k10L5.tvv")?);
///     // DLoopDetector's islands at 1 keyframe/s; LoopDetectorParams::covisibility() is ORB-SLAM's.
///     let mut detector = LoopDetector::new(vocabulary.clone(), LoopDetectorParams::default())?;
///     for (id, t, features) in slam_keyframes() {
///         on_keyframe(&mut detector, id, t, features)?;
///     }
///     detector.remove_keyframe(3)?; // the map culled keyframe 3: never a candidate again
///     let state = std::env::temp_dir().join(format!("loop-state-{}.tvlc", std::process::id()));
///     detector.save(&state)?; // atomic write
///     let detector = LoopDetector::load(&state, vocabulary)?; // typed errors on corrupt files
///     assert_eq!(detector.len(), 39);
/// #     std::fs::remove_file(&state).unwrap();
///     Ok(())
/// }
/// ```
#[derive(Clone, Debug)]
pub struct LoopDetector {
    pub(crate) vocabulary: Arc<Vocabulary>,
    pub(crate) params: LoopDetectorParams,
    pub(crate) database: Database,
    pub(crate) store: KeyframeStore,
    pub(crate) strategy: StrategyState,
    /// The last id inserted (removed keyframes included).
    pub(crate) last_id: Option<KeyframeId>,
    /// The last timestamp inserted.
    pub(crate) last_timestamp: Option<f64>,
    /// Entry of the last keyframe detected on.
    pub(crate) last_detected: Option<EntryId>,
}

impl LoopDetector {
    /// An empty detector over `vocabulary` with `params`.
    ///
    /// Fails with [`Error::InvalidParameter`] when a parameter is out of range or the
    /// vocabulary's scoring is not a similarity in [0, 1] (KL is a divergence and Dot is
    /// unbounded; both strategies compare scores with thresholds made for [0, 1]).
    pub fn new(vocabulary: Arc<Vocabulary>, params: LoopDetectorParams) -> Result<Self> {
        params.validate()?;
        check_scoring(&vocabulary)?;
        let database = Database::new(
            vocabulary.scoring(),
            vocabulary.word_count() as u32,
            DirectIndex::Levels(levels_up(&vocabulary, &params)),
        )?;
        let strategy = match params.strategy {
            Strategy::Islands(_) => StrategyState::Islands(IslandState::default()),
            Strategy::Covisibility(_) => StrategyState::Covisibility(CovisibilityState::default()),
        };
        Ok(Self {
            vocabulary,
            params,
            database,
            store: KeyframeStore::default(),
            strategy,
            last_id: None,
            last_timestamp: None,
            last_detected: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &LoopDetectorParams {
        &self.params
    }

    /// The vocabulary.
    pub fn vocabulary(&self) -> &Arc<Vocabulary> {
        &self.vocabulary
    }

    /// The keyframe database (read only; entries are the detector's, ids its own).
    pub fn database(&self) -> &Database {
        &self.database
    }

    /// DBoW2's `levelsup` of the direct index: vocabulary depth − `direct_index_level`,
    /// 0 (the leaves) when the level is not above the depth.
    pub fn levels_up(&self) -> u32 {
        levels_up(&self.vocabulary, &self.params)
    }

    /// Number of keyframes present.
    pub fn len(&self) -> usize {
        self.store.len()
    }

    /// True when no keyframe is present.
    pub fn is_empty(&self) -> bool {
        self.store.len() == 0
    }

    /// True when keyframe `id` is present (inserted, not removed).
    pub fn contains(&self, id: KeyframeId) -> bool {
        self.store.by_id(id).is_some()
    }

    /// The ids of the present keyframes, increasing.
    pub fn keyframe_ids(&self) -> impl Iterator<Item = KeyframeId> + '_ {
        self.store.iter().map(|k| k.id)
    }

    /// The timestamp of keyframe `id`, if present.
    pub fn timestamp(&self, id: KeyframeId) -> Option<f64> {
        self.store.by_id(id).map(|k| k.timestamp)
    }

    /// The covisible keyframes of `id`, heaviest edge first, if present.
    pub fn covisible(&self, id: KeyframeId) -> Option<Vec<KeyframeId>> {
        let k = self.store.by_id(id)?;
        Some(
            k.neighbours
                .iter()
                .filter_map(|&(e, _)| self.store.by_entry(e).map(|n| n.id))
                .collect(),
        )
    }

    /// Adds a keyframe (its bag-of-words vector and direct index go to the database) without
    /// detecting; see [`detect`](Self::detect). O(features · depth) for the transform plus
    /// O(words) for the database.
    ///
    /// Fails with [`Error::InvalidParameter`], leaving the detector unchanged, when the
    /// keypoint and descriptor counts differ, a coordinate, angle or the timestamp is not
    /// finite, the id is not greater than every id inserted before (removed ones included),
    /// the timestamp is smaller than the previous keyframe's, or a covisible id is repeated
    /// or not present.
    pub fn insert(&mut self, keyframe: KeyframeInput) -> Result<()> {
        keyframe.validate()?;
        if let Some(last) = self.last_id {
            if keyframe.id <= last {
                return Err(Error::param(
                    "keyframe.id",
                    format!("keyframe ids must increase: {} after {last}", keyframe.id),
                ));
            }
        }
        if let Some(t) = self.last_timestamp {
            if keyframe.timestamp < t {
                return Err(Error::param(
                    "keyframe.timestamp",
                    format!(
                        "keyframe {}: timestamp {} is before the previous one ({t})",
                        keyframe.id, keyframe.timestamp
                    ),
                ));
            }
        }
        let covisible = match &keyframe.covisible {
            Some(ids) => Some(self.resolve_covisible(keyframe.id, ids)?),
            None => None,
        };
        let (bow, features) = self
            .vocabulary
            .transform_with_direct_index(&keyframe.descriptors, self.levels_up());
        let entry = self.database.next_id();
        // Covisibility strategy: continue the feature tracks of the previous keyframes. With
        // the caller's graph the tracks give this keyframe no edge, so its features start new
        // tracks without the guided matching (a later keyframe inserted without a graph still
        // continues them).
        let next_track_before = match &self.strategy {
            StrategyState::Covisibility(state) => Some(state.tracks.next),
            _ => None,
        };
        let tracked = match (&self.params.strategy, &mut self.strategy) {
            (Strategy::Covisibility(p), StrategyState::Covisibility(state)) => {
                let angles: Vec<f32> = keyframe.keypoints.iter().map(|k| k.angle).collect();
                let new_side = MatchSide {
                    features: &features,
                    descriptors: &keyframe.descriptors,
                    angles: &angles,
                };
                let tracked_keyframes = if covisible.is_some() {
                    0
                } else {
                    p.track_keyframes
                };
                let previous: Vec<PreviousMatches<'_>> = self
                    .store
                    .before(entry)
                    .take(tracked_keyframes)
                    .filter_map(|k| {
                        let old_side = MatchSide {
                            features: self.database.feature_vector(k.entry)?,
                            descriptors: &k.descriptors,
                            angles: &k.angles,
                        };
                        Some(PreviousMatches {
                            entry: k.entry,
                            tracks: &k.tracks,
                            matches: matching::search_by_bow(
                                &new_side,
                                &old_side,
                                &self.params.verification.matching,
                            ),
                        })
                    })
                    .collect();
                let (tracks, weights) =
                    state
                        .tracks
                        .observe(entry, keyframe.descriptors.len(), &previous)?;
                Some((tracks, weights, p.min_covisibility_weight))
            }
            _ => None,
        };
        let added = self.database.add(bow, Some(features));
        let entry = match added {
            Ok(e) => e,
            Err(e) => {
                // A refused keyframe leaves the detector as it was: its tracks and the track
                // ids it took are given back.
                if let (Some((tracks, _, _)), StrategyState::Covisibility(state)) =
                    (&tracked, &mut self.strategy)
                {
                    state.tracks.forget(entry, tracks);
                    if let Some(next) = next_track_before {
                        state.tracks.next = next;
                    }
                }
                return Err(e);
            }
        };
        let mut stored = StoredKeyframe::from_input(&keyframe, entry);
        let weights = tracked.map(|(tracks, weights, min_weight)| {
            stored.tracks = tracks;
            (weights, min_weight)
        });
        self.store.push(stored);
        match (covisible, weights) {
            (Some(entries), _) => {
                for (position, e) in entries.into_iter().enumerate() {
                    self.store.connect(entry, e, caller_weight(position));
                }
            }
            (None, Some((weights, min_weight))) => {
                // ORB-SLAM's UpdateConnections: every keyframe sharing ≥ 15 tracks, or the
                // best one when none does.
                let strong: Vec<(EntryId, u32)> = weights
                    .iter()
                    .copied()
                    .filter(|&(_, w)| w >= min_weight)
                    .collect();
                let chosen = if strong.is_empty() {
                    weights.first().copied().into_iter().collect()
                } else {
                    strong
                };
                for (e, w) in chosen {
                    self.store.connect(entry, e, w);
                }
            }
            (None, None) => {}
        }
        self.last_id = Some(keyframe.id);
        self.last_timestamp = Some(keyframe.timestamp);
        Ok(())
    }

    /// The entries of covisible ids, checked (present, distinct, not `id`).
    fn resolve_covisible(&self, id: KeyframeId, ids: &[KeyframeId]) -> Result<Vec<EntryId>> {
        let mut entries = Vec::with_capacity(ids.len());
        for &c in ids {
            if c == id {
                return Err(Error::param(
                    "keyframe.covisible",
                    format!("keyframe {id} lists itself as covisible"),
                ));
            }
            let k = self.store.by_id(c).ok_or_else(|| {
                Error::param(
                    "keyframe.covisible",
                    format!("keyframe {id}: covisible keyframe {c} is not in the detector"),
                )
            })?;
            if entries.contains(&k.entry) {
                return Err(Error::param(
                    "keyframe.covisible",
                    format!("keyframe {id}: covisible keyframe {c} is listed twice"),
                ));
            }
            entries.push(k.entry);
        }
        Ok(entries)
    }

    /// Replaces the covisible keyframes of `id` (best first) as the SLAM system's
    /// covisibility graph evolves; the graph is undirected, so `id` also leaves or joins the
    /// others' lists. Fails as [`insert`](Self::insert) does for bad ids.
    pub fn update_covisibility(&mut self, id: KeyframeId, covisible: &[KeyframeId]) -> Result<()> {
        let entry = self
            .store
            .by_id(id)
            .ok_or_else(|| Error::param("id", format!("no keyframe {id} in the detector")))?
            .entry;
        let entries = self.resolve_covisible(id, covisible)?;
        self.store.disconnect_all(entry);
        for (position, e) in entries.into_iter().enumerate() {
            self.store.connect(entry, e, caller_weight(position));
        }
        Ok(())
    }

    /// Looks for a loop closing at keyframe `id` among the keyframes inserted before it, and
    /// updates the strategy's temporal state. Detections must follow insertion order: each
    /// call's keyframe must be newer than the previous call's.
    ///
    /// Fails with [`Error::InvalidParameter`] when `id` is not present or not newer than the
    /// last keyframe detected on.
    pub fn detect(&mut self, id: KeyframeId) -> Result<Detection> {
        let entry = self
            .store
            .by_id(id)
            .ok_or_else(|| Error::param("id", format!("no keyframe {id} in the detector")))?
            .entry;
        if let Some(last) = self.last_detected {
            if entry <= last {
                let last_id = self.store.by_entry(last).map_or_else(
                    || "a removed keyframe".to_string(),
                    |k| format!("keyframe {}", k.id),
                );
                return Err(Error::param(
                    "id",
                    format!(
                        "detections follow insertion order: keyframe {id} is not newer than \
                         {last_id}, detected last"
                    ),
                ));
            }
        }
        let bow = self
            .database
            .entry_bow(entry)
            .expect("a stored keyframe has a database entry")
            .clone();
        let detection = match (&self.params.strategy, &mut self.strategy) {
            (Strategy::Islands(p), StrategyState::Islands(s)) => {
                let outcome = islands::detect(p, s, &self.database, &self.store, entry, &bow)?;
                self.finish_islands(entry, outcome)
            }
            (Strategy::Covisibility(p), StrategyState::Covisibility(s)) => {
                let outcome = covisibility::detect(p, s, &self.database, &self.store, entry, &bow)?;
                self.finish_covisibility(entry, outcome)
            }
            _ => unreachable!("the strategy state always matches the parameters"),
        };
        self.last_detected = Some(entry);
        Ok(detection)
    }

    /// [`insert`](Self::insert) then [`detect`](Self::detect): the verified loop, if any.
    pub fn insert_and_detect(&mut self, keyframe: KeyframeInput) -> Result<Option<LoopCandidate>> {
        Ok(self.insert_and_report(keyframe)?.candidate)
    }

    /// [`insert`](Self::insert) then [`detect`](Self::detect), with the full [`Detection`].
    pub fn insert_and_report(&mut self, keyframe: KeyframeInput) -> Result<Detection> {
        let id = keyframe.id;
        self.insert(keyframe)?;
        self.detect(id)
    }

    /// Removes keyframe `id` (map culling): from the database, the covisibility graph and the
    /// strategy's state; it is never a candidate again and its id is not reused.
    ///
    /// Fails with [`Error::InvalidParameter`] when `id` is not present.
    pub fn remove_keyframe(&mut self, id: KeyframeId) -> Result<()> {
        let entry = self
            .store
            .by_id(id)
            .ok_or_else(|| Error::param("id", format!("no keyframe {id} in the detector")))?
            .entry;
        self.database.remove(entry)?;
        let removed = self.store.remove(entry);
        if let StrategyState::Covisibility(s) = &mut self.strategy {
            s.forget(entry);
            if let Some(k) = removed {
                s.tracks.forget(entry, &k.tracks);
            }
        }
        Ok(())
    }

    fn id_of(&self, entry: EntryId) -> Option<KeyframeId> {
        self.store.by_entry(entry).map(|k| k.id)
    }

    fn finish_islands(&self, entry: EntryId, outcome: IslandOutcome) -> Detection {
        let (status, best) = match outcome {
            IslandOutcome::TooRecent => (DetectionStatus::TooSoon, None),
            IslandOutcome::NoResults => (DetectionStatus::NoDatabaseResults, None),
            IslandOutcome::LowNss => (DetectionStatus::LowNormalisationFactor, None),
            IslandOutcome::LowScores { best } => (DetectionStatus::LowScores, Some(best)),
            IslandOutcome::NoGroups { best } => (DetectionStatus::NoGroups, Some(best)),
            IslandOutcome::NotConsistent { island } => (
                DetectionStatus::NoTemporalConsistency,
                Some(island.best_entry),
            ),
            IslandOutcome::Proposal { island, nss_factor } => {
                let best_match = self.id_of(island.best_entry);
                let candidate = self.verify_entries(entry, island.best_entry).map(|mut c| {
                    c.normalised_score = nss_factor.map(|f| c.score / f);
                    c.group_score = island.score;
                    c
                });
                return Detection {
                    status: if candidate.is_some() {
                        DetectionStatus::LoopDetected
                    } else {
                        DetectionStatus::NoGeometricalConsistency
                    },
                    candidate,
                    best_match,
                };
            }
        };
        Detection {
            status,
            candidate: None,
            best_match: best.and_then(|e| self.id_of(e)),
        }
    }

    fn finish_covisibility(&mut self, entry: EntryId, outcome: CovisibilityOutcome) -> Detection {
        let (status, best) = match outcome {
            CovisibilityOutcome::TooSoon => (DetectionStatus::TooSoon, None),
            CovisibilityOutcome::NoResults => (DetectionStatus::NoDatabaseResults, None),
            CovisibilityOutcome::LowScores { best } => (DetectionStatus::LowScores, Some(best)),
            CovisibilityOutcome::NotConsistent { best } => {
                (DetectionStatus::NoTemporalConsistency, Some(best))
            }
            CovisibilityOutcome::Proposals(proposals) => {
                let best_match = self.id_of(proposals[0].entry);
                for p in &proposals {
                    if let Some(mut c) = self.verify_entries(entry, p.entry) {
                        c.group_score = p.accumulated;
                        if let StrategyState::Covisibility(s) = &mut self.strategy {
                            s.last_loop = entry;
                        }
                        return Detection {
                            status: DetectionStatus::LoopDetected,
                            candidate: Some(c),
                            best_match,
                        };
                    }
                }
                return Detection {
                    status: DetectionStatus::NoGeometricalConsistency,
                    candidate: None,
                    best_match,
                };
            }
        };
        Detection {
            status,
            candidate: None,
            best_match: best.and_then(|e| self.id_of(e)),
        }
    }

    /// The geometric verification alone, between two present keyframes (for candidates the
    /// caller found otherwise, e.g. relocalisation): guided matching, then the two-view model,
    /// with the detector's [`VerificationParams`]. `Ok(None)` when the pair does not verify.
    /// The strategy's state is not touched; `score` is s(query, old) and `group_score` too.
    ///
    /// Fails with [`Error::InvalidParameter`] when either keyframe is not present.
    pub fn verify(&self, query: KeyframeId, old: KeyframeId) -> Result<Option<LoopCandidate>> {
        let entry = |id: KeyframeId| {
            self.store
                .by_id(id)
                .map(|k| k.entry)
                .ok_or_else(|| Error::param("id", format!("no keyframe {id} in the detector")))
        };
        Ok(self.verify_entries(entry(query)?, entry(old)?))
    }

    /// Guided matching then the two-view model between the keyframes at `query` and `old`.
    fn verify_entries(&self, query: EntryId, old: EntryId) -> Option<LoopCandidate> {
        let q = self.store.by_entry(query)?;
        let o = self.store.by_entry(old)?;
        let (qf, of) = (
            self.database.feature_vector(query)?,
            self.database.feature_vector(old)?,
        );
        let params = &self.params.verification;
        let matches = matching::search_by_bow(
            &MatchSide {
                features: qf,
                descriptors: &q.descriptors,
                angles: &q.angles,
            },
            &MatchSide {
                features: of,
                descriptors: &o.descriptors,
                angles: &o.angles,
            },
            &params.matching,
        );
        // Fewer matches than the model needs inliers can never verify: skip the RANSAC.
        if matches.len() < params.min_matches.max(params.ransac.min_inliers) {
            return None;
        }
        let p1: Vec<geometry::Point> = matches
            .iter()
            .map(|&(i, _)| {
                let p = q.points[i as usize];
                [p[0] as f64, p[1] as f64]
            })
            .collect();
        let p2: Vec<geometry::Point> = matches
            .iter()
            .map(|&(_, j)| {
                let p = o.points[j as usize];
                [p[0] as f64, p[1] as f64]
            })
            .collect();
        let stream = ((query as u64) << 32) | old as u64;
        let fit = ransac::estimate(&p1, &p2, &params.ransac, stream)?;
        let score = self.database.scoring().score(
            self.database.entry_bow(query)?,
            self.database.entry_bow(old)?,
        );
        Some(LoopCandidate {
            query_id: q.id,
            match_id: o.id,
            score,
            normalised_score: None,
            group_score: score,
            matches,
            inliers: fit.inliers,
            inlier_count: fit.inlier_count,
            model: fit.model,
        })
    }
}

/// The weight of the edge to the caller's covisible keyframe at `position` (best first):
/// 2³² − 1 − position, so caller edges keep their order and rank above derived ones.
fn caller_weight(position: usize) -> u32 {
    u32::MAX - position.min(u32::MAX as usize) as u32
}

fn levels_up(vocabulary: &Vocabulary, params: &LoopDetectorParams) -> u32 {
    vocabulary.depth().saturating_sub(params.direct_index_level)
}

fn check_scoring(vocabulary: &Vocabulary) -> Result<()> {
    use crate::scoring::ScoringType;
    match vocabulary.scoring() {
        ScoringType::Kl | ScoringType::Dot => Err(Error::param(
            "vocabulary",
            format!(
                "the loop detector needs a similarity scoring in [0, 1] (L1, L2, χ², \
                 Bhattacharyya); the vocabulary scores with {:?}",
                vocabulary.scoring()
            ),
        )),
        _ => Ok(()),
    }
}
