//! Querying the database: approximate accumulation over compact postings, then exact
//! re-scoring of the candidates the approximation cannot separate.
//!
//! **Phase 1 (accumulate).** For each query word (value q), the word's posting list is walked
//! and a per-entry accumulator (a dense array indexed by slot, reused across queries through a
//! per-thread scratch buffer) gets the word's term, computed from the posting's stored value
//! d̃ (bfloat16 in sparse lists, f32 in dense ones; see the crate-private `inverted_index`
//! module):
//!
//! | scoring | term per common word | score from the sum S |
//! |---|---|---|
//! | L1 | min(q, d), summed in f32 | S (= −½ Σc(\|q−d\| − q − d)) |
//! | L2 | q·d | 1 if S ≥ 1, else 1 − √(1 − S) |
//! | χ² | q·d/(q+d) | 2·S |
//! | KL | q·p with p = ln d − ln ε stored instead of d | M − S, M = Σ over all query words of q(ln q − ln ε) |
//! | Bhattacharyya | √(q·d) | S |
//! | Dot | q·d | S |
//!
//! Every scoring but L1 sums in f64 and counts the common words (exactly). (KL rearranges
//! DBoW2's Σc q ln(q/d) + Σ_{q∖d} q(ln q − ln ε) as M − Σc q(ln d − ln ε), so that no
//! logarithm is taken per posting.)
//!
//! **Phase 2 (exact).** A stored value is within a relative u_v = 2⁻⁸ + 2⁻²³ of the entry's
//! f64 value (f32 rounding, then bfloat16 rounding), plus an absolute 2⁻¹³² below bfloat16's
//! normal range. So each entry's exact score lies within a bound E of its phase-1 score:
//! - L1, L2, χ², Bhattacharyya, Dot (non-negative terms, each within a relative u_v of its
//!   exact value): E = g/(1 − g)·|S| + n·A with g = u_v + the relative rounding of the
//!   summation (f32's γₙ = nu/(1 − nu), u = 2⁻²⁴, for L1, Higham, *Accuracy and Stability of
//!   Numerical Algorithms*, §4.2; f64's for the others) and of [`ScoringType::score`]'s own
//!   evaluation, A the absolute part;
//! - KL: E = 4u_v·|S|/(1 − u_v) + 4(n_q + n_e)·2⁻⁵²·mag + n_e·A, with
//!   mag = ‖q‖₁(2 max|ln q| + max|ln d| + 2|ln ε|) (a bound of Σc q|p| and of the f64 terms'
//!   magnitudes); when a list of the query's words holds a negative p (a value d < ε), the
//!   first term is 4u_v·mag instead: much looser, so such queries re-score far more
//!   candidates.
//!
//! With θ the N-th best lower bound, every entry of the exact top N has an upper bound ≥ θ;
//! those candidates are re-scored with [`ScoringType::score`] on the entries' f64 vectors,
//! sorted, and the best N returned. So the scores are exactly `ScoringType::score`'s and the
//! entries exactly a brute-force scoring's; only the candidates within ~0.4 % of the N-th
//! score pay the exact O(|d|) re-scoring (through a dense table of the query). With
//! `max_results = 0` (all) every candidate is re-scored.
//!
//! Entries are filtered by: at least one common word (at least [`MIN_COMMON_WORDS`] for χ²
//! and Bhattacharyya), present, id below `max_id`. Posting lists are sorted by slot, so
//! `max_id` cuts each list at a binary-searched prefix.

use std::cell::RefCell;

use rayon::prelude::*;

use super::early_termination::{RangeProbe, Start, EARLY_MAX_RESULTS};
use super::inverted_index::{PostingList, BLOCK};
use super::{Database, EntryId, EntryStats};
use crate::bow::BowVector;
use crate::error::Result;
use crate::scoring::{l2_from_dot, ScoringType, LOG_EPS};

/// Least number of words an entry must share with the query to be returned under χ² and
/// Bhattacharyya scoring (DBoW2's `MIN_COMMON_WORDS`, applied in `queryChiSquare` and
/// `queryBhattacharyya`).
pub const MIN_COMMON_WORDS: u32 = 5;

