//! Feature tracks, from which the covisibility graph is derived when the caller has none.
//!
//! ORB-SLAM connects two keyframes in its covisibility graph when they observe at least 15
//! common map points (`KeyFrame::UpdateConnections`, `th = 15`), the edge weight being that
//! number, and connects a keyframe to its best neighbour when none reaches 15. Without a map,
//! a *track* stands for a map point: every feature of a new keyframe that the guided matching
//! ([`matching`](super::matching), the verification's parameters) pairs with a feature of one
//! of the `track_keyframes` previous keyframes (nearest first, first pairing wins, one feature
//! per track) continues that feature's track; the others start new tracks. The weight between
//! the new keyframe and an older one is the number of tracks they share, and the same rule of
//! 15 applies. So a distant façade tracked along a straight drive keeps its keyframes connected
//! for as long as it is seen, as ORB-SLAM's map points would, and those keyframes are never
//! loop candidates of each other.
//!
//! A keyframe inserted with the caller's covisible keyframes is not matched: its features all
//! start new tracks, which keyframes inserted after it without a graph may continue.
//!
//! Only tracks seen by two keyframes or more are stored (with their observers, by entry); a
//! track of one keyframe is known by that keyframe alone.

use rustc_hash::{FxHashMap, FxHashSet};

use crate::database::EntryId;
use crate::error::{Error, Result};

/// A feature that has no track yet (only during assignment).
const UNSET: u32 = u32::MAX;

/// A new keyframe's tracks (one per feature) and its weights with older keyframes (entry,
/// shared tracks), heaviest first.
pub(crate) type Observed = (Vec<u32>, Vec<(EntryId, u32)>);

/// The tracks of the present keyframes.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Tracks {
    /// Observers (entries, increasing) of each track seen by two present keyframes or more.
    observers: FxHashMap<u32, Vec<EntryId>>,
    /// The id the next new track gets.
    pub next: u32,
}

/// The guided matches of a new keyframe with a previous one.
pub(crate) struct PreviousMatches<'a> {
    pub entry: EntryId,
    pub tracks: &'a [u32],
    /// (new keyframe's feature, previous keyframe's feature).
    pub matches: Vec<(u32, u32)>,
}

impl Tracks {
    /// Rebuilds the observer lists from the present keyframes' tracks (entries increasing).
    pub(crate) fn rebuild<'a>(
        next: u32,
        keyframes: impl Iterator<Item = (EntryId, &'a [u32])>,
    ) -> Self {
        let mut observers: FxHashMap<u32, Vec<EntryId>> = FxHashMap::default();
        for (entry, tracks) in keyframes {
            for &t in tracks {
                observers.entry(t).or_default().push(entry);
            }
        }
        observers.retain(|_, v| v.len() >= 2);
        Self { observers, next }
    }

    /// Gives the `n` features of the keyframe at `entry` their tracks from its matches with
    /// previous keyframes (nearest first), registers them, and returns the tracks and the
    /// weights (shared tracks) with every older keyframe sharing one, heaviest first.
    ///
    /// Fails with [`Error::InvalidParameter`] (leaving the tracks unchanged) when the 2³² − 1
    /// track ids are used up.
    pub(crate) fn observe(
        &mut self,
        entry: EntryId,
        n: usize,
        previous: &[PreviousMatches<'_>],
    ) -> Result<Observed> {
        let mut tracks = vec![UNSET; n];
        let mut source = vec![0 as EntryId; n];
        let mut used: FxHashSet<u32> = FxHashSet::default();
        for p in previous {
            for &(i, j) in &p.matches {
                let t = p.tracks[j as usize];
                if tracks[i as usize] == UNSET && used.insert(t) {
                    tracks[i as usize] = t;
                    source[i as usize] = p.entry;
                }
            }
        }
        let fresh = tracks.iter().filter(|&&t| t == UNSET).count() as u64;
        if self.next as u64 + fresh >= UNSET as u64 {
            return Err(Error::param(
                "keyframe",
                "all 2^32 - 1 feature track ids are used",
            ));
        }
        let mut weights: FxHashMap<EntryId, u32> = FxHashMap::default();
        for (i, t) in tracks.iter_mut().enumerate() {
            if *t == UNSET {
                *t = self.next;
                self.next += 1;
                continue;
            }
            match self.observers.get_mut(t) {
                Some(list) => {
                    for &o in list.iter() {
                        *weights.entry(o).or_default() += 1;
                    }
                    list.push(entry);
                }
                None => {
                    *weights.entry(source[i]).or_default() += 1;
                    self.observers.insert(*t, vec![source[i], entry]);
                }
            }
        }
        let mut weights: Vec<(EntryId, u32)> = weights.into_iter().collect();
        weights.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        Ok((tracks, weights))
    }

    /// Forgets the removed keyframe at `entry` with `tracks`.
    pub(crate) fn forget(&mut self, entry: EntryId, tracks: &[u32]) {
        for t in tracks {
            if let Some(list) = self.observers.get_mut(t) {
                list.retain(|&e| e != entry);
                if list.len() < 2 {
                    self.observers.remove(t);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_tracks_weigh_edges() {
        let mut t = Tracks::default();
        // Keyframe 0: 3 new tracks 0, 1, 2.
        let (k0, w0) = t.observe(0, 3, &[]).unwrap();
        assert_eq!((k0.clone(), w0), (vec![0, 1, 2], vec![]));
        // Keyframe 1 matches features 0 and 2 of keyframe 0; its feature 1 is new.
        let (k1, w1) = t
            .observe(
                1,
                3,
                &[PreviousMatches {
                    entry: 0,
                    tracks: &k0,
                    matches: vec![(0, 0), (2, 2)],
                }],
            )
            .unwrap();
        assert_eq!(k1, vec![0, 3, 2]);
        assert_eq!(w1, vec![(0, 2)]);
        // Keyframe 2 continues track 0 through keyframe 1 and track 3; track 0 is shared with
        // both older keyframes, track 3 with keyframe 1 only. A second pairing of track 0
        // (through keyframe 0) is ignored.
        let (k2, w2) = t
            .observe(
                2,
                3,
                &[
                    PreviousMatches {
                        entry: 1,
                        tracks: &k1,
                        matches: vec![(0, 0), (1, 1)],
                    },
                    PreviousMatches {
                        entry: 0,
                        tracks: &k0,
                        matches: vec![(2, 0)],
                    },
                ],
            )
            .unwrap();
        assert_eq!(k2, vec![0, 3, 4]);
        assert_eq!(w2, vec![(1, 2), (0, 1)]);
        // Removing keyframe 1 leaves track 3 with one observer (dropped) and track 0 with two.
        t.forget(1, &k1);
        let rebuilt = Tracks::rebuild(t.next, [(0, &k0[..]), (2, &k2[..])].into_iter());
        assert_eq!(t, rebuilt);
    }
}
