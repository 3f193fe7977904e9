//! k-majority clustering of one node's binary descriptors: seeded D² k-means++ seeding,
//! Lloyd iterations with bitwise-majority centroids, an iteration cap, an
//! assignment-unchanged convergence test and repair of empty clusters.
//!
//! The algorithm (for `n > k` descriptors; the caller handles DBoW2's `n ≤ k` case):
//!
//! 1. **Seeding** (Arthur & Vassilvitskii, "k-means++", SODA 2007): the first centre is a
//!    descriptor drawn uniformly; each further centre is drawn with probability proportional
//!    to D(x)², the squared Hamming distance to the nearest centre chosen so far. (DBoW2
//!    documents k-means++ but samples ∝ D(x).) Draws use [`SplitMix64::below`] on the integer
//!    sum of D², and the chosen descriptor is the first whose running sum exceeds the draw, so
//!    the result is exact integer arithmetic, independent of thread count. When every D² is
//!    zero (fewer than k distinct descriptors) seeding stops with fewer centres.
//! 2. **Assignment**: each descriptor goes to the centre at minimum Hamming distance, the
//!    first centre winning ties (strict `<`, as DBoW2 and as the tree is traversed). After
//!    the first assignment this is computed with Hamerly's bounds (Hamerly 2010, after Elkan
//!    2003; see [`hamerly`](super::hamerly)), which skip the distances that cannot change a
//!    descriptor's cluster and give exactly the same assignment, ties included.
//! 3. **Repair**: a cluster left empty is re-seeded with the descriptor farthest from its
//!    centre in the largest cluster (largest first, lowest index on ties; a cluster whose
//!    members all equal its centre is passed over). When no cluster has such a member the
//!    empty cluster is removed. (DBoW2 crashes on an empty cluster, DBoW2 PR #14.)
//! 4. **Update**: each centre becomes the bitwise majority of its members
//!    ([`BitCounts::majority`]), then back to 2. The members' bit counts are kept from one
//!    iteration to the next: a descriptor that changes cluster is removed from the old
//!    cluster's counts and added to the new one's, and only clusters whose members changed
//!    get a new majority (the counts are exact integers, so this is the same centre as a
//!    recount; after a repair everything is recounted).
//!
//! The loop stops when an assignment leaves every descriptor where it was and no repair was
//! needed (DBoW2's test), or after `max_iterations` updates. The returned assignment is always
//! the nearest-centre assignment to the returned centres with no empty cluster, so
//! re-quantising a training descriptor through the tree follows the path it was clustered in.

use rayon::prelude::*;

use super::centroid::BitCounts;
use super::hamerly::{assign_exact, reassign, Bounds, Members};
use crate::features::hamming::{with_kernel, Kernel};
#[cfg(test)]
use crate::features::hamming::{Nearest, Scalar};
use crate::features::Descriptor;
use crate::rng::SplitMix64;

/// Descriptors per parallel work item; fixed, so results never depend on the thread count.
const CHUNK: usize = 4096;

/// Nodes with at least this many descriptors are clustered with data parallelism.
const PARALLEL_MIN: usize = 2 * CHUNK;

/// The outcome of clustering one node.
#[derive(Debug)]
pub(crate) struct Clusters {
    /// The cluster centres (1..=k of them).
    pub(crate) centroids: Vec<Descriptor>,
    /// For each input descriptor, the index of its cluster.
    pub(crate) assignment: Vec<u32>,
    /// Number of members of each cluster (all ≥ 1).
    pub(crate) sizes: Vec<u32>,
}

/// Index of the nearest centre (first wins ties) and its distance.
#[cfg(test)]
fn nearest(d: &Descriptor, centroids: &[Descriptor]) -> (u32, u32) {
    let (i, dist) = Scalar.nearest(d, centroids);
    (i as u32, dist)
}

/// Clusters `descs` (`descs.len() > k ≥ 1`) into at most `k` clusters; see the module docs.
pub(crate) fn k_majority(
    descs: &[Descriptor],
    k: usize,
    max_iterations: u32,
    seed: u64,
) -> Clusters {
    debug_assert!(descs.len() > k && k >= 1);
    let parallel = descs.len() >= PARALLEL_MIN;
    let mut assignment = vec![u32::MAX; descs.len()];
    let mut bounds = vec![[0u16; 2]; descs.len()];
    let centroids = seed_d2(descs, k, seed, parallel, &mut assignment, &mut bounds);
    lloyd_from(descs, centroids, assignment, bounds, max_iterations)
}