/// One query result.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct QueryResult {
    /// The entry.
    pub entry: EntryId,
    /// Its score against the query: [`ScoringType::score`]`(query, entry)` (for KL lower is
    /// better).
    pub score: f64,
    /// Number of words the entry shares with the query (DBoW2's `nWords`; ORB-SLAM filters
    /// loop candidates on it).
    pub common_words: u32,
}

/// The value stored (as f32) in a posting for a word of weight `w`: `w` itself, or for KL
/// `ln w − ln ε` (see the module docs).
///
/// A value that rounds to 0 in f32 is stored as the smallest f32 subnormal (2⁻¹⁴⁹) instead, so
/// that 0 can mark absence in dense lists; the error bound's absolute term covers it.
pub(crate) fn posting_value(scoring: ScoringType, w: f64) -> f32 {
    let v = match scoring {
        ScoringType::Kl => (w.ln() - LOG_EPS) as f32,
        _ => w as f32,
    };
    if v == 0.0 {
        f32::from_bits(1)
    } else {
        v
    }
}

/// A query value as L1's phase 1 sums it: rounded to f32, at least f32's least subnormal (so
/// that every term min(q̃, d̃) of a present word is positive).
#[inline(always)]
pub(super) fn l1_query_value(q: f64) -> f32 {
    (q as f32).max(f32::from_bits(1))
}

/// The answer of [`Database::query_at_least`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ThresholdedResults {
    /// The best entries at least as good as the threshold, best first, at most
    /// `max_results` of them.
    pub results: Vec<QueryResult>,
    /// The best entry of all, whatever its score (`None` when no entry qualifies).
    pub best: Option<QueryResult>,
}

/// A candidate: bounds of its "goodness" (the score, negated for KL, so higher is better),
/// then its exact score once re-scored.
#[derive(Clone, Copy)]
pub(super) struct Candidate {
    low: f64,
    high: f64,
    score: f64,
    slot: u32,
    count: u32,
}

/// Per-thread buffers reused across queries.
#[derive(Default)]
pub(super) struct Scratch {
    /// Phase-1 sum per slot (every scoring but L1).
    sums: Vec<f64>,
    /// Phase-1 sum of min(q, d) per slot (L1).
    mins: Vec<f32>,
    /// Common words per slot.
    counts: Vec<u32>,
    candidates: Vec<Candidate>,
    /// The query as a dense table over the vocabulary (0 = absent), all zeros between
    /// queries.
    q_dense: Vec<f64>,
}

/// Largest vocabulary whose query is re-scored through a dense table (16 MiB of f64 per
/// thread at most).
pub(super) const DENSE_QUERY_MAX_WORDS: usize = 1 << 21;

thread_local! {
    /// The calling thread's query buffers (sized to the largest database it has queried).
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Readies L1's accumulators for `n` slots: whole blocks, so that a run's slots index a
/// fixed-size array (no bounds check per posting); only the first `n` are zeroed and read.
fn zero_blocks(mins: &mut Vec<f32>, n: usize) {
    let padded = n.div_ceil(BLOCK) * BLOCK;
    if mins.len() < padded {
        mins.resize(padded, 0.0);
    }
    mins[..n].fill(0.0);
}

/// `f` on the calling thread's scratch buffers (fresh ones if they are in use: a query
/// nested in another on the same thread, e.g. through a rayon join).
fn with_scratch<T>(f: impl FnOnce(&mut Scratch) -> T) -> T {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut scratch) => f(&mut scratch),
        Err(_) => f(&mut Scratch::default()),
    })
}

/// Magnitudes of the query vector used in the error bound.
pub(super) struct QueryStats {
    stats: EntryStats,
    /// Whether a posting list of the query's words holds a negative value (only KL's can).
    negative: bool,
    /// Largest value.
    max: f64,
    /// M: Σ q(ln q − ln ε) (KL only).
    kl_all_missing: f64,
}

