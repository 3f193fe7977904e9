//! Deterministic randomness for the synthetic world: a seeded sequential generator for scene
//! construction, counter-based hashes for per-pixel and per-texel noise (so that parallel
//! rendering is reproducible whatever the thread schedule), and lattice value noise for
//! material textures.
//!
//! Algorithms (implemented here from their published descriptions):
//! - SplitMix64 (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number
//!   generators", OOPSLA 2014): the crate's one definition, [`crate::rng`]; [`mix64`] is one
//!   output of a stream whose state is the input, [`Rng`] a stream seeded by a hash.
//! - `lowbias32` (C. Wellons, "Prospecting for hash functions", 2018): a 32-bit integer hash
//!   `x ^= x>>16; x *= 0x7feb352d; x ^= x>>15; x *= 0x846ca68b; x ^= x>>16`.
//! - Value noise: hashed values on the integer lattice, blended with the quintic fade
//!   `6t⁵ − 15t⁴ + 10t³` (K. Perlin, "Improving noise", SIGGRAPH 2002).
//! - Gaussian samples: Box–Muller for the scene generator; for sensor noise a 4096-entry table
//!   of the inverse standard-normal CDF (Acklam's rational approximation, relative error
//!   < 1.15e-9) indexed by hash bits.
//!
//! No crate is used for the rest: the world needs *counter-based* reproducibility (value = f(seed, index))
//! rather than a stream, and these few lines are cheaper than adapting a stream generator.

use super::floor::floor_f32;
use crate::rng::SplitMix64;

/// One SplitMix64 output for input `x` (a bijective 64-bit mix).
#[inline]
pub(crate) fn mix64(x: u64) -> u64 {
    SplitMix64::new(x).next_u64()
}

/// Hashes a sequence of words into one (order-sensitive).
#[inline]
pub(crate) fn hash(words: &[u64]) -> u64 {
    let mut h = 0x243F_6A88_85A3_08D3u64;
    for &w in words {
        h = mix64(h ^ w);
    }
    h
}

/// The 32-bit `lowbias32` integer hash.
#[inline]
pub(crate) fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// A uniform value in [0, 1) from the top 24 bits of a 32-bit hash.
#[inline]
pub(crate) fn unit32(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// A uniform value in [0, 1) from a 64-bit hash (53 bits).
#[inline]
pub(crate) fn unit64(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// A sequential generator (SplitMix64) for building the scene.
#[derive(Clone, Debug)]
pub(crate) struct Rng {
    stream: SplitMix64,
}

impl Rng {
    /// A generator for `(seed, purpose)`; different purposes give independent streams.
    pub(crate) fn new(seed: u64, purpose: u64) -> Self {
        Self {
            stream: SplitMix64::new(hash(&[seed, purpose])),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.stream.next_u64()
    }

    /// Uniform in [0, 1).
    pub(crate) fn f64(&mut self) -> f64 {
        unit64(self.next_u64())
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    /// Uniform integer in [0, n) (n > 0).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// True with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.f64() < p
    }

    /// A standard normal sample (Box–Muller, cosine branch). Only the tests use it.
    #[cfg(test)]
    pub(crate) fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.f64(); // (0, 1]
        let u2 = self.f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Picks an index with probability proportional to `weights` (not all zero).
    pub(crate) fn weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut x = self.f64() * total;
        for (i, &w) in weights.iter().enumerate() {
            if x < w {
                return i;
            }
            x -= w;
        }
        weights.len() - 1
    }
}

#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lattice2(seed: u32, ix: i32, iy: i32) -> f32 {
    unit32(hash32(
        seed ^ hash32(
            (ix as u32).wrapping_mul(0x9E37_79B1) ^ (iy as u32).wrapping_mul(0x85EB_CA77),
        ),
    ))
}

#[inline]
fn lattice3(seed: u32, ix: i32, iy: i32, iz: i32) -> f32 {
    unit32(hash32(
        seed ^ hash32(
            (ix as u32).wrapping_mul(0x9E37_79B1)
                ^ (iy as u32).wrapping_mul(0x85EB_CA77)
                ^ (iz as u32).wrapping_mul(0xC2B2_AE3D),
        ),
    ))
}

/// 2-D value noise in [0, 1] with unit lattice spacing.
#[inline]
pub(crate) fn noise2(seed: u32, x: f32, y: f32) -> f32 {
    let (fx, fy) = (floor_f32(x), floor_f32(y));
    let (ix, iy) = (fx as i32, fy as i32);
    let (tx, ty) = (fade(x - fx), fade(y - fy));
    let a = lattice2(seed, ix, iy);
    let b = lattice2(seed, ix + 1, iy);
    let c = lattice2(seed, ix, iy + 1);
    let d = lattice2(seed, ix + 1, iy + 1);
    let ab = a + (b - a) * tx;
    let cd = c + (d - c) * tx;
    ab + (cd - ab) * ty
}

/// 3-D value noise in [0, 1] with unit lattice spacing.
#[inline]
pub(crate) fn noise3(seed: u32, x: f32, y: f32, z: f32) -> f32 {
    let (fx, fy, fz) = (floor_f32(x), floor_f32(y), floor_f32(z));
    let (ix, iy, iz) = (fx as i32, fy as i32, fz as i32);
    let (tx, ty, tz) = (fade(x - fx), fade(y - fy), fade(z - fz));
    let mut layer = [0.0f32; 2];
    for (k, l) in layer.iter_mut().enumerate() {
        let z = iz + k as i32;
        let a = lattice3(seed, ix, iy, z);
        let b = lattice3(seed, ix + 1, iy, z);
        let c = lattice3(seed, ix, iy + 1, z);
        let d = lattice3(seed, ix + 1, iy + 1, z);
        let ab = a + (b - a) * tx;
        let cd = c + (d - c) * tx;
        *l = ab + (cd - ab) * ty;
    }
    layer[0] + (layer[1] - layer[0]) * tz
}

/// Two-octave 2-D value noise in [0, 1] (octave weights 2/3 and 1/3, second octave at twice
/// the frequency).
#[inline]
pub(crate) fn fbm2(seed: u32, x: f32, y: f32) -> f32 {
    (2.0 * noise2(seed, x, y) + noise2(seed ^ 0x5bd1_e995, 2.03 * x + 17.1, 2.03 * y - 3.7)) / 3.0
}

/// The inverse standard-normal CDF (Acklam's approximation) for p in (0, 1).
pub(crate) fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p_low = 0.02425;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
}