/// [`lloyd_from`] from the centres `centroids` (the first assignment computes all distances).
#[cfg(test)]
fn lloyd(descs: &[Descriptor], centroids: Vec<Descriptor>, max_iterations: u32) -> Clusters {
    let parallel = descs.len() >= PARALLEL_MIN;
    let mut assignment = vec![u32::MAX; descs.len()];
    let mut bounds = vec![[0u16; 2]; descs.len()];
    assign_exact(descs, &centroids, &mut assignment, &mut bounds, parallel);
    lloyd_from(descs, centroids, assignment, bounds, max_iterations)
}

/// Steps 2–4 of the module docs, with Hamerly's bounds and incremental counts
/// ([`hamerly`](super::hamerly)), from the centres `centroids`, the nearest-centre
/// `assignment` for them (first on ties) and valid `bounds`.
fn lloyd_from(
    descs: &[Descriptor],
    mut centroids: Vec<Descriptor>,
    mut assignment: Vec<u32>,
    mut bounds: Vec<Bounds>,
    max_iterations: u32,
) -> Clusters {
    let parallel = descs.len() >= PARALLEL_MIN;
    let mut sizes = cluster_sizes(&assignment, centroids.len());
    let mut repaired = repair(descs, &mut centroids, &mut assignment, &mut sizes);
    let mut counts = count_members(descs, &assignment, centroids.len(), parallel);
    let mut dirty = vec![true; centroids.len()];
    // Whether `bounds` hold for `centroids` (a repair moves descriptors without them).
    let mut bounded = !repaired;
    let mut moved = vec![0u32; centroids.len()];
    for _ in 0..max_iterations {
        // Update: only the clusters whose members changed can have a new majority.
        for (c, centre) in centroids.iter_mut().enumerate() {
            moved[c] = 0;
            if std::mem::take(&mut dirty[c]) {
                let next = counts[c].majority();
                moved[c] = centre.hamming(&next);
                *centre = next;
            }
        }
        let changed = if bounded {
            reassign(
                descs,
                &centroids,
                &moved,
                Members {
                    assignment: &mut assignment,
                    bounds: &mut bounds,
                    counts: &mut counts,
                    dirty: &mut dirty,
                },
                parallel,
            )
        } else {
            let changed = assign_exact(descs, &centroids, &mut assignment, &mut bounds, parallel);
            counts = count_members(descs, &assignment, centroids.len(), parallel);
            dirty.iter_mut().for_each(|d| *d = true);
            bounded = true;
            changed
        };
        sizes.clear();
        sizes.extend(counts.iter().map(BitCounts::len));
        let repaired_now = repair(descs, &mut centroids, &mut assignment, &mut sizes);
        if repaired_now {
            counts = count_members(descs, &assignment, centroids.len(), parallel);
            dirty = vec![true; centroids.len()];
            moved = vec![0; centroids.len()];
            bounded = false;
        }
        repaired = repaired_now;
        if changed == 0 && !repaired_now {
            break;
        }
    }
    if repaired {
        // Stopped at the cap right after a repair: make the assignment nearest-consistent
        // with the centres again and drop clusters this empties.
        assign(descs, &centroids, &mut assignment, parallel);
        sizes = cluster_sizes(&assignment, centroids.len());
        remove_empty(&mut centroids, &mut assignment, &mut sizes);
    }
    Clusters {
        centroids,
        assignment,
        sizes,
    }
}

/// The plain k-majority (before Hamerly's bounds and the incremental counts): every
/// iteration recomputes all distances and recounts every cluster. The reference the fast path
/// is tested against.
#[cfg(test)]
pub(crate) fn k_majority_reference(
    descs: &[Descriptor],
    k: usize,
    max_iterations: u32,
    seed: u64,
) -> Clusters {
    let parallel = descs.len() >= PARALLEL_MIN;
    lloyd_reference(
        descs,
        seed_d2_reference(descs, k, seed, parallel),
        max_iterations,
    )
}

