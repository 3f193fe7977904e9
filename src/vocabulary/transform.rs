//! Transforming an image's descriptors into a bag-of-words vector, exactly as DBoW2's
//! `TemplatedVocabulary::transform`.
//!
//! Each descriptor is quantised by descending the tree from the root to the nearest child at
//! every level (minimum Hamming distance, the first child winning ties) down to a leaf, whose
//! word and weight it takes. Then:
//!
//! - words whose weight is 0 (never seen in training, or stopped) are skipped;
//! - TF and TF-IDF: `vᵢ = Σ weightᵢ` over the descriptors quantised to word `i`;
//! - IDF and BINARY: `vᵢ = weightᵢ`, counted once however many descriptors reach word `i`;
//! - the vector is normalised as the vocabulary's scoring requires
//!   ([`ScoringType::normalisation`]): L1 or L2 norm, or, for Dot (no normalisation) with TF
//!   or TF-IDF, every entry is divided by the **number of distinct words** in the vector, not
//!   by the number of descriptors. This is DBoW2's behaviour (a known quirk, kept for
//!   compatibility); IDF and BINARY vectors are left as they are under Dot.
//!
//! The direct index ([`FeatureVector`]) records, for every descriptor whose word has a
//! non-zero weight, the node its path passes at level `L − levels_up` counted from the root
//! (level 0 when `levels_up ≥ L`, i.e. the root), as DBoW2. DBoW2 leaves the node id
//! uninitialised when the path reaches a leaf above that level; here the leaf is used.

use crate::bow::Normalisation;
use crate::bow::{BowVector, FeatureVector, NodeId, WordId, WordValue};
use crate::features::Descriptor;

use super::Vocabulary;

impl Vocabulary {
    /// The bag-of-words vector of an image's descriptors (module docs: DBoW2's `transform`).
    /// An empty input gives an empty vector.
    pub fn transform(&self, descriptors: &[Descriptor]) -> BowVector {
        let mut words = Vec::with_capacity(descriptors.len());
        self.tree().words_of(descriptors, &mut words);
        self.vector_from_words(&mut words)
    }

    /// The bag-of-words vector and the direct index at level `L − levels_up` (DBoW2's
    /// `transform(features, v, fv, levelsup)`; ORB-SLAM uses `levels_up = 4`).
    pub fn transform_with_direct_index(
        &self,
        descriptors: &[Descriptor],
        levels_up: u32,
    ) -> (BowVector, FeatureVector) {
        let level = self.depth().saturating_sub(levels_up);
        let mut found = Vec::with_capacity(descriptors.len());
        self.tree()
            .words_and_level_nodes(descriptors, level, &mut found);
        let weights = self.weights();
        let pairs: Vec<(NodeId, u32)> = found
            .iter()
            .enumerate()
            .filter(|(_, (w, _))| weights[*w as usize] > 0.0)
            .map(|(i, &(_, node))| (node, i as u32))
            .collect();
        let mut words: Vec<WordId> = found.iter().map(|&(w, _)| w).collect();
        (
            self.vector_from_words(&mut words),
            FeatureVector::from_pairs(pairs),
        )
    }

    /// The word of one descriptor.
    pub fn quantise(&self, descriptor: &Descriptor) -> WordId {
        let tree = self.tree();
        tree.word_of_leaf(tree.descend(descriptor))
    }

    /// The nodes a descriptor passes from the root (node 0, included) to its leaf.
    pub fn node_path(&self, descriptor: &Descriptor) -> Vec<NodeId> {
        self.tree().path(descriptor)
    }

    /// Builds the weighted, normalised vector from the words of an image's descriptors
    /// (`words` is sorted in place).
    fn vector_from_words(&self, words: &mut [WordId]) -> BowVector {
        words.sort_unstable();
        let weights = self.weights();
        let accumulate = self.weighting().accumulates();
        let mut entries: Vec<(WordId, WordValue)> = Vec::with_capacity(words.len());
        let mut i = 0;
        while i < words.len() {
            let w = words[i];
            let mut j = i + 1;
            while j < words.len() && words[j] == w {
                j += 1;
            }
            let weight = weights[w as usize];
            if weight > 0.0 {
                let value = if accumulate {
                    // DBoW2 adds the weight once per descriptor, in order.
                    let mut v = 0.0;
                    for _ in i..j {
                        v += weight;
                    }
                    v
                } else {
                    weight
                };
                entries.push((w, value));
            }
            i = j;
        }
        let norm = self.scoring().normalisation();
        if norm == Normalisation::None {
            if accumulate && !entries.is_empty() {
                let distinct = entries.len() as f64;
                for (_, v) in &mut entries {
                    *v /= distinct;
                }
            }
            return BowVector::from_sorted(entries).unwrap_or_default();
        }
        let mut v = BowVector::from_sorted(entries).unwrap_or_default();
        v.normalise(norm);
        v
    }
}
