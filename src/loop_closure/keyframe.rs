//! Keyframes: what the caller inserts ([`KeyframeInput`]) and what the detector keeps of them
//! (positions, angles and descriptors for verification; covisibility edges).

use crate::database::EntryId;
use crate::error::{Error, Result};
use crate::features::{Descriptor, Features, KeyPoint};

/// The caller's identifier of a keyframe (ORB-SLAM's `KeyFrame::mnId`). Ids must be strictly
/// increasing in insertion order; a removed keyframe's id is never accepted again.
pub type KeyframeId = u64;

/// A keyframe as a SLAM system hands it to the [`LoopDetector`](super::LoopDetector).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeyframeInput {
    /// Identifier, strictly greater than every id inserted before.
    pub id: KeyframeId,
    /// Time in seconds (any origin), finite, not smaller than the previous keyframe's
    /// (reported back, and checked so that a reordered stream is caught).
    pub timestamp: f64,
    /// Keypoints in pixels (undistorted, as ORB-SLAM's `mvKeysUn`, for the geometric check);
    /// `angle` in degrees is used by the orientation check of the matching.
    pub keypoints: Vec<KeyPoint>,
    /// One descriptor per keypoint, index-aligned.
    pub descriptors: Vec<Descriptor>,
    /// The keyframes that see the same map points, best first (ORB-SLAM's covisibility
    /// graph, `GetVectorCovisibleKeyFrames`), all already inserted and present. `None`: the
    /// covisibility strategy derives the edges from feature tracks (see
    /// [`covisibility`](super::covisibility)). `Some`: no feature tracking is done for this keyframe
    /// (its features start new tracks), which saves the guided matching against the
    /// previous keyframes. The islands strategy ignores it.
    pub covisible: Option<Vec<KeyframeId>>,
}

impl KeyframeInput {
    /// A keyframe from extracted features, without covisibility.
    pub fn new(id: KeyframeId, timestamp: f64, features: Features) -> Self {
        Self {
            id,
            timestamp,
            keypoints: features.keypoints,
            descriptors: features.descriptors,
            covisible: None,
        }
    }

    /// The same keyframe with its covisible keyframes (best first).
    pub fn with_covisible(mut self, covisible: Vec<KeyframeId>) -> Self {
        self.covisible = Some(covisible);
        self
    }

    /// Checks what can be checked without the detector: as many keypoints as descriptors,
    /// at most 2³² − 2 of them, finite timestamp and keypoint coordinates and angles.
    pub(crate) fn validate(&self) -> Result<()> {
        if self.keypoints.len() != self.descriptors.len() {
            return Err(Error::param(
                "keyframe",
                format!(
                    "keyframe {}: {} keypoints but {} descriptors",
                    self.id,
                    self.keypoints.len(),
                    self.descriptors.len()
                ),
            ));
        }
        if self.keypoints.len() >= u32::MAX as usize {
            return Err(Error::param("keyframe", "more than 2^32 - 2 features"));
        }
        if !self.timestamp.is_finite() {
            return Err(Error::param(
                "keyframe.timestamp",
                format!(
                    "keyframe {}: timestamp {} is not finite",
                    self.id, self.timestamp
                ),
            ));
        }
        if let Some(i) = self
            .keypoints
            .iter()
            .position(|k| !(k.x.is_finite() && k.y.is_finite() && k.angle.is_finite()))
        {
            return Err(Error::param(
                "keyframe.keypoints",
                format!(
                    "keyframe {}: keypoint {i} has a non-finite x, y or angle",
                    self.id
                ),
            ));
        }
        Ok(())
    }
}

/// What the detector keeps of a keyframe.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StoredKeyframe {
    pub id: KeyframeId,
    pub timestamp: f64,
    /// Its database entry.
    pub entry: EntryId,
    /// Keypoint x, y (pixels).
    pub points: Vec<[f32; 2]>,
    /// Keypoint angles (degrees).
    pub angles: Vec<f32>,
    pub descriptors: Vec<Descriptor>,
    /// Covisible keyframes (by entry) with the edge weight, heaviest first (then by entry).
    pub neighbours: Vec<(EntryId, u32)>,
    /// The feature tracks (covisibility strategy; empty otherwise).
    pub tracks: Vec<u32>,
}

impl StoredKeyframe {
    pub(crate) fn from_input(input: &KeyframeInput, entry: EntryId) -> Self {
        Self {
            id: input.id,
            timestamp: input.timestamp,
            entry,
            points: input.keypoints.iter().map(|k| [k.x, k.y]).collect(),
            angles: input.keypoints.iter().map(|k| k.angle).collect(),
            descriptors: input.descriptors.clone(),
            neighbours: Vec::new(),
            tracks: Vec::new(),
        }
    }
}

