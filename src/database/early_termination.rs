//! Early termination of L1 top-N queries: the longest posting lists of a query are not
//! walked when no entry can reach the top N through them.
//!
//! The idea is MaxScore's (Turtle & Flood, "Query evaluation: strategies and optimizations",
//! *Information Processing & Management* 31(6), 1995): a word contributes at most q to an
//! L1 score Σc min(q, d), so the words whose posting lists are longest (the commonest, of
//! the lowest weights) can together add at most the sum of their query values to any
//! entry. Once that sum is below a score some N entries are known to reach, an entry can
//! enter the top N only with enough score from the other words, and only such entries need
//! an exact score. Thermal keyframes share their common words with most of the database
//! (postings touched per query grow as the database does: 3 % of all postings at 10⁵
//! entries of real statistics), so skipping them is what keeps a query of a million-entry
//! database in milliseconds.
//!
//! It answers L1 queries for a top N of at most [`EARLY_MAX_RESULTS`] (a place-recognition
//! top 5, not a loop detector's top 50), with or without a threshold.
//!
//! # The algorithm (every step exact)
//!
//! With q̃ the query values as phase 1 sums them (f32), lists sorted by increasing length
//! and S_k the sum of q̃ over the lists from the k-th on:
//! 1. **Probe.** The shortest lists, up to 1/8 of the postings the query touches, are summed
//!    into the per-slot f32 accumulators (phase 1 of [`query`](super::query), in another
//!    order). The `max(N, 8)` live entries of the largest sums are scored exactly
//!    ([`ScoringType::score`]); θ, the N-th best of those scores, is a score N entries reach,
//!    so the N-th best score of the database is at least θ.
//! 2. **Walk.** Further lists are summed until S_k(1 + G) + C ≤ ¾θ (at most three quarters
//!    of θ can come from the lists left; G and C as below), then ½θ, then ¼θ, each time
//!    step 3 leaves more entries to score than walking the rest would cost. If every list is walked, or θ is not
//!    defined (fewer than N entries share a word with the probe), the query goes on as
//!    usual.
//! 3. **Select.** An entry's computed exact score is at most t(1 + G) + S_k(1 + G) + C, with
//!    t its phase-1 sum over the walked lists. Entries whose bound is below θ cannot be in
//!    the top N (their score is below the scores of N entries); the others are scored
//!    exactly and the best N returned, ties broken by entry id, as `query` does. If more
//!    entries remain than the postings left over 4096 (an exact score costs about as much
//!    as 4096 postings), or than [`MAX_EXACT`], step 2 goes on to its next stop; after the last,
//!    the rest of the lists is walked and the query goes on as usual.
//!
//! [`query_at_least`](Database::query_at_least) runs the same steps with θ raised to
//! min(threshold, θ₁), θ₁ the best probed score: an entry below both is neither in the
//! thresholded answer nor the best entry of all (whose score is at least θ₁).
//!
//! The constants of the bound are those of phase 1's (see [`query`](super::query)): with n
//! the query's words, u_v the stored values' relative error and γₙ f32 summation's,
//! g = u_v + γₙ(1 + u_v) and G = g/(1 − g) bound the relative error of t, and covers S_k's
//! rounding of the query values (2⁻²⁴ ≤ G); C = 4n·2⁻¹³² (values below bfloat16's normal
//! range) + 4(n + n_e + 4)·2⁻⁵²·(‖q‖₁ + ‖d‖₁) (`ScoringType::score`'s own rounding), with n_e
//! and ‖d‖₁ the largest over the database's entries.

use super::inverted_index::{PostingList, BLOCK};
use super::query::{
    l1_query_value, QueryResult, DENSE_QUERY_MAX_WORDS, F32_UNIT, F64_UNIT, VALUE_ABS, VALUE_UNIT,
};
use super::Database;
use crate::bow::BowVector;
use crate::scoring::ScoringType;

/// Largest top N answered by early termination. Its probe scores max(N, 8) entries exactly
/// before it knows whether it pays: for a top 50 (the loop detector's) on 10⁴ real
/// keyframes, where θ is low and every list ends up walked anyway, that made the query 14 %
/// slower (0.99 ms against 0.87 ms, `benches/loop_closure.rs`), so larger N skip it.
pub(super) const EARLY_MAX_RESULTS: usize = 16;

/// Most entries scored exactly in step 3, whatever the postings left.
pub(super) const MAX_EXACT: usize = 4096;

