//! Bootstrapped training sets of any size from the real drive frames (issue 18, item 4: an
//! ORBvoc-size vocabulary from 10⁷ descriptors, where the 100 frames give only 227,489).
//!
//! Generator, for `n` descriptors in images of [`IMAGE_SIZE`] (the last image takes the
//! remainder), with a seed `s`:
//!
//! - image `j` has its own SplitMix64 generator seeded with `mix(s, j)` (so images can be
//!   generated in parallel and the result is the same on any thread count);
//! - it draws one source frame `f` uniformly among the frames of
//!   [`training_descriptors`](super::training_descriptors) (the 100 drive frames, OpenCV-mode
//!   ORB, 2300 features), so that an image holds the descriptors of one view, as a real
//!   training image does and as the document frequencies of the weighting step assume;
//! - each of its descriptors is a descriptor of frame `f` drawn uniformly (with replacement),
//!   with every one of its 256 bits flipped independently with probability 2⁻⁵ = 1/32 (the
//!   flip mask of each 64-bit word is the AND of five random words): 8 bits flipped on
//!   average, well inside the distance at which ORB descriptors match (≈ 50 bits), so that
//!   the copies of a real descriptor stay a cluster but are almost never identical.
//!
//! Draws use Lemire's multiply-shift reduction (`(x · m) >> 64`), whose tiny bias does not
//! matter here. The generator is exact integer arithmetic: the same `(n, s)` always give the
//! same images.
#![allow(dead_code)]

use rayon::prelude::*;
use thermal_vpr::Descriptor;

/// Descriptors per bootstrapped image.
pub const IMAGE_SIZE: usize = 1000;

/// Bits flipped with probability 2^-`FLIP_LOG2`.
pub const FLIP_LOG2: u32 = 5;

fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }

    fn below(&mut self, m: usize) -> usize {
        ((self.next() as u128 * m as u128) >> 64) as usize
    }
}

/// `n` bootstrapped descriptors from `frames` (module docs), in images of [`IMAGE_SIZE`].
pub fn bootstrap_from(frames: &[Vec<Descriptor>], n: usize, seed: u64) -> Vec<Vec<Descriptor>> {
    let frames: Vec<&Vec<Descriptor>> = frames.iter().filter(|f| !f.is_empty()).collect();
    assert!(
        !frames.is_empty(),
        "no source descriptors to bootstrap from"
    );
    let images = n.div_ceil(IMAGE_SIZE);
    (0..images)
        .into_par_iter()
        .map(|j| {
            let len = IMAGE_SIZE.min(n - j * IMAGE_SIZE);
            let mut rng = SplitMix64(mix64(seed ^ mix64(j as u64)));
            let frame = frames[rng.below(frames.len())];
            (0..len)
                .map(|_| {
                    let src = frame[rng.below(frame.len())];
                    let mut words: [u64; 4] = bytemuck::cast(src.0);
                    for w in &mut words {
                        let mut mask = u64::MAX;
                        for _ in 0..FLIP_LOG2 {
                            mask &= rng.next();
                        }
                        *w ^= mask;
                    }
                    Descriptor(bytemuck::cast(words))
                })
                .collect()
        })
        .collect()
}

/// `n` descriptors bootstrapped from the drive frames' training descriptors, seed `seed`.
pub fn bootstrap(n: usize, seed: u64) -> Vec<Vec<Descriptor>> {
    bootstrap_from(&super::training_descriptors(), n, seed)
}
