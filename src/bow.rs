//! Bag-of-words vectors: what a [`Vocabulary`](crate::vocabulary) turns an image's descriptors
//! into, and what the [`Database`](crate::database) indexes and scores.
//!
//! Semantics follow DBoW2 (Gálvez-López & Tardós, "Bags of Binary Words for Fast Place
//! Recognition in Image Sequences", IEEE T-RO 2012): a [`BowVector`] is a sparse vector of
//! word weights sorted by word id; a [`FeatureVector`] is the direct index, mapping a node of
//! the tree at a chosen level to the indices of the features that pass through it.

/// The normalisation DBoW2 applies to a vector before it is scored (what
/// `scoring::ScoringType::normalisation` picks; also reachable as `scoring::Normalisation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Normalisation {
    /// No normalisation (Dot).
    None,
    /// Divide by Σ|vᵢ|.
    L1,
    /// Divide by √Σvᵢ².
    L2,
}

/// Identifier of a word (a leaf of the vocabulary tree), 0-based in DBoW2's order.
pub type WordId = u32;

/// Identifier of a node of the vocabulary tree (the root is node 0), in DBoW2's order.
pub type NodeId = u32;

/// Weight of a word in a [`BowVector`] (f64, as DBoW2's `WordValue`).
pub type WordValue = f64;

/// A sparse bag-of-words vector: `(word id, value)` pairs, sorted by strictly increasing word
/// id, with no zero values.
///
/// Serialised (serde) as its list of pairs. Deserialising checks what
/// [`from_sorted`](Self::from_sorted) checks, and also that every value is finite (no
/// transform produces NaN or ±∞, and they would poison every score): a hostile or corrupt
/// input is a deserialiser error, never a vector that breaks the invariant.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BowVector(Vec<(WordId, WordValue)>);

impl<'de> serde::Deserialize<'de> for BowVector {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        /// The serialised form (the derived one of `BowVector`), before it is checked.
        #[derive(serde::Deserialize)]
        #[serde(rename = "BowVector")]
        struct Raw(Vec<(WordId, WordValue)>);
        let Raw(entries) = Raw::deserialize(deserializer)?;
        if let Some(&(word, value)) = entries.iter().find(|(_, v)| !v.is_finite()) {
            return Err(serde::de::Error::custom(format!(
                "BowVector: word {word} has the non-finite value {value}"
            )));
        }
        BowVector::from_sorted(entries).ok_or_else(|| {
            serde::de::Error::custom("BowVector: word ids are not strictly increasing")
        })
    }
}

impl BowVector {
    /// An empty vector.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds a vector from `(word, value)` pairs in any order; values of repeated words are
    /// summed and zero entries dropped.
    pub fn from_unsorted(mut entries: Vec<(WordId, WordValue)>) -> Self {
        entries.sort_unstable_by_key(|&(w, _)| w);
        let mut out: Vec<(WordId, WordValue)> = Vec::with_capacity(entries.len());
        for (w, v) in entries {
            match out.last_mut() {
                Some((lw, lv)) if *lw == w => *lv += v,
                _ => out.push((w, v)),
            }
        }
        out.retain(|&(_, v)| v != 0.0);
        Self(out)
    }

    /// Wraps pairs that are already sorted by strictly increasing word id; returns `None`
    /// otherwise.
    pub fn from_sorted(entries: Vec<(WordId, WordValue)>) -> Option<Self> {
        entries
            .windows(2)
            .all(|w| w[0].0 < w[1].0)
            .then_some(Self(entries))
    }

    /// The entries, sorted by word id.
    pub fn entries(&self) -> &[(WordId, WordValue)] {
        &self.0
    }

    /// Heap bytes held (the capacity of the pair list).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.0.capacity() * std::mem::size_of::<(WordId, WordValue)>()
    }

    /// Number of distinct words.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True when no word is present.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The value of `word`, if present.
    pub fn get(&self, word: WordId) -> Option<WordValue> {
        self.0
            .binary_search_by_key(&word, |&(w, _)| w)
            .ok()
            .map(|i| self.0[i].1)
    }

    /// Normalises in place as DBoW2's `BowVector::normalize`: divides by the L1 norm
    /// (Σ|vᵢ|) or the L2 norm (√Σvᵢ²); a zero norm leaves the vector unchanged.
    pub fn normalise(&mut self, norm: Normalisation) {
        let n = match norm {
            Normalisation::None => return,
            Normalisation::L1 => self.0.iter().map(|&(_, v)| v.abs()).sum::<f64>(),
            Normalisation::L2 => self.0.iter().map(|&(_, v)| v * v).sum::<f64>().sqrt(),
        };
        if n > 0.0 {
            for (_, v) in &mut self.0 {
                *v /= n;
            }
        }
    }
}

/// The direct index of one image: for each node at the chosen level of the tree, the indices
/// (into the image's feature list) of the features whose path passes through it; sorted by
/// node id, each index list ascending. Used to restrict feature matching to features that
/// share a node (DBoW2's `FeatureVector`, ORB-SLAM's `SearchByBoW`).
///
/// Serialised (serde) as its list of `(node, features)` entries. Deserialising applies
/// [`check`](Self::check): an entry list that breaks the invariant is a deserialiser error.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FeatureVector(Vec<(NodeId, Vec<u32>)>);

