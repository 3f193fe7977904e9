//! Feature matching guided by the vocabulary's direct index, as ORB-SLAM's
//! `ORBmatcher::SearchByBoW(KeyFrame*, KeyFrame*, …)` (Mur-Artal & Tardós, ORB-SLAM2, 2017).
//!
//! Only features under the same vocabulary node (the [`FeatureVector`] at the detector's
//! direct-index level) are compared. Walking the two feature vectors' common nodes in
//! increasing node id, for each query feature i under the node (in increasing index):
//! - the best and second-best Hamming distances d₁ ≤ d₂ to the matched keyframe's features
//!   under the node that are not yet matched (the first of equal distances wins);
//! - the match (i, j) is kept when d₁ < `max_distance` (ORB-SLAM's `TH_LOW` = 50, strict as in
//!   its keyframe-to-keyframe search) and d₁ < `nn_ratio`·d₂ (0.75 in ORB-SLAM's loop closing;
//!   with a single feature under the node d₂ = 256); j is then taken (one-to-one, first come).
//!
//! With `check_orientation` (ORB-SLAM: on), the angle differences of the matches
//! (query − matched, in [0°, 360°)) are binned into `orientation_bins` (30) bins of
//! 360°/30 = 12°, bin = round(Δ/12°) mod 30, and only the matches in the three fullest bins
//! survive, the second and third only when they hold at least a tenth of the fullest
//! (ORB-SLAM's `ComputeThreeMaxima`). ORB-SLAM computes the bin as round(Δ·(1/30)), i.e.
//! 30° bins of which only 13 are used: a known slip; we use the 12° bins it intends.

use serde::{Deserialize, Serialize};

use crate::bow::FeatureVector;
use crate::error::{Error, Result};
use crate::features::hamming::{with_kernel, Kernel};
use crate::features::Descriptor;

/// Parameters of the guided matching (module docs give each default's source).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatchingParams {
    /// A match needs a Hamming distance strictly below this (ORB-SLAM's `TH_LOW`: 50).
    pub max_distance: u32,
    /// A match needs best < `nn_ratio` × second best (ORB-SLAM's loop closing: 0.75).
    pub nn_ratio: f32,
    /// Keep only the matches of the three dominant rotation bins (ORB-SLAM: true).
    pub check_orientation: bool,
    /// Number of rotation bins over 360° (ORB-SLAM's `HISTO_LENGTH`: 30).
    pub orientation_bins: u32,
}

impl Default for MatchingParams {
    fn default() -> Self {
        Self {
            max_distance: 50,
            nn_ratio: 0.75,
            check_orientation: true,
            orientation_bins: 30,
        }
    }
}

impl MatchingParams {
    /// Checks the ranges: distance in 1..=257, ratio in (0, 1], at least one bin.
    pub fn validate(&self) -> Result<()> {
        if !(1..=257).contains(&self.max_distance) {
            return Err(Error::param("matching.max_distance", "must be in 1..=257"));
        }
        if !(self.nn_ratio > 0.0 && self.nn_ratio <= 1.0) {
            return Err(Error::param("matching.nn_ratio", "must be in (0, 1]"));
        }
        if self.orientation_bins == 0 || self.orientation_bins > 360 {
            return Err(Error::param(
                "matching.orientation_bins",
                "must be in 1..=360",
            ));
        }
        Ok(())
    }
}

/// One side of a match: a keyframe's direct index, descriptors and keypoint angles (degrees).
pub(crate) struct MatchSide<'a> {
    pub features: &'a FeatureVector,
    pub descriptors: &'a [Descriptor],
    pub angles: &'a [f32],
}

/// The guided matches (query index, matched index), sorted by query index (module docs).
/// Indices in the feature vectors must be below the descriptor counts (the detector checks
/// it on insertion and on load).
///
/// The pairing loop runs compiled with the CPU's POPCNT instruction where it has one (the
/// crate's Hamming-kernel dispatch, [`Kernel`]): the x86-64 baseline lacks it, and each
/// Hamming distance is then a bit-twiddling sequence several times slower. The matches do not
/// depend on it.
pub(crate) fn search_by_bow(
    query: &MatchSide<'_>,
    other: &MatchSide<'_>,
    params: &MatchingParams,
) -> Vec<(u32, u32)> {
    search_by_bow_with(Kernel::detect(), query, other, params)
}