/// A table of 4096 standard-normal quantiles at the cell midpoints (i + 0.5)/4096, so that a
/// uniformly random index gives a (discretised) standard normal sample.
pub(crate) struct NormalTable {
    values: Box<[f32; 4096]>,
}

impl NormalTable {
    /// Builds the table.
    pub(crate) fn new() -> Self {
        let mut values = Box::new([0.0f32; 4096]);
        for (i, v) in values.iter_mut().enumerate() {
            *v = inverse_normal_cdf((i as f64 + 0.5) / 4096.0) as f32;
        }
        Self { values }
    }

    /// A standard normal sample from the low 12 bits of `h`.
    #[inline]
    pub(crate) fn sample(&self, h: u32) -> f32 {
        self.values[(h & 4095) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_streams_differ() {
        let mut a = Rng::new(7, 1);
        let mut b = Rng::new(7, 1);
        let mut c = Rng::new(7, 2);
        let va: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let vc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = Rng::new(1, 0);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
        let below: Vec<usize> = (0..1000).map(|_| r.below(10)).collect();
        assert!(below.iter().all(|&v| v < 10));
        assert!((0..10).all(|k| below.contains(&k)));
    }

    #[test]
    fn normal_table_has_unit_variance() {
        let t = NormalTable::new();
        let n = 4096;
        let var: f64 = (0..n).map(|i| (t.sample(i) as f64).powi(2)).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        assert!((inverse_normal_cdf(0.975) - 1.959_964).abs() < 1e-5);
    }

    #[test]
    fn value_noise_is_bounded_and_continuous() {
        for i in 0..1000 {
            let x = i as f32 * 0.173;
            let v = noise2(3, x, -x * 0.7);
            assert!((0.0..=1.0).contains(&v));
            let w = noise3(3, x, 0.3 * x, -0.1 * x);
            assert!((0.0..=1.0).contains(&w));
            let d = (noise2(3, x + 1e-3, -x * 0.7) - v).abs();
            assert!(d < 0.01, "jump {d}");
        }
    }
}