pub(super) const F32_UNIT: f64 = 1.0 / (1u64 << 24) as f64; // 2⁻²⁴
pub(super) const F64_UNIT: f64 = f64::EPSILON; // 2⁻⁵²
/// Relative error of a stored posting value: f32 rounding (2⁻²⁴), then bfloat16 rounding
/// (2⁻⁸ of the f32), with room to spare: 2⁻⁸ + 2⁻²³.
pub(super) const VALUE_UNIT: f64 = 1.0 / 256.0 + 1.0 / (1u64 << 23) as f64;
/// Absolute error of a stored value at or below bfloat16's normal range (spacing 2⁻¹³³, and
/// the floor of 0 at 2⁻¹³³): 2⁻¹³².
pub(super) const VALUE_ABS: f64 = 1.0 / (1u128 << 66) as f64 / (1u128 << 66) as f64;

impl Database {
    /// The best `max_results` entries for `bow` (all matching entries when `max_results` is
    /// 0, as DBoW2's `max_results <= 0`), best first, ties broken by lower entry id.
    ///
    /// With `max_id = Some(m)` only entries with id **< m** are considered (DBoW2's code; its
    /// documentation says ≤). `bow` must be normalised as the scoring requires. Only entries
    /// sharing a word with the query are returned, and under χ² and Bhattacharyya only those
    /// sharing at least [`MIN_COMMON_WORDS`] (see the [module docs](super)).
    ///
    /// Takes `&self`: any number of threads may query at once. Fails with
    /// [`Error::InvalidParameter`](crate::Error::InvalidParameter) when a word id is ≥
    /// [`word_count`](Database::word_count), word ids are not strictly increasing, or a value
    /// is not in (0, [`MAX_VALUE`](super::MAX_VALUE)].
    ///
    /// Cost: O(Σ over the query's words of their posting-list lengths + entries), plus one
    /// O(|d|) exact re-scoring per candidate the bounds cannot separate (O(|q| + |d|) under
    /// KL; see the [module docs](self)).
    pub fn query(
        &self,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    ) -> Result<Vec<QueryResult>> {
        self.check_bow(bow, "query")?;
        Ok(self.query_scratch(bow, max_results, max_id, None).0)
    }

    /// The best `max_results` entries for `bow` (all when 0) **whose score is at least as
    /// good as `min_score`** (≥ it; ≤ it under KL), best first, and the best entry of all
    /// whatever its score: `results` is [`query`](Self::query)'s answer with the entries
    /// worse than `min_score` dropped, and `best` is `query(bow, 1, max_id)`'s entry (`None`
    /// when no entry qualifies), with the same scores to the last bit.
    ///
    /// Faster than [`query`](Self::query) when most of the top entries are below the
    /// threshold: candidates whose upper bound is below it are not re-scored (only those that
    /// can be the best entry are). A loop detector that knows its acceptance threshold before
    /// querying (DLoopDetector's α·η₀) asks for this.
    ///
    /// Fails as [`query`](Self::query) does, and with
    /// [`Error::InvalidParameter`](crate::Error::InvalidParameter) when `min_score` is NaN
    /// (±∞ are allowed: +∞ keeps only `best` under the higher-is-better scorings).
    pub fn query_at_least(
        &self,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
        min_score: f64,
    ) -> Result<ThresholdedResults> {
        self.check_bow(bow, "query")?;
        if min_score.is_nan() {
            return Err(crate::Error::param("min_score", "must not be NaN"));
        }
        let (results, best) = self.query_scratch(bow, max_results, max_id, Some(min_score));
        Ok(ThresholdedResults { results, best })
    }

    /// [`query_with`](Self::query_with) on the calling thread's scratch buffers, over all
    /// slots.
    fn query_scratch(
        &self,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
        min_score: Option<f64>,
    ) -> (Vec<QueryResult>, Option<QueryResult>) {
        with_scratch(|scratch| {
            self.query_with(
                scratch,
                bow,
                max_results,
                max_id,
                min_score,
                0..usize::MAX,
                Start::Fresh,
            )
        })
    }

    /// [`query`](Self::query) for each vector of `queries`, in parallel on the rayon thread
    /// pool; results in the order of `queries`. Fails if any query is invalid.
    pub fn query_batch(
        &self,
        queries: &[BowVector],
        max_results: usize,
        max_id: Option<EntryId>,
    ) -> Result<Vec<Vec<QueryResult>>> {
        queries
            .par_iter()
            .map(|q| self.query(q, max_results, max_id))
            .collect()
    }

