//! Hamming-distance kernels with run-time CPU dispatch: the crate's one definition, used by
//! the vocabulary (training, transforms) and by loop closure's guided matching.
//!
//! [`Descriptor::hamming`] is the portable distance (four `u64::count_ones`). The hot loops of training (assigning descriptors to the nearest of k centres) and of
//! transforms (choosing the nearest of a node's children at every level) both reduce to: the
//! index of the descriptor at minimum Hamming distance in a short contiguous block, the first
//! one winning ties. Three implementations, chosen from the CPU's features by
//! [`Kernel::detect`] (std caches the detection); the vector ones hold the
//! [`simd`](super::simd) token that proves their features:
//!
//! - `Avx512` (x86-64 with AVX-512F and AVX512-VPOPCNTDQ): eight candidates per step, two
//!   per 512-bit register; `vpxorq` + `vpopcntq` give 64-bit word counts, which two
//!   unpack-add and two permute-add steps fold into eight distances in candidate order; the
//!   minimum and its first lane come from a reduction and a compare mask. A block that is not
//!   a multiple of eight is finished with masked loads, the missing lanes forced to the
//!   maximum.
//! - `Popcnt` (x86-64 with POPCNT): the portable loop compiled with the `popcnt` instruction
//!   (the x86-64 baseline lacks it, and `u64::count_ones` then falls back to a bit-twiddling
//!   sequence several times slower).
//! - `Portable`: four `u64::count_ones` per candidate; every other target.
//!
//! All three return the same index for the same input (tested below), so vocabularies and
//! vectors never depend on the machine. [`with_kernel!`] runs a block of code compiled with
//! the chosen kernel's target features (the `Popcnt` kernel is that alone: the portable loop
//! under POPCNT).

use super::simd::{Avx512Token, PopcntToken};
use crate::features::Descriptor;

/// Chooses among a block of candidates.
pub(crate) trait Nearest: Copy {
    /// Index of the candidate at minimum Hamming distance from `q` (first on ties) and that
    /// distance; `(0, u32::MAX)` for an empty block.
    fn nearest(self, q: &Descriptor, block: &[Descriptor]) -> (usize, u32);
}

/// The portable kernel (compiled with whatever target features its caller has).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scalar;

impl Nearest for Scalar {
    #[inline(always)]
    fn nearest(self, q: &Descriptor, block: &[Descriptor]) -> (usize, u32) {
        let mut best = u32::MAX;
        let mut best_i = 0;
        for (i, c) in block.iter().enumerate() {
            let d = q.hamming(c);
            if d < best {
                best = d;
                best_i = i;
            }
        }
        (best_i, best)
    }
}

/// The kernel chosen for this CPU. The vector variants hold the token that proves their
/// features, so only [`Kernel::detect`] (or a caller holding a token) can name them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// See the module docs.
    Portable,
    /// See the module docs.
    Popcnt(PopcntToken),
    /// See the module docs.
    Avx512(Avx512Token),
}

impl Kernel {
    /// The fastest kernel this CPU supports (feature detection is cached by `std`).
    #[inline]
    pub(crate) fn detect() -> Self {
        if let Some(t) = Avx512Token::detect() {
            return Kernel::Avx512(t);
        }
        if let Some(t) = PopcntToken::detect() {
            return Kernel::Popcnt(t);
        }
        Kernel::Portable
    }

    /// Every kernel this CPU can run (for tests).
    #[cfg(test)]
    pub(crate) fn available() -> Vec<Self> {
        let mut v = vec![Kernel::Portable];
        v.extend(PopcntToken::detect().map(Kernel::Popcnt));
        v.extend(Avx512Token::detect().map(Kernel::Avx512));
        v
    }
}

/// Runs `$body` with `$k` bound to a value of the kernel type for `$kernel` (implementing
/// [`Nearest`]), inside a function compiled with that kernel's target features. `$body` must
/// be `#[inline(always)]` code generic over `K: Nearest`.
macro_rules! with_kernel {
    ($kernel:expr, |$k:ident| $body:expr) => {{
        #[allow(unused_imports)]
        use $crate::features::hamming::{Kernel, Nearest, Scalar};
        match $kernel {
            Kernel::Avx512(token) => {
                #[allow(unused_variables)]
                let $k = $crate::features::hamming::Avx512(token);
                token.run(|| $body)
            }
            Kernel::Popcnt(token) => {
                #[allow(unused_variables)]
                let $k = Scalar;
                token.run(|| $body)
            }
            Kernel::Portable => {
                #[allow(unused_variables)]
                let $k = Scalar;
                $body
            }
        }
    }};
}
pub(crate) use with_kernel;

/// The AVX-512F + VPOPCNTDQ kernel; only a holder of an [`Avx512Token`] can make one.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx512(pub(crate) Avx512Token);