/// [`lloyd`] as it was: all distances and a full recount at every iteration.
#[cfg(test)]
fn lloyd_reference(
    descs: &[Descriptor],
    mut centroids: Vec<Descriptor>,
    max_iterations: u32,
) -> Clusters {
    let parallel = descs.len() >= PARALLEL_MIN;
    let mut assignment = vec![u32::MAX; descs.len()];
    assign(descs, &centroids, &mut assignment, parallel);
    let mut sizes = cluster_sizes(&assignment, centroids.len());
    let mut repaired = repair(descs, &mut centroids, &mut assignment, &mut sizes);
    for _ in 0..max_iterations {
        centroids = majority_centroids(descs, &assignment, centroids.len(), parallel);
        let changed = assign(descs, &centroids, &mut assignment, parallel);
        sizes = cluster_sizes(&assignment, centroids.len());
        let repaired_now = repair(descs, &mut centroids, &mut assignment, &mut sizes);
        repaired = repaired_now;
        if changed == 0 && !repaired_now {
            break;
        }
    }
    if repaired {
        assign(descs, &centroids, &mut assignment, parallel);
        sizes = cluster_sizes(&assignment, centroids.len());
        remove_empty(&mut centroids, &mut assignment, &mut sizes);
    }
    Clusters {
        centroids,
        assignment,
        sizes,
    }
}

/// D² k-means++ seeding (module docs, step 1), which also leaves in `assignment` the
/// nearest centre of every descriptor (first on ties: a later centre replaces it only when
/// strictly closer) and in `bounds` Hamerly's bounds for the centres chosen: the exact distance
/// to that centre and the second smallest distance. Each new centre's distance to every
/// descriptor is computed anyway for the D² weights, so this costs a compare and a select per
/// descriptor, and the first assignment needs no distance of its own. (Skipping distances by
/// the triangle inequality here, Elkan's lemma 1, was tried and was not faster: 3.5–4.0 s
/// against 2.9–3.6 s CPU for k10L6 on 10⁶ descriptors, three interleaved runs; a 256-bit
/// Hamming distance costs a few instructions, about what the branch that skips it costs.)
fn seed_d2(
    descs: &[Descriptor],
    k: usize,
    seed: u64,
    parallel: bool,
    assignment: &mut [u32],
    bounds: &mut [Bounds],
) -> Vec<Descriptor> {
    let mut rng = SplitMix64::new(seed);
    let first = descs[rng.below(descs.len() as u64) as usize];
    let mut centroids = Vec::with_capacity(k);
    centroids.push(first);
    let kernel = Kernel::detect();
    // Folds in centre `j`; per-chunk sums of D² after it.
    let update = |assignment: &mut [u32],
                  bounds: &mut [Bounds],
                  j: usize,
                  centre: &Descriptor|
     -> Vec<u64> {
        let work = |((a, b), dc): ((&mut [u32], &mut [Bounds]), &[Descriptor])| -> u64 {
            with_kernel!(kernel, |k| {
                let mut sum = 0u64;
                for ((near, bound), x) in a.iter_mut().zip(b.iter_mut()).zip(dc) {
                    let d = x.hamming(centre) as u16;
                    let [dist, second] = *bound;
                    let closer = d < dist;
                    *near = if closer { j as u32 } else { *near };
                    *bound = if closer {
                        [d, dist]
                    } else {
                        [dist, second.min(d)]
                    };
                    let d = bound[0] as u64;
                    sum += d * d;
                }
                sum
            })
        };
        if parallel {
            assignment
                .par_chunks_mut(CHUNK)
                .zip(bounds.par_chunks_mut(CHUNK))
                .zip(descs.par_chunks(CHUNK))
                .map(work)
                .collect()
        } else {
            assignment
                .chunks_mut(CHUNK)
                .zip(bounds.chunks_mut(CHUNK))
                .zip(descs.chunks(CHUNK))
                .map(work)
                .collect()
        }
    };
    assignment.fill(0);
    bounds.fill([u16::MAX, u16::MAX]);
    let mut sums = update(assignment, bounds, 0, &first);
    while centroids.len() < k {
        let total: u64 = sums.iter().sum();
        if total == 0 {
            break;
        }
        let mut r = rng.below(total);
        let mut chosen = descs.len() - 1;
        'find: for (ci, &s) in sums.iter().enumerate() {
            if r >= s {
                r -= s;
                continue;
            }
            let start = ci * CHUNK;
            for (i, b) in bounds[start..].iter().enumerate() {
                let d2 = (b[0] as u64) * (b[0] as u64);
                if r < d2 {
                    chosen = start + i;
                    break 'find;
                }
                r -= d2;
            }
        }
        let centre = descs[chosen];
        centroids.push(centre);
        sums = update(assignment, bounds, centroids.len() - 1, &centre);
    }
    centroids
}