    /// [`query`](Self::query) with the one query split across the threads of the current
    /// rayon pool: each thread scores a contiguous range of entries (whole blocks of 65,536
    /// slots, so a database of at most 65,536 entries runs on one thread) and returns the
    /// exact top `max_results` of its range; the merged, re-sorted lists give the exact top
    /// `max_results` of all. The answer is [`query`](Self::query)'s, entry for entry and bit
    /// for bit.
    ///
    /// For one large database queried by one caller at a time (a city-scale map): latency
    /// falls with the threads while the total work stays that of one query. For many
    /// queries, [`query_batch`](Self::query_batch) (one query per thread) has the better
    /// throughput. Fails as [`query`](Self::query) does.
    pub fn query_parallel(
        &self,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    ) -> Result<Vec<QueryResult>> {
        self.check_bow(bow, "query")?;
        let blocks = self.slot_ids.len().div_ceil(BLOCK);
        let parts = rayon::current_num_threads().min(blocks);
        if parts <= 1 {
            return Ok(self.query_scratch(bow, max_results, max_id, None).0);
        }
        let range = |k: usize| (blocks * k / parts * BLOCK)..(blocks * (k + 1) / parts * BLOCK);
        let limit = self.slot_limit(max_id);
        // Under L1 every range stops at the θ of the whole: a range's own θ, from its own
        // best entries, is lower where the query's true matches lie in another range, and
        // would make it walk nearly every list. Step 1 of early termination runs on every
        // range at once; their best slots, scored together, give θ; each range then goes on
        // from its probed sums.
        let early = self.scoring == ScoringType::L1
            && (1..=EARLY_MAX_RESULTS).contains(&max_results)
            && self.early_applies(bow);
        let mut merged: Vec<QueryResult> = if early {
            let lists = self.l1_lists(bow);
            let probed: Vec<(usize, RangeProbe)> = (0..parts)
                .into_par_iter()
                .map(|k| {
                    let r = range(k);
                    let end = limit.min(r.end).max(r.start);
                    // The range's accumulators travel with its probe to the thread that goes
                    // on with it (they are this thread's buffer, handed back there).
                    with_scratch(|scratch| {
                        let mut mins = std::mem::take(&mut scratch.mins);
                        zero_blocks(&mut mins, end - r.start);
                        self.probe_range(&lists, max_results, r.start, end, mins)
                    })
                })
                .collect();
            let walked = probed.first().map_or(0, |&(k, _)| k);
            let (probes, theta): (Vec<RangeProbe>, f64) = {
                let probes: Vec<RangeProbe> = probed.into_iter().map(|(_, p)| p).collect();
                let theta = with_scratch(|scratch| {
                    self.ranges_theta(&probes, &mut scratch.q_dense, bow, max_results)
                });
                (probes, theta)
            };
            probes
                .into_par_iter()
                .enumerate()
                .map(|(k, probe)| {
                    let start = Start::Probed {
                        lists: walked,
                        theta,
                    };
                    with_scratch(|scratch| {
                        scratch.mins = probe.mins;
                        self.query_with(scratch, bow, max_results, max_id, None, range(k), start)
                            .0
                    })
                })
                .flatten()
                .collect()
        } else {
            (0..parts)
                .into_par_iter()
                .map(|k| {
                    with_scratch(|scratch| {
                        let start = Start::Fresh;
                        self.query_with(scratch, bow, max_results, max_id, None, range(k), start)
                            .0
                    })
                })
                .flatten()
                .collect()
        };
        // Slots increase with entry ids, so ties break by entry id as `query` breaks them by
        // slot.
        let scoring = self.scoring;
        merged.sort_unstable_by(|a, b| {
            scoring
                .cmp_best_first(a.score, b.score)
                .then(a.entry.cmp(&b.entry))
        });
        if max_results > 0 {
            merged.truncate(max_results);
        }
        Ok(merged)
    }