/// The stops of steps 2 and 3: what the lists left unwalked may add at most, as fractions
/// of θ. A higher fraction skips more lists but leaves more entries to score exactly: on the
/// real-statistics workload of `benches/scale.rs` (10⁵ entries, top 5), ½ walks 57 % of the
/// postings a query touches and scores ~6 entries exactly, ¾ walks 47 % and scores ~10,
/// 0.9 leaves over 4096; where many entries resemble the query (the 100 observations of a
/// place in `benches/query.rs`'s real workload), the first stops leave too many.
const REST_FRACTIONS: [f64; 3] = [0.75, 0.5, 0.25];

/// Scoring an entry exactly (its ~1000 words, read cold, each looked up in the query's dense
/// table) costs about as much as adding this many postings: a stop's entries are scored only
/// if there are fewer than the postings left to walk over this. Measured on `benches/query.rs`
/// (10⁴ entries, top 5, thread CPU time): 512 made the real workload's query 2.1× slower than
/// walking every list (1.23 ms against 0.60 ms: its ~100 near-duplicates per query all
/// pass), 4096 gives 0.65 ms there and 0.38 ms on the Zipf workload (1.17 ms walking every
/// list), 16384 0.68 and 0.44 ms.
const EXACT_COST_POSTINGS: usize = 4096;

