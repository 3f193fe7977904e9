//! Training a vocabulary: hierarchical k-majority clustering (Nistér & Stewénius, "Scalable
//! Recognition with a Vocabulary Tree", CVPR 2006, on binary descriptors as DBoW2's
//! `HKmeansStep`) followed by word weighting.
//!
//! The tree is grown from the root, which holds every training descriptor:
//!
//! - a node with at most k descriptors gets one child per descriptor, in input order (DBoW2's
//!   rule, duplicates included);
//! - a larger node is clustered into at most k children by [`k_majority`](super::kmeans) with
//!   a generator seeded from the node's position in the tree ([`child_seed`]);
//! - a child is split further when it has more than one descriptor and lies above depth L;
//!   otherwise it is a leaf (a word). One addition to DBoW2, whose k-means++ would produce
//!   empty clusters and crash there: a child with more than k descriptors, all identical, is
//!   a leaf (splitting it could only make a chain of single children down to depth L).
//!
//! The children of a node are ordered as their clusters, and node ids are then assigned in
//! DBoW2's order (all children of a node consecutively, subtrees depth first), leaves
//! numbered as words in node order. Training works on one copy of the descriptors,
//! partitioned in place as the tree grows (a stable counting sort, from the caller's images at
//! the root and from a temporary copy of the node below it), so a subtree works on one
//! contiguous slice; big nodes are clustered with data parallelism and sibling subtrees grow
//! in parallel (rayon). Every
//! reduction is an integer sum and every random draw comes from the node's own generator, so
//! the result is identical for a seed whatever the number of threads.
//!
//! Finally the weights: for TF-IDF and IDF every training image is re-quantised through the
//! finished tree to count the images containing each word ([`weighting`](super::weighting)).

use crate::progress::{Progress, Stage, StageCounter};

use rayon::prelude::*;

use super::kmeans::k_majority;
use super::rng::{child_seed, mix64};
use super::tree::{Link, Tree};
use super::weighting::{document_frequencies, word_weights, WeightingType};
use super::{Vocabulary, MAX_DEPTH, MAX_K};
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::scoring::ScoringType;

/// Parameters of [`Vocabulary::train`].
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TrainParams {
    /// Branching factor k, 2..=255 (DBoW2 default 10).
    pub k: u32,
    /// Maximum depth L, 1..=32 (DBoW2 default 5; ORBvoc uses 6).
    pub depth: u32,
    /// Word weighting (default TF-IDF).
    pub weighting: WeightingType,
    /// Scoring the vocabulary's vectors are normalised for (default L1).
    pub scoring: ScoringType,
    /// Seed of the clustering; the same seed and data give the same vocabulary.
    pub seed: u64,
    /// Cap on Lloyd updates per node (DBoW2 has none and iterates until the assignment is
    /// stable); clustering stops earlier when it converges.
    pub max_iterations: u32,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            k: 10,
            depth: 5,
            weighting: WeightingType::TfIdf,
            scoring: ScoringType::L1,
            seed: 0,
            max_iterations: 25,
        }
    }
}

impl TrainParams {
    /// Checks the ranges [`Vocabulary::train`](super::Vocabulary::train) accepts (k in
    /// 2..=[`MAX_K`], depth in 1..=[`MAX_DEPTH`]), so that a caller can refuse bad
    /// parameters before extracting any feature.
    pub fn validate(&self) -> Result<()> {
        if !(2..=MAX_K).contains(&self.k) {
            return Err(Error::param(
                "k",
                format!("branching factor {} outside 2..={MAX_K}", self.k),
            ));
        }
        if !(1..=MAX_DEPTH).contains(&self.depth) {
            return Err(Error::param(
                "depth",
                format!("depth {} outside 1..={MAX_DEPTH}", self.depth),
            ));
        }
        Ok(())
    }
}

/// A node of the tree while it grows: its descriptor and its children.
struct Grown {
    descriptor: Descriptor,
    children: Vec<Grown>,
}

/// Growing context shared by all nodes.
struct Ctx<'a> {
    k: usize,
    depth: u32,
    max_iterations: u32,
    progress: StageCounter<'a>,
}

/// Subtrees at least this large grow in parallel with their siblings.
const PARALLEL_SUBTREE: usize = 512;

/// Stable counting sort by cluster: writes the descriptors of `source` (in order, one per
/// entry of `assignment`) into `dst`, cluster after cluster, each cluster's members in their
/// order in `source`.
fn scatter<'a>(
    source: impl Iterator<Item = &'a Descriptor>,
    assignment: &[u32],
    sizes: &[u32],
    dst: &mut [Descriptor],
) {
    let mut cursor = Vec::with_capacity(sizes.len());
    let mut acc = 0usize;
    for &s in sizes {
        cursor.push(acc);
        acc += s as usize;
    }
    for (d, &a) in source.zip(assignment) {
        dst[cursor[a as usize]] = *d;
        cursor[a as usize] += 1;
    }
}