/// D² k-means++ seeding as it was (all distances to every new centre), for the reference.
#[cfg(test)]
fn seed_d2_reference(descs: &[Descriptor], k: usize, seed: u64, parallel: bool) -> Vec<Descriptor> {
    let mut rng = SplitMix64::new(seed);
    let first = descs[rng.below(descs.len() as u64) as usize];
    let mut centroids = Vec::with_capacity(k);
    centroids.push(first);
    let mut dist = vec![u32::MAX; descs.len()];
    // Per-chunk sums of D² after folding in the newest centre.
    let kernel = Kernel::detect();
    let update = |dist: &mut [u32], centre: &Descriptor| -> Vec<u64> {
        let work = |(ds, dc): (&mut [u32], &[Descriptor])| -> u64 {
            with_kernel!(kernel, |k| {
                let mut sum = 0u64;
                for (d, x) in ds.iter_mut().zip(dc) {
                    *d = (*d).min(x.hamming(centre));
                    sum += (*d as u64) * (*d as u64);
                }
                sum
            })
        };
        if parallel {
            dist.par_chunks_mut(CHUNK)
                .zip(descs.par_chunks(CHUNK))
                .map(work)
                .collect()
        } else {
            dist.chunks_mut(CHUNK)
                .zip(descs.chunks(CHUNK))
                .map(work)
                .collect()
        }
    };
    let mut sums = update(&mut dist, &first);
    while centroids.len() < k {
        let total: u64 = sums.iter().sum();
        if total == 0 {
            break;
        }
        let mut r = rng.below(total);
        let mut chosen = descs.len() - 1;
        'find: for (ci, &s) in sums.iter().enumerate() {
            if r >= s {
                r -= s;
                continue;
            }
            let start = ci * CHUNK;
            for (i, &d) in dist[start..].iter().enumerate() {
                let d2 = (d as u64) * (d as u64);
                if r < d2 {
                    chosen = start + i;
                    break 'find;
                }
                r -= d2;
            }
        }
        let centre = descs[chosen];
        centroids.push(centre);
        sums = update(&mut dist, &centre);
    }
    centroids
}

/// Assigns every descriptor to its nearest centre in place; returns how many moved.
fn assign(
    descs: &[Descriptor],
    centroids: &[Descriptor],
    assignment: &mut [u32],
    parallel: bool,
) -> usize {
    let kernel = Kernel::detect();
    let work = |(a, d): (&mut [u32], &[Descriptor])| -> usize {
        with_kernel!(kernel, |k| {
            let mut changed = 0;
            for (slot, x) in a.iter_mut().zip(d) {
                let c = k.nearest(x, centroids).0 as u32;
                changed += (*slot != c) as usize;
                *slot = c;
            }
            changed
        })
    };
    if parallel {
        assignment
            .par_chunks_mut(CHUNK)
            .zip(descs.par_chunks(CHUNK))
            .map(work)
            .sum()
    } else {
        work((assignment, descs))
    }
}

fn cluster_sizes(assignment: &[u32], k: usize) -> Vec<u32> {
    let mut sizes = vec![0u32; k];
    for &a in assignment {
        sizes[a as usize] += 1;
    }
    sizes
}

/// Bit counts of every cluster's members.
fn count_members(
    descs: &[Descriptor],
    assignment: &[u32],
    k: usize,
    parallel: bool,
) -> Vec<BitCounts> {
    let work = |(a, d): (&[u32], &[Descriptor])| -> Vec<BitCounts> {
        let mut counts = vec![BitCounts::default(); k];
        for (&c, x) in a.iter().zip(d) {
            counts[c as usize].add(x);
        }
        counts
    };
    if parallel {
        assignment
            .par_chunks(CHUNK)
            .zip(descs.par_chunks(CHUNK))
            .map(work)
            .reduce_with(|mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| x.merge(y));
                a
            })
            .unwrap_or_else(|| vec![BitCounts::default(); k])
    } else {
        work((assignment, descs))
    }
}

