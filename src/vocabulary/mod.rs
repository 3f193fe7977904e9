//! The vocabulary tree: a hierarchical k-majority clustering of binary descriptors whose
//! leaves are the visual words, with one weight per word (Gálvez-López & Tardós, "Bags of
//! Binary Words for Fast Place Recognition in Image Sequences", IEEE T-RO 2012; semantics
//! follow DBoW2 exactly, see `docs` of each part).
//!
//! - [`Vocabulary::train`]: hierarchical k-majority with seeded D² k-means++ ([`train`],
//!   [`kmeans`](self) internals), TF-IDF / TF / IDF / BINARY weighting ([`WeightingType`]);
//! - [`Vocabulary::transform`], [`Vocabulary::transform_with_direct_index`]: descriptors →
//!   [`BowVector`](crate::bow::BowVector) and [`FeatureVector`](crate::bow::FeatureVector);
//! - files: the native binary format ([`Vocabulary::load`], the zero-copy
//!   [`Vocabulary::load_mapped`], [`Vocabulary::save`], see [`io::native`]), ORB-SLAM's
//!   `ORBvoc.txt` ([`Vocabulary::import_orbvoc`], [`Vocabulary::export_orbvoc`], see
//!   [`io::orbvoc`]) and ORB-SLAM3's `.bin` ([`io::orbslam3`]) read and written; DBoW2's
//!   YAML, DBoW3's and fbow's binaries read; gzip and tar.gz transparently.
//!   [`Vocabulary::load_any`] detects the format from the content ([`VocabularyFormat`]),
//!   [`Vocabulary::save_any`] writes by an unambiguous extension (see [`io::any`]).
//!
//! In memory the tree is flat and indexed by DBoW2 node id (see the `tree` module): the
//! descriptors of siblings are contiguous, so a level of the descent reads a few cache lines.
//! The nearest-child search runs on AVX-512 (VPOPCNTDQ) or POPCNT when the CPU has them,
//! chosen at run time, with identical results (see `features::hamming`), and transforms
//! descend 16 descriptors at a time with prefetching to overlap memory latency.
//!
//! ```
//! use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
//! use thermal_vpr::NoProgress;
//! use thermal_vpr::Descriptor;
//!
//! let images: Vec<Vec<Descriptor>> = (0..4u8)
//!     .map(|i| (0..50u8).map(|j| Descriptor([i.wrapping_mul(61) ^ j; 32])).collect())
//!     .collect();
//! let params = TrainParams { k: 4, depth: 3, ..TrainParams::default() };
//! let voc = Vocabulary::train(&images, &params, &NoProgress)?;
//! let v = voc.transform(&images[0]);
//! assert!(!v.is_empty());
//! let copy = Vocabulary::from_bytes(&voc.to_bytes())?;
//! assert_eq!(copy.transform(&images[0]), v);
//! # Ok::<(), thermal_vpr::Error>(())
//! ```

pub(crate) mod centroid;
pub(crate) mod hamerly;
pub mod io;
pub(crate) mod kmeans;
pub(crate) mod rng;
pub(crate) mod storage;
pub mod train;
mod transform;
pub(crate) mod tree;
pub mod weighting;

use std::sync::OnceLock;

use crate::bow::{NodeId, WordId, WordValue};
use crate::error::Result;
use crate::features::Descriptor;
use crate::progress::Progress;
use crate::scoring::ScoringType;

pub use io::VocabularyFormat;
pub use train::TrainParams;
pub use weighting::WeightingType;

use storage::Shared;
use tree::Tree;

/// Largest branching factor a vocabulary may have (it is stored in one byte).
pub const MAX_K: u32 = 255;

/// Largest depth a vocabulary may have.
pub const MAX_DEPTH: u32 = 32;

/// A trained vocabulary tree with its word weights, weighting and scoring.
///
/// Immutable once built (except [`set_scoring`](Self::set_scoring) and
/// [`stop_words`](Self::stop_words)); `Sync`, so transforms may run from many threads.
#[derive(Clone)]
pub struct Vocabulary {
    tree: Tree,
    weights: Shared<f64>,
    weighting: WeightingType,
    scoring: ScoringType,
    fingerprint: OnceLock<u64>,
}

impl std::fmt::Debug for Vocabulary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vocabulary")
            .field("k", &self.k())
            .field("depth", &self.depth())
            .field("weighting", &self.weighting)
            .field("scoring", &self.scoring)
            .field("nodes", &self.node_count())
            .field("words", &self.word_count())
            .finish()
    }
}

