//! The scale workload: 10⁴ to 10⁶ database entries with the word statistics of real thermal
//! frames (issue 18), shared by `benches/scale.rs` and the exactness test
//! (`tests/scale_exactness.rs`).
//!
//! # What is measured on the real frames
//!
//! The 100 drive frames' native ORB descriptors (ORB-SLAM selection, 1000 features, after
//! min-max AGC; [`native_drive::native_orb1000`]) are quantised by the k = 10, L = 5 TF-IDF / L1
//! vocabulary trained on them ([`native_drive::native_k10l5`]). From the 100 bags of words:
//! - the document frequency df(w) of every word (frames containing it);
//! - the number of distinct words of each frame;
//! - the distribution of a word's feature count within a frame (tf: 1, 2, 3, …).
//!
//! # How entries are drawn from them
//!
//! Entries come in independent *tracks* of [`TRACK`] consecutive entries (a robot's drive
//! between two map merges), each from its own seed, so that tracks are generated in parallel.
//! Within a track, entry e:
//! 1. takes its number of distinct words from a random real frame;
//! 2. keeps each word of entry e − 1 with probability ½ (a tracked point, with its count),
//!    at most as many as it needs (none for a track's first entry);
//! 3. fills the rest with words drawn with probability ∝ df(w) (Walker's alias method),
//!    redrawing a word it already holds, each with a count drawn from the real tf
//!    distribution;
//! 4. is weighted as DBoW2's TF-IDF does: nᵢ · idfᵢ with the vocabulary's idf (its word
//!    weights; the 1/n normalisation cancels in the L1 normalisation), then normalised as the
//!    scoring requires.
//!
//! So word popularity follows the measured document frequencies (words never seen in the 100
//! frames never appear), entry sizes and counts are the real ones, and consecutive entries
//! share half their words, as keyframes of a drive do. No word is uniform random.
//!
//! Queries are revisits: a random entry keeps each word with probability ½ and draws the rest
//! as in step 3, so every query has one near-duplicate (and its track neighbours) among the
//! entries.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use thermal_vpr::bow::BowVector;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::vocabulary::Vocabulary;

use super::native_drive;

/// Entries per track (see the module docs).
pub const TRACK: usize = 1000;

/// Walker's alias table (Vose's construction): O(1) draws from a discrete distribution.
struct Alias {
    prob: Vec<f64>,
    alias: Vec<u32>,
    /// The item of each table slot.
    items: Vec<u32>,
}

impl Alias {
    fn new(items: Vec<u32>, weights: &[f64]) -> Self {
        let n = weights.len();
        let total: f64 = weights.iter().sum();
        let mut scaled: Vec<f64> = weights.iter().map(|w| w * n as f64 / total).collect();
        let mut prob = vec![0.0; n];
        let mut alias = vec![0u32; n];
        let (mut small, mut large): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| scaled[i] < 1.0);
        while let (Some(s), Some(&l)) = (small.pop(), large.last()) {
            prob[s] = scaled[s];
            alias[s] = l as u32;
            scaled[l] -= 1.0 - scaled[s];
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        for i in large.into_iter().chain(small) {
            prob[i] = 1.0;
        }
        Self { prob, alias, items }
    }

    fn sample(&self, rng: &mut StdRng) -> u32 {
        let i = rng.random_range(0..self.prob.len());
        let slot = if rng.random::<f64>() < self.prob[i] {
            i
        } else {
            self.alias[i] as usize
        };
        self.items[slot]
    }
}

/// The word statistics of the real frames and the samplers built from them.
pub struct ScaleWorkload {
    /// The vocabulary's idf (word weight) of every word.
    idf: Vec<f64>,
    /// Vocabulary size.
    pub word_count: u32,
    /// Words with df ≥ 1, drawn ∝ df.
    words: Alias,
    /// Distinct words of each real frame.
    frame_sizes: Vec<usize>,
    /// tf values 1, 2, … drawn with their real frequencies.
    tf: Alias,
    /// Words with df ≥ 1.
    pub words_seen: usize,
    /// df of each word over the real frames (0 for unseen words).
    pub df: Vec<u32>,
    /// Number of real frames.
    pub frames: usize,
}

/// A drawn entry before weighting: `(word, count)` pairs.
type Draft = Vec<(u32, u32)>;

impl ScaleWorkload {
    /// Measures the statistics on the real drive frames (needs them; see
    /// [`native_drive::drive_dir`]).
    pub fn from_drive() -> Self {
        let frames = native_drive::native_orb1000();
        let voc: Vocabulary = native_drive::native_k10l5();
        Self::measure(&voc, &frames)
    }