impl<'de> serde::Deserialize<'de> for FeatureVector {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        /// The serialised form (the derived one of `FeatureVector`), before it is checked.
        #[derive(serde::Deserialize)]
        #[serde(rename = "FeatureVector")]
        struct Raw(Vec<(NodeId, Vec<u32>)>);
        let Raw(entries) = Raw::deserialize(deserializer)?;
        let fv = FeatureVector(entries);
        fv.check()
            .map_err(|reason| serde::de::Error::custom(format!("FeatureVector: {reason}")))?;
        Ok(fv)
    }
}

impl FeatureVector {
    /// An empty direct index.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the index from `(node, feature index)` pairs in any order.
    pub fn from_pairs(mut pairs: Vec<(NodeId, u32)>) -> Self {
        pairs.sort_unstable();
        let mut out: Vec<(NodeId, Vec<u32>)> = Vec::new();
        for (node, feature) in pairs {
            match out.last_mut() {
                Some((n, list)) if *n == node => list.push(feature),
                _ => out.push((node, vec![feature])),
            }
        }
        Self(out)
    }

    /// The `(node, features)` entries, sorted by node id.
    pub fn entries(&self) -> &[(NodeId, Vec<u32>)] {
        &self.0
    }

    /// Heap bytes held (capacities, not lengths).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.0.capacity() * std::mem::size_of::<(NodeId, Vec<u32>)>()
            + self.0.iter().map(|(_, l)| l.capacity() * 4).sum::<usize>()
    }

    /// Checks the invariant of a direct index (what [`from_pairs`](Self::from_pairs) of a
    /// transform's paths builds): node ids strictly increasing, no node without features, and
    /// every feature index under one node only, lists ascending. A value deserialised from
    /// elsewhere may break it; the database refuses such a direct index.
    pub fn check(&self) -> std::result::Result<(), String> {
        let mut seen: Vec<u32> = Vec::new();
        for (k, (node, list)) in self.0.iter().enumerate() {
            if k > 0 && self.0[k - 1].0 >= *node {
                return Err(format!("nodes not strictly increasing at node {node}"));
            }
            if list.is_empty() {
                return Err(format!("node {node} has no feature"));
            }
            if list.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("features of node {node} not strictly increasing"));
            }
            seen.extend_from_slice(list);
        }
        seen.sort_unstable();
        if let Some(w) = seen.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("feature {} is under two nodes", w[0]));
        }
        Ok(())
    }

    /// Number of nodes present.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True when no feature was indexed.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The features under `node`, if any.
    pub fn get(&self, node: NodeId) -> Option<&[u32]> {
        self.0
            .binary_search_by_key(&node, |(n, _)| *n)
            .ok()
            .map(|i| self.0[i].1.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_unsorted_merges_and_sorts() {
        let v = BowVector::from_unsorted(vec![(5, 1.0), (2, 0.5), (5, 2.0), (9, 0.0)]);
        assert_eq!(v.entries(), &[(2, 0.5), (5, 3.0)]);
        assert_eq!(v.get(5), Some(3.0));
        assert_eq!(v.get(9), None);
        assert!(BowVector::from_sorted(vec![(2, 1.0), (2, 1.0)]).is_none());
    }

    #[test]
    fn normalisation_matches_dbow2() {
        let mut v = BowVector::from_unsorted(vec![(0, 3.0), (1, 4.0)]);
        v.normalise(Normalisation::L2);
        assert!((v.get(0).unwrap() - 0.6).abs() < 1e-12);
        let mut v = BowVector::from_unsorted(vec![(0, 3.0), (1, 1.0)]);
        v.normalise(Normalisation::L1);
        assert_eq!(v.entries(), &[(0, 0.75), (1, 0.25)]);
    }

    #[test]
    fn feature_vector_groups_by_node() {
        let f = FeatureVector::from_pairs(vec![(7, 3), (2, 1), (7, 0)]);
        assert_eq!(f.get(7), Some(&[0u32, 3][..]));
        assert_eq!(f.len(), 2);
    }

    #[test]
    fn deserialisation_checks_the_invariants() {
        let v: BowVector = serde_json::from_str("[[2, 0.5], [5, 0.25]]").unwrap();
        assert_eq!(v.entries(), &[(2, 0.5), (5, 0.25)]);
        assert_eq!(serde_json::to_string(&v).unwrap(), "[[2,0.5],[5,0.25]]");
        for json in ["[[5, 0.5], [2, 0.5]]", "[[2, 0.5], [2, 0.5]]"] {
            let err = serde_json::from_str::<BowVector>(json).unwrap_err();
            assert!(err.to_string().contains("BowVector"), "{json}: {err}");
        }
        let f: FeatureVector = serde_json::from_str("[[4, [0]], [5, [1, 2]]]").unwrap();
        assert_eq!(f, FeatureVector::from_pairs(vec![(5, 2), (4, 0), (5, 1)]));
        for json in [
            "[[9,[1]],[4,[2]]]", // nodes out of order
            "[[5,[]]]",          // a node without features
            "[[5,[2,1]]]",       // features out of order
            "[[5,[1,1]]]",       // a feature twice
            "[[4,[1]],[5,[1]]]", // a feature under two nodes
        ] {
            let err = serde_json::from_str::<FeatureVector>(json).unwrap_err();
            assert!(err.to_string().contains("FeatureVector"), "{json}: {err}");
        }
    }
}
