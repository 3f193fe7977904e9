//! Scoring of bag-of-words vectors: the six DBoW2 scorings.
//!
//! Formulas (DBoW2 `ScoringObject.cpp`, identical in DBoW3; Σc is a sum over the words
//! present in both vectors v and w; the sums run in increasing word id). Vectors are
//! normalised before scoring: L1 for every scoring except L2 (L2 norm) and Dot (none), see
//! [`ScoringType::normalisation`].
//!
//! | scoring | s(v, w) | range (v, w normalised, non-negative) | better |
//! |---|---|---|---|
//! | L1 | −½ Σc(\|vᵢ−wᵢ\| − \|vᵢ\| − \|wᵢ\|) = 1 − ½‖v−w‖₁ | [0, 1] | higher |
//! | L2 | d = Σc vᵢwᵢ; 1 if d ≥ 1, else 1 − √(1 − d) | [0, 1] | higher |
//! | χ² | 2 Σc vᵢwᵢ/(vᵢ+wᵢ) (terms with vᵢ+wᵢ = 0 skipped) | [0, 1] | higher |
//! | KL | Σc vᵢ ln(vᵢ/wᵢ) + Σ_{i∈v∖w} vᵢ(ln vᵢ − ln ε), ε = `f64::EPSILON` | ≥ 0 (see below) | **lower** |
//! | Bhattacharyya | Σc √(vᵢwᵢ) | [0, 1] | higher |
//! | Dot | Σc vᵢwᵢ | ≥ 0, unbounded | higher |
//!
//! Notes, all following DBoW2:
//! - L2's `1 − √(1 − d)` has an infinite slope at d = 1: a rounding error of 1e-16 in d moves
//!   the self-score of a vector from 1 to about 1 − 1e-8. The clamp `d ≥ 1 → 1` only catches
//!   sums that round above 1.
//! - KL is the only divergence: 0 for identical vectors, larger is worse, not symmetric and
//!   not scaled. Words of v missing from w count as if w held ε there; by Gibbs' inequality
//!   KL ≥ −ln(1 + m·ε) where m is the number of such words, i.e. ≥ 0 up to m·2.2e-16.
//!   Words of w missing from v add nothing.
//! - KL terms with vᵢ = 0 or wᵢ = 0 are skipped, χ² terms with vᵢ + wᵢ = 0 are skipped.
//! - Dot is the only scoring for which a vector's score with itself is not necessarily the
//!   best (v = (0.9, 0.1) scores 0.82 with itself but 0.9 with w = (1, 0)). With DBoW2's
//!   BINARY weighting every value is 1 and Dot counts the common words.

use std::cmp::Ordering;

use serde::{Deserialize, Serialize};

use crate::bow::BowVector;
// Defined beside `BowVector::normalise` so that `bow` does not depend on `scoring`.
pub use crate::bow::Normalisation;

/// ln ε with ε = `f64::EPSILON` = 2⁻⁵², the stand-in value KL uses for words missing from the
/// second vector (DBoW2's `GeneralScoring::LOG_EPS = log(DBL_EPSILON)`).
pub const LOG_EPS: f64 = -36.04365338911715;

/// The scoring used to compare two bag-of-words vectors; the numeric codes are DBoW2's
/// `ScoringType` (as written in `ORBvoc.txt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum ScoringType {
    /// s = 1 − ½‖v − w‖₁ over L1-normalised vectors; in [0, 1], higher is better (default).
    #[default]
    L1 = 0,
    /// s = 1 − √(1 − Σc vᵢwᵢ) over L2-normalised vectors (1 when the sum reaches 1); in
    /// [0, 1], higher is better.
    L2 = 1,
    /// s = 2 Σc vᵢwᵢ/(vᵢ + wᵢ) over L1-normalised vectors; in [0, 1], higher is better.
    ChiSquare = 2,
    /// Kullback–Leibler divergence Σc vᵢ ln(vᵢ/wᵢ) + Σ_{i∈v∖w} vᵢ(ln vᵢ − ln ε) over
    /// L1-normalised vectors; **lower is better** (0 for identical vectors), not symmetric.
    Kl = 3,
    /// s = Σc √(vᵢwᵢ) over L1-normalised vectors; in [0, 1], higher is better.
    Bhattacharyya = 4,
    /// s = Σc vᵢwᵢ, unnormalised; higher is better.
    Dot = 5,
}