    fn measure(voc: &Vocabulary, frames: &[Vec<thermal_vpr::Descriptor>]) -> Self {
        let word_count = voc.word_count() as u32;
        let mut df = vec![0u32; word_count as usize];
        let mut tf_hist: Vec<u64> = Vec::new();
        let mut frame_sizes = Vec::new();
        for frame in frames {
            let mut words: Vec<u32> = frame.iter().map(|d| voc.quantise(d)).collect();
            words.sort_unstable();
            let mut distinct = 0;
            for run in words.chunk_by(|a, b| a == b) {
                df[run[0] as usize] += 1;
                distinct += 1;
                if tf_hist.len() < run.len() {
                    tf_hist.resize(run.len(), 0);
                }
                tf_hist[run.len() - 1] += 1;
            }
            frame_sizes.push(distinct);
        }
        let seen: Vec<u32> = (0..word_count).filter(|&w| df[w as usize] > 0).collect();
        let weights: Vec<f64> = seen.iter().map(|&w| df[w as usize] as f64).collect();
        let tf_weights: Vec<f64> = tf_hist.iter().map(|&c| c as f64).collect();
        Self {
            idf: voc.word_weights().to_vec(),
            word_count,
            words_seen: seen.len(),
            words: Alias::new(seen, &weights),
            frame_sizes,
            tf: Alias::new((1..=tf_weights.len() as u32).collect(), &tf_weights),
            df,
            frames: frames.len(),
        }
    }

    /// Mean distinct words per real frame.
    pub fn mean_frame_words(&self) -> f64 {
        self.frame_sizes.iter().sum::<usize>() as f64 / self.frame_sizes.len() as f64
    }

    /// Fills `draft` (which holds the words it keeps) up to `size` distinct words.
    fn fill(&self, draft: &mut Draft, size: usize, stamp: &mut [u32], mark: u32, rng: &mut StdRng) {
        for &(w, _) in draft.iter() {
            stamp[w as usize] = mark;
        }
        // A frame cannot hold more distinct words than have been seen.
        let size = size.min(self.words_seen);
        while draft.len() < size {
            let w = self.words.sample(rng);
            if stamp[w as usize] != mark {
                stamp[w as usize] = mark;
                draft.push((w, self.tf.sample(rng)));
            }
        }
    }

    /// The drafts of track `t` (entries `t·TRACK …`), `len` of them.
    fn track(&self, t: usize, len: usize) -> Vec<Draft> {
        let mut rng = StdRng::seed_from_u64(0x0005_ca1e_0000 ^ t as u64);
        let mut stamp = vec![u32::MAX; self.word_count as usize];
        let mut out: Vec<Draft> = Vec::with_capacity(len);
        for e in 0..len {
            let size = self.frame_sizes[rng.random_range(0..self.frame_sizes.len())];
            let mut draft: Draft = match out.last() {
                Some(prev) => prev
                    .iter()
                    .copied()
                    .filter(|_| rng.random_bool(0.5))
                    .take(size)
                    .collect(),
                None => Vec::new(),
            };
            self.fill(&mut draft, size, &mut stamp, e as u32, &mut rng);
            out.push(draft);
        }
        out
    }

    /// The TF-IDF vector of a draft, normalised for `scoring`.
    fn weigh(&self, draft: &Draft, scoring: ScoringType) -> BowVector {
        let pairs = draft
            .iter()
            .map(|&(w, n)| (w, n as f64 * self.idf[w as usize]))
            .collect();
        let mut v = BowVector::from_unsorted(pairs);
        v.normalise(scoring.normalisation());
        v
    }

    /// Entries `0..n` for `scoring`, generated in parallel (one task per track).
    pub fn entries(&self, n: usize, scoring: ScoringType) -> Vec<BowVector> {
        self.entries_range(0..n, n, scoring)
    }

    /// Entries `range` of the `n` for `scoring` (`range.start` a multiple of [`TRACK`]): the
    /// same vectors as [`entries`](Self::entries)`(n, scoring)[range]`, so that a large
    /// database is built in chunks.
    pub fn entries_range(
        &self,
        range: std::ops::Range<usize>,
        n: usize,
        scoring: ScoringType,
    ) -> Vec<BowVector> {
        assert_eq!(range.start % TRACK, 0, "chunks start at a track");
        (range.start / TRACK..range.end.div_ceil(TRACK))
            .into_par_iter()
            .flat_map_iter(|t| {
                let len = TRACK.min(n - t * TRACK);
                let keep = TRACK.min(range.end - t * TRACK);
                self.track(t, len)
                    .into_iter()
                    .take(keep)
                    .map(|d| self.weigh(&d, scoring))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// `count` revisit queries of random entries among `0..n` (see the module docs), the
    /// same for every `n` ≥ the entries they revisit given the seed.
    pub fn queries(
        &self,
        n: usize,
        count: usize,
        scoring: ScoringType,
        seed: u64,
    ) -> Vec<BowVector> {
        let mut rng = StdRng::seed_from_u64(seed);
        let picks: Vec<(usize, u64)> = (0..count)
            .map(|_| (rng.random_range(0..n), rng.random()))
            .collect();
        picks
            .into_par_iter()
            .map(|(e, s)| {
                let (t, k) = (e / TRACK, e % TRACK);
                let len = TRACK.min(n - t * TRACK);
                let original = self.track(t, len).swap_remove(k);
                let mut rng = StdRng::seed_from_u64(s);
                let mut draft: Draft = original
                    .iter()
                    .copied()
                    .filter(|_| rng.random_bool(0.5))
                    .collect();
                let mut stamp = vec![u32::MAX; self.word_count as usize];
                self.fill(&mut draft, original.len(), &mut stamp, 0, &mut rng);
                self.weigh(&draft, scoring)
            })
            .collect()
    }
}