    /// The query over the slots of `part` (its start a multiple of [`BLOCK`]): the top
    /// `max_results` (all when 0) and, with `min_score`, only those at least as good as it,
    /// plus the exact best entry of all (computed only with `min_score`).
    #[allow(clippy::too_many_arguments)]
    fn query_with(
        &self,
        scratch: &mut Scratch,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
        min_score: Option<f64>,
        part: std::ops::Range<usize>,
        start: Start,
    ) -> (Vec<QueryResult>, Option<QueryResult>) {
        debug_assert_eq!(part.start % BLOCK, 0);
        let limit = self.slot_limit(max_id).min(part.end);
        // Slots `lo..limit` are scored; the buffers are indexed by slot − lo. A part wholly
        // at or above `max_id` holds no candidate.
        if part.start >= limit {
            return (Vec::new(), None);
        }
        let lo = part.start;
        let n = limit - lo;
        let min_common = match self.scoring {
            ScoringType::ChiSquare | ScoringType::Bhattacharyya => MIN_COMMON_WORDS,
            _ => 1,
        };
        // Under L1 (the default) the phase-1 sum is of min(q, d), in f32, and common-word
        // counts are not accumulated: min(q, d) > 0 for a present word (query and posting
        // values are positive, the query's rounded up to f32's least subnormal), so an entry
        // shares a word with the query exactly when its sum is non-zero, and its count is
        // taken when it is re-scored. The other scorings sum in f64 and count.
        let counted = self.scoring != ScoringType::L1;
        let (sums, counts, mins) = (&mut scratch.sums, &mut scratch.counts, &mut scratch.mins);
        sums.clear();
        counts.clear();
        if counted {
            sums.resize(n, 0.0);
            counts.resize(n, 0);
        } else if matches!(start, Start::Fresh) {
            zero_blocks(mins, n);
        } else {
            // Probed: the caller's accumulators hold the probe's sums, in whole blocks.
            debug_assert!(mins.len() >= n.div_ceil(BLOCK) * BLOCK);
        }
        let (s, c) = (&mut sums[..], &mut counts[..]);
        // Whether a list of the query's words holds a negative value (L1's never do).
        let negative = match self.scoring {
            ScoringType::L1 => {
                if (1..=EARLY_MAX_RESULTS).contains(&max_results) {
                    let table = &mut scratch.q_dense;
                    let floor = min_score.unwrap_or(f64::NEG_INFINITY);
                    let early =
                        self.query_l1_early(mins, table, bow, max_results, lo, limit, start, floor);
                    if let Some(results) = early {
                        // Best first: the first is the best of all (θ ≤ its score), and the
                        // threshold cuts a prefix.
                        return match min_score {
                            None => (results, None),
                            Some(m) => {
                                let best = results.first().copied();
                                let kept = results
                                    .into_iter()
                                    .filter(|r| self.scoring.cmp_best_first(r.score, m).is_le())
                                    .collect();
                                (kept, best)
                            }
                        };
                    }
                } else {
                    self.accumulate_l1(bow, mins, lo, limit);
                }
                false
            }
            ScoringType::L2 | ScoringType::Dot | ScoringType::Kl => {
                self.accumulate(bow, s, c, lo, |q, d| q * d)
            }
            ScoringType::ChiSquare => self.accumulate(bow, s, c, lo, |q, d| q * d / (q + d)),
            ScoringType::Bhattacharyya => self.accumulate(bow, s, c, lo, |q, d| (q * d).sqrt()),
        };

        let qs = QueryStats {
            stats: EntryStats::of(bow),
            negative,
            max: bow.entries().iter().map(|&(_, q)| q).fold(0.0, f64::max),
            kl_all_missing: match self.scoring {
                ScoringType::Kl => bow
                    .entries()
                    .iter()
                    .map(|&(_, q)| q * (q.ln() - LOG_EPS))
                    .sum(),
                _ => 0.0,
            },
        };
        let candidates = &mut scratch.candidates;
        candidates.clear();
        for rel in 0..n {
            let slot = lo + rel;
            let count = if counted { scratch.counts[rel] } else { 0 };
            let shares = if counted {
                count >= min_common
            } else {
                scratch.mins[rel] != 0.0
            };
            if shares && self.entries[slot].is_some() {
                let sum = if counted {
                    scratch.sums[rel]
                } else {
                    scratch.mins[rel] as f64
                };
                let (low, high) = self.bounds(sum, &self.stats[slot], &qs);
                candidates.push(Candidate {
                    low,
                    high,
                    score: 0.0,
                    slot: slot as u32,
                    count,
                });
            }
        }

        // Keep the candidates that can be in the exact top N: upper bound ≥ θ, the N-th
        // largest lower bound.
        if max_results > 0 && candidates.len() > max_results {
            candidates.select_nth_unstable_by(max_results - 1, |a, b| b.low.total_cmp(&a.low));
            let theta = candidates[max_results - 1].low;
            candidates.retain(|c| c.high >= theta);
        }
        let scoring = self.scoring;
        // With a threshold, candidates whose upper bound is below it are not re-scored, but
        // those that can be the best of all still are: the exact best's goodness is at least
        // the largest lower bound (and the best-by-lower-bound candidate passed θ above).
        let floor = min_score.map(|m| if scoring.higher_is_better() { m } else { -m });
        if let Some(floor) = floor {
            let top_low = candidates
                .iter()
                .map(|c| c.low)
                .fold(f64::NEG_INFINITY, f64::max);
            let cut = floor.min(top_low);
            candidates.retain(|c| c.high >= cut);
        }
        // Re-score against a dense table of the query when the vocabulary is small enough
        // for one (the same bits as the merge, faster: `score_and_common_words_dense`). The
        // table is all zeros between queries.
        let table = &mut scratch.q_dense;
        let dense = candidates.len() > 1 && self.word_count as usize <= DENSE_QUERY_MAX_WORDS;
        if dense {
            if table.len() < self.word_count as usize {
                table.resize(self.word_count as usize, 0.0);
            }
            for &(w, q) in bow.entries() {
                table[w as usize] = q;
            }
        }
        for k in 0..candidates.len() {
            // Candidates' vectors are cold: request the one two ahead (its first 1 KiB; the
            // hardware prefetcher follows the rest).
            if let Some(Some(ahead)) = candidates
                .get(k + 2)
                .map(|a| &self.entries[a.slot as usize])
            {
                crate::prefetch::slice(ahead.bow.entries(), 16);
            }
            let c = &mut candidates[k];
            let entry = self.entries[c.slot as usize].as_ref().expect("live slot");
            let (score, common) = if dense {
                scoring.score_and_common_words_dense(bow, table, &entry.bow)
            } else {
                scoring.score_and_common_words(bow, &entry.bow)
            };
            c.score = score;
            c.count = common;
        }
        if dense {
            for &(w, _) in bow.entries() {
                table[w as usize] = 0.0;
            }
        }
        let best_first = |a: &Candidate, b: &Candidate| {
            scoring
                .cmp_best_first(a.score, b.score)
                .then(a.slot.cmp(&b.slot))
        };
        let result = |c: &Candidate| QueryResult {
            entry: self.slot_ids[c.slot as usize],
            score: c.score,
            common_words: c.count,
        };
        let mut best = None;
        if let Some(m) = min_score {
            best = candidates
                .iter()
                .min_by(|a, b| best_first(a, b))
                .map(result);
            candidates.retain(|c| scoring.cmp_best_first(c.score, m).is_le());
        }
        if max_results > 0 && candidates.len() > max_results {
            candidates.select_nth_unstable_by(max_results - 1, best_first);
            candidates.truncate(max_results);
        }
        candidates.sort_unstable_by(best_first);
        (candidates.iter().map(result).collect(), best)
    }