impl ScoringType {
    /// The normalisation the vectors get before this scoring.
    pub fn normalisation(self) -> Normalisation {
        match self {
            ScoringType::L2 => Normalisation::L2,
            ScoringType::Dot => Normalisation::None,
            _ => Normalisation::L1,
        }
    }

    /// DBoW2's numeric code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The scoring for a DBoW2 numeric code.
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0 => Self::L1,
            1 => Self::L2,
            2 => Self::ChiSquare,
            3 => Self::Kl,
            4 => Self::Bhattacharyya,
            5 => Self::Dot,
            _ => return None,
        })
    }

    /// All six scorings, in code order.
    pub const ALL: [ScoringType; 6] = [
        ScoringType::L1,
        ScoringType::L2,
        ScoringType::ChiSquare,
        ScoringType::Kl,
        ScoringType::Bhattacharyya,
        ScoringType::Dot,
    ];

    /// True when a higher score means more similar vectors: every scoring but KL, which is a
    /// divergence (lower is better).
    pub fn higher_is_better(self) -> bool {
        !matches!(self, ScoringType::Kl)
    }

    /// Orders two scores best first: `Ordering::Less` when `a` is better than `b` (higher, or
    /// lower for KL). Uses `f64::total_cmp`, so it is a total order even with NaN.
    pub fn cmp_best_first(self, a: f64, b: f64) -> Ordering {
        if self.higher_is_better() {
            b.total_cmp(&a)
        } else {
            a.total_cmp(&b)
        }
    }

    /// True when a vector's score with itself is the best score it can get against any
    /// vector: every scoring but Dot (for normalised, non-negative vectors).
    pub fn self_score_is_best(self) -> bool {
        !matches!(self, ScoringType::Dot)
    }

    /// The score of `a` against `b` with DBoW2's formula for this scoring (see the
    /// [module docs](self)). Both vectors must already be normalised as
    /// [`normalisation`](Self::normalisation) says; this function does not normalise.
    ///
    /// Walks the two sorted sparse vectors together, accumulating in increasing word id, in
    /// f64, exactly as DBoW2's `ScoringObject.cpp` does, so the results are DBoW2's to the
    /// last bit. Symmetric for every scoring but KL (where `a` is the query v and `b` the
    /// reference w): bit for bit for L2, χ², Bhattacharyya and Dot, to rounding (~1e-16 per
    /// common word) for L1, whose term `|v−w| − |v| − |w|` is evaluated left to right.
    /// O(|a| + |b|).
    pub fn score(self, a: &BowVector, b: &BowVector) -> f64 {
        self.score_and_common_words(a, b).0
    }

    /// [`score`](Self::score) (the same computation, so the same bits) and the number of
    /// words present in both vectors.
    pub(crate) fn score_and_common_words(self, a: &BowVector, b: &BowVector) -> (f64, u32) {
        self.common_score(Merge(a, b))
    }

    /// [`score_and_common_words`](Self::score_and_common_words)`(q, b)`, bit for bit, with the
    /// query also given as a dense table (`q_dense[word]` = its value in `q`, 0 where absent;
    /// every value of `q` must be positive): `b`'s words are walked in increasing id and each
    /// common word's term is added in that order, exactly the merge's sum. O(|b|) steps with
    /// no dependency between them but the sum, instead of the merge's O(|q| + |b|) dependent
    /// steps. KL (whose sum also runs over the query's missing words), and a `b` with a word
    /// outside the table, are merged.
    pub(crate) fn score_and_common_words_dense(
        self,
        q: &BowVector,
        q_dense: &[f64],
        b: &BowVector,
    ) -> (f64, u32) {
        let fits = b
            .entries()
            .last()
            .is_none_or(|&(w, _)| (w as usize) < q_dense.len());
        if fits {
            self.common_score(Dense { q, q_dense, b })
        } else {
            self.common_score(Merge(q, b))
        }
    }

    /// The score and number of common words from a [`CommonSum`].
    #[inline(always)]
    fn common_score(self, common: impl CommonSum) -> (f64, u32) {
        match self {
            ScoringType::L1 => {
                let (s, n) = common.sum(|v, w| (v - w).abs() - v.abs() - w.abs());
                // 0 − s, not −s: a sum of +0 terms gives +0, not −0 (which sorts below +0).
                ((0.0 - s) / 2.0, n)
            }
            ScoringType::L2 => {
                let (s, n) = common.sum(|v, w| v * w);
                (l2_from_dot(s), n)
            }
            ScoringType::ChiSquare => {
                let (s, n) = common.sum(|v, w| if v + w != 0.0 { v * w / (v + w) } else { 0.0 });
                (2.0 * s, n)
            }
            ScoringType::Kl => common.kl(),
            ScoringType::Bhattacharyya => common.sum(|v, w| (v * w).sqrt()),
            ScoringType::Dot => common.sum(|v, w| v * w),
        }
    }
}

