//! Querying the database: approximate accumulation over compact postings, then exact
//! re-scoring of the candidates the approximation cannot separate.
//!
//! **Phase 1 (accumulate).** For each query word (value q), the word's posting list is walked
//! and a per-entry accumulator (a dense array indexed by slot, reused across queries through a
//! per-thread scratch buffer) gets the word's term, computed in f64 from the posting's f32
//! value d̃, and a common-word count (exact):
//!
//! | scoring | term per common word | score from the sum S |
//! |---|---|---|
//! | L1 | \|q−d\| − \|q\| − \|d\| | −S/2 |
//! | L2 | q·d | 1 if S ≥ 1, else 1 − √(1 − S) |
//! | χ² | q·d/(q+d) | 2·S |
//! | KL | q·p with p = ln d − ln ε stored instead of d | M − S, M = Σ over all query words of q(ln q − ln ε) |
//! | Bhattacharyya | √(q·d) | S |
//! | Dot | q·d | S |
//!
//! (KL rearranges DBoW2's Σc q ln(q/d) + Σ_{q∖d} q(ln q − ln ε) as M − Σc q(ln d − ln ε), so
//! that no logarithm is taken per posting.)
//!
//! **Phase 2 (exact).** Storing f32 values perturbs each term by a relative 2⁻²⁴ at most, so
//! each entry's exact score lies within a bound E of its phase-1 score:
//! E = 4(2⁻²⁴ + (n_q + n_e + 4)·2⁻⁵²)·mag + n_e·A, where mag bounds the sum of the terms'
//! magnitudes (L1: 2(‖q‖₁+‖d‖₁); L2, Dot: ‖q‖₂‖d‖₂; χ²: ‖q‖₁+‖d‖₁; Bhattacharyya:
//! √(‖q‖₁‖d‖₁); KL: ‖q‖₁(2 max|ln q| + max|ln d| + 2|ln ε|)), the n·2⁻⁵² part covers f64
//! rounding in both computations and A the absolute error of values below f32's normal range.
//! With θ the N-th best lower bound, every entry of the exact top N has an upper bound ≥ θ;
//! those candidates are re-scored with [`ScoringType::score`] on the entries' f64 vectors,
//! sorted, and the best N returned. So the scores are exactly `ScoringType::score`'s and the
//! entries exactly a brute-force scoring's; only the candidates within ~1e-7 of the N-th
//! score pay an O(|q| + |d|) merge. With `max_results = 0` (all) every candidate is re-scored.
//!
//! Entries are filtered by: at least one common word (at least [`MIN_COMMON_WORDS`] for χ²
//! and Bhattacharyya), present, id below `max_id`. Posting lists are sorted by slot, so
//! `max_id` cuts each list at a binary-searched prefix.

use std::cell::RefCell;

use rayon::prelude::*;

use super::inverted_index::PostingList;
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

/// A candidate: bounds of its "goodness" (the score, negated for KL, so higher is better),
/// then its exact score once re-scored.
#[derive(Clone, Copy)]
struct Candidate {
    low: f64,
    high: f64,
    score: f64,
    slot: u32,
    count: u32,
}

/// Per-thread buffers reused across queries.
#[derive(Default)]
struct Scratch {
    /// Phase-1 sum per slot.
    sums: Vec<f64>,
    /// Common words per slot.
    counts: Vec<u32>,
    candidates: Vec<Candidate>,
}

