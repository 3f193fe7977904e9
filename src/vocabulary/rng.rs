//! The seeds of vocabulary training.
//!
//! Draws come from the crate's one SplitMix64 ([`crate::rng`]; its finaliser is re-exported
//! here for the vocabulary's modules). Every node of the tree gets its own generator, seeded
//! from its parent's seed and its index among its siblings ([`child_seed`]), so the
//! clustering of a node never depends on the order in which threads reach it.

pub(crate) use crate::rng::mix64;
use crate::rng::GOLDEN;

/// The seed of child `index` of a node whose seed is `parent`:
/// `mix64(parent ^ mix64((index + 1)·GOLDEN))` (wrapping).
#[inline]
pub(crate) fn child_seed(parent: u64, index: usize) -> u64 {
    mix64(parent ^ mix64((index as u64).wrapping_add(1).wrapping_mul(GOLDEN)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn child_seeds_differ() {
        let seeds = [child_seed(5, 0), child_seed(5, 1), child_seed(6, 0)];
        assert!(seeds[0] != seeds[1] && seeds[0] != seeds[2], "{seeds:x?}");
    }
}