/// A query vector v and a database vector w, seen two ways: the sum over their common words
/// of a term, and DBoW2's KL of v from w.
trait CommonSum {
    /// Σ over the words present in both of `term(vᵢ, wᵢ)`, in increasing word id, and the
    /// number of such words.
    fn sum(&self, term: impl Fn(f64, f64) -> f64) -> (f64, u32);
    /// [`kl`]`(v, w)`.
    fn kl(&self) -> (f64, u32);
}

/// Two sparse vectors, merged ([`sum_common`]).
struct Merge<'a>(&'a BowVector, &'a BowVector);

impl CommonSum for Merge<'_> {
    #[inline(always)]
    fn sum(&self, term: impl Fn(f64, f64) -> f64) -> (f64, u32) {
        sum_common(self.0, self.1, term)
    }
    fn kl(&self) -> (f64, u32) {
        kl(self.0, self.1)
    }
}

/// The query sparse and as a dense table, and a sparse vector whose words all index the table.
struct Dense<'a> {
    q: &'a BowVector,
    q_dense: &'a [f64],
    b: &'a BowVector,
}

/// Words of `b` gathered per step of [`Dense`]'s sum.
const GATHER: usize = 64;

impl CommonSum for Dense<'_> {
    /// In two passes per run of [`GATHER`] words of `b`, both branch-free: the first looks
    /// each word up in the table and appends its pair (v, w) to a buffer, advancing the
    /// buffer's end only when the word is in the query (v ≠ 0); the second adds the terms of
    /// the gathered pairs in order. The sum is that of the common words' terms in increasing
    /// word id, as [`sum_common`]'s; only the common words are on the chain of dependent
    /// additions (a third to a half of a keyframe's words against a revisit, fewer against
    /// another place), and no term is evaluated for an absent word.
    #[inline(always)]
    fn sum(&self, term: impl Fn(f64, f64) -> f64) -> (f64, u32) {
        let mut sum = 0.0;
        let mut n = 0;
        let mut vs = [0.0f64; GATHER];
        let mut ws = [0.0f64; GATHER];
        for run in self.b.entries().chunks(GATHER) {
            let mut m = 0;
            for &(word, w) in run {
                let v = self.q_dense[word as usize];
                vs[m] = v;
                ws[m] = w;
                m += (v != 0.0) as usize;
            }
            for (&v, &w) in vs[..m].iter().zip(&ws[..m]) {
                sum += term(v, w);
            }
            n += m as u32;
        }
        (sum, n)
    }
    fn kl(&self) -> (f64, u32) {
        kl(self.q, self.b)
    }
}

/// DBoW2's L2 score from the dot product d of two L2-normalised vectors: 1 if d ≥ 1 (rounding),
/// else 1 − √(1 − d).
pub(crate) fn l2_from_dot(d: f64) -> f64 {
    if d >= 1.0 {
        1.0
    } else {
        1.0 - (1.0 - d).sqrt()
    }
}

/// Σ over the words present in both vectors of `term(vᵢ, wᵢ)`, in increasing word id, and
/// the number of such words.
///
/// The merge is branch-free: each step evaluates `term` on the current pair, adds it when the
/// word ids are equal and `+0.0` otherwise, and advances the side(s) with the smaller id. The
/// sums are bit-identical to adding only the common words' terms in the same order: x + (+0.0)
/// = x for every x but −0.0, and a sum that starts at +0.0 never becomes −0.0 under
/// round-to-nearest; a term that is not finite on a non-common pair is discarded by the
/// selection, never added. This takes the unpredictable "equal / less / greater" branch out
/// of the merge (about 1900 steps for two ~940-word vectors); the database re-scores its
/// candidates through [`ScoringType::score_and_common_words_dense`] instead, which also
/// drops the dependency between steps.
fn sum_common(a: &BowVector, b: &BowVector, term: impl Fn(f64, f64) -> f64) -> (f64, u32) {
    let (a, b) = (a.entries(), b.entries());
    let (mut i, mut j) = (0, 0);
    let mut sum = 0.0;
    let mut n = 0;
    while i < a.len() && j < b.len() {
        let ((wa, va), (wb, vb)) = (a[i], b[j]);
        let t = term(va, vb);
        let equal = wa == wb;
        sum += if equal { t } else { 0.0 };
        n += equal as u32;
        i += (wa <= wb) as usize;
        j += (wb <= wa) as usize;
    }
    (sum, n)
}