/// Equality of the tree, the weights (bit for bit), the weighting and the scoring.
impl PartialEq for Vocabulary {
    fn eq(&self, other: &Self) -> bool {
        self.tree == other.tree
            && self.weighting == other.weighting
            && self.scoring == other.scoring
            && self.weights().len() == other.weights().len()
            && self
                .weights()
                .iter()
                .zip(other.weights())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl Vocabulary {
    /// Wraps a validated tree and its weights.
    pub(crate) fn from_tree(
        tree: Tree,
        weights: impl Into<Shared<f64>>,
        weighting: WeightingType,
        scoring: ScoringType,
    ) -> std::result::Result<Self, String> {
        let weights = weights.into();
        if weights.as_slice().len() != tree.word_count() as usize {
            return Err(format!(
                "{} weights for {} words",
                weights.as_slice().len(),
                tree.word_count()
            ));
        }
        if !weights.as_slice().iter().all(|w| w.is_finite()) {
            let w = weights.as_slice().iter().position(|w| !w.is_finite());
            return Err(format!("word {} has a non-finite weight", w.unwrap_or(0)));
        }
        Ok(Self {
            tree,
            weights,
            weighting,
            scoring,
            fingerprint: OnceLock::new(),
        })
    }

    /// Trains a vocabulary on the descriptors of `images` (one `Vec` per training image; the
    /// image boundaries matter for IDF). Hierarchical k-majority clustering, deterministic for
    /// `params.seed` whatever the number of rayon threads, then DBoW2's weighting; see
    /// [`train`] for the exact algorithm. `progress` receives reports from any thread.
    ///
    /// Fails with [`Error::Empty`](crate::Error::Empty) when there are no images or no
    /// descriptors, [`Error::InvalidParameter`](crate::Error::InvalidParameter) for k or L out
    /// of range.
    pub fn train(
        images: &[Vec<Descriptor>],
        params: &TrainParams,
        progress: &dyn Progress,
    ) -> Result<Self> {
        train::train(images, params, progress)
    }

    pub(crate) fn tree(&self) -> &Tree {
        &self.tree
    }

    pub(crate) fn weights(&self) -> &[f64] {
        self.weights.as_slice()
    }

    /// Branching factor k.
    pub fn k(&self) -> u32 {
        self.tree.k()
    }

    /// Maximum depth L (the root is at depth 0, the deepest words at depth L).
    pub fn depth(&self) -> u32 {
        self.tree.depth()
    }

    /// The word weighting.
    pub fn weighting(&self) -> WeightingType {
        self.weighting
    }

    /// The scoring whose normalisation [`transform`](Self::transform) applies.
    pub fn scoring(&self) -> ScoringType {
        self.scoring
    }

    /// Changes the scoring (DBoW2 `setScoringType`); later transforms normalise for it.
    pub fn set_scoring(&mut self, scoring: ScoringType) {
        self.scoring = scoring;
        self.fingerprint = OnceLock::new();
    }

    /// Number of words (leaves).
    pub fn word_count(&self) -> usize {
        self.tree.word_count() as usize
    }

    /// Number of nodes, the root included.
    pub fn node_count(&self) -> usize {
        self.tree.node_count()
    }

    /// The weight of `word` (its IDF, or 1), `None` when out of range.
    pub fn word_weight(&self, word: WordId) -> Option<WordValue> {
        self.weights().get(word as usize).copied()
    }

    /// All word weights, by word id.
    pub fn word_weights(&self) -> &[WordValue] {
        self.weights()
    }

    /// The word of `node` when it is a leaf; `None` for an internal node or out of range.
    pub fn word_of_node(&self, node: NodeId) -> Option<WordId> {
        let l = self.tree.links().get(node as usize)?;
        (l.children == 0).then_some(l.target)
    }

    /// The node of every word, by word id (leaves in node order).
    pub fn word_nodes(&self) -> Vec<NodeId> {
        let links = self.tree.links();
        (0..links.len() as u32)
            .filter(|&n| links[n as usize].children == 0)
            .collect()
    }

    /// The descriptor (cluster centre) of `node`; the root's is all zeros.
    pub fn node_descriptor(&self, node: NodeId) -> Option<&Descriptor> {
        self.tree.descriptors().get(node as usize)
    }

    /// The children of `node` (consecutive ids; empty for a leaf), `None` when out of range.
    pub fn children(&self, node: NodeId) -> Option<std::ops::Range<NodeId>> {
        ((node as usize) < self.node_count()).then(|| self.tree.children(node))
    }

    /// Sets to 0 the weight of every word whose weight is below `min_weight` (DBoW2
    /// `stopWords`); transforms then skip those words. Returns how many were stopped.
    pub fn stop_words(&mut self, min_weight: f64) -> usize {
        let mut n = 0;
        for w in self.weights.make_mut() {
            if *w < min_weight && *w != 0.0 {
                *w = 0.0;
                n += 1;
            }
        }
        self.fingerprint = OnceLock::new();
        n
    }

    /// A stable 64-bit hash of the vocabulary: XXH3-64 of its canonical little-endian content
    /// (k, L, weighting and scoring codes, node and word counts, every node descriptor and
    /// link, every weight's bits), independent of the file it came from. Databases store it to
    /// refuse a different vocabulary. Computed once, on first call.
    pub fn fingerprint(&self) -> u64 {
        *self
            .fingerprint
            .get_or_init(|| io::native::fingerprint(self))
    }
}