thread_local! {
    /// The calling thread's query buffers (sized to the largest database it has queried).
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Magnitudes of the query vector used in the error bound.
struct QueryStats {
    stats: EntryStats,
    /// Largest value.
    max: f64,
    /// M: Σ q(ln q − ln ε) (KL only).
    kl_all_missing: f64,
}

const F32_UNIT: f64 = 1.0 / (1u64 << 24) as f64; // 2⁻²⁴
const F64_UNIT: f64 = f64::EPSILON; // 2⁻⁵²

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
    /// O(|q| + |d|) merge per re-scored candidate (see the [module docs](self)).
    pub fn query(
        &self,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    ) -> Result<Vec<QueryResult>> {
        self.check_bow(bow, "query")?;
        Ok(SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut scratch) => self.query_with(&mut scratch, bow, max_results, max_id),
            Err(_) => self.query_with(&mut Scratch::default(), bow, max_results, max_id),
        }))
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

    fn query_with(
        &self,
        scratch: &mut Scratch,
        bow: &BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    ) -> Vec<QueryResult> {
        let limit = match max_id {
            Some(m) => self.slot_ids.partition_point(|&id| id < m),
            None => self.slot_ids.len(),
        };
        let (sums, counts) = (&mut scratch.sums, &mut scratch.counts);
        sums.clear();
        sums.resize(limit, 0.0);
        counts.clear();
        let min_common = match self.scoring {
            ScoringType::ChiSquare | ScoringType::Bhattacharyya => MIN_COMMON_WORDS,
            _ => 1,
        };
        // Under L1 (the default) the common-word counts are not accumulated: every term
        // −2·min(q, d) of a present word is strictly negative (query and posting values are
        // positive), so an entry shares a word with the query exactly when its sum is
        // non-zero, and its count is taken when it is re-scored. The other scorings count.
        let counted = self.scoring != ScoringType::L1;
        if counted {
            counts.resize(limit, 0);
        }
        let (s, c) = (&mut sums[..], &mut counts[..]);
        match self.scoring {
            // −2·min(q, d) = |q − d| − q − d for the positive values of L1 vectors.
            ScoringType::L1 => self.accumulate::<false>(bow, s, c, |q, d| -2.0 * q.min(d)),
            ScoringType::L2 | ScoringType::Dot | ScoringType::Kl => {
                self.accumulate::<true>(bow, s, c, |q, d| q * d)
            }
            ScoringType::ChiSquare => self.accumulate::<true>(bow, s, c, |q, d| q * d / (q + d)),
            ScoringType::Bhattacharyya => self.accumulate::<true>(bow, s, c, |q, d| (q * d).sqrt()),
        }

        let qs = QueryStats {
            stats: EntryStats::of(bow),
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
        for (slot, &sum) in scratch.sums.iter().enumerate() {
            let count = if counted { scratch.counts[slot] } else { 0 };
            let shares = if counted {
                count >= min_common
            } else {
                sum != 0.0
            };
            if shares && self.entries[slot].is_some() {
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
        for c in candidates.iter_mut() {
            let entry = self.entries[c.slot as usize].as_ref().expect("live slot");
            let (score, common) = scoring.score_and_common_words(bow, &entry.bow);
            c.score = score;
            c.count = common;
        }
        let best_first = |a: &Candidate, b: &Candidate| {
            scoring
                .cmp_best_first(a.score, b.score)
                .then(a.slot.cmp(&b.slot))
        };
        if max_results > 0 && candidates.len() > max_results {
            candidates.select_nth_unstable_by(max_results - 1, best_first);
            candidates.truncate(max_results);
        }
        candidates.sort_unstable_by(best_first);
        candidates
            .iter()
            .map(|c| QueryResult {
                entry: self.slot_ids[c.slot as usize],
                score: c.score,
                common_words: c.count,
            })
            .collect()
    }

    /// Bounds of the exact goodness (score, or −score for KL) of an entry whose phase-1 sum
    /// is `sum` (see the module docs for the bound).
    #[inline]
    fn bounds(&self, sum: f64, e: &EntryStats, q: &QueryStats) -> (f64, f64) {
        let qn = &q.stats;
        let mag = match self.scoring {
            ScoringType::L1 => 2.0 * (qn.norm1 + e.norm1),
            ScoringType::L2 | ScoringType::Dot => qn.norm2 * e.norm2,
            ScoringType::ChiSquare => qn.norm1 + e.norm1,
            ScoringType::Bhattacharyya => (qn.norm1 * e.norm1).sqrt(),
            ScoringType::Kl => {
                qn.norm1 * (2.0 * qn.max_abs_ln + e.max_abs_ln + 2.0 * LOG_EPS.abs())
            }
        };
        let r = 4.0 * (F32_UNIT + (qn.words as f64 + e.words as f64 + 4.0) * F64_UNIT);
        // Absolute error per word for values below f32's normal range (2⁻¹⁵⁰ per value).
        let a = q.max * 2f64.powi(-149) + q.max.sqrt() * 2f64.powi(-74) + 2f64.powi(-148);
        let err = r * mag + e.words as f64 * a;
        match self.scoring {
            ScoringType::L1 => (-(sum + err) / 2.0, -(sum - err) / 2.0),
            ScoringType::L2 => (l2_from_dot(sum - err), l2_from_dot(sum + err)),
            ScoringType::ChiSquare => (2.0 * (sum - err), 2.0 * (sum + err)),
            ScoringType::Kl => {
                let kl = q.kl_all_missing - sum;
                (-(kl + err), -(kl - err))
            }
            ScoringType::Bhattacharyya | ScoringType::Dot => (sum - err, sum + err),
        }
    }

    /// Adds `term(query value, posting value)` to `sums` and 1 to `counts` for every slot
    /// below `sums.len()` in the posting list of each query word, in increasing word id.
    #[inline(always)]
    fn accumulate<const COUNT: bool>(
        &self,
        bow: &BowVector,
        sums: &mut [f64],
        counts: &mut [u32],
        term: impl Fn(f64, f64) -> f64,
    ) {
        let n = sums.len();
        let limit = (n < self.slot_ids.len()).then_some(n);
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
            if let Some(dense) = list.dense() {
                // Absent slots hold 0, whose term is 0 under every scoring.
                let m = dense.len().min(n);
                if COUNT {
                    for ((s, c), &d) in sums[..m].iter_mut().zip(&mut counts[..m]).zip(&dense[..m])
                    {
                        *s += term(q, d as f64);
                        *c += (d != 0.0) as u32;
                    }
                } else {
                    for (s, &d) in sums[..m].iter_mut().zip(&dense[..m]) {
                        *s += term(q, d as f64);
                    }
                }
                continue;
            }
            list.for_each_run(limit, |base, offsets, values| {
                let (sums, counts) = (&mut sums[base..], &mut counts[base..]);
                for (&o, &d) in offsets.iter().zip(values) {
                    sums[o as usize] += term(q, d as f64);
                    if COUNT {
                        counts[o as usize] += 1;
                    }
                }
            });
        }
    }
}
