//! SplitMix64, the one seeded random-number generator of the crate.
//!
//! SplitMix64 (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number
//! generators", OOPSLA 2014; the constants are those of Vigna's public-domain `splitmix64.c`):
//! the state advances by the golden-ratio increment `0x9E3779B97F4A7C15` (wrapping) and each
//! output is the new state passed through the [`mix64`] finaliser
//! `z = (z ^ z>>30)·0xBF58476D1CE4E5B9; z = (z ^ z>>27)·0x94D049BB133111EB; z ^ z>>31`
//! (wrapping `u64` arithmetic).
//!
//! It is written out here rather than taken from a crate because its output stream for a seed
//! is a file-format contract: vocabularies trained with a given seed, the translator's seeded
//! style codes (whose Python transcription is in `preprocess::translator::style`), RANSAC
//! draws and the synthetic world all stay bit-identical across dependency upgrades (`rand`'s
//! range sampling algorithms are allowed to change between versions). Every user derives its
//! draws from [`SplitMix64::next_u64`] or [`mix64`]; how it maps 64 bits to a range or a
//! float is its own documented choice.

/// The golden-ratio increment of the SplitMix64 state.
pub(crate) const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finaliser (a bijection of `u64` with good avalanche).
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A SplitMix64 stream.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A stream starting from state `seed` (its first output is `mix64(seed + GOLDEN)`).
    #[inline]
    pub(crate) fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix64(self.state)
    }

    /// A value in `0..bound` (`bound > 0`) by Lemire's multiply-shift: the high 64 bits of
    /// `next_u64() × bound`. The bias is at most `bound / 2⁶⁴`.
    #[inline]
    pub(crate) fn below(&mut self, bound: u64) -> u64 {
        debug_assert!(bound > 0);
        ((self.next_u64() as u128 * bound as u128) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_reference_splitmix64() {
        // First outputs of Vigna's splitmix64.c seeded with 1234567, a widely quoted test
        // vector (the Python transcription in `preprocess::translator::style` gives the same).
        let mut r = SplitMix64::new(1_234_567);
        let got: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(
            got,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423
            ]
        );
    }

    #[test]
    fn below_stays_in_range() {
        let mut r = SplitMix64::new(7);
        for bound in [1u64, 2, 3, 10, 1 << 40] {
            for _ in 0..100 {
                assert!(r.below(bound) < bound);
            }
        }
    }
}
