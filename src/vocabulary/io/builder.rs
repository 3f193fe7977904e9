//! Building a validated tree from the node records of a peer library's file: DBoW2's YAML,
//! DBoW3's binary and ORB-SLAM3's binary all list every non-root node with its DBoW2 node id
//! (explicit, or implicit in record order), its parent's id, its descriptor and its weight.
//!
//! The records come in file order, which for every DBoW2-family writer puts a parent before
//! its children and the children of a node together in increasing id (DBoW2 creates the k
//! children of a node at once, `HKmeansStep`, and saves by a stack traversal that writes each
//! node's children in order). Our tree stores siblings contiguously under DBoW2's node ids,
//! so, as for `ORBvoc.txt` (see [`orbvoc`](super::orbvoc)), a file whose siblings are not
//! consecutive ids in file order is refused rather than renumbered. Word ids are DBoW2's
//! (`createWords`: leaves in increasing node id); an explicit word list that disagrees is
//! refused for the same reason.

use super::super::tree::{Link, Tree};
use super::super::{Vocabulary, WeightingType, MAX_DEPTH, MAX_K};
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::scoring::ScoringType;

/// How a record's position is named in errors.
#[derive(Clone, Copy)]
pub(crate) enum Loc {
    /// A line number (text formats).
    Line,
    /// A byte offset (binary formats).
    Byte,
}

/// One non-root node as a file states it.
pub(crate) struct NodeRecord {
    /// DBoW2 node id, 1..N.
    pub(crate) id: u64,
    /// Its parent's node id.
    pub(crate) parent: u64,
    pub(crate) descriptor: Descriptor,
    pub(crate) weight: f64,
    /// Whether the file marks it a leaf, where the format says.
    pub(crate) is_leaf: Option<bool>,
    /// Where it was read (line or byte, per [`Loc`]).
    pub(crate) at: u64,
}

/// The parameters a file states.
pub(crate) struct Params {
    pub(crate) k: i64,
    pub(crate) depth: i64,
    pub(crate) scoring: i64,
    pub(crate) weighting: i64,
}

/// Checks and converts the stated parameters; `at` names where they were read.
pub(crate) fn params(
    p: &Params,
    src: &str,
    at: &str,
) -> Result<(u32, u32, ScoringType, WeightingType)> {
    let bad = |why: String| Error::format_at(src, at, why);
    if !(1..=MAX_K as i64).contains(&p.k) {
        return Err(bad(format!(
            "branching factor k = {} outside 1..={MAX_K}",
            p.k
        )));
    }
    if !(1..=MAX_DEPTH as i64).contains(&p.depth) {
        return Err(bad(format!(
            "depth L = {} outside 1..={MAX_DEPTH}",
            p.depth
        )));
    }
    let scoring = u8::try_from(p.scoring)
        .ok()
        .and_then(ScoringType::from_code)
        .ok_or_else(|| bad(format!("scoring code {} outside 0..=5", p.scoring)))?;
    let weighting = u8::try_from(p.weighting)
        .ok()
        .and_then(WeightingType::from_code)
        .ok_or_else(|| bad(format!("weighting code {} outside 0..=3", p.weighting)))?;
    Ok((p.k as u32, p.depth as u32, scoring, weighting))
}