    /// Bounds of the exact goodness (score, or −score for KL) of an entry whose phase-1 sum
    /// is `sum` (under L1 the f32 sum of min(q̃, d̃); see the module docs for the bound).
    ///
    /// L1: the exact score is P = Σc min(q, d) (= −½ Σc(|q−d| − q − d) for positive values).
    /// Each term min(q̃, d̃) is within a relative u_v of min(q, d) (min is monotone in both
    /// arguments, q̃ is within 2⁻²⁴ of q and d̃ within u_v of d), plus the absolute A = 2⁻¹³²
    /// of values below the normal ranges; f32 recursive summation of at most n positive terms
    /// (n = query words) errs by at most γₙ = nu/(1 − nu) of their sum (Higham, *Accuracy and
    /// Stability of Numerical Algorithms*, 2nd ed., §4.2). So |t − P| ≤ g·P + 2nA with
    /// g = u_v + γₙ(1 + u_v), hence |t − P| ≤ g/(1 − g)·t + 4nA. [`ScoringType::score`]'s own
    /// f64 evaluation adds 4(n_q + n_e + 4)·2⁻⁵²·(‖q‖₁ + ‖d‖₁).
    #[inline]
    fn bounds(&self, sum: f64, e: &EntryStats, q: &QueryStats) -> (f64, f64) {
        let qn = &q.stats;
        let n = qn.words as f64 + e.words as f64 + 8.0;
        // Absolute error per word from values below bfloat16's normal range.
        let a = q.max * VALUE_ABS + q.max.sqrt() * VALUE_ABS.sqrt() + VALUE_ABS;
        let err = match self.scoring {
            ScoringType::L1 => {
                let nq = qn.words as f64;
                if nq * F32_UNIT >= 0.25 {
                    // γₙ is no bound this far (2²² query words or more): no pruning.
                    f64::INFINITY
                } else {
                    let gamma = nq * F32_UNIT / (1.0 - nq * F32_UNIT);
                    let g = VALUE_UNIT + gamma * (1.0 + VALUE_UNIT);
                    let f64_part =
                        4.0 * (nq + e.words as f64 + 4.0) * F64_UNIT * (qn.norm1 + e.norm1);
                    g / (1.0 - g) * sum + 4.0 * nq * VALUE_ABS + f64_part
                }
            }
            ScoringType::Kl => {
                // mag bounds Σc q|p| and the magnitudes of `ScoringType::score`'s terms.
                let mag = qn.norm1 * (2.0 * qn.max_abs_ln + e.max_abs_ln + 2.0 * LOG_EPS.abs());
                let values = if q.negative {
                    VALUE_UNIT * mag
                } else {
                    // Every p̃ ≥ 0: relative to the sum.
                    VALUE_UNIT / (1.0 - VALUE_UNIT) * sum.abs()
                };
                4.0 * values + 4.0 * n * F64_UNIT * mag + e.words as f64 * a
            }
            // Non-negative terms: relative to the sum, covering the stored values' rounding,
            // the f64 summation here and in `ScoringType::score`.
            _ => {
                let g = VALUE_UNIT + 2.0 * n * F64_UNIT;
                g / (1.0 - g) * sum.abs() + e.words as f64 * a
            }
        };
        match self.scoring {
            ScoringType::L2 => (l2_from_dot(sum - err), l2_from_dot(sum + err)),
            ScoringType::ChiSquare => (2.0 * (sum - err), 2.0 * (sum + err)),
            ScoringType::Kl => {
                let kl = q.kl_all_missing - sum;
                (-(kl + err), -(kl - err))
            }
            ScoringType::L1 | ScoringType::Bhattacharyya | ScoringType::Dot => {
                (sum - err, sum + err)
            }
        }
    }

