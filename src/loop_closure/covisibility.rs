//! The covisibility strategy of ORB-SLAM2 (Mur-Artal & Tardós, IEEE T-RO 2017; Mur-Artal et
//! al., "ORB-SLAM", IEEE T-RO 2015, §VII-A; the code `raulmur/ORB_SLAM2`,
//! `LoopClosing::DetectLoop` and `KeyFrameDatabase::DetectLoopCandidates`).
//!
//! For the keyframe with database entry t and connected (covisible) keyframes C:
//! 1. If t < (entry of the last verified loop, 0 at first) + `min_keyframes_since_loop` (10),
//!    nothing is detected and the consistent groups are kept.
//! 2. **minScore** = the smallest score s(vₜ, v_c) over c ∈ C, starting from 1.
//! 3. **Candidates**: the database's best `max_db_results` + |C| entries with id < t,
//!    minus C. ORB-SLAM walks the inverted file over *every* keyframe sharing a word; we
//!    take the best-scoring ones instead (bounded work per query, so insert + detect stays
//!    in milliseconds at 10,000 keyframes), which differs from ORB-SLAM only when a keyframe
//!    outside the best `max_db_results` would pass its filters. With m the largest number of
//!    words shared with the query among them, those sharing more than ⌊0.8·m⌋
//!    (`min_common_words_ratio`, ORB-SLAM's `maxCommonWords*0.8f` truncated) are *scored*;
//!    those scoring ≥ minScore are kept. None left → the consistent groups are cleared.
//! 4. **Accumulation**: each kept candidate's accumulated score is its score plus the scores
//!    of those of its `accumulation_neighbours` (10) best covisible keyframes that were
//!    scored in step 3; the group's best-scoring keyframe represents it. Groups with
//!    accumulated score > `min_accumulated_ratio` (0.75) × the best (which starts at
//!    minScore) are kept, one per representative, best accumulated score first (ORB-SLAM
//!    keeps the order of its inverted-file walk).
//! 5. **Consistency**: each representative's group is itself plus all its covisible
//!    keyframes. A group is consistent with a group of the previous query when they share a
//!    keyframe; it then gets that group's counter + 1 (each previous group extends at most
//!    one current group), otherwise it starts at 0. Representatives whose counter reaches
//!    `consistency_threshold` (3, ORB-SLAM's `mnCovisibilityConsistencyTh`) go on to the
//!    geometric check, in order, until one passes; a verified loop becomes "the last loop".
//!
//! Without covisibility from the caller, the graph is derived from feature tracks with
//! ORB-SLAM's rule of 15 shared points (`min_covisibility_weight`): consecutive keyframes of a
//! drive see the same scene, and what ORB-SLAM's covisibility graph excludes from loop
//! candidates is exactly the keyframes that still see it. A *track* stands for a map point:
//! every feature of a new keyframe that the guided matching pairs with a feature of one of the
//! `track_keyframes` previous keyframes (nearest first, first pairing wins, one feature per
//! track) continues that feature's track, the others start new tracks; the weight between two
//! keyframes is the number of tracks they share.

use serde::{Deserialize, Serialize};

use super::keyframe::KeyframeStore;
use super::tracks::Tracks;
use crate::bow::BowVector;
use crate::database::{Database, EntryId};
use crate::error::{Error, Result};

/// Parameters of the covisibility strategy (module docs give each default's source).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CovisibilityParams {
    /// No detection until this many keyframes after the last loop (ORB-SLAM: 10).
    pub min_keyframes_since_loop: u32,
    /// Candidates must share more than this fraction of the largest number of common words
    /// (ORB-SLAM: 0.8).
    pub min_common_words_ratio: f64,
    /// Covisible keyframes whose scores accumulate into a candidate's (ORB-SLAM: 10).
    pub accumulation_neighbours: usize,
    /// Groups need more than this fraction of the best accumulated score (ORB-SLAM: 0.75).
    pub min_accumulated_ratio: f64,
    /// Consecutive consistent queries needed (ORB-SLAM's `mnCovisibilityConsistencyTh`: 3).
    pub consistency_threshold: u32,
    /// Derived covisibility: keyframes sharing at least this many feature tracks are
    /// connected (ORB-SLAM's `KeyFrame::UpdateConnections`: 15).
    pub min_covisibility_weight: u32,
    /// Derived covisibility: a new keyframe's features continue the tracks of this many
    /// previous keyframes (nearest first; none for a keyframe given with the caller's
    /// graph). ORB-SLAM tracks against the last frame and its local map (the keyframes
    /// sharing points with the frame and their 10 best covisible keyframes,
    /// `Tracking::UpdateLocalKeyFrames`); no source gives a count for a map-less
    /// derivation, so 10 is ours, measured on the 100 real drive frames (2 → 5 loops reported
    /// on a drive that never comes back, 5 → 3, 10 → 0; tests/loop_closure_real.rs).
    pub track_keyframes: usize,
    /// Best database results considered per query besides the connected keyframes (ORB-SLAM
    /// considers every keyframe sharing a word; see the module docs).
    pub max_db_results: usize,
}

