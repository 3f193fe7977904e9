//! The islands strategy of DLoopDetector (Gálvez-López & Tardós, "Bags of Binary Words for
//! Fast Place Recognition in Image Sequences", IEEE T-RO 2012, §V; the library
//! `dorian3d/DLoopDetector`, `TemplatedLoopDetector::detectLoop`).
//!
//! For the keyframe with database entry t (entries count insertions, removed ones included):
//! 1. If t ≤ `dislocal`, nothing is detected (the start of the run has no old places).
//! 2. Query the database for the `max_db_results` best entries with id < t − `dislocal`
//!    (DBoW2's `max_id`); none → no detection.
//! 3. With `use_nss`, the normalising factor η₀ = s(vₜ, vₜ₋₁) is the score of the keyframe
//!    against the previous present keyframe; if η₀ < `min_nss_factor` (0.005), or η₀ ≤ 0
//!    (no previous keyframe, or no word in common: the normalised score would be infinite),
//!    nothing is detected. Results with s < `alpha`·η₀ are dropped (i.e. a normalised score
//!    η = s/η₀ < α; without `use_nss`, s < α). (η₀ is computed before the query, which then
//!    re-scores only the candidates that can reach the threshold or be the best result:
//!    [`Database::query_at_least`]; the outcome is the same as querying first.)
//! 4. **Islands**: the remaining results, sorted by entry, are cut wherever two consecutive
//!    entries are `max_intragroup_gap` or more apart (DLoopDetector's strict
//!    `id − last < gap` keeps them together); an island spanning fewer than
//!    `min_matches_per_group` entries (last − first + 1) is dropped; its score is the sum of its
//!    results' scores, its representative the entry with the highest score (the first of
//!    equal ones). The best island has the highest score (the first of equal ones).
//! 5. **Temporal consistency**: the window counts consecutive queries whose best islands
//!    overlap or lie within `max_distance_between_groups` entries of the previous query's, the
//!    queries themselves being at most `max_distance_between_queries` entries apart; a query
//!    that breaks the chain restarts the count at 1. A loop is proposed when the count
//!    exceeds `k`. Queries without an island leave the window untouched (as DLoopDetector).
//! 6. The proposal (the best island's representative) is verified geometrically by the
//!    detector.
//!
//! Defaults: DLoopDetector's `Parameters(height, width, frequency = 1, nss = true,
//! alpha = 0.3, k = 3)` with its `set(frequency)` rule, so entry counts scale with the
//! keyframe rate f (Hz): dislocal = 20f, max_db_results = 50f, min_matches_per_group = f,
//! max_intragroup_gap = 3f, max_distance_between_groups = 3f,
//! max_distance_between_queries = 2f (truncated to integers as DLoopDetector does), i.e. 20 s
//! of exclusion, 3 s gaps and 2 s between queries whatever the rate
//! ([`IslandParams::at_frequency`]). (DLoopDetector's parameterless constructor uses k = 4.)
//! A single result is an island like any other here (DLoopDetector skips the length check
//! for a lone result).

use serde::{Deserialize, Serialize};

use super::keyframe::KeyframeStore;
use crate::bow::BowVector;
use crate::database::{Database, EntryId, QueryResult};
use crate::error::{Error, Result};

/// Parameters of the islands strategy (module docs give each default's source; counts are
/// in keyframes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IslandParams {
    /// Normalise scores by the score against the previous keyframe (DLoopDetector: true).
    pub use_nss: bool,
    /// Least (normalised) score of a result (DLoopDetector: 0.3).
    pub alpha: f64,
    /// A loop needs more than `k` temporally consistent queries (DLoopDetector: 3).
    pub k: u32,
    /// The last `dislocal` keyframes are never loop candidates (20f).
    pub dislocal: u32,
    /// Results taken from each database query (50f).
    pub max_db_results: usize,
    /// Least score against the previous keyframe for a query to count (0.005).
    pub min_nss_factor: f64,
    /// Least span, in entries, of an island (f).
    pub min_matches_per_group: u32,
    /// Results this many entries apart or more start a new island (3f).
    pub max_intragroup_gap: u32,
    /// Largest gap between the islands of consecutive queries in the window (3f).
    pub max_distance_between_groups: u32,
    /// Largest gap, in entries, between consecutive queries of the window (2f).
    pub max_distance_between_queries: u32,
}