/// Clusters `descs` (≥ 1 of them) held by a node at depth `level - 1` and returns its
/// children, grown recursively. `descs` is reordered: the members of each child become
/// contiguous. `source`, when given, holds the same descriptors in the same order (the
/// caller's images, for the root): the partition then reads from it and needs no temporary
/// copy of `descs`.
fn grow(
    descs: &mut [Descriptor],
    source: Option<&[Vec<Descriptor>]>,
    level: u32,
    seed: u64,
    ctx: &Ctx,
) -> Vec<Grown> {
    if descs.len() <= ctx.k {
        ctx.progress.add(descs.len() as u64);
        return descs
            .iter()
            .map(|&d| Grown {
                descriptor: d,
                children: Vec::new(),
            })
            .collect();
    }
    let clusters = k_majority(descs, ctx.k, ctx.max_iterations, seed);
    match source {
        Some(images) => scatter(
            images.iter().flatten(),
            &clusters.assignment,
            &clusters.sizes,
            descs,
        ),
        None => {
            // Only this partition's copy is alive at a time on a thread (it holds no rayon
            // join point), so the temporaries never add up to the whole training set.
            let copy = descs.to_vec();
            scatter(copy.iter(), &clusters.assignment, &clusters.sizes, descs);
        }
    }
    let super::kmeans::Clusters {
        centroids, sizes, ..
    } = clusters;
    // Cut the buffer into per-cluster slices.
    let mut parts = Vec::with_capacity(sizes.len());
    let mut rest = descs;
    for (i, &s) in sizes.iter().enumerate() {
        let (m, r) = rest.split_at_mut(s as usize);
        rest = r;
        parts.push((i, centroids[i], m));
    }
    let child = |(i, centre, members): (usize, Descriptor, &mut [Descriptor])| {
        let identical = members.len() > ctx.k && members.iter().all(|d| *d == members[0]);
        let children = if members.len() > 1 && level < ctx.depth && !identical {
            grow(members, None, level + 1, child_seed(seed, i), ctx)
        } else {
            ctx.progress.add(members.len() as u64);
            Vec::new()
        };
        Grown {
            descriptor: centre,
            children,
        }
    };
    let total: usize = sizes.iter().map(|&s| s as usize).sum();
    if total >= PARALLEL_SUBTREE {
        parts.into_par_iter().map(child).collect()
    } else {
        parts.into_iter().map(child).collect()
    }
}

/// Lays the grown tree out in DBoW2 node order: the children of a node get consecutive ids
/// when the node is expanded, and subtrees are expanded depth first.
fn flatten(root_children: Vec<Grown>) -> Result<(Vec<Descriptor>, Vec<Link>)> {
    fn count(nodes: &[Grown]) -> usize {
        nodes.iter().map(|n| 1 + count(&n.children)).sum()
    }
    let total = 1 + count(&root_children);
    if total > u32::MAX as usize {
        return Err(Error::param(
            "images",
            format!("the tree would have {total} nodes, more than 32-bit node ids allow"),
        ));
    }
    let mut descriptors = vec![Descriptor::default(); total];
    let mut links = vec![Link::default(); total];
    let mut next = 1u32;
    let mut words = 0u32;
    fn expand(
        id: u32,
        children: Vec<Grown>,
        next: &mut u32,
        descriptors: &mut [Descriptor],
        links: &mut [Link],
    ) {
        let first = *next;
        links[id as usize] = Link::internal(first, children.len() as u32);
        *next += children.len() as u32;
        let mut pending = Vec::with_capacity(children.len());
        for (i, c) in children.into_iter().enumerate() {
            descriptors[(first as usize) + i] = c.descriptor;
            pending.push(c.children);
        }
        for (i, grandchildren) in pending.into_iter().enumerate() {
            let child = first + i as u32;
            if grandchildren.is_empty() {
                links[child as usize] = Link::leaf(u32::MAX);
            } else {
                expand(child, grandchildren, next, descriptors, links);
            }
        }
    }
    expand(0, root_children, &mut next, &mut descriptors, &mut links);
    // Words in increasing node id.
    for l in links.iter_mut() {
        if l.children == 0 {
            l.target = words;
            words += 1;
        }
    }
    Ok((descriptors, links))
}

/// Trains a vocabulary on the descriptors of `images`; see [`Vocabulary::train`].
pub(crate) fn train(
    images: &[Vec<Descriptor>],
    params: &TrainParams,
    progress: &dyn Progress,
) -> Result<Vocabulary> {
    params.validate()?;
    if images.is_empty() {
        return Err(Error::Empty("no training images".into()));
    }
    let total: usize = images.iter().map(Vec::len).sum();
    if total == 0 {
        return Err(Error::Empty(format!(
            "{} training images but no descriptors",
            images.len()
        )));
    }
    // The one copy of the training set, partitioned in place as the tree grows.
    let mut descs: Vec<Descriptor> = Vec::with_capacity(total);
    images.iter().for_each(|im| descs.extend_from_slice(im));
    let ctx = Ctx {
        k: params.k as usize,
        depth: params.depth,
        max_iterations: params.max_iterations,
        progress: StageCounter::start(progress, None, Stage::Clustering, total as u64),
    };
    let root_children = grow(&mut descs, Some(images), 1, mix64(params.seed), &ctx);
    drop(descs);
    let (descriptors, links) = flatten(root_children)?;
    let tree = Tree::new(params.k, params.depth, descriptors, links)
        .map_err(|e| Error::format("<training>", format!("internal error: {e}")))?;
    let weights = if params.weighting.uses_idf() {
        let counter = StageCounter::start(progress, None, Stage::Weighting, images.len() as u64);
        let df = document_frequencies(&tree, images, &|| counter.add(1));
        word_weights(params.weighting, images.len(), &df)
    } else {
        vec![1.0; tree.word_count() as usize]
    };
    Vocabulary::from_tree(tree, weights, params.weighting, params.scoring)
        .map_err(|e| Error::format("<training>", format!("internal error: {e}")))
}