impl Nearest for Avx512 {
    #[inline(always)]
    fn nearest(self, q: &Descriptor, block: &[Descriptor]) -> (usize, u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `self.0` proves AVX-512F and VPOPCNTDQ; the kernel reads only `q` and
            // the `block.len()` descriptors of `block` (masked loads for a partial step).
            unsafe { x86::nearest_avx512(self.0, q, block) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Scalar.nearest(q, block)
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The AVX-512 kernel.
    use std::arch::x86_64::*;

    use crate::features::simd::Avx512Token;
    use crate::features::Descriptor;

    /// See the module docs. Reads `q` (one aligned 32-byte load: `Descriptor` is
    /// `align(32)`) and, per step of eight candidates, only the `4 · min(8, left)` words of
    /// the candidates left (masked loads), so it stays inside `block`.
    ///
    /// # Safety
    /// None beyond holding the token (which proves AVX-512F and VPOPCNTDQ); the function is
    /// `unsafe` only because it is compiled with those features.
    #[target_feature(enable = "avx512f,avx512vpopcntdq")]
    #[inline]
    pub(super) unsafe fn nearest_avx512(
        _: Avx512Token,
        q: &Descriptor,
        block: &[Descriptor],
    ) -> (usize, u32) {
        let qv = _mm512_broadcast_i64x4(_mm256_load_si256(q.0.as_ptr() as *const __m256i));
        let lo = _mm512_setr_epi64(0, 4, 1, 5, 8, 12, 9, 13);
        let hi = _mm512_setr_epi64(2, 6, 3, 7, 10, 14, 11, 15);
        let max = _mm512_set1_epi64(u32::MAX as i64);
        let mut best = u32::MAX;
        let mut best_i = 0usize;
        let mut i = 0usize;
        let base = block.as_ptr() as *const i64;
        while i < block.len() {
            let left = (block.len() - i).min(8);
            let words = 4 * left; // u64 words of the candidates left in this step
            let p = base.add(4 * i);
            let load = |j: usize| -> __m512i {
                let m = if words >= 8 * (j + 1) {
                    0xff
                } else if words > 8 * j {
                    ((1u32 << (words - 8 * j)) - 1) as __mmask8
                } else {
                    0
                };
                // `wrapping_add`: the address of a fully masked load may lie past `block`.
                _mm512_maskz_loadu_epi64(m, p.wrapping_add(8 * j))
            };
            let a = _mm512_popcnt_epi64(_mm512_xor_si512(load(0), qv));
            let b = _mm512_popcnt_epi64(_mm512_xor_si512(load(1), qv));
            let c = _mm512_popcnt_epi64(_mm512_xor_si512(load(2), qv));
            let d = _mm512_popcnt_epi64(_mm512_xor_si512(load(3), qv));
            // a = [c0w0 c0w1 c0w2 c0w3 c1w0 c1w1 c1w2 c1w3] (c = candidate, w = word).
            let ab = _mm512_add_epi64(_mm512_unpacklo_epi64(a, b), _mm512_unpackhi_epi64(a, b));
            let cd = _mm512_add_epi64(_mm512_unpacklo_epi64(c, d), _mm512_unpackhi_epi64(c, d));
            // ab = [c0(w0+w1) c2(w0+w1) c0(w2+w3) c2(w2+w3) c1(..) c3(..) c1(..) c3(..)].
            let s = _mm512_add_epi64(
                _mm512_permutex2var_epi64(ab, lo, cd),
                _mm512_permutex2var_epi64(ab, hi, cd),
            );
            let valid: __mmask8 = if left == 8 {
                0xff
            } else {
                ((1u32 << left) - 1) as __mmask8
            };
            let s = _mm512_mask_blend_epi64(valid, max, s);
            let m = _mm512_reduce_min_epu64(s) as u32;
            if m < best {
                let eq = _mm512_cmpeq_epu64_mask(s, _mm512_set1_epi64(m as i64));
                best = m;
                best_i = i + eq.trailing_zeros() as usize;
            }
            i += 8;
        }
        (best_i, best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nearest_with(kernel: Kernel, q: &Descriptor, block: &[Descriptor]) -> (usize, u32) {
        with_kernel!(kernel, |k| k.nearest(q, block))
    }

    #[test]
    fn every_kernel_agrees_with_the_scalar_loop() {
        let mut s = 1u64;
        let mut rnd = || {
            s = crate::vocabulary::rng::mix64(s.wrapping_add(1));
            s
        };
        for len in 0..=21 {
            for trial in 0..200 {
                let mut block: Vec<Descriptor> = (0..len)
                    .map(|_| {
                        let mut d = [0u8; 32];
                        for c in d.chunks_mut(8) {
                            c.copy_from_slice(&rnd().to_le_bytes());
                        }
                        Descriptor(d)
                    })
                    .collect();
                // Force ties: duplicate a candidate now and then.
                if len >= 2 && trial % 3 == 0 {
                    let j = (rnd() as usize) % len;
                    let k = (rnd() as usize) % len;
                    block[j] = block[k];
                }
                let q = if len > 0 && trial % 5 == 0 {
                    block[(rnd() as usize) % len]
                } else {
                    Descriptor(std::array::from_fn(|i| (rnd() >> (i % 8)) as u8))
                };
                let want = Scalar.nearest(&q, &block);
                for k in Kernel::available() {
                    assert_eq!(nearest_with(k, &q, &block), want, "{k:?}, {len} candidates");
                }
            }
        }
    }
}