impl Default for CovisibilityParams {
    fn default() -> Self {
        Self {
            min_keyframes_since_loop: 10,
            min_common_words_ratio: 0.8,
            accumulation_neighbours: 10,
            min_accumulated_ratio: 0.75,
            consistency_threshold: 3,
            min_covisibility_weight: 15,
            track_keyframes: 10,
            max_db_results: 100,
        }
    }
}

impl CovisibilityParams {
    /// Checks the ranges: ratios in [0, 1], at least one result, at most 64 tracked
    /// keyframes.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.min_common_words_ratio) {
            return Err(Error::param(
                "covisibility.min_common_words_ratio",
                "must be in [0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_accumulated_ratio) {
            return Err(Error::param(
                "covisibility.min_accumulated_ratio",
                "must be in [0, 1]",
            ));
        }
        if self.track_keyframes > 64 {
            return Err(Error::param(
                "covisibility.track_keyframes",
                "must be at most 64",
            ));
        }
        if self.max_db_results == 0 {
            return Err(Error::param(
                "covisibility.max_db_results",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// A consistent group: its keyframes (entries, increasing) and its counter.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ConsistentGroup {
    pub members: Vec<EntryId>,
    pub count: u32,
}

/// What the covisibility strategy remembers between queries.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct CovisibilityState {
    /// Entry of the last verified loop's query (0 before any).
    pub last_loop: EntryId,
    pub groups: Vec<ConsistentGroup>,
    /// Feature tracks, for covisibility derived without the caller's graph.
    pub tracks: Tracks,
}

impl CovisibilityState {
    /// Forgets a removed keyframe.
    pub(crate) fn forget(&mut self, entry: EntryId) {
        for g in &mut self.groups {
            if let Ok(p) = g.members.binary_search(&entry) {
                g.members.remove(p);
            }
        }
        self.groups.retain(|g| !g.members.is_empty());
    }
}

/// A representative that passed step 5.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Proposal {
    pub entry: EntryId,
    pub score: f64,
    pub accumulated: f64,
}

/// The outcome of one query.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum CovisibilityOutcome {
    TooSoon,
    NoResults,
    LowScores { best: EntryId },
    NotConsistent { best: EntryId },
    Proposals(Vec<Proposal>),
}

/// Runs steps 1–5 of the module docs for the keyframe at `entry` with vector `bow`.
pub(crate) fn detect(
    params: &CovisibilityParams,
    state: &mut CovisibilityState,
    database: &Database,
    store: &KeyframeStore,
    entry: EntryId,
    bow: &BowVector,
) -> Result<CovisibilityOutcome> {
    if (entry as u64) < state.last_loop as u64 + params.min_keyframes_since_loop as u64 {
        return Ok(CovisibilityOutcome::TooSoon);
    }
    let scoring = database.scoring();
    let connected: Vec<EntryId> = store
        .by_entry(entry)
        .map(|k| k.neighbours.iter().map(|&(e, _)| e).collect())
        .unwrap_or_default();
    let mut min_score = 1.0f64;
    for &c in &connected {
        if let Some(v) = database.entry_bow(c) {
            min_score = min_score.min(scoring.score(bow, v));
        }
    }
    let mut sorted_connected = connected.clone();
    sorted_connected.sort_unstable();
    let results: Vec<_> = database
        .query(
            bow,
            params.max_db_results.saturating_add(connected.len()),
            Some(entry),
        )?
        .into_iter()
        .filter(|r| sorted_connected.binary_search(&r.entry).is_err())
        .take(params.max_db_results)
        .collect();
    if results.is_empty() {
        state.groups.clear();
        return Ok(CovisibilityOutcome::NoResults);
    }
    let best = results[0].entry;
    let max_common = results.iter().map(|r| r.common_words).max().unwrap_or(0);
    let min_common = (max_common as f32 * params.min_common_words_ratio as f32) as u32;
    // Scored: shares more than min_common words. Sorted by entry for lookups.
    let mut scored: Vec<(EntryId, f64)> = results
        .iter()
        .filter(|r| r.common_words > min_common)
        .map(|r| (r.entry, r.score))
        .collect();
    scored.sort_unstable_by_key(|&(e, _)| e);
    let score_of = |e: EntryId| {
        scored
            .binary_search_by_key(&e, |&(x, _)| x)
            .ok()
            .map(|i| scored[i].1)
    };
    // Kept: scored with s ≥ minScore, in decreasing score (the query's order).
    let kept: Vec<(EntryId, f64)> = results
        .iter()
        .filter(|r| r.common_words > min_common && r.score >= min_score)
        .map(|r| (r.entry, r.score))
        .collect();
    if kept.is_empty() {
        state.groups.clear();
        return Ok(CovisibilityOutcome::LowScores { best });
    }
    let mut accumulated: Vec<Proposal> = Vec::with_capacity(kept.len());
    let mut best_acc = min_score;
    for &(e, s) in &kept {
        let mut acc = s;
        let (mut rep, mut rep_score) = (e, s);
        if let Some(k) = store.by_entry(e) {
            for &(n, _) in k.neighbours.iter().take(params.accumulation_neighbours) {
                if let Some(sn) = score_of(n) {
                    acc += sn;
                    if sn > rep_score {
                        rep = n;
                        rep_score = sn;
                    }
                }
            }
        }
        accumulated.push(Proposal {
            entry: rep,
            score: rep_score,
            accumulated: acc,
        });
        best_acc = best_acc.max(acc);
    }
    let retain = params.min_accumulated_ratio * best_acc;
    let mut candidates: Vec<Proposal> = Vec::new();
    for p in accumulated.into_iter().filter(|p| p.accumulated > retain) {
        if !candidates.iter().any(|c| c.entry == p.entry) {
            candidates.push(p);
        }
    }
    candidates.sort_by(|a, b| {
        b.accumulated
            .total_cmp(&a.accumulated)
            .then(a.entry.cmp(&b.entry))
    });

    // Step 5: consistency with the previous query's groups.
    let previous = std::mem::take(&mut state.groups);
    let mut extended = vec![false; previous.len()];
    let mut current: Vec<ConsistentGroup> = Vec::new();
    let mut enough: Vec<Proposal> = Vec::new();
    for c in &candidates {
        let mut members: Vec<EntryId> = store
            .by_entry(c.entry)
            .map(|k| k.neighbours.iter().map(|&(e, _)| e).collect())
            .unwrap_or_default();
        members.push(c.entry);
        members.sort_unstable();
        members.dedup();
        let mut consistent_somewhere = false;
        let mut enough_here = false;
        for (g, prev) in previous.iter().enumerate() {
            if !intersects(&members, &prev.members) {
                continue;
            }
            consistent_somewhere = true;
            let count = prev.count.saturating_add(1);
            if !extended[g] {
                current.push(ConsistentGroup {
                    members: members.clone(),
                    count,
                });
                extended[g] = true;
            }
            if count >= params.consistency_threshold && !enough_here {
                enough.push(*c);
                enough_here = true;
            }
        }
        if !consistent_somewhere {
            current.push(ConsistentGroup { members, count: 0 });
        }
    }
    state.groups = current;
    if enough.is_empty() {
        return Ok(CovisibilityOutcome::NotConsistent {
            best: candidates.first().map_or(best, |c| c.entry),
        });
    }
    Ok(CovisibilityOutcome::Proposals(enough))
}

/// True when two increasing lists share an element.
fn intersects(a: &[EntryId], b: &[EntryId]) -> bool {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Equal => return true,
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersection_and_forgetting() {
        assert!(intersects(&[1, 4, 9], &[2, 9]));
        assert!(!intersects(&[1, 4, 9], &[2, 5, 10]));
        let mut s = CovisibilityState {
            last_loop: 0,
            tracks: Tracks::default(),
            groups: vec![
                ConsistentGroup {
                    members: vec![3],
                    count: 1,
                },
                ConsistentGroup {
                    members: vec![3, 4],
                    count: 2,
                },
            ],
        };
        s.forget(3);
        assert_eq!(
            s.groups,
            vec![ConsistentGroup {
                members: vec![4],
                count: 2
            }]
        );
    }

    #[test]
    fn defaults_follow_orb_slam() {
        let p = CovisibilityParams::default();
        assert_eq!(
            (
                p.min_keyframes_since_loop,
                p.accumulation_neighbours,
                p.consistency_threshold
            ),
            (10, 10, 3)
        );
        assert_eq!(
            (p.min_common_words_ratio, p.min_accumulated_ratio),
            (0.8, 0.75)
        );
        assert!(p.validate().is_ok());
        assert_eq!((p.min_covisibility_weight, p.track_keyframes), (15, 10));
        assert!(CovisibilityParams {
            min_accumulated_ratio: 1.5,
            ..p
        }
        .validate()
        .is_err());
    }
}