/// [`search_by_bow`] with the given kernel's target features.
fn search_by_bow_with(
    kernel: Kernel,
    query: &MatchSide<'_>,
    other: &MatchSide<'_>,
    params: &MatchingParams,
) -> Vec<(u32, u32)> {
    let mut matches = with_kernel!(kernel, |_k| pair_under_common_nodes(query, other, params));
    if params.check_orientation && !matches.is_empty() {
        keep_dominant_rotations(&mut matches, query, other, params.orientation_bins);
    }
    matches.sort_unstable();
    matches
}

/// The ratio-tested, one-to-one pairs under the common nodes, in walking order (module docs).
#[inline(always)]
fn pair_under_common_nodes(
    query: &MatchSide<'_>,
    other: &MatchSide<'_>,
    params: &MatchingParams,
) -> Vec<(u32, u32)> {
    let mut taken = vec![false; other.descriptors.len()];
    let mut matches: Vec<(u32, u32)> = Vec::new();
    let (a, b) = (query.features.entries(), other.features.entries());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                for &qi in &a[i].1 {
                    let d = &query.descriptors[qi as usize];
                    let (mut best, mut second, mut best_j) = (256u32, 256u32, u32::MAX);
                    for &oj in &b[j].1 {
                        if taken[oj as usize] {
                            continue;
                        }
                        let dist = d.hamming(&other.descriptors[oj as usize]);
                        if dist < best {
                            second = best;
                            best = dist;
                            best_j = oj;
                        } else if dist < second {
                            second = dist;
                        }
                    }
                    if best_j != u32::MAX
                        && best < params.max_distance
                        && (best as f32) < params.nn_ratio * second as f32
                    {
                        taken[best_j as usize] = true;
                        matches.push((qi, best_j));
                    }
                }
                i += 1;
                j += 1;
            }
        }
    }
    matches
}

/// ORB-SLAM's rotation consistency check (module docs): keeps the matches of the three
/// dominant bins of angle differences.
fn keep_dominant_rotations(
    matches: &mut Vec<(u32, u32)>,
    query: &MatchSide<'_>,
    other: &MatchSide<'_>,
    orientation_bins: u32,
) {
    let bins = orientation_bins as usize;
    let width = 360.0 / bins as f32;
    let bin_of = |&(qi, oj): &(u32, u32)| -> usize {
        let rot = (query.angles[qi as usize] - other.angles[oj as usize]).rem_euclid(360.0);
        ((rot / width).round() as usize) % bins
    };
    let mut histogram = vec![0usize; bins];
    for m in matches.iter() {
        histogram[bin_of(m)] += 1;
    }
    let keep = three_maxima(&histogram);
    matches.retain(|m| keep.contains(&Some(bin_of(m))));
}

