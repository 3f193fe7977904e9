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
//! numbered as words in node order. Descriptors are partitioned in place (stable counting
//! sort) as the tree grows, so a subtree works on one contiguous slice; big nodes are
//! clustered with data parallelism and sibling subtrees grow in parallel (rayon). Every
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
    fn validate(&self) -> Result<()> {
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

/// Clusters `descs` (≥ 1 of them) held by a node at depth `level - 1` and returns its
/// children, grown recursively. `scratch` has the length of `descs` and is clobbered.
fn grow(
    descs: &mut [Descriptor],
    scratch: &mut [Descriptor],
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
    // Stable counting sort of the descriptors by cluster into `scratch`.
    let mut offsets = Vec::with_capacity(clusters.sizes.len() + 1);
    let mut acc = 0usize;
    for &s in &clusters.sizes {
        offsets.push(acc);
        acc += s as usize;
    }
    offsets.push(acc);
    let mut cursor = offsets.clone();
    for (d, &a) in descs.iter().zip(&clusters.assignment) {
        scratch[cursor[a as usize]] = *d;
        cursor[a as usize] += 1;
    }
    // Cut both buffers into per-cluster slices.
    let mut parts = Vec::with_capacity(clusters.sizes.len());
    let (mut rest_members, mut rest_scratch) = (scratch, descs);
    for (i, &s) in clusters.sizes.iter().enumerate() {
        let (m, rm) = rest_members.split_at_mut(s as usize);
        let (sc, rs) = rest_scratch.split_at_mut(s as usize);
        rest_members = rm;
        rest_scratch = rs;
        parts.push((i, clusters.centroids[i], m, sc));
    }
    let child = |(i, centre, members, scratch): (
        usize,
        Descriptor,
        &mut [Descriptor],
        &mut [Descriptor],
    )| {
        let identical = members.len() > ctx.k && members.iter().all(|d| *d == members[0]);
        let children = if members.len() > 1 && level < ctx.depth && !identical {
            grow(members, scratch, level + 1, child_seed(seed, i), ctx)
        } else {
            ctx.progress.add(members.len() as u64);
            Vec::new()
        };
        Grown {
            descriptor: centre,
            children,
        }
    };
    if offsets[offsets.len() - 1] >= PARALLEL_SUBTREE {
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
    let mut descs: Vec<Descriptor> = Vec::with_capacity(total);
    images.iter().for_each(|im| descs.extend_from_slice(im));
    let mut scratch = vec![Descriptor::default(); total];
    let ctx = Ctx {
        k: params.k as usize,
        depth: params.depth,
        max_iterations: params.max_iterations,
        progress: StageCounter::start(progress, None, Stage::Clustering, total as u64),
    };
    let root_children = grow(&mut descs, &mut scratch, 1, mix64(params.seed), &ctx);
    drop((descs, scratch));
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