    /// Adds `term(query value, posting value)` to `sums[slot − lo]` and 1 to
    /// `counts[slot − lo]` for every slot in `lo..lo + sums.len()` (`lo` a multiple of
    /// [`BLOCK`]) in the posting list of each query word, in increasing word id. Returns
    /// whether any of those lists holds a negative value.
    #[inline(always)]
    fn accumulate(
        &self,
        bow: &BowVector,
        sums: &mut [f64],
        counts: &mut [u32],
        lo: usize,
        term: impl Fn(f64, f64) -> f64,
    ) -> bool {
        let limit = lo + sums.len();
        let mut negative = false;
        self.for_each_list(bow, |q, list| {
            negative |= list.has_negative();
            if let Some(dense) = list.dense() {
                // Absent slots hold 0, whose term is 0 under every scoring.
                let m = dense.len().min(limit).max(lo) - lo;
                for ((s, c), &d) in sums[..m]
                    .iter_mut()
                    .zip(&mut counts[..m])
                    .zip(&dense[lo..lo + m])
                {
                    *s += term(q, d as f64);
                    *c += (d != 0.0) as u32;
                }
                return;
            }
            list.for_each_run(lo, self.cut(limit), |base, postings| {
                let base = base - lo;
                let (sums, counts) = (&mut sums[base..], &mut counts[base..]);
                for &p in postings {
                    sums[p.offset()] += term(q, p.value() as f64);
                    counts[p.offset()] += 1;
                }
            });
        });
        negative
    }