impl Default for IslandParams {
    /// [`IslandParams::at_frequency`]`(1.0)`.
    fn default() -> Self {
        Self::at_frequency(1.0)
    }
}

impl IslandParams {
    /// DLoopDetector's defaults for keyframes arriving at `frequency` Hz (module docs);
    /// values are truncated to integers as DLoopDetector's `set`, except that the counts and
    /// gaps are at least 1 (DLoopDetector's truncation gives a gap of 0 between queries below
    /// 0.5 Hz, with which no two queries are ever consistent), and `frequency` is clamped to
    /// [0.05, 1000] Hz.
    pub fn at_frequency(frequency: f64) -> Self {
        let f = if frequency.is_finite() {
            frequency.clamp(0.05, 1000.0)
        } else {
            1.0
        };
        Self {
            use_nss: true,
            alpha: 0.3,
            k: 3,
            dislocal: (20.0 * f) as u32,
            max_db_results: ((50.0 * f) as usize).max(1),
            min_nss_factor: 0.005,
            min_matches_per_group: (f as u32).max(1),
            max_intragroup_gap: ((3.0 * f) as u32).max(1),
            max_distance_between_groups: ((3.0 * f) as u32).max(1),
            max_distance_between_queries: ((2.0 * f) as u32).max(1),
        }
    }

    /// Checks the ranges: α and the NSS factor finite and ≥ 0, at least one result, and gaps
    /// of at least 1 within an island and between consecutive queries (with 0, consecutive
    /// queries, which are at least one entry apart, would never be consistent).
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return Err(Error::param("islands.alpha", "must be finite and ≥ 0"));
        }
        if !(self.min_nss_factor >= 0.0 && self.min_nss_factor.is_finite()) {
            return Err(Error::param(
                "islands.min_nss_factor",
                "must be finite and ≥ 0",
            ));
        }
        if self.max_db_results == 0 {
            return Err(Error::param("islands.max_db_results", "must be at least 1"));
        }
        if self.max_intragroup_gap == 0 {
            return Err(Error::param(
                "islands.max_intragroup_gap",
                "must be at least 1",
            ));
        }
        if self.max_distance_between_queries == 0 {
            return Err(Error::param(
                "islands.max_distance_between_queries",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// A run of database results with close entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Island {
    pub first: EntryId,
    pub last: EntryId,
    pub score: f64,
    pub best_entry: EntryId,
    pub best_score: f64,
}

/// The temporal window (DLoopDetector's `tTemporalWindow`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TemporalWindow {
    pub last_island: Island,
    pub last_query: EntryId,
    pub entries: u32,
}

/// What the islands strategy remembers between queries.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct IslandState {
    pub window: Option<TemporalWindow>,
}

/// The outcome of one query.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum IslandOutcome {
    TooRecent,
    NoResults,
    LowNss,
    LowScores {
        best: EntryId,
    },
    NoGroups {
        best: EntryId,
    },
    NotConsistent {
        island: Island,
    },
    Proposal {
        island: Island,
        nss_factor: Option<f64>,
    },
}

