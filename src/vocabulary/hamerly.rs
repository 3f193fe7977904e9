//! The assignment step of k-majority accelerated with Hamerly's bounds (G. Hamerly, "Making
//! k-means even faster", SDM 2010; the idea of bounding distances with the triangle inequality
//! is C. Elkan's, "Using the triangle inequality to accelerate k-means", ICML 2003), on
//! Hamming distance, which is a metric; and the incremental update of the clusters' bit
//! counts.
//!
//! Each descriptor `x`, assigned to centre `a`, keeps an upper bound `u ≥ d(x, cₐ)` and a
//! lower bound `l ≤ min_{c≠a} d(x, c_c)`. When the centres move, centre `c` by
//! `δ_c = d(c_old, c_new)`, the triangle inequality keeps them bounds after `u ← u + δₐ` and
//! `l ← l − max_{c≠a} δ_c` (Hamerly's update). The step then decides, for each descriptor:
//!
//! 1. if `u < l`, `x` stays at `a`: `d(x, cₐ) ≤ u < l ≤ d(x, c_c)` for every other centre,
//!    so `a` is the unique nearest centre;
//! 2. else `u ← d(x, cₐ)` exactly, and the same test again;
//! 3. else all `k` distances are computed: `a ←` the nearest centre, the first one on ties
//!    (strict `<`, the rule of the plain step and of the tree's descent), `u ←` its
//!    distance, `l ←` the second smallest distance.
//!
//! Both tests are strict, so a tie between `a` and any other centre always reaches step 3:
//! the assignment is exactly the plain step's (nearest centre, first on ties), only with fewer
//! distances computed. Bounds are `u16` (distances are at most 256): `u` saturates at
//! `u16::MAX` and `l` stops at 0, which keeps both valid.
//!
//! Each descriptor that changes cluster is removed from the old cluster's [`BitCounts`] and
//! added to the new one's (so the next majority centres need no recount over all members),
//! and both clusters are marked as changed. Work is split into fixed chunks; the moves of a
//! chunk are applied in index order after the parallel pass, and counts are integer sums, so
//! the result does not depend on the thread count.

use rayon::prelude::*;

use super::centroid::BitCounts;
use crate::features::hamming::{with_kernel, Kernel};
use crate::features::Descriptor;

/// Descriptors per parallel work item (as the other steps of k-majority).
const CHUNK: usize = 4096;

/// `[upper, lower]` bounds of one descriptor (module docs).
pub(crate) type Bounds = [u16; 2];

/// Index of the nearest centre (first on ties), its distance and the second smallest
/// distance (`u32::MAX` with a single centre).
#[inline(always)]
fn nearest_two(x: &Descriptor, centroids: &[Descriptor]) -> (u32, u32, u32) {
    let (mut best, mut best_i, mut second) = (u32::MAX, 0u32, u32::MAX);
    for (i, c) in centroids.iter().enumerate() {
        let d = x.hamming(c);
        if d < best {
            second = best;
            best = d;
            best_i = i as u32;
        } else if d < second {
            second = d;
        }
    }
    (best_i, best, second)
}

#[inline(always)]
fn clamp(d: u32) -> u16 {
    d.min(u16::MAX as u32) as u16
}

/// Assigns every descriptor to its nearest centre (first on ties) computing all distances,
/// and sets its exact bounds; returns how many descriptors changed cluster.
pub(crate) fn assign_exact(
    descs: &[Descriptor],
    centroids: &[Descriptor],
    assignment: &mut [u32],
    bounds: &mut [Bounds],
    parallel: bool,
) -> usize {
    let kernel = Kernel::detect();
    let work = |((a, b), d): ((&mut [u32], &mut [Bounds]), &[Descriptor])| -> usize {
        with_kernel!(kernel, |k| {
            let mut changed = 0;
            for ((slot, bound), x) in a.iter_mut().zip(b.iter_mut()).zip(d) {
                let (c, d1, d2) = nearest_two(x, centroids);
                changed += (*slot != c) as usize;
                *slot = c;
                *bound = [clamp(d1), clamp(d2)];
            }
            changed
        })
    };
    if parallel {
        assignment
            .par_chunks_mut(CHUNK)
            .zip(bounds.par_chunks_mut(CHUNK))
            .zip(descs.par_chunks(CHUNK))
            .map(work)
            .sum()
    } else {
        work(((assignment, bounds), descs))
    }
}

