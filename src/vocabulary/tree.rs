//! The vocabulary tree as flat arrays, indexed by DBoW2 node id.
//!
//! Node ids are DBoW2's: the root is node 0 and the children of every internal node have
//! consecutive ids (DBoW2 creates the k children of a node together, then recurses into them
//! depth first). The tree is therefore two arrays:
//!
//! - `descriptors[n]`: the descriptor (cluster centre) of node `n` (all zeros for the root);
//!   the children of a node are one contiguous block, so choosing among k = 10 children reads
//!   320 consecutive bytes, five or six cache lines;
//! - `links[n]`: a [`Link`]: for an internal node its first child's id and its number of
//!   children, for a leaf its word id and 0.
//!
//! Word ids are assigned to leaves in increasing node id (DBoW2 `createWords`), which keeps
//! `ORBvoc.txt` word ids. [`Tree::new`] validates the structure once (every child range in
//! bounds and pointing forward, every non-root node with exactly one parent, 1..=k children
//! per internal node, depth ≤ L, word ids in leaf order), after which traversal can trust it:
//! parents precede children, so no path can cycle.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};

use super::storage::Shared;
use crate::bow::{NodeId, WordId};
use crate::features::hamming::{with_kernel, Nearest, Scalar};
use crate::features::Descriptor;

/// How a node leads on: its children (internal node) or its word (leaf).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Pod, Zeroable)]
pub(crate) struct Link {
    /// Internal node: the id of its first child. Leaf: its word id.
    pub(crate) target: u32,
    /// Number of children; 0 for a leaf.
    pub(crate) children: u32,
}

impl Link {
    /// The link of a leaf with word `word`.
    pub(crate) fn leaf(word: WordId) -> Self {
        Self {
            target: word,
            children: 0,
        }
    }

    /// The link of an internal node whose children are `first..first + count`.
    pub(crate) fn internal(first: NodeId, count: u32) -> Self {
        Self {
            target: first,
            children: count,
        }
    }
}

/// Descriptors descended together by the batch traversal.
const BATCH: usize = 16;

/// A validated vocabulary tree.
#[derive(Clone, Debug)]
pub(crate) struct Tree {
    k: u32,
    depth: u32,
    descriptors: Shared<Descriptor>,
    links: Shared<Link>,
    word_count: u32,
}

impl PartialEq for Tree {
    fn eq(&self, other: &Self) -> bool {
        self.k == other.k
            && self.depth == other.depth
            && self.word_count == other.word_count
            && self.descriptors() == other.descriptors()
            && self.links() == other.links()
    }
}

impl Tree {
    /// Validates and wraps the arrays of a tree with branching factor `k` and depth `depth`.
    /// On failure returns what is wrong, naming the node.
    pub(crate) fn new(
        k: u32,
        depth: u32,
        descriptors: impl Into<Shared<Descriptor>>,
        links: impl Into<Shared<Link>>,
    ) -> Result<Self, String> {
        let (descriptors, links) = (descriptors.into(), links.into());
        let words = validate(k, depth, descriptors.as_slice(), links.as_slice())?;
        Ok(Self {
            k,
            depth,
            descriptors,
            links,
            word_count: words,
        })
    }

    /// Branching factor k.
    pub(crate) fn k(&self) -> u32 {
        self.k
    }

    /// Maximum depth L.
    pub(crate) fn depth(&self) -> u32 {
        self.depth
    }

    /// Number of nodes, root included.
    pub(crate) fn node_count(&self) -> usize {
        self.links().len()
    }

    /// Number of words (leaves).
    pub(crate) fn word_count(&self) -> u32 {
        self.word_count
    }

    /// Node descriptors by node id.
    pub(crate) fn descriptors(&self) -> &[Descriptor] {
        self.descriptors.as_slice()
    }

    /// Node links by node id.
    pub(crate) fn links(&self) -> &[Link] {
        self.links.as_slice()
    }

    /// The word of leaf `node` (only meaningful for a leaf).
    #[inline]
    pub(crate) fn word_of_leaf(&self, node: NodeId) -> WordId {
        self.links()[node as usize].target
    }

    /// The children of `node` (empty for a leaf). `node` must be in range.
    pub(crate) fn children(&self, node: NodeId) -> Range<NodeId> {
        let l = self.links()[node as usize];
        if l.children == 0 {
            0..0
        } else {
            l.target..l.target + l.children
        }
    }

    /// The parent of every node (the root's is 0), as DBoW2 stores it.
    pub(crate) fn parents(&self) -> Vec<NodeId> {
        let mut parent = vec![0u32; self.links().len()];
        for (id, l) in self.links().iter().enumerate() {
            if l.children > 0 {
                parent[l.target as usize..(l.target + l.children) as usize].fill(id as u32);
            }
        }
        parent
    }