#[cfg(test)]
thread_local! {
    /// Queries this thread answered by early termination (for the tests: that it ran).
    pub(super) static TAKEN: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Least number of entries scored exactly to set θ.
const PROBE_MIN: usize = 8;

/// Where [`query_l1_early`](Database::query_l1_early) starts.
#[derive(Clone, Copy, Debug)]
pub(super) enum Start {
    /// From nothing summed: it probes itself.
    Fresh,
    /// The first `lists` lists of [`l1_lists`](Database::l1_lists) are already summed into
    /// the accumulators (step 1 done by the caller: [`query_parallel`]'s per-range probes),
    /// and θ is `theta` (−∞ when undefined).
    ///
    /// [`query_parallel`]: Database::query_parallel
    Probed { lists: usize, theta: f64 },
}

/// The probe of one range of slots for [`query_parallel`](Database::query_parallel): its
/// accumulators after step 1 (whole blocks) and the slots of its largest sums.
pub(super) struct RangeProbe {
    /// Per-slot sums of the probed lists (slot = the range's start + index).
    pub(super) mins: Vec<f32>,
    /// The live slots of the range's `max(N, 8)` largest non-zero sums.
    pub(super) best: Vec<usize>,
}

impl Database {
    /// The top `max_results` (> 0) entries of the slots `lo..limit` under L1, or `None`
    /// when early termination does not apply; every list has then been summed into
    /// `mins[..limit − lo]` (zeroed by the caller, or holding the probe's sums with
    /// [`Start::Probed`]), and phase 1 is complete. `table` is the query's dense table buffer
    /// (all zeros, and left so). `start` says whether step 1 is still to do
    /// ([`Start::Fresh`]) or was done by the caller ([`Start::Probed`], with the θ of the
    /// whole database: see [`query_parallel`](Database::query_parallel), whose ranges share
    /// it, so that a range's best entries below it are left out).
    /// `floor` is the threshold of [`query_at_least`](Database::query_at_least) (−∞ for a
    /// plain query): entries below it are only needed if one is the best of all, so θ is at
    /// least min(floor, θ₁), θ₁ the best probed score (a score the best entry reaches).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn query_l1_early(
        &self,
        mins: &mut [f32],
        table: &mut Vec<f64>,
        bow: &BowVector,
        max_results: usize,
        lo: usize,
        limit: usize,
        start: Start,
        floor: f64,
    ) -> Option<Vec<QueryResult>> {
        debug_assert!(self.scoring == ScoringType::L1 && max_results > 0);
        let n = limit - lo;
        let lists = self.l1_lists(bow);
        let mut walk = |mins: &mut [f32], k: usize| {
            if let Some(&(_, ahead)) = lists.get(k + 4) {
                ahead.prefetch();
            }
            let (q, list) = lists[k];
            self.add_l1_list(mins, lo, limit, q, list);
        };
        let finish = |mins: &mut [f32], from: usize, walk: &mut dyn FnMut(&mut [f32], usize)| {
            for k in from..lists.len() {
                walk(mins, k);
            }
            None
        };

        let walked = match start {
            Start::Fresh => 0,
            Start::Probed { lists, .. } => lists,
        };
        if !self.early_applies(bow) {
            return finish(mins, walked, &mut walk);
        }
        // The bound's constants (see the module docs).
        let nq = bow.len() as f64;
        let gamma = nq * F32_UNIT / (1.0 - nq * F32_UNIT);
        let g = VALUE_UNIT + gamma * (1.0 + VALUE_UNIT);
        let grow = 1.0 + g / (1.0 - g);
        let q_norm1: f64 = bow.entries().iter().map(|&(_, q)| q.abs()).sum();
        let c = 4.0 * nq * VALUE_ABS
            + 4.0
                * (nq + self.largest.words as f64 + 4.0)
                * F64_UNIT
                * (q_norm1 + self.largest.norm1);
        // S_k for every k.
        let mut rest = vec![0.0f64; lists.len() + 1];
        for k in (0..lists.len()).rev() {
            rest[k] = rest[k + 1] + lists[k].0 as f64;
        }

        // 1. Probe (unless the caller did).
        let (mut k, theta) = match start {
            Start::Fresh => {
                let k = probe(&lists, mins, &mut walk);
                if k == lists.len() {
                    return None;
                }
                let best = self.best_sums(&mins[..n], lo, max_results.max(PROBE_MIN));
                let theta = match self.probe_theta(&best, table, bow, max_results) {
                    Some((nth, best)) => nth.max(floor.min(best)),
                    None => f64::NEG_INFINITY,
                };
                (k, theta)
            }
            Start::Probed { lists: k, theta } => (k, theta),
        };
        if k == lists.len() {
            return None;
        }
        if theta == f64::NEG_INFINITY {
            return finish(mins, k, &mut walk);
        }
        if table.len() < self.word_count as usize {
            table.resize(self.word_count as usize, 0.0);
        }
        for &(w, q) in bow.entries() {
            table[w as usize] = q;
        }
        let score = |slot: usize| {
            let entry = self.entries[slot].as_ref().expect("live slot");
            ScoringType::L1.score_and_common_words_dense(bow, table, &entry.bow)
        };

        // Postings of the lists from the k-th on.
        let mut left = vec![0usize; lists.len() + 1];
        for k in (0..lists.len()).rev() {
            left[k] = left[k + 1] + lists[k].1.len();
        }
        // 2 and 3 at each stop: walk until the lists left can add at most that fraction of
        // θ, then count the entries whose bound reaches θ (bound ≥ θ ⇔
        // t ≥ (θ − S_k·grow − c)/grow); score them exactly if that costs less than walking
        // the rest, else go on to the next stop.
        let mut result = None;
        for &fraction in &REST_FRACTIONS {
            while k < lists.len() && rest[k] * grow + c > theta * fraction {
                walk(mins, k);
                k += 1;
            }
            if k == lists.len() {
                break;
            }
            let allowed = (left[k] / EXACT_COST_POSTINGS).min(MAX_EXACT);
            let t = (theta - rest[k] * grow - c) / grow;
            let mut exact = Vec::new();
            for (rel, &m) in mins[..n].iter().enumerate() {
                if m as f64 >= t && self.entries[lo + rel].is_some() {
                    exact.push(lo + rel);
                    if exact.len() > allowed {
                        break;
                    }
                }
            }
            if exact.len() > allowed {
                continue;
            }
            let mut scored: Vec<(f64, u32, usize)> = exact
                .into_iter()
                .map(|slot| {
                    let (s, common) = score(slot);
                    (s, common, slot)
                })
                .collect();
            scored.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.2.cmp(&b.2)));
            scored.truncate(max_results);
            result = Some(
                scored
                    .into_iter()
                    .map(|(score, common_words, slot)| QueryResult {
                        entry: self.slot_ids[slot],
                        score,
                        common_words,
                    })
                    .collect(),
            );
            break;
        }
        for &(w, _) in bow.entries() {
            table[w as usize] = 0.0;
        }
        match result {
            Some(r) => {
                #[cfg(test)]
                TAKEN.with(|t| t.set(t.get() + 1));
                Some(r)
            }
            None => finish(mins, k, &mut walk),
        }
    }

    /// Whether the bound of the module docs holds for `bow` (γₙ is no bound from 2²² query
    /// words on) and its exact scores can use the dense query table.
    pub(super) fn early_applies(&self, bow: &BowVector) -> bool {
        (bow.len() as f64) * F32_UNIT < 0.25 && self.word_count as usize <= DENSE_QUERY_MAX_WORDS
    }

    /// The query's words that have a posting list, with their phase-1 values, shortest list
    /// first.
    pub(super) fn l1_lists(&self, bow: &BowVector) -> Vec<(f32, &PostingList)> {
        let mut lists: Vec<(f32, &PostingList)> = bow
            .entries()
            .iter()
            .filter_map(|&(w, q)| self.index.get(w).map(|l| (l1_query_value(q), l)))
            .collect();
        lists.sort_by_key(|&(_, l)| l.len());
        lists
    }

    /// θ of step 1 from the live slots `probe` (the largest probed sums): the N-th best exact
    /// score among them, and the best of them, or `None` when there are fewer than N.
    /// `table` as in [`query_l1_early`](Self::query_l1_early).
    fn probe_theta(
        &self,
        probe: &[usize],
        table: &mut Vec<f64>,
        bow: &BowVector,
        max_results: usize,
    ) -> Option<(f64, f64)> {
        if probe.len() < max_results {
            return None;
        }
        if table.len() < self.word_count as usize {
            table.resize(self.word_count as usize, 0.0);
        }
        for &(w, q) in bow.entries() {
            table[w as usize] = q;
        }
        let mut probed: Vec<f64> = probe
            .iter()
            .map(|&slot| {
                let entry = self.entries[slot].as_ref().expect("live slot");
                ScoringType::L1
                    .score_and_common_words_dense(bow, table, &entry.bow)
                    .0
            })
            .collect();
        for &(w, _) in bow.entries() {
            table[w as usize] = 0.0;
        }
        probed.sort_unstable_by(|a, b| b.total_cmp(a));
        Some((probed[max_results - 1], probed[0]))
    }

    /// Step 1 over the slots `lo..limit` of one range (`lo` a multiple of [`BLOCK`]), for
    /// [`query_parallel`](Database::query_parallel): the number of lists probed (the same
    /// for every range: [`probe`] chooses them from the lengths of whole lists), the range's
    /// sums of them and its best slots. `lists` is [`l1_lists`](Self::l1_lists)'s; `mins`
    /// holds whole blocks of at least `limit − lo` slots, the first `limit − lo` zero.
    pub(super) fn probe_range(
        &self,
        lists: &[(f32, &PostingList)],
        max_results: usize,
        lo: usize,
        limit: usize,
        mut mins: Vec<f32>,
    ) -> (usize, RangeProbe) {
        let n = limit - lo;
        debug_assert!(mins.len() >= n.div_ceil(BLOCK) * BLOCK);
        let mut walk = |mins: &mut [f32], k: usize| {
            if let Some(&(_, ahead)) = lists.get(k + 4) {
                ahead.prefetch();
            }
            let (q, list) = lists[k];
            self.add_l1_list(mins, lo, limit, q, list);
        };
        let k = probe(lists, &mut mins, &mut walk);
        let best = self.best_sums(&mins[..n], lo, max_results.max(PROBE_MIN));
        (k, RangeProbe { mins, best })
    }

    /// θ of the whole database from the probes of its ranges: the N-th best exact score of
    /// all their best slots, −∞ when undefined. It is a score N entries reach, and (ties of
    /// sums aside) at least the θ of one probe over every slot ([`Start::Fresh`]'s), since
    /// that probe's `max(N, 8)` best slots are among the ranges' best. `table` as in
    /// [`query_l1_early`](Self::query_l1_early).
    pub(super) fn ranges_theta(
        &self,
        probes: &[RangeProbe],
        table: &mut Vec<f64>,
        bow: &BowVector,
        max_results: usize,
    ) -> f64 {
        let slots: Vec<usize> = probes.iter().flat_map(|p| p.best.iter().copied()).collect();
        self.probe_theta(&slots, table, bow, max_results)
            .map_or(f64::NEG_INFINITY, |(nth, _)| nth)
    }

    /// The slots of the `m` largest non-zero sums among the live slots of `mins` (slot =
    /// `lo` + index), in no particular order.
    fn best_sums(&self, mins: &[f32], lo: usize, m: usize) -> Vec<usize> {
        // (sum, slot), the smallest first once full.
        let mut best: Vec<(f32, usize)> = Vec::with_capacity(m + 1);
        let mut floor = 0.0f32;
        for (rel, &v) in mins.iter().enumerate() {
            if v > floor && self.entries[lo + rel].is_some() {
                let at = best.partition_point(|&(b, _)| b < v);
                best.insert(at, (v, lo + rel));
                if best.len() > m {
                    best.remove(0);
                }
                if best.len() == m {
                    floor = best[0].0;
                }
            }
        }
        best.into_iter().map(|(_, slot)| slot).collect()
    }
}

/// Step 1's walk: `walk(mins, k)` for the shortest lists, up to 1/8 of the postings the query
/// touches; returns the number of lists walked.
fn probe(
    lists: &[(f32, &PostingList)],
    mins: &mut [f32],
    walk: &mut impl FnMut(&mut [f32], usize),
) -> usize {
    let touched: usize = lists.iter().map(|(_, l)| l.len()).sum();
    let (mut k, mut walked) = (0, 0);
    while k < lists.len() && walked + lists[k].1.len() <= touched / 8 {
        walked += lists[k].1.len();
        walk(mins, k);
        k += 1;
    }
    k
}