/// Bitwise-majority centre of every cluster (none may be empty).
#[cfg(test)]
fn majority_centroids(
    descs: &[Descriptor],
    assignment: &[u32],
    k: usize,
    parallel: bool,
) -> Vec<Descriptor> {
    count_members(descs, assignment, k, parallel)
        .iter_mut()
        .map(BitCounts::majority)
        .collect()
}

/// Re-seeds empty clusters (module docs, step 3); returns whether anything changed.
fn repair(
    descs: &[Descriptor],
    centroids: &mut Vec<Descriptor>,
    assignment: &mut [u32],
    sizes: &mut Vec<u32>,
) -> bool {
    if sizes.iter().all(|&s| s > 0) {
        return false;
    }
    for e in 0..centroids.len() {
        if sizes[e] != 0 {
            continue;
        }
        let mut order: Vec<usize> = (0..centroids.len()).filter(|&c| sizes[c] >= 2).collect();
        order.sort_by_key(|&c| (std::cmp::Reverse(sizes[c]), c));
        for c in order {
            let mut far = None;
            let mut far_d = 0;
            for (i, (&a, x)) in assignment.iter().zip(descs).enumerate() {
                if a as usize == c {
                    let d = x.hamming(&centroids[c]);
                    if d > far_d {
                        far_d = d;
                        far = Some(i);
                    }
                }
            }
            if let Some(i) = far {
                assignment[i] = e as u32;
                sizes[c] -= 1;
                sizes[e] = 1;
                centroids[e] = descs[i];
                break;
            }
        }
    }
    remove_empty(centroids, assignment, sizes);
    true
}