/// The present keyframes, sorted by entry (hence by id and by insertion), with the
/// undirected covisibility graph stored in both endpoints.
///
/// Removal leaves a hole that the next compaction (once holes outnumber keyframes) drops,
/// so lookups stay binary searches; walking back from an entry ([`before`](Self::before))
/// reads one byte per hole.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct KeyframeStore {
    frames: Vec<Option<StoredKeyframe>>,
    /// Entry and id of each slot (both strictly increasing; holes keep theirs until
    /// compaction), for binary searches.
    entries: Vec<EntryId>,
    ids: Vec<KeyframeId>,
    /// Whether each slot holds a keyframe (a byte per slot, so that walking back over holes
    /// reads 1 byte per hole, not a whole [`StoredKeyframe`]).
    present: Vec<bool>,
    live: usize,
}

impl KeyframeStore {
    pub(crate) fn len(&self) -> usize {
        self.live
    }

    /// Appends a keyframe whose entry and id exceed every present one's.
    pub(crate) fn push(&mut self, frame: StoredKeyframe) {
        debug_assert!(self.entries.last().is_none_or(|&e| e < frame.entry));
        self.entries.push(frame.entry);
        self.ids.push(frame.id);
        self.present.push(true);
        self.frames.push(Some(frame));
        self.live += 1;
    }

    fn slot_of_entry(&self, entry: EntryId) -> Option<usize> {
        self.entries.binary_search(&entry).ok()
    }

    pub(crate) fn by_entry(&self, entry: EntryId) -> Option<&StoredKeyframe> {
        self.slot_of_entry(entry)
            .and_then(|s| self.frames[s].as_ref())
    }

    fn by_entry_mut(&mut self, entry: EntryId) -> Option<&mut StoredKeyframe> {
        let s = self.slot_of_entry(entry)?;
        self.frames[s].as_mut()
    }

    /// The keyframe with caller id `id` (ids increase with entries, so a binary search over
    /// the present ones).
    pub(crate) fn by_id(&self, id: KeyframeId) -> Option<&StoredKeyframe> {
        let s = self.ids.binary_search(&id).ok()?;
        self.frames[s].as_ref()
    }

    /// The present keyframes, increasing.
    pub(crate) fn iter(&self) -> impl DoubleEndedIterator<Item = &StoredKeyframe> + '_ {
        self.frames.iter().flatten()
    }

    /// The present keyframe inserted last before `entry`.
    pub(crate) fn previous(&self, entry: EntryId) -> Option<&StoredKeyframe> {
        self.before(entry).next()
    }

    /// The present keyframes inserted before `entry`, nearest first.
    pub(crate) fn before(&self, entry: EntryId) -> impl Iterator<Item = &StoredKeyframe> + '_ {
        let slot = self.entries.partition_point(|&e| e < entry);
        (0..slot)
            .rev()
            .filter(move |&s| self.present[s])
            .filter_map(move |s| self.frames[s].as_ref())
    }

    /// Adds the undirected edge a–b with `weight` (the larger weight wins if it exists).
    pub(crate) fn connect(&mut self, a: EntryId, b: EntryId, weight: u32) {
        for (x, y) in [(a, b), (b, a)] {
            if let Some(f) = self.by_entry_mut(x) {
                match f.neighbours.iter().position(|&(e, _)| e == y) {
                    Some(p) => {
                        let w = f.neighbours[p].1.max(weight);
                        f.neighbours.remove(p);
                        insert_sorted(&mut f.neighbours, (y, w));
                    }
                    None => insert_sorted(&mut f.neighbours, (y, weight)),
                }
            }
        }
    }

    /// Removes every edge of `entry`.
    pub(crate) fn disconnect_all(&mut self, entry: EntryId) {
        let neighbours = match self.by_entry_mut(entry) {
            Some(f) => std::mem::take(&mut f.neighbours),
            None => return,
        };
        for (n, _) in neighbours {
            if let Some(f) = self.by_entry_mut(n) {
                f.neighbours.retain(|&(e, _)| e != entry);
            }
        }
    }

    /// Removes the keyframe at `entry` (and its edges); returns it.
    pub(crate) fn remove(&mut self, entry: EntryId) -> Option<StoredKeyframe> {
        self.disconnect_all(entry);
        let slot = self.slot_of_entry(entry)?;
        let frame = self.frames[slot].take()?;
        self.present[slot] = false;
        self.live -= 1;
        if self.frames.len() - self.live > self.live.max(16) {
            self.compact();
        }
        Some(frame)
    }

    fn compact(&mut self) {
        let frames: Vec<Option<StoredKeyframe>> = std::mem::take(&mut self.frames)
            .into_iter()
            .filter(Option::is_some)
            .collect();
        self.entries = frames.iter().flatten().map(|f| f.entry).collect();
        self.ids = frames.iter().flatten().map(|f| f.id).collect();
        self.present = vec![true; frames.len()];
        self.frames = frames;
    }
}

/// Inserts into a list sorted by (weight descending, entry ascending).
fn insert_sorted(list: &mut Vec<(EntryId, u32)>, item: (EntryId, u32)) {
    let key = (std::cmp::Reverse(item.1), item.0);
    let at = list.partition_point(|&(e, w)| (std::cmp::Reverse(w), e) < key);
    list.insert(at, item);
}