/// Builds the vocabulary from the records in file order and, where the file lists them, its
/// words as `(word id, node id, location)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build(
    k: u32,
    depth: u32,
    scoring: ScoringType,
    weighting: WeightingType,
    records: &[NodeRecord],
    words: Option<&[(u64, u64, u64)]>,
    loc: Loc,
    src: &str,
) -> Result<Vocabulary> {
    let at = |pos: u64, why: String| {
        let l = match loc {
            Loc::Line => format!("line {pos}"),
            Loc::Byte => format!("byte {pos}"),
        };
        Error::format_at(src, l, why)
    };
    if records.is_empty() {
        return Err(Error::format(src, "no nodes: the vocabulary has no words"));
    }
    let n = records.len() + 1;
    if n > u32::MAX as usize {
        return Err(Error::format(src, "too many nodes for 32-bit node ids"));
    }
    let mut descriptors = vec![Descriptor::default(); n];
    let mut links = vec![Link::default(); n];
    let mut level = vec![0u8; n];
    let mut seen = vec![false; n];
    let mut marked_leaf = vec![None::<bool>; n];
    let mut leaf_weight = vec![0f64; n];
    let mut pos_of = vec![0u64; n];
    seen[0] = true;
    for r in records {
        if r.id == 0 || r.id >= n as u64 {
            return Err(at(
                r.at,
                format!("node id {} outside 1..{n} ({} nodes listed)", r.id, n - 1),
            ));
        }
        let id = r.id as usize;
        if seen[id] {
            return Err(at(r.at, format!("node {id} listed twice")));
        }
        if r.parent >= n as u64 || !seen[r.parent as usize] {
            return Err(at(
                r.at,
                format!(
                    "node {id} names parent {}, which is not a node listed before it",
                    r.parent
                ),
            ));
        }
        let parent = r.parent as usize;
        if marked_leaf[parent] == Some(true) {
            return Err(at(r.at, format!("node {id}'s parent {parent} is a leaf")));
        }
        if !r.weight.is_finite() {
            return Err(at(
                r.at,
                format!("node {id} has weight {}, not finite", r.weight),
            ));
        }
        let p = &mut links[parent];
        if p.children == 0 {
            p.target = id as u32;
        } else if (p.target + p.children) as usize != id {
            return Err(at(
                r.at,
                format!(
                    "node {id} is a child of {parent}, whose children so far are {}..={}: \
                     thermal-vpr needs the children of a node to be consecutive ids in file \
                     order, as DBoW2 writes them",
                    p.target,
                    p.target + p.children - 1
                ),
            ));
        }
        if p.children >= k {
            return Err(at(
                r.at,
                format!("node {parent} gets more than k = {k} children"),
            ));
        }
        p.children += 1;
        let lvl = level[parent] as u32 + 1;
        if lvl > depth {
            return Err(at(
                r.at,
                format!("node {id} at depth {lvl}, deeper than L = {depth}"),
            ));
        }
        level[id] = lvl as u8;
        seen[id] = true;
        descriptors[id] = r.descriptor;
        marked_leaf[id] = r.is_leaf;
        leaf_weight[id] = r.weight;
        pos_of[id] = r.at;
    }
    // Leaves are the nodes without children; a stated is_leaf must agree.
    let mut weights = Vec::with_capacity(n / 2 + 1);
    let mut word_of = vec![u32::MAX; n];
    for id in 1..n {
        let has_children = links[id].children > 0;
        let rec_at = pos_of[id];
        if !has_children && marked_leaf[id] == Some(false) {
            return Err(at(
                rec_at,
                format!("internal node {id} (is_leaf = 0) has no children"),
            ));
        }
        if has_children {
            if leaf_weight[id] != 0.0 {
                return Err(at(
                    rec_at,
                    format!(
                        "internal node {id} has weight {}, expected 0 (DBoW2 weights words only)",
                        leaf_weight[id]
                    ),
                ));
            }
        } else {
            word_of[id] = weights.len() as u32;
            links[id] = Link::leaf(weights.len() as u32);
            weights.push(leaf_weight[id]);
        }
    }
    if let Some(words) = words {
        if words.len() != weights.len() {
            return Err(Error::format(
                src,
                format!(
                    "{} words listed, the tree has {} leaves",
                    words.len(),
                    weights.len()
                ),
            ));
        }
        for &(word, node, pos) in words {
            let ours = word_of.get(node as usize).copied().unwrap_or(u32::MAX);
            if ours == u32::MAX {
                return Err(at(
                    pos,
                    format!("word {word} names node {node}, which is not a leaf"),
                ));
            }
            if ours as u64 != word {
                return Err(at(
                    pos,
                    format!(
                        "word {word} is node {node}, whose DBoW2 word id (leaves in node order, \
                         `createWords`) is {ours}: files that renumber words are not supported"
                    ),
                ));
            }
        }
    }
    let tree = Tree::new(k, depth, descriptors, links)
        .map_err(|why| Error::format(src, format!("invalid tree: {why}")))?;
    Vocabulary::from_tree(tree, weights, weighting, scoring).map_err(|why| Error::format(src, why))
}