/// The three fullest bins (ORB-SLAM's `ComputeThreeMaxima`): the second and third are
/// dropped when they hold less than a tenth of the first; the first of equal bins wins.
fn three_maxima(histogram: &[usize]) -> [Option<usize>; 3] {
    let (mut m1, mut m2, mut m3) = (0usize, 0usize, 0usize);
    let (mut i1, mut i2, mut i3) = (None, None, None);
    for (i, &n) in histogram.iter().enumerate() {
        if n > m1 {
            (m3, i3) = (m2, i2);
            (m2, i2) = (m1, i1);
            (m1, i1) = (n, Some(i));
        } else if n > m2 {
            (m3, i3) = (m2, i2);
            (m2, i2) = (n, Some(i));
        } else if n > m3 {
            (m3, i3) = (n, Some(i));
        }
    }
    if (m2 as f64) < 0.1 * m1 as f64 {
        (i2, i3) = (None, None);
    } else if (m3 as f64) < 0.1 * m1 as f64 {
        i3 = None;
    }
    [i1, i2, i3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc(seed: u8) -> Descriptor {
        let mut d = [0u8; 32];
        for (k, b) in d.iter_mut().enumerate() {
            *b = seed
                .wrapping_mul(37)
                .wrapping_add((k as u8).wrapping_mul(91))
                ^ (seed >> 1);
        }
        Descriptor(d)
    }

    fn flip(d: &Descriptor, bits: usize) -> Descriptor {
        let mut out = *d;
        for b in 0..bits {
            out.0[b / 8 % 32] ^= 1 << (b % 8);
        }
        out
    }

    #[test]
    fn matches_within_nodes_with_ratio_and_threshold() {
        // Node 1: query 0 ↔ other 0 (3 bits apart, the rest far): kept.
        // Node 2: query 1 has two equally close candidates: ratio fails.
        // Node 3: query 2 ↔ other 3 at 60 bits: above TH_LOW.
        // Node 4 only in the query.
        let q = vec![desc(1), desc(2), desc(3), desc(4)];
        let o = vec![
            flip(&desc(1), 3),
            flip(&desc(2), 4),
            flip(&desc(2), 4),
            flip(&desc(3), 60),
        ];
        let qf = FeatureVector::from_pairs(vec![(1, 0), (2, 1), (3, 2), (4, 3)]);
        let of = FeatureVector::from_pairs(vec![(1, 0), (2, 1), (2, 2), (3, 3)]);
        let angles = [0.0f32; 4];
        let m = search_by_bow(
            &MatchSide {
                features: &qf,
                descriptors: &q,
                angles: &angles,
            },
            &MatchSide {
                features: &of,
                descriptors: &o,
                angles: &angles,
            },
            &MatchingParams::default(),
        );
        assert_eq!(m, vec![(0, 0)]);
    }

    #[test]
    fn one_to_one_and_orientation_filter() {
        // 20 features matched with a consistent 90° rotation, plus one at 200°.
        let q: Vec<Descriptor> = (0..21).map(|i| desc(10 + i)).collect();
        let o: Vec<Descriptor> = q.iter().map(|d| flip(d, 2)).collect();
        let qf = FeatureVector::from_pairs((0..21).map(|i| (i % 3, i)).collect());
        let of = qf.clone();
        let qa: Vec<f32> = (0..21)
            .map(|i| {
                if i == 20 {
                    250.0
                } else {
                    100.0 + i as f32 * 0.1
                }
            })
            .collect();
        let oa = vec![10.0f32; 21];
        let run = |check: bool| {
            search_by_bow(
                &MatchSide {
                    features: &qf,
                    descriptors: &q,
                    angles: &qa,
                },
                &MatchSide {
                    features: &of,
                    descriptors: &o,
                    angles: &oa,
                },
                &MatchingParams {
                    check_orientation: check,
                    ..MatchingParams::default()
                },
            )
        };
        let all = run(false);
        assert_eq!(all.len(), 21);
        assert!(all.iter().all(|&(a, b)| a == b));
        let filtered = run(true);
        assert_eq!(filtered.len(), 20);
        assert!(!filtered.contains(&(20, 20)));
    }

    #[test]
    fn every_kernel_gives_the_same_matches() {
        // 600 random features on each side under the same 40 nodes, the other side's a noisy
        // copy of the query's half the time: near ties, ratio rejections and taken features.
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut next = || rng.next_u64();
        let n = 600u32;
        let q: Vec<Descriptor> = (0..n)
            .map(|_| Descriptor(std::array::from_fn(|_| next() as u8)))
            .collect();
        let o: Vec<Descriptor> = q
            .iter()
            .map(|d| {
                if next() % 2 == 0 {
                    flip(d, (next() % 40) as usize)
                } else {
                    Descriptor(std::array::from_fn(|_| next() as u8))
                }
            })
            .collect();
        let qf = FeatureVector::from_pairs((0..n).map(|i| ((next() % 40) as u32, i)).collect());
        let of = qf.clone();
        // A consistent rotation of 24°–30° (the copies' matches survive the orientation
        // check; the others' spread over every bin).
        let qa: Vec<f32> = (0..n).map(|_| (next() % 360) as f32).collect();
        let oa: Vec<f32> = qa
            .iter()
            .map(|a| (a + 330.0 + (next() % 7) as f32) % 360.0)
            .collect();
        let (qs, os) = (
            MatchSide {
                features: &qf,
                descriptors: &q,
                angles: &qa,
            },
            MatchSide {
                features: &of,
                descriptors: &o,
                angles: &oa,
            },
        );
        let params = MatchingParams::default();
        let reference = search_by_bow_with(Kernel::Portable, &qs, &os, &params);
        assert!(reference.len() > 20, "{} matches", reference.len());
        for kernel in Kernel::available() {
            assert_eq!(
                search_by_bow_with(kernel, &qs, &os, &params),
                reference,
                "{kernel:?}"
            );
        }
    }

    #[test]
    fn three_maxima_follows_orb_slam() {
        assert_eq!(
            three_maxima(&[5, 100, 20, 9, 50]),
            [Some(1), Some(4), Some(2)]
        );
        assert_eq!(three_maxima(&[5, 100, 9, 1]), [Some(1), None, None]);
        assert_eq!(three_maxima(&[50, 100, 9, 1]), [Some(1), Some(0), None]);
        assert_eq!(three_maxima(&[0, 0]), [None, None, None]);
    }
}