/// DBoW2's KL: one pass over v's words in increasing id; a common word adds vᵢ ln(vᵢ/wᵢ)
/// (skipped when either is 0), a word of v missing from w adds vᵢ(ln vᵢ − ln ε) (skipped when
/// vᵢ = 0). Also returns the number of words present in both.
fn kl(v: &BowVector, w: &BowVector) -> (f64, u32) {
    let (v, w) = (v.entries(), w.entries());
    let mut j = 0;
    let mut sum = 0.0;
    let mut n = 0;
    for &(word, vi) in v {
        while j < w.len() && w[j].0 < word {
            j += 1;
        }
        if j < w.len() && w[j].0 == word {
            let wi = w[j].1;
            if vi != 0.0 && wi != 0.0 {
                sum += vi * (vi / wi).ln();
            }
            n += 1;
            j += 1;
        } else if vi != 0.0 {
            sum += vi * (vi.ln() - LOG_EPS);
        }
    }
    (sum, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bow(pairs: &[(u32, f64)]) -> BowVector {
        BowVector::from_sorted(pairs.to_vec()).unwrap()
    }

    const TOL: f64 = 1e-12;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= TOL * b.abs().max(1.0)
    }

    /// v and w share words 2 and 3; word 1 is only in v, word 4 only in w. Both L1-normalised.
    fn pair() -> (BowVector, BowVector) {
        (
            bow(&[(1, 0.5), (2, 0.3), (3, 0.2)]),
            bow(&[(2, 0.6), (3, 0.2), (4, 0.2)]),
        )
    }

    #[test]
    fn log_eps_is_ln_of_f64_epsilon() {
        assert_eq!(LOG_EPS, f64::EPSILON.ln());
        assert!(close(LOG_EPS, -52.0 * std::f64::consts::LN_2));
    }

    #[test]
    fn l1_hand_computed() {
        let (v, w) = pair();
        // word 2: |0.3 − 0.6| − 0.3 − 0.6 = −0.6; word 3: |0.2 − 0.2| − 0.2 − 0.2 = −0.4;
        // s = −(−0.6 − 0.4)/2 = 0.5. Check: ‖v − w‖₁ = 0.5 + 0.3 + 0 + 0.2 = 1, 1 − ½·1 = 0.5.
        assert!(close(ScoringType::L1.score(&v, &w), 0.5));
        // Disjoint vectors: no common word, s = 0.
        assert_eq!(
            ScoringType::L1.score(&bow(&[(1, 1.0)]), &bow(&[(2, 1.0)])),
            0.0
        );
    }

    #[test]
    fn l2_hand_computed() {
        // L2-normalised: v = (0.6, 0.8) on words 1, 2; w = (0.8, 0.6) on words 2, 3.
        // d = 0.8·0.8 = 0.64; s = 1 − √(1 − 0.64) = 1 − 0.6 = 0.4.
        let v = bow(&[(1, 0.6), (2, 0.8)]);
        let w = bow(&[(2, 0.8), (3, 0.6)]);
        assert!(close(ScoringType::L2.score(&v, &w), 0.4));
        // d = 0.6·0.8 + 0.8·0.6 = 0.96; s = 1 − √0.04 = 0.8.
        let u = bow(&[(1, 0.8), (2, 0.6)]);
        assert!(close(ScoringType::L2.score(&v, &u), 0.8));
        // A dot product that rounds above 1 is clamped to 1 (DBoW2's "rounding errors" case).
        let big = bow(&[(1, 1.0 + 1e-15)]);
        assert_eq!(ScoringType::L2.score(&big, &big), 1.0);
    }

    #[test]
    fn chi_square_hand_computed() {
        let (v, w) = pair();
        // word 2: 0.3·0.6/(0.3 + 0.6) = 0.18/0.9 = 0.2; word 3: 0.2·0.2/0.4 = 0.1;
        // s = 2·(0.2 + 0.1) = 0.6.
        assert!(close(ScoringType::ChiSquare.score(&v, &w), 0.6));
    }

    #[test]
    fn kl_hand_computed() {
        let (v, w) = pair();
        let ln2 = std::f64::consts::LN_2;
        // KL(v‖w): word 1 only in v: 0.5·(ln 0.5 − ln 2⁻⁵²) = 0.5·(−ln2 + 52 ln2) = 25.5 ln2;
        // word 2: 0.3·ln(0.3/0.6) = −0.3 ln2; word 3: 0.2·ln 1 = 0. Total 25.2 ln2 ≈ 17.4673.
        assert!(close(ScoringType::Kl.score(&v, &w), 25.2 * ln2));
        // KL(w‖v): word 2: 0.6·ln(0.6/0.3) = 0.6 ln2; word 3: 0; word 4 only in w:
        // 0.2·(ln 0.2 + 52 ln2) = 0.2 ln0.2 + 10.4 ln2. Total 11 ln2 + 0.2 ln 0.2 ≈ 7.3026.
        assert!(close(
            ScoringType::Kl.score(&w, &v),
            11.0 * ln2 + 0.2 * 0.2f64.ln()
        ));
        // Identical vectors: every term is vᵢ ln 1 = 0.
        assert_eq!(ScoringType::Kl.score(&v, &v), 0.0);
    }

    #[test]
    fn bhattacharyya_hand_computed() {
        let (v, w) = pair();
        // √(0.3·0.6) + √(0.2·0.2) = √0.18 + 0.2 ≈ 0.424264 + 0.2 = 0.624264.
        assert!(close(
            ScoringType::Bhattacharyya.score(&v, &w),
            0.18f64.sqrt() + 0.2
        ));
    }

    #[test]
    fn dot_hand_computed() {
        let (v, w) = pair();
        // 0.3·0.6 + 0.2·0.2 = 0.18 + 0.04 = 0.22.
        assert!(close(ScoringType::Dot.score(&v, &w), 0.22));
        // BINARY weighting: every value 1, Dot counts the common words (here 2).
        let a = bow(&[(1, 1.0), (2, 1.0), (3, 1.0)]);
        let b = bow(&[(2, 1.0), (3, 1.0), (4, 1.0)]);
        assert_eq!(ScoringType::Dot.score(&a, &b), 2.0);
    }

    #[test]
    fn dot_self_score_is_not_always_best() {
        // The counterexample in the module docs: 0.9² + 0.1² = 0.82 < 0.9·1.
        let v = bow(&[(0, 0.9), (1, 0.1)]);
        let w = bow(&[(0, 1.0)]);
        assert!(ScoringType::Dot.score(&v, &v) < ScoringType::Dot.score(&v, &w));
        assert!(!ScoringType::Dot.self_score_is_best());
    }

    #[test]
    fn empty_vectors_score_as_no_common_word() {
        let e = BowVector::new();
        let (v, _) = pair();
        for s in ScoringType::ALL {
            if s != ScoringType::Kl {
                assert_eq!(s.score(&e, &v), 0.0, "{s:?}");
                assert_eq!(s.score(&v, &e), 0.0, "{s:?}");
            }
        }
        // KL of an empty vector: no word of v, nothing to add.
        assert_eq!(ScoringType::Kl.score(&e, &v), 0.0);
        // KL of v against an empty vector: every word of v is missing.
        let all_missing: f64 = v
            .entries()
            .iter()
            .map(|&(_, x)| x * (x.ln() - LOG_EPS))
            .sum();
        assert!(close(ScoringType::Kl.score(&v, &e), all_missing));
    }

    #[test]
    fn best_first_ordering() {
        assert_eq!(ScoringType::L1.cmp_best_first(0.9, 0.1), Ordering::Less);
        assert_eq!(ScoringType::Kl.cmp_best_first(0.9, 0.1), Ordering::Greater);
        for s in ScoringType::ALL {
            assert_eq!(s.higher_is_better(), s != ScoringType::Kl);
            assert_eq!(ScoringType::from_code(s.code()), Some(s));
        }
        assert_eq!(ScoringType::from_code(6), None);
    }

    /// A random sparse vector over `vocab` words with positive values, normalised for `s`.
    fn sparse(vocab: u32, max_len: usize) -> impl Strategy<Value = BowVector> {
        proptest::collection::vec((0..vocab, 1e-6f64..1.0), 1..max_len)
            .prop_map(BowVector::from_unsorted)
    }

    fn normalised(mut v: BowVector, s: ScoringType) -> BowVector {
        v.normalise(s.normalisation());
        v
    }

    /// The dense-table score and count of `a` against `b` (words below `vocab`) are the
    /// merge's, bit for bit, under every scoring.
    fn check_dense_is_merge(
        a: &BowVector,
        b: &BowVector,
        vocab: usize,
    ) -> std::result::Result<(), TestCaseError> {
        for s in ScoringType::ALL {
            let (v, w) = (normalised(a.clone(), s), normalised(b.clone(), s));
            prop_assume!(v.entries().iter().all(|&(_, x)| x > 0.0));
            let mut table = vec![0.0; vocab];
            for &(word, x) in v.entries() {
                table[word as usize] = x;
            }
            let (merged, n) = s.score_and_common_words(&v, &w);
            let (dense, m) = s.score_and_common_words_dense(&v, &table, &w);
            prop_assert_eq!(merged.to_bits(), dense.to_bits(), "{:?}", s);
            prop_assert_eq!(n, m);
            // A table too short for `w` falls back to the merge.
            let (short, k) = s.score_and_common_words_dense(&v, &table[..1], &w);
            prop_assert_eq!(merged.to_bits(), short.to_bits());
            prop_assert_eq!(n, k);
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn dense_table_scores_are_the_merge_bits(a in sparse(60, 40), b in sparse(60, 40)) {
            check_dense_is_merge(&a, &b, 60)?;
        }

        /// Vectors longer than the dense sum's gathering runs (several full runs and a
        /// partial one).
        #[test]
        fn dense_table_scores_of_long_vectors_are_the_merge_bits(
            a in sparse(600, 400),
            b in sparse(600, 400),
        ) {
            check_dense_is_merge(&a, &b, 600)?;
        }

        #[test]
        fn ranges_symmetry_and_self_score(a in sparse(60, 40), b in sparse(60, 40)) {
            for s in ScoringType::ALL {
                let (v, w) = (normalised(a.clone(), s), normalised(b.clone(), s));
                let vw = s.score(&v, &w);
                let wv = s.score(&w, &v);
                prop_assert!(vw.is_finite());
                match s {
                    ScoringType::L1 | ScoringType::L2 | ScoringType::ChiSquare
                    | ScoringType::Bhattacharyya => {
                        prop_assert!((-TOL..=1.0 + TOL).contains(&vw), "{:?} {}", s, vw);
                    }
                    ScoringType::Dot => prop_assert!(vw >= 0.0),
                    ScoringType::Kl => {
                        // Gibbs: KL ≥ −ln(1 + m ε), m = words of v missing from w.
                        let m = v.entries().iter().filter(|&&(id, _)| w.get(id).is_none()).count();
                        let bound = -((m as f64) * f64::EPSILON).ln_1p() - TOL;
                        prop_assert!(vw >= bound, "KL {} < {}", vw, bound);
                    }
                }
                if s == ScoringType::Kl {
                    // Not symmetric in general; symmetric here only by accident.
                    prop_assert!(close(s.score(&v, &v), 0.0));
                } else if s == ScoringType::L1 {
                    // (|v−w| − |v|) − |w| and (|w−v| − |w|) − |v| round differently.
                    prop_assert!(close(vw, wv), "L1 {} vs {}", vw, wv);
                } else {
                    // Commutative terms in the same word order: equal bit for bit.
                    prop_assert_eq!(vw.to_bits(), wv.to_bits(), "{:?}", s);
                }
                if s.self_score_is_best() {
                    let self_v = s.score(&v, &v);
                    // L2's self-score can lose up to ~1e-8 to rounding (see module docs).
                    let slack = if s == ScoringType::L2 { 1e-7 } else { TOL };
                    prop_assert!(
                        s.cmp_best_first(self_v, vw) != Ordering::Greater
                            || (self_v - vw).abs() <= slack,
                        "{:?}: self {} vs other {}", s, self_v, vw
                    );
                }
            }
        }

        #[test]
        fn l1_equals_one_minus_half_l1_distance(a in sparse(60, 40), b in sparse(60, 40)) {
            let (v, w) = (normalised(a, ScoringType::L1), normalised(b, ScoringType::L1));
            // ‖v − w‖₁ over the union of both supports.
            let mut dist = 0.0;
            for id in 0..60 {
                dist += (v.get(id).unwrap_or(0.0) - w.get(id).unwrap_or(0.0)).abs();
            }
            prop_assert!((ScoringType::L1.score(&v, &w) - (1.0 - 0.5 * dist)).abs() < 1e-12);
        }
    }

    #[test]
    fn kl_is_not_symmetric() {
        let (v, w) = pair();
        let (vw, wv) = (ScoringType::Kl.score(&v, &w), ScoringType::Kl.score(&w, &v));
        assert!((vw - wv).abs() > 1.0, "{vw} vs {wv}");
    }
}