/// The clusters' state carried between Lloyd iterations.
pub(crate) struct Members<'a> {
    /// Cluster of each descriptor.
    pub(crate) assignment: &'a mut [u32],
    /// Bounds of each descriptor, valid for `centroids`.
    pub(crate) bounds: &'a mut [Bounds],
    /// Bit counts of each cluster's members.
    pub(crate) counts: &'a mut [BitCounts],
    /// Clusters whose members changed since the flags were last cleared.
    pub(crate) dirty: &'a mut [bool],
}

/// The bounded assignment step (module docs) after the centres moved: `moved[c]` is the
/// Hamming distance between centre `c`'s previous and current value, and the bounds of
/// `members` were valid for the previous centres. Updates the assignment, the bounds, the
/// counts and the dirty flags; returns how many descriptors changed cluster.
pub(crate) fn reassign(
    descs: &[Descriptor],
    centroids: &[Descriptor],
    moved: &[u32],
    members: Members,
    parallel: bool,
) -> usize {
    let k = centroids.len();
    // Hamerly's lower-bound decrease: the largest move among the other centres.
    let (mut top, mut top_i, mut runner_up) = (0u32, usize::MAX, 0u32);
    for (c, &m) in moved.iter().enumerate() {
        if m > top {
            runner_up = top;
            top = m;
            top_i = c;
        } else if m > runner_up {
            runner_up = m;
        }
    }
    let shrink: Vec<u16> = (0..k)
        .map(|c| clamp(if c == top_i { runner_up } else { top }))
        .collect();
    let grow: Vec<u16> = moved.iter().map(|&m| clamp(m)).collect();
    let kernel = Kernel::detect();
    // Decides one chunk; `on_move(i, old)` for each descriptor `i` (chunk index) that moved.
    let decide = |a: &mut [u32],
                  b: &mut [Bounds],
                  d: &[Descriptor],
                  on_move: &mut dyn FnMut(usize, u32)|
     -> usize {
        with_kernel!(kernel, |kk| {
            let mut changed = 0;
            for (i, ((slot, bound), x)) in a.iter_mut().zip(b.iter_mut()).zip(d).enumerate() {
                let old = *slot as usize;
                let upper = bound[0].saturating_add(grow[old]);
                let lower = bound[1].saturating_sub(shrink[old]);
                if upper < lower {
                    *bound = [upper, lower];
                    continue;
                }
                let exact = clamp(x.hamming(&centroids[old]));
                if exact < lower {
                    *bound = [exact, lower];
                    continue;
                }
                let (c, d1, d2) = nearest_two(x, centroids);
                *bound = [clamp(d1), clamp(d2)];
                if c as usize != old {
                    *slot = c;
                    changed += 1;
                    on_move(i, old as u32);
                }
            }
            changed
        })
    };
    let Members {
        assignment,
        bounds,
        counts,
        dirty,
    } = members;
    let mut apply = |i: usize, old: u32, new: u32| {
        counts[old as usize].remove(&descs[i]);
        counts[new as usize].add(&descs[i]);
        dirty[old as usize] = true;
        dirty[new as usize] = true;
    };
    if parallel {
        let per_chunk: Vec<(usize, Vec<(u32, u32)>)> = assignment
            .par_chunks_mut(CHUNK)
            .zip(bounds.par_chunks_mut(CHUNK))
            .zip(descs.par_chunks(CHUNK))
            .enumerate()
            .map(|(ci, ((a, b), d))| {
                let mut moves = Vec::new();
                let changed = decide(a, b, d, &mut |i, old| {
                    moves.push(((ci * CHUNK + i) as u32, old));
                });
                (changed, moves)
            })
            .collect();
        let mut changed = 0;
        for (n, moves) in per_chunk {
            changed += n;
            for (i, old) in moves {
                apply(i as usize, old, assignment[i as usize]);
            }
        }
        changed
    } else {
        let mut moves = Vec::new();
        let changed = decide(assignment, bounds, descs, &mut |i, old| {
            moves.push((i, old))
        });
        for (i, old) in moves {
            apply(i, old, assignment[i]);
        }
        changed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::hamming::{Nearest, Scalar};

    fn random(n: usize, seed: u64, bits: u8) -> Vec<Descriptor> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                let mut x = [0u8; 32];
                for b in &mut x {
                    s = crate::vocabulary::rng::mix64(s.wrapping_add(7));
                    // Few distinct values, so ties are common.
                    *b = (s as u8) & bits;
                }
                Descriptor(x)
            })
            .collect()
    }

    #[test]
    fn nearest_two_matches_the_plain_kernel_with_ties() {
        let cs = random(9, 1, 0x03);
        for x in random(500, 2, 0x03) {
            let (i, d1, d2) = nearest_two(&x, &cs);
            assert_eq!(Scalar.nearest(&x, &cs), (i as usize, d1));
            let mut ds: Vec<u32> = cs.iter().map(|c| x.hamming(c)).collect();
            ds.sort_unstable();
            assert_eq!((d1, d2), (ds[0], ds[1]));
        }
    }

    /// The bounded step equals the plain one as centres drift, ties included, on both paths.
    #[test]
    fn bounded_step_equals_the_plain_step() {
        for (parallel, n, mask) in [(false, 700, 0x01u8), (true, 3 * CHUNK + 17, 0x11)] {
            let descs = random(n, 3, mask);
            let mut centroids = random(6, 4, mask);
            let mut assignment = vec![0u32; n];
            let mut bounds = vec![[0u16; 2]; n];
            assign_exact(&descs, &centroids, &mut assignment, &mut bounds, parallel);
            let mut counts = vec![BitCounts::default(); centroids.len()];
            for (x, &a) in descs.iter().zip(&assignment) {
                counts[a as usize].add(x);
            }
            let mut moves_seen = 0;
            for step in 0..12u64 {
                // Move some centres a little (and one not at all).
                let drift = random(centroids.len(), 100 + step, mask);
                let old = centroids.clone();
                for (c, (centre, noise)) in centroids.iter_mut().zip(&drift).enumerate() {
                    if c != 2 {
                        centre.0[(step as usize + c) % 32] ^= noise.0[0] | 1;
                    }
                }
                let moved: Vec<u32> = old
                    .iter()
                    .zip(&centroids)
                    .map(|(a, b)| a.hamming(b))
                    .collect();
                let before = assignment.clone();
                let mut dirty = vec![false; centroids.len()];
                let changed = reassign(
                    &descs,
                    &centroids,
                    &moved,
                    Members {
                        assignment: &mut assignment,
                        bounds: &mut bounds,
                        counts: &mut counts,
                        dirty: &mut dirty,
                    },
                    parallel,
                );
                let plain: Vec<u32> = descs
                    .iter()
                    .map(|x| Scalar.nearest(x, &centroids).0 as u32)
                    .collect();
                assert_eq!(assignment, plain, "step {step}");
                let moved_now = before.iter().zip(&plain).filter(|(a, b)| a != b).count();
                assert_eq!(changed, moved_now);
                moves_seen += moved_now;
                for (c, counted) in counts.iter().enumerate() {
                    let mut fresh = BitCounts::default();
                    descs
                        .iter()
                        .zip(&plain)
                        .filter(|&(_, &a)| a as usize == c)
                        .for_each(|(x, _)| fresh.add(x));
                    assert_eq!(counted.len(), fresh.len());
                    assert_eq!(counted.totals(), fresh.totals());
                    let touched = before
                        .iter()
                        .zip(&plain)
                        .any(|(&a, &b)| a != b && (a as usize == c || b as usize == c));
                    assert_eq!(dirty[c], touched);
                }
                for ((x, &a), b) in descs.iter().zip(&assignment).zip(&bounds) {
                    assert!(b[0] as u32 >= x.hamming(&centroids[a as usize]));
                    for (c, centre) in centroids.iter().enumerate() {
                        if c != a as usize {
                            assert!(b[1] as u32 <= x.hamming(centre));
                        }
                    }
                }
            }
            assert!(moves_seen > 0, "the test moved nothing");
        }
    }
}