/// Runs steps 1–5 of the module docs for the keyframe at `entry` with vector `bow`.
pub(crate) fn detect(
    params: &IslandParams,
    state: &mut IslandState,
    database: &Database,
    store: &KeyframeStore,
    entry: EntryId,
    bow: &BowVector,
) -> Result<IslandOutcome> {
    if entry <= params.dislocal {
        return Ok(IslandOutcome::TooRecent);
    }
    let max_id = entry - params.dislocal;
    // η₀ first, so that the query knows the acceptance threshold α·η₀ and re-scores only the
    // candidates that can reach it (`Database::query_at_least`); the outcomes are those of
    // the module docs' order (no results before a low factor).
    let nss_factor = if params.use_nss {
        let previous = store
            .previous(entry)
            .and_then(|p| database.entry_bow(p.entry));
        Some(previous.map_or(0.0, |p| database.scoring().score(bow, p)))
    } else {
        None
    };
    // η₀ ≤ 0 is low whatever the factor: a normalised score s/η₀ would be infinite.
    let low_nss = nss_factor.is_some_and(|f| f.is_nan() || f <= 0.0 || f < params.min_nss_factor);
    let threshold = if low_nss {
        // Nothing can be accepted: the query only tells whether there are results.
        f64::INFINITY
    } else {
        params.alpha * nss_factor.unwrap_or(1.0)
    };
    let answer = database.query_at_least(bow, params.max_db_results, Some(max_id), threshold)?;
    let Some(best) = answer.best else {
        return Ok(IslandOutcome::NoResults);
    };
    if low_nss {
        return Ok(IslandOutcome::LowNss);
    }
    // The top results with s ≥ threshold, best first.
    let mut results = answer.results;
    if results.is_empty() {
        return Ok(IslandOutcome::LowScores { best: best.entry });
    }
    let islands = compute_islands(params, &mut results);
    let Some(island) = best_island(&islands) else {
        return Ok(IslandOutcome::NoGroups { best: best.entry });
    };
    let consistent = update_window(params, state, island, entry);
    if consistent > params.k {
        Ok(IslandOutcome::Proposal { island, nss_factor })
    } else {
        Ok(IslandOutcome::NotConsistent { island })
    }
}

/// Step 4: the islands of `results` (re-sorted by entry), in increasing entry.
pub(crate) fn compute_islands(params: &IslandParams, results: &mut [QueryResult]) -> Vec<Island> {
    results.sort_by_key(|r| r.entry);
    let mut islands = Vec::new();
    let mut i = 0;
    while i < results.len() {
        let mut j = i;
        let mut island = Island {
            first: results[i].entry,
            last: results[i].entry,
            score: results[i].score,
            best_entry: results[i].entry,
            best_score: results[i].score,
        };
        while j + 1 < results.len()
            && results[j + 1].entry - island.last < params.max_intragroup_gap
        {
            j += 1;
            let r = &results[j];
            island.last = r.entry;
            island.score += r.score;
            if r.score > island.best_score {
                island.best_score = r.score;
                island.best_entry = r.entry;
            }
        }
        if island.last - island.first + 1 >= params.min_matches_per_group {
            islands.push(island);
        }
        i = j + 1;
    }
    islands
}

/// The island with the highest score, the first of equal ones.
fn best_island(islands: &[Island]) -> Option<Island> {
    let mut best: Option<Island> = None;
    for island in islands {
        if best.is_none_or(|b| island.score > b.score) {
            best = Some(*island);
        }
    }
    best
}