    /// L1's phase 1: adds min(q̃, d̃) in f32 to `mins[slot − lo]` for every slot in
    /// `lo..limit` (`lo` a multiple of [`BLOCK`]) in the posting list of each query word, q̃ being the query value rounded to f32 (at least
    /// f32's least subnormal, so that every term is positive). `mins` holds whole blocks of
    /// [`BLOCK`] slots. Summing in f32 needs no conversion per posting and keeps the sums of a
    /// 10,000-entry database within the L1 data cache; [`bounds`](Self::bounds) accounts for
    /// the rounding.
    #[inline(always)]
    fn accumulate_l1(&self, bow: &BowVector, mins: &mut [f32], lo: usize, limit: usize) {
        self.for_each_list(bow, |q, list| {
            self.add_l1_list(mins, lo, limit, l1_query_value(q), list)
        });
    }

    /// Adds min(q̃, d̃) to `mins[slot − lo]` for every slot of `list` in `lo..limit` (see
    /// [`accumulate_l1`](Self::accumulate_l1)).
    #[inline(always)]
    pub(super) fn add_l1_list(
        &self,
        mins: &mut [f32],
        lo: usize,
        limit: usize,
        q: f32,
        list: &PostingList,
    ) {
        // min(q̃, d) for positive, non-NaN values: one `minss`, without `f32::min`'s NaN
        // handling.
        #[inline(always)]
        fn min(q: f32, d: f32) -> f32 {
            if q < d {
                q
            } else {
                d
            }
        }
        if let Some(dense) = list.dense() {
            // Absent slots hold 0: min(q̃, 0) = 0.
            let m = dense.len().min(limit).max(lo) - lo;
            for (s, &d) in mins[..m].iter_mut().zip(&dense[lo..lo + m]) {
                *s += min(q, d);
            }
            return;
        }
        list.for_each_run(lo, self.cut(limit), |base, postings| {
            let base = base - lo;
            // `mins` holds whole blocks, so this always succeeds; as a fixed-size array
            // the block is indexed by a 16-bit offset without a bounds check.
            let Some(block) = mins
                .get_mut(base..base + BLOCK)
                .and_then(|b| <&mut [f32; BLOCK]>::try_from(b).ok())
            else {
                debug_assert!(false, "mins holds whole blocks");
                return;
            };
            for &p in postings {
                block[p.offset()] += min(q, p.value());
            }
        });
    }

    /// The number of slots holding ids below `max_id` (all of them for `None`).
    fn slot_limit(&self, max_id: Option<EntryId>) -> usize {
        match max_id {
            Some(m) => self.slot_ids.partition_point(|&id| id < m),
            None => self.slot_ids.len(),
        }
    }

    /// The slot limit to cut posting lists at when only the slots below `limit` are summed.
    #[inline]
    fn cut(&self, limit: usize) -> Option<usize> {
        (limit < self.slot_ids.len()).then_some(limit)
    }

    /// Calls `f(query value, posting list)` for each query word that has a list, in
    /// increasing word id.
    #[inline(always)]
    fn for_each_list(&self, bow: &BowVector, mut f: impl FnMut(f64, &PostingList)) {
        // Look every list up first (independent hash probes overlap), then walk them with the
        // list four ahead already requested (`PostingList::prefetch`: the query is bound by
        // memory latency; this took the 10,000-keyframe loop-detector query from 3.0 to
        // 1.9 ms).
        let lists: Vec<(f64, &PostingList)> = bow
            .entries()
            .iter()
            .filter_map(|&(word, q)| self.index.get(word).map(|l| (q, l)))
            .collect();
        for (k, &(q, list)) in lists.iter().enumerate() {
            if let Some(&(_, next)) = lists.get(k + 4) {
                next.prefetch();
            }
            f(q, list);
        }
    }
}
