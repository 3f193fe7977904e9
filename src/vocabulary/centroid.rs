//! Bitwise-majority centroids of binary descriptors (the "k-majority" of Grana et al., used by
//! DBoW2's `FORB::meanValue`).
//!
//! The centroid of `n` descriptors has bit `j` set when at least `⌈n/2⌉` of them have bit `j`
//! set: a strict majority for odd `n`, and a tie (exactly `n/2` ones) sets the bit for even
//! `n`, exactly as DBoW2 (`sum ≥ n/2 + n%2`).
//!
//! Counting is done eight bits at a time: each descriptor byte is spread by a 256-entry table
//! into a `u64` whose eight bytes are its eight bits, and these are added into one `u64` per
//! descriptor byte, so 32 additions count all 256 bits; the packed 8-bit lanes are flushed into
//! `u32` counters every 255 descriptors, before they can overflow.
//!
//! Descriptors can also be removed (the incremental update of k-majority's Lloyd iterations,
//! where only the descriptors that changed cluster move between the counts of two clusters):
//! removals go into a second set of packed lanes, flushed together with the first, so each
//! counter becomes `count + added − removed`, exact integer arithmetic that never underflows
//! as long as only added descriptors are removed.

use crate::features::Descriptor;

/// `SPREAD[b]` has byte `j` equal to bit `j` of `b`.
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut j = 0;
        let mut v = 0u64;
        while j < 8 {
            v |= (((b >> j) & 1) as u64) << (8 * j);
            j += 1;
        }
        t[b] = v;
        b += 1;
    }
    t
};

/// Per-bit counts of a set of descriptors.
#[derive(Clone)]
pub(crate) struct BitCounts {
    /// `counts[j]`: how many of the added descriptors have bit `j` set.
    counts: [u32; 256],
    /// Packed 8-bit partial counts, one `u64` per descriptor byte.
    lanes: [u64; 32],
    /// Packed 8-bit partial counts of removed descriptors.
    removed: [u64; 32],
    /// Descriptors added into `lanes` or `removed` since the last flush (the larger).
    pending: u32,
    /// Descriptors in the set (added minus removed).
    n: u32,
}

impl Default for BitCounts {
    fn default() -> Self {
        Self {
            counts: [0; 256],
            lanes: [0; 32],
            removed: [0; 32],
            pending: 0,
            n: 0,
        }
    }
}

impl BitCounts {
    /// Adds one descriptor.
    #[inline]
    pub(crate) fn add(&mut self, d: &Descriptor) {
        for (lane, &byte) in self.lanes.iter_mut().zip(d.0.iter()) {
            *lane += SPREAD[byte as usize];
        }
        self.pending += 1;
        self.n += 1;
        if self.pending == 255 {
            self.flush();
        }
    }

    /// Removes one descriptor, which must have been added (module docs).
    #[inline]
    pub(crate) fn remove(&mut self, d: &Descriptor) {
        for (lane, &byte) in self.removed.iter_mut().zip(d.0.iter()) {
            *lane += SPREAD[byte as usize];
        }
        self.pending += 1;
        self.n -= 1;
        if self.pending == 255 {
            self.flush();
        }
    }

    fn flush(&mut self) {
        for (i, (lane, removed)) in self.lanes.iter_mut().zip(&mut self.removed).enumerate() {
            let (add, sub) = (lane.to_le_bytes(), removed.to_le_bytes());
            for j in 0..8 {
                let c = &mut self.counts[8 * i + j];
                *c = *c + add[j] as u32 - sub[j] as u32;
            }
            *lane = 0;
            *removed = 0;
        }
        self.pending = 0;
    }

    /// Adds the counts of `other` (integer sums, so the result does not depend on how the
    /// descriptors were split between the two).
    pub(crate) fn merge(&mut self, other: &BitCounts) {
        let mut other = other.clone();
        other.flush();
        self.flush();
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.n += other.n;
    }

    /// The per-bit counts (for tests).
    #[cfg(test)]
    pub(crate) fn totals(&self) -> [u32; 256] {
        let mut c = self.clone();
        c.flush();
        c.counts
    }

    /// Number of descriptors in the set.
    pub(crate) fn len(&self) -> u32 {
        self.n
    }

    /// The bitwise-majority descriptor (DBoW2's tie rule: bit set when count ≥ ⌈n/2⌉). All
    /// zeros when nothing was added. Flushes the pending lanes (which changes no count).
    pub(crate) fn majority(&mut self) -> Descriptor {
        self.flush();
        let mut out = [0u8; 32];
        if self.n == 0 {
            return Descriptor(out);
        }
        let threshold = self.n.div_ceil(2);
        for (byte, counts) in out.iter_mut().zip(self.counts.chunks_exact(8)) {
            let mut b = 0u8;
            for (j, &c) in counts.iter().enumerate() {
                b |= ((c >= threshold) as u8) << j;
            }
            *byte = b;
        }
        Descriptor(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive_majority(ds: &[Descriptor]) -> Descriptor {
        let n = ds.len() as u32;
        let mut out = [0u8; 32];
        for bit in 0..256 {
            let c = ds.iter().filter(|d| d.bit(bit)).count() as u32;
            if c >= n / 2 + n % 2 {
                out[bit / 8] |= 1 << (bit % 8);
            }
        }
        Descriptor(out)
    }

    #[test]
    fn tie_sets_the_bit_and_odd_needs_strict_majority() {
        let one = Descriptor([0xff; 32]);
        let zero = Descriptor([0; 32]);
        let mut c = BitCounts::default();
        c.add(&one);
        c.add(&zero);
        assert_eq!(c.majority(), one, "2 descriptors, 1 vote each: tie → 1");
        c.add(&zero);
        assert_eq!(c.majority(), zero, "1 of 3 is not a majority");
        assert_eq!(BitCounts::default().majority(), zero);
    }

    #[test]
    fn matches_naive_count_across_flushes_and_merges() {
        let mut state = 99u64;
        let ds: Vec<Descriptor> = (0..1000)
            .map(|_| {
                let mut d = [0u8; 32];
                for b in &mut d {
                    state = crate::vocabulary::rng::mix64(state.wrapping_add(1));
                    *b = (state >> 13) as u8 & (state >> 29) as u8;
                }
                Descriptor(d)
            })
            .collect();
        let mut all = BitCounts::default();
        ds.iter().for_each(|d| all.add(d));
        assert_eq!(all.majority(), naive_majority(&ds));
        let (mut a, mut b) = (BitCounts::default(), BitCounts::default());
        ds[..377].iter().for_each(|d| a.add(d));
        ds[377..].iter().for_each(|d| b.add(d));
        a.merge(&b);
        assert_eq!(a.len(), 1000);
        assert_eq!(a.majority(), naive_majority(&ds));
        // Removals, one by one across flushes, give the counts of what is left.
        let mut c = all.clone();
        ds[..600].iter().for_each(|d| c.remove(d));
        assert_eq!(c.len(), 400);
        assert_eq!(c.majority(), naive_majority(&ds[600..]));
        // Interleaved adds and removes (the pending lanes hold both).
        let mut f = BitCounts::default();
        for (i, d) in ds.iter().enumerate() {
            f.add(d);
            if i % 3 == 2 {
                f.remove(&ds[i - 1]);
            }
        }
        let left: Vec<Descriptor> = ds
            .iter()
            .enumerate()
            .filter(|&(i, _)| i % 3 != 1)
            .map(|(_, d)| *d)
            .collect();
        assert_eq!(f.len() as usize, left.len());
        assert_eq!(f.majority(), naive_majority(&left));
    }
}