    /// Among the children of internal `node`, the one at minimum Hamming distance from `d`;
    /// the first child wins ties (DBoW2's strict `<`).
    #[inline(always)]
    fn best_child<K: Nearest>(
        k: K,
        descs: &[Descriptor],
        links: &[Link],
        node: usize,
        d: &Descriptor,
    ) -> usize {
        let l = links[node];
        let first = l.target as usize;
        let block = &descs[first..first + l.children as usize];
        first + k.nearest(d, block).0
    }

    /// The leaf reached from the root by descending to the nearest child at every level.
    #[inline(always)]
    fn descend_with<K: Nearest>(&self, k: K, d: &Descriptor) -> NodeId {
        let (descs, links) = (self.descriptors(), self.links());
        let mut node = 0usize;
        loop {
            node = Self::best_child(k, descs, links, node, d);
            if links[node].children == 0 {
                return node as NodeId;
            }
        }
    }

    /// The leaf of one descriptor.
    pub(crate) fn descend(&self, d: &Descriptor) -> NodeId {
        with_kernel!(Kernel::detect(), |k| self.descend_with(k, d))
    }

    /// Descends a batch of descriptors together, level by level, prefetching the children of
    /// the nodes just chosen so that the memory latency of one descriptor's next level
    /// overlaps the work on the others. Calls `emit(i, leaf, node at depth level)` for each
    /// descriptor `i` of the batch (in no particular order).
    #[inline(always)]
    fn descend_batch<K: Nearest>(
        &self,
        k: K,
        batch: &[Descriptor],
        level: u32,
        mut emit: impl FnMut(usize, NodeId, NodeId),
    ) {
        debug_assert!(batch.len() <= BATCH);
        let (descs, links) = (self.descriptors(), self.links());
        let mut node = [0u32; BATCH];
        let mut at = [0u32; BATCH];
        let mut active = [0u8; BATCH];
        let mut n_active = batch.len();
        for (i, a) in active.iter_mut().enumerate().take(n_active) {
            *a = i as u8;
        }
        let mut depth = 0u32;
        while n_active > 0 {
            depth += 1;
            let mut kept = 0;
            for r in 0..n_active {
                let i = active[r] as usize;
                let c = Self::best_child(k, descs, links, node[i] as usize, &batch[i]);
                if depth <= level {
                    at[i] = c as u32;
                }
                let l = links[c];
                if l.children == 0 {
                    emit(i, c as NodeId, at[i]);
                } else {
                    node[i] = c as u32;
                    prefetch_children(descs, links, l);
                    active[kept] = i as u8;
                    kept += 1;
                }
            }
            n_active = kept;
        }
    }

    /// The words of many descriptors, appended to `out` in order (one kernel dispatch).
    pub(crate) fn words_of(&self, descs: &[Descriptor], out: &mut Vec<WordId>) {
        let start = out.len();
        out.resize(start + descs.len(), 0);
        let dst = &mut out[start..];
        with_kernel!(Kernel::detect(), |k| {
            for (b, batch) in descs.chunks(BATCH).enumerate() {
                let dst = &mut dst[b * BATCH..];
                self.descend_batch(k, batch, 0, |i, leaf, _| {
                    dst[i] = self.links()[leaf as usize].target;
                });
            }
        })
    }

    /// For many descriptors, `(word, node at depth level)` appended to `out` in order.
    pub(crate) fn words_and_level_nodes(
        &self,
        descs: &[Descriptor],
        level: u32,
        out: &mut Vec<(WordId, NodeId)>,
    ) {
        let start = out.len();
        out.resize(start + descs.len(), (0, 0));
        let dst = &mut out[start..];
        with_kernel!(Kernel::detect(), |k| {
            for (b, batch) in descs.chunks(BATCH).enumerate() {
                let dst = &mut dst[b * BATCH..];
                self.descend_batch(k, batch, level, |i, leaf, node| {
                    dst[i] = (self.links()[leaf as usize].target, node);
                });
            }
        })
    }

    /// Every node on the path from the root (included) to the leaf of `d`.
    pub(crate) fn path(&self, d: &Descriptor) -> Vec<NodeId> {
        let (descs, links) = (self.descriptors(), self.links());
        let mut path = vec![0];
        let mut node = 0usize;
        loop {
            node = Self::best_child(Scalar, descs, links, node, d);
            path.push(node as NodeId);
            if links[node].children == 0 {
                return path;
            }
        }
    }
}

/// Hints the CPU to fetch the descriptors and links of the children `l` points to.
#[inline(always)]
fn prefetch_children(descs: &[Descriptor], links: &[Link], l: Link) {
    let children = l.target as usize..l.target as usize + l.children as usize;
    crate::prefetch::whole(&descs[children.clone()]);
    crate::prefetch::whole(&links[children]);
}