/// Removes clusters without members, renumbering the assignment.
fn remove_empty(centroids: &mut Vec<Descriptor>, assignment: &mut [u32], sizes: &mut Vec<u32>) {
    if sizes.iter().all(|&s| s > 0) {
        return;
    }
    let mut remap = vec![u32::MAX; centroids.len()];
    let mut kept = 0usize;
    for c in 0..centroids.len() {
        if sizes[c] > 0 {
            remap[c] = kept as u32;
            centroids[kept] = centroids[c];
            sizes[kept] = sizes[c];
            kept += 1;
        }
    }
    centroids.truncate(kept);
    sizes.truncate(kept);
    for a in assignment.iter_mut() {
        *a = remap[*a as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(byte: u8) -> Descriptor {
        Descriptor([byte; 32])
    }

    fn check_consistent(descs: &[Descriptor], c: &Clusters) {
        assert!(c.sizes.iter().all(|&s| s > 0), "empty cluster left");
        assert_eq!(c.sizes.iter().sum::<u32>() as usize, descs.len());
        for (x, &a) in descs.iter().zip(&c.assignment) {
            assert_eq!(
                nearest(x, &c.centroids).0,
                a,
                "assignment not nearest-first"
            );
        }
    }

    #[test]
    fn separates_obvious_groups() {
        let mut descs = Vec::new();
        for i in 0..30u8 {
            let mut a = d(0x00);
            a.0[0] = i % 4;
            descs.push(a);
            let mut b = d(0xff);
            b.0[0] = 0xf0 | (i % 4);
            descs.push(b);
        }
        let c = k_majority(&descs, 2, 50, 1);
        check_consistent(&descs, &c);
        assert_eq!(c.centroids.len(), 2);
        assert_eq!(c.sizes, vec![30, 30]);
        for (i, &a) in c.assignment.iter().enumerate() {
            assert_eq!(a, c.assignment[i % 2], "groups mixed");
        }
    }

    #[test]
    fn duplicates_give_fewer_clusters_without_empties() {
        // 3 distinct values among 40 descriptors, k = 5: seeding stops at 3 centres.
        let descs: Vec<_> = (0..40).map(|i| d([0x00, 0x0f, 0xff][i % 3])).collect();
        let c = k_majority(&descs, 5, 50, 3);
        check_consistent(&descs, &c);
        assert_eq!(c.centroids.len(), 3);
        let all_same = vec![d(7); 12];
        let c = k_majority(&all_same, 3, 50, 3);
        assert_eq!(c.centroids, vec![d(7)]);
        assert_eq!(c.sizes, vec![12]);
    }

    #[test]
    fn empty_cluster_is_repaired_from_the_farthest_point_of_the_largest() {
        // Centres 0 and 1 both equal to 0x00 leave cluster 1 empty after assignment.
        let mut descs = vec![d(0x00); 6];
        let mut far = d(0x00);
        far.0[..4].copy_from_slice(&[0xff; 4]);
        descs.push(far);
        let mut centroids = vec![d(0x00), d(0x00)];
        let mut assignment = vec![0u32; descs.len()];
        let mut sizes = cluster_sizes(&assignment, 2);
        assert!(repair(&descs, &mut centroids, &mut assignment, &mut sizes));
        assert_eq!(centroids[1], far);
        assert_eq!(assignment[6], 1);
        assert_eq!(sizes, vec![6, 1]);
        // Nothing to re-seed from: the empty cluster is removed.
        let same = vec![d(1); 4];
        let mut centroids = vec![d(1), d(1), d(1)];
        let mut assignment = vec![0u32; 4];
        let mut sizes = cluster_sizes(&assignment, 3);
        assert!(repair(&same, &mut centroids, &mut assignment, &mut sizes));
        assert_eq!(centroids.len(), 1);
        assert_eq!(sizes, vec![4]);
    }

    #[test]
    fn parallel_and_sequential_paths_agree() {
        let mut s = 5u64;
        let descs: Vec<Descriptor> = (0..PARALLEL_MIN + 1000)
            .map(|_| {
                let mut x = [0u8; 32];
                for b in &mut x {
                    s = crate::vocabulary::rng::mix64(s.wrapping_add(3));
                    *b = s as u8;
                }
                Descriptor(x)
            })
            .collect();
        let par = k_majority(&descs, 8, 5, 11);
        check_consistent(&descs, &par);
        // The sequential path run on the same data by hand.
        let seq = seed_d2_reference(&descs, 8, 11, false);
        assert_eq!(seed_d2_reference(&descs, 8, 11, true), seq);
        let mut a1 = vec![u32::MAX; descs.len()];
        let mut a2 = a1.clone();
        assign(&descs, &seq, &mut a1, true);
        assign(&descs, &seq, &mut a2, false);
        assert_eq!(a1, a2);
        assert_eq!(
            majority_centroids(&descs, &a1, seq.len(), true),
            majority_centroids(&descs, &a1, seq.len(), false)
        );
    }

    /// The bounded seeding picks the reference's centres and leaves the nearest-centre
    /// assignment (first on ties) and valid bounds, on both paths.
    #[test]
    fn bounded_seeding_equals_the_reference() {
        for (n, groups, noise, mask) in [
            (500, 4, 3, 0xff),
            (900, 30, 0, 0x03),
            (PARALLEL_MIN + 500, 12, 4, 0xff),
            (PARALLEL_MIN + 99, 3, 1, 0x01),
        ] {
            let descs = clustered(n, groups, noise, mask, 77 + n as u64);
            for (k, seed) in [(10, 0), (3, 5), (16, 1)] {
                for parallel in [false, true] {
                    let reference = seed_d2_reference(&descs, k, seed, parallel);
                    let mut assignment = vec![u32::MAX; n];
                    let mut bounds = vec![[0u16; 2]; n];
                    let centroids =
                        seed_d2(&descs, k, seed, parallel, &mut assignment, &mut bounds);
                    assert_eq!(centroids, reference, "n {n} k {k}");
                    for ((x, &a), b) in descs.iter().zip(&assignment).zip(&bounds) {
                        let (near, dist) = nearest(x, &centroids);
                        assert_eq!((a, b[0] as u32), (near, dist));
                        for (c, centre) in centroids.iter().enumerate() {
                            if c != a as usize {
                                assert!(b[1] as u32 <= x.hamming(centre));
                            }
                        }
                    }
                }
            }
        }
    }

    /// Random descriptors around `groups` centres, bits flipped with probability 2^-`noise`
    /// (`noise` 0: uniform bits; `mask` limits the bytes, so duplicates and ties are common).
    fn clustered(n: usize, groups: usize, noise: u32, mask: u8, seed: u64) -> Vec<Descriptor> {
        let mut s = seed;
        let mut next = || {
            s = crate::vocabulary::rng::mix64(s.wrapping_add(0x9E37_79B9_7F4A_7C15));
            s
        };
        let centres: Vec<[u64; 4]> = (0..groups)
            .map(|_| [next(), next(), next(), next()])
            .collect();
        (0..n)
            .map(|_| {
                let g = (next() % groups as u64) as usize;
                let mut w = centres[g];
                for x in &mut w {
                    let mut flip = u64::MAX;
                    for _ in 0..noise {
                        flip &= next();
                    }
                    *x ^= if noise == 0 { next() } else { flip };
                }
                let mut bytes: [u8; 32] = bytemuck::cast(w);
                bytes.iter_mut().for_each(|b| *b &= mask);
                Descriptor(bytes)
            })
            .collect()
    }

    /// The fast path (bounds, incremental counts) gives exactly the reference's clusters.
    #[test]
    fn fast_path_equals_the_reference() {
        let mut cases = 0;
        for (n, groups, noise, mask) in [
            (50, 3, 3, 0xff),
            (300, 12, 4, 0xff),
            (1000, 5, 2, 0xff),
            (1000, 40, 0, 0xff),
            (800, 6, 3, 0x01),
            (600, 4, 1, 0x03),
            (2000, 30, 5, 0xff),
            (PARALLEL_MIN + 3000, 25, 4, 0xff),
            (PARALLEL_MIN + 777, 9, 2, 0x11),
        ] {
            let descs = clustered(n, groups, noise, mask, n as u64 ^ mask as u64);
            for (k, cap, seed) in [(10, 25, 0), (4, 3, 7), (2, 1, 9), (16, 50, 3)] {
                if n <= k {
                    continue;
                }
                let fast = k_majority(&descs, k, cap, seed);
                let reference = k_majority_reference(&descs, k, cap, seed);
                assert_eq!(fast.centroids, reference.centroids, "n {n} k {k} cap {cap}");
                assert_eq!(
                    fast.assignment, reference.assignment,
                    "n {n} k {k} cap {cap}"
                );
                assert_eq!(fast.sizes, reference.sizes, "n {n} k {k} cap {cap}");
                check_consistent(&descs, &fast);
                cases += 1;
            }
        }
        assert!(cases >= 30);
    }

    /// The same on inputs with many duplicates, and from starting centres that need repairs
    /// (duplicated centres leave clusters empty), with caps as low as 1 (a repair on the last
    /// iteration).
    #[test]
    fn fast_path_equals_the_reference_with_repairs() {
        for seed in 0..40u64 {
            let mut descs = clustered(120 + seed as usize * 7, 3, 6, 0xff, seed);
            // A block of duplicates and a few far outliers.
            let dup = descs[0];
            descs.extend(std::iter::repeat_n(dup, 40 + seed as usize));
            descs.extend(clustered(3, 3, 0, 0xff, seed + 1000));
            for (k, cap) in [(8, 25), (12, 1), (12, 2), (5, 4)] {
                let fast = k_majority(&descs, k, cap, seed);
                let reference = k_majority_reference(&descs, k, cap, seed);
                assert_eq!(fast.centroids, reference.centroids, "seed {seed} k {k}");
                assert_eq!(fast.assignment, reference.assignment, "seed {seed} k {k}");
                assert_eq!(fast.sizes, reference.sizes, "seed {seed} k {k}");
                // From duplicated and far-off centres: empty clusters at the first
                // assignment, so repairs are certain.
                let mut start: Vec<Descriptor> = descs[..k / 2].to_vec();
                start.extend_from_within(..);
                start.push(Descriptor([0xaa; 32]));
                let before = start.clone();
                let (mut a, mut sizes) = (vec![0u32; descs.len()], Vec::new());
                assign(&descs, &start, &mut a, false);
                sizes.extend(cluster_sizes(&a, start.len()));
                let mut probe = start.clone();
                assert!(repair(&descs, &mut probe, &mut a, &mut sizes));
                let fast = lloyd(&descs, start.clone(), cap);
                let reference = lloyd_reference(&descs, before, cap);
                assert_eq!(fast.centroids, reference.centroids, "seed {seed} k {k}");
                assert_eq!(fast.assignment, reference.assignment, "seed {seed} k {k}");
                assert_eq!(fast.sizes, reference.sizes, "seed {seed} k {k}");
                check_consistent(&descs, &fast);
            }
        }
    }
}