/// Step 5: adds the query's best island to the window; returns the consistent count.
pub(crate) fn update_window(
    params: &IslandParams,
    state: &mut IslandState,
    island: Island,
    entry: EntryId,
) -> u32 {
    let entries = match &state.window {
        Some(w)
            if entry
                .checked_sub(w.last_query)
                .is_some_and(|d| d <= params.max_distance_between_queries) =>
        {
            let (a1, a2) = (w.last_island.first as i64, w.last_island.last as i64);
            let (b1, b2) = (island.first as i64, island.last as i64);
            let overlap = (b1 <= a1 && a1 <= b2) || (a1 <= b1 && b1 <= a2);
            let fit =
                overlap || (a1 - b2).max(b1 - a2) <= params.max_distance_between_groups as i64;
            if fit {
                w.entries.saturating_add(1)
            } else {
                1
            }
        }
        _ => 1,
    };
    state.window = Some(TemporalWindow {
        last_island: island,
        last_query: entry,
        entries,
    });
    entries
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(entry: EntryId, score: f64) -> QueryResult {
        QueryResult {
            entry,
            score,
            common_words: 10,
        }
    }

    #[test]
    fn slow_keyframe_rates_keep_queries_consistent() {
        // DLoopDetector's truncation would give 2·0.4 → 0 entries between queries: no two
        // queries could ever be consistent.
        for f in [0.05, 0.3, 0.4, 0.49] {
            let p = IslandParams::at_frequency(f);
            assert!(p.max_distance_between_queries >= 1, "{f} Hz");
            assert!(p.max_distance_between_groups >= 1, "{f} Hz");
            p.validate().unwrap();
        }
        let mut state = IslandState::default();
        let p = IslandParams::at_frequency(0.4);
        let island = |e: EntryId| Island {
            first: e,
            last: e,
            score: 0.5,
            best_entry: e,
            best_score: 0.5,
        };
        let counts: Vec<u32> = (0..4)
            .map(|i| update_window(&p, &mut state, island(10 + i), 100 + i))
            .collect();
        assert_eq!(counts, vec![1, 2, 3, 4]);
        let zero = IslandParams {
            max_distance_between_queries: 0,
            ..p
        };
        assert!(zero.validate().is_err());
    }

    #[test]
    fn defaults_follow_dloopdetector() {
        let p = IslandParams::default();
        assert_eq!(
            (
                p.dislocal,
                p.max_db_results,
                p.min_matches_per_group,
                p.max_intragroup_gap
            ),
            (20, 50, 1, 3)
        );
        assert_eq!(
            (
                p.max_distance_between_groups,
                p.max_distance_between_queries
            ),
            (3, 2)
        );
        assert_eq!(
            (p.alpha, p.k, p.min_nss_factor, p.use_nss),
            (0.3, 3, 0.005, true)
        );
        let p = IslandParams::at_frequency(10.0);
        assert_eq!(
            (p.dislocal, p.max_db_results, p.max_intragroup_gap),
            (200, 500, 30)
        );
    }

    #[test]
    fn islands_split_on_gaps_and_keep_sums() {
        let p = IslandParams {
            min_matches_per_group: 2,
            ..IslandParams::default()
        };
        // Gap 3: entries 10, 12 (gap 2 < 3) together; 15 (gap 3) starts a new one; 30 alone.
        let mut results = vec![r(12, 0.5), r(10, 0.4), r(15, 0.3), r(16, 0.6), r(30, 0.9)];
        let islands = compute_islands(&p, &mut results);
        assert_eq!(islands.len(), 2, "{islands:?}");
        assert_eq!(
            (islands[0].first, islands[0].last, islands[0].best_entry),
            (10, 12, 12)
        );
        assert!((islands[0].score - 0.9).abs() < 1e-12);
        assert_eq!(
            (islands[1].first, islands[1].last, islands[1].best_entry),
            (15, 16, 16)
        );
        // Entry 30 spans 1 < 2: dropped. Best island: the first of equal scores.
        assert_eq!(best_island(&islands).unwrap().first, 10);
    }

    #[test]
    fn temporal_window_counts_consistent_queries() {
        let p = IslandParams::default();
        let mut s = IslandState::default();
        let island = |first, last| Island {
            first,
            last,
            score: 1.0,
            best_entry: first,
            best_score: 1.0,
        };
        assert_eq!(update_window(&p, &mut s, island(10, 12), 100), 1);
        assert_eq!(update_window(&p, &mut s, island(12, 14), 101), 2); // overlap
        assert_eq!(update_window(&p, &mut s, island(17, 18), 103), 3); // gap 3 ≤ 3, queries 2 apart
        assert_eq!(update_window(&p, &mut s, island(22, 23), 104), 1); // gap 4 > 3
        assert_eq!(update_window(&p, &mut s, island(22, 23), 107), 1); // queries 3 apart > 2
    }
}