/// Checks the structure (module docs) and returns the number of words.
fn validate(k: u32, depth: u32, descriptors: &[Descriptor], links: &[Link]) -> Result<u32, String> {
    let n = links.len();
    if descriptors.len() != n {
        return Err(format!("{} descriptors for {} nodes", descriptors.len(), n));
    }
    if n > u32::MAX as usize {
        return Err(format!("{n} nodes do not fit 32-bit node ids"));
    }
    if n < 2 || links[0].children == 0 {
        return Err("the root has no children: the vocabulary has no words".into());
    }
    // level[c] = depth of node c + 1, 0 while no parent has claimed it.
    let mut level = vec![0u8; n];
    level[0] = 1;
    let mut words = 0u32;
    for (id, link) in links.iter().enumerate() {
        let here = level[id];
        if here == 0 {
            return Err(format!("node {id} has no parent"));
        }
        if link.children == 0 {
            if id == 0 {
                return Err("the root is a leaf".into());
            }
            if link.target != words {
                return Err(format!(
                    "leaf node {id} has word id {} but is leaf number {words} in node order",
                    link.target
                ));
            }
            words += 1;
            continue;
        }
        if link.children > k {
            return Err(format!(
                "node {id} has {} children, more than k = {k}",
                link.children
            ));
        }
        if (here as u32) > depth {
            return Err(format!(
                "node {id} at depth {} has children below the maximum depth L = {depth}",
                here - 1
            ));
        }
        let first = link.target as usize;
        let end = first + link.children as usize;
        if first <= id || end > n {
            return Err(format!(
                "node {id}'s children {first}..{end} are out of range (must lie in {}..{n})",
                id + 1
            ));
        }
        for (c, slot) in level[first..end].iter_mut().enumerate() {
            if *slot != 0 {
                return Err(format!("node {} has two parents", first + c));
            }
            *slot = here + 1;
        }
    }
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(b: u8) -> Descriptor {
        Descriptor([b; 32])
    }

    /// Root → {1, 2}; 1 → {3, 4}; 2 is a leaf. Words: 2 → 0, 3 → 1, 4 → 2.
    fn small() -> (Vec<Descriptor>, Vec<Link>) {
        (
            vec![d(0), d(0x00), d(0xff), d(0x01), d(0x02)],
            vec![
                Link::internal(1, 2),
                Link::internal(3, 2),
                Link::leaf(0),
                Link::leaf(1),
                Link::leaf(2),
            ],
        )
    }

    #[test]
    fn valid_tree_descends_with_first_child_on_ties() {
        let (ds, ls) = small();
        let t = Tree::new(2, 2, ds, ls).unwrap();
        assert_eq!(t.word_count(), 3);
        assert_eq!(t.descend(&d(0xfe)), 2);
        assert_eq!(t.descend(&d(0x01)), 3);
        // 0x00 is at distance 32 from both 0x01 and 0x02: the first child (3) wins.
        assert_eq!(t.descend(&d(0x00)), 3);
        assert_eq!(t.descend(&d(0x03)), 3);
        assert_eq!(t.path(&d(0x02)), vec![0, 1, 4]);
        let level = |q: u8, l: u32| {
            let mut out = Vec::new();
            t.words_and_level_nodes(&[d(q)], l, &mut out);
            out[0]
        };
        assert_eq!(level(0x02, 1), (2, 1));
        assert_eq!(level(0xff, 2), (0, 2), "leaf above the level");
        assert_eq!(level(0x02, 0), (2, 0));
        // A batch longer than BATCH, in input order.
        let qs: Vec<Descriptor> = (0..40).map(|i| d([0xff, 0x00, 0x02][i % 3])).collect();
        let mut words = Vec::new();
        t.words_of(&qs, &mut words);
        let want: Vec<u32> = (0..40).map(|i| [0, 1, 2][i % 3]).collect();
        assert_eq!(words, want);
        assert_eq!(t.parents(), vec![0, 0, 0, 1, 1]);
        assert_eq!(t.children(1), 3..5);
    }

    #[test]
    fn malformed_structures_are_rejected() {
        type Mutation = Box<dyn Fn(&mut Vec<Link>)>;
        let cases: Vec<(&str, Mutation)> = vec![
            ("cycle", Box::new(|l| l[1] = Link::internal(0, 2))),
            ("self", Box::new(|l| l[1] = Link::internal(1, 1))),
            ("out of range", Box::new(|l| l[1] = Link::internal(3, 9))),
            ("overflow", Box::new(|l| l[1] = Link::internal(u32::MAX, 2))),
            (
                "too many children",
                Box::new(|l| l[0] = Link::internal(1, 4)),
            ),
            ("two parents", Box::new(|l| l[1] = Link::internal(2, 2))),
            ("orphan", Box::new(|l| l[1] = Link::leaf(0))),
            ("word order", Box::new(|l| l[3] = Link::leaf(2))),
            ("root leaf", Box::new(|l| l[0] = Link::leaf(0))),
        ];
        for (name, mutate) in cases {
            let (ds, mut ls) = small();
            mutate(&mut ls);
            assert!(Tree::new(2, 2, ds, ls).is_err(), "{name} accepted");
        }
        let (ds, ls) = small();
        assert!(Tree::new(2, 1, ds, ls).is_err(), "depth > L accepted");
        let (mut ds, ls) = small();
        ds.pop();
        assert!(Tree::new(2, 2, ds, ls).is_err());
    }
}
