//! Foliage at the scale of leaves: sunlit and shaded leaves in the crowns, and sunflecks on
//! the ground beneath them, with temperatures from the same energy balance as every surface.
//!
//! # Leaves
//! A crown's texel carries two temperatures ([`super::materials::Family::Canopy`]): T_sh of a
//! shaded leaf (diffuse light only) and T_mean of the texel's leaves on average, whose beam
//! is the spherical leaf-angle distribution's mean projection G = 0.5 times the texel's
//! transmission P towards the sun. Leaves are thin (0.5 mm, a time constant of about a
//! minute), so a leaf's temperature follows its own beam quasi-steadily:
//!
//! T_leaf = T_sh + g_b·DNI·|n·s|·I,
//!
//! with g_b = a(1 − f_L)·H(0) the leaf channel's steady response to absorbed shortwave, n the
//! leaf's normal, s the sun's direction and I ∈ {0, 1} whether a gap lets the beam reach it.
//! The same relation for the texel mean gives P = (T_mean − T_sh)/(0.5·g_b·DNI), so P is read
//! back from the energy balance rather than painted. Leaf normals follow the spherical
//! leaf-angle distribution (cos θ_L uniform: G = 0.5 for every sun direction, as the atlas
//! assumes; J. Ross, *The Radiation Regime and Architecture of Plant Stands*, 1981); a leaf
//! `k` steps of the crown march inside the crown is sunlit with probability P·e^(−0.35k)
//! (the leaves in front of it shade it); sunlit leaves come in clusters of about 0.3 m (the
//! gaps between twigs). Where a pixel covers many leaves (footprint f larger than the leaf
//! size l = 0.1 m), it sees their mean, and the leaf-scale deviation shrinks as the square root
//! of their number, by min(1, l/f).
//!
//! A foliage mass (a forest's interior, a hillside) holds many crowns per texel; those that
//! face the sun take more of it: their sunlit fraction is the texel's times an exposure
//! 0.3 + 1.4·n (n value noise on the 6 m scale of crowns, mean 0.5, so the texel's mean is
//! kept).
//!
//! At night DNI = 0: every leaf sits at T_sh and the texture is gone, by the physics.
//!
//! # Sunflecks
//! Under a crown, the ground's texel (0.5 m) receives the crown's mean transmission P_g of the
//! beam; at the scale of leaf gaps the beam arrives in sunflecks (pinhole images of the sun,
//! ≈ 0.1 m) that cover P_g of the ground and move with the sun by about its height × 7.3·10⁻⁵
//! rad/s, so a fleck rests on a spot for about [`FLECK_DWELL_SAMPLES`] × 5 minutes. Over that
//! time the surface answers to the beam's local excess with the first samples of its own
//! kernel, g_f = Σ_{m < dwell} g[m] ([`super::thermal::ChannelKernel::fast_gain`]):
//!
//! T = T_texel + a(1 − f_L)·g_f·DNI·cos θ·(I − P_g),
//!
//! which keeps the texel's mean and gives fast surfaces (grass, soil, leaves) and even
//! asphalt a dappled texture by day, none at night.
//!
//! Thresholds on value noise select the fraction P exactly: [`NoiseQuantiles`] holds the
//! noise's quantiles, measured once by sampling.

use super::rng::{hash32, noise2, noise3, unit32};

/// Samples of the day grid a sunfleck rests on one spot (see the module docs).
pub const FLECK_DWELL_SAMPLES: usize = 3;

/// Leaf size, m.
pub const LEAF_M: f64 = 0.1;

/// Size of sunlit leaf clusters and of sunflecks, m.
pub const CLUSTER_M: f64 = 0.3;

/// Shade of the leaves in front per march step inside a crown.
pub const DEPTH_SHADE: f32 = 0.35;

/// Quantiles of 2-D and 3-D value noise (1024 each), so that `noise < quantile(P)` holds on
/// exactly the fraction P of space.
#[derive(Clone, Debug)]
pub struct NoiseQuantiles {
    q2: Vec<f32>,
    q3: Vec<f32>,
}

impl Default for NoiseQuantiles {
    fn default() -> Self {
        Self::new()
    }
}

impl NoiseQuantiles {
    const N: usize = 1024;

    /// Measures the quantiles from 2¹⁶ samples of each noise at hashed points.
    pub fn new() -> Self {
        let sample = |three: bool| -> Vec<f32> {
            let mut v: Vec<f32> = (0..65_536u32)
                .map(|i| {
                    let h = hash32(i.wrapping_mul(0x9e37_79b9) ^ 0x51ab);
                    let x = unit32(hash32(h ^ 1)) * 997.0;
                    let y = unit32(hash32(h ^ 2)) * 991.0;
                    let z = unit32(hash32(h ^ 3)) * 983.0;
                    if three {
                        noise3(0x1eaf, x, y, z)
                    } else {
                        noise2(0x1eaf, x, y)
                    }
                })
                .collect();
            v.sort_by(f32::total_cmp);
            (0..=Self::N)
                .map(|k| v[(k * (v.len() - 1)) / Self::N])
                .collect()
        };
        Self {
            q2: sample(false),
            q3: sample(true),
        }
    }

    fn quantile(q: &[f32], p: f32) -> f32 {
        if p <= 0.0 {
            return f32::NEG_INFINITY;
        }
        if p >= 1.0 {
            return f32::INFINITY;
        }
        let x = p * Self::N as f32;
        let i = (x as usize).min(Self::N - 1);
        q[i] + (q[i + 1] - q[i]) * (x - i as f32)
    }

    /// Whether 2-D point (x, y) (in units of the feature size) is in the fraction `p`.
    #[inline]
    pub fn in_fraction2(&self, seed: u32, x: f32, y: f32, p: f32) -> bool {
        noise2(seed, x, y) < Self::quantile(&self.q2, p)
    }

    /// Whether 3-D point (x, y, z) is in the fraction `p`.
    #[inline]
    pub fn in_fraction3(&self, seed: u32, x: f32, y: f32, z: f32, p: f32) -> bool {
        noise3(seed, x, y, z) < Self::quantile(&self.q3, p)
    }
}

/// A leaf normal from the spherical leaf-angle distribution (cos θ uniform, azimuth uniform),
/// drawn from hash `h`, pointing up.
#[inline]
pub fn leaf_normal(h: u32) -> [f32; 3] {
    let c = unit32(hash32(h ^ 0x0c05));
    let phi = unit32(hash32(h ^ 0xa21)) * std::f32::consts::TAU;
    let s = (1.0 - c * c).max(0.0).sqrt();
    [s * phi.cos(), s * phi.sin(), c]
}

/// The temperature (K) of the leaf a pixel sees in a crown, and the crown's mean there.
#[derive(Clone, Copy, Debug)]
pub struct LeafLight {
    /// The shaded leaf, K.
    pub shaded: f32,
    /// The texel mean, K.
    pub mean: f32,
    /// g_b·DNI: the warming of a leaf facing the beam, K.
    pub beam: f32,
}

impl LeafLight {
    /// The texel's implied sunlit fraction P (0 with no beam).
    #[inline]
    pub fn sunlit_fraction(&self) -> f32 {
        if self.beam <= 1e-4 {
            return 0.0;
        }
        ((self.mean - self.shaded) / (0.5 * self.beam)).clamp(0.0, 1.0)
    }

    /// The temperature of the leaf at `p` (m), `depth` march steps inside the crown, for sun
    /// direction `sun` and pixel footprint `footprint` (m), with the traversal's leaf seed;
    /// `exposure` scales the texel's sunlit fraction where crowns within it face the sun more
    /// or less than its mean (1 in a single crown).
    #[allow(clippy::too_many_arguments)]
    pub fn leaf(
        &self,
        quantiles: &NoiseQuantiles,
        seed: u32,
        p: [f64; 3],
        depth: u8,
        sun: [f64; 3],
        footprint: f64,
        exposure: f32,
    ) -> f32 {
        let pf = (self.sunlit_fraction() * exposure).clamp(0.0, 1.0)
            * (-DEPTH_SHADE * depth as f32).exp();
        let mean = self.shaded + self.beam * 0.5 * pf;
        if self.beam <= 1e-4 {
            return mean;
        }
        let c = [
            (p[0] / CLUSTER_M) as f32,
            (p[1] / CLUSTER_M) as f32,
            (p[2] / CLUSTER_M) as f32,
        ];
        let lit = quantiles.in_fraction3(seed ^ 0x5ec7, c[0], c[1], c[2], pf);
        let cell = [
            (p[0] / LEAF_M).floor() as i32 as u32,
            (p[1] / LEAF_M).floor() as i32 as u32,
            (p[2] / LEAF_M).floor() as i32 as u32,
        ];
        let h = hash32(
            seed ^ cell[0].wrapping_mul(0x9e37_79b1)
                ^ cell[1].wrapping_mul(0x85eb_ca77)
                ^ cell[2].wrapping_mul(0xc2b2_ae3d),
        );
        let n = leaf_normal(h);
        let cos = (n[0] as f64 * sun[0] + n[1] as f64 * sun[1] + n[2] as f64 * sun[2]).abs() as f32;
        let leaf = self.shaded + if lit { self.beam * cos } else { 0.0 };
        let detail = (LEAF_M / footprint.max(1e-6)).min(1.0) as f32;
        mean + (leaf - mean) * detail
    }
}

/// The sunfleck deviation of the beam on the ground at (x, y) (m): DNI·cos θ·(I − P) scaled by
/// the footprint's averaging, W/m², for sun fraction `p` at the texel.
#[inline]
pub fn fleck_excess(
    quantiles: &NoiseQuantiles,
    seed: u32,
    xy: [f64; 2],
    p: f32,
    beam_on_ground: f32,
    footprint: f64,
) -> f32 {
    if !(p > 0.01 && p < 0.99) || beam_on_ground <= 0.0 {
        return 0.0;
    }
    let i = quantiles.in_fraction2(
        seed ^ 0xf1ec,
        (xy[0] / (0.5 * CLUSTER_M)) as f32,
        (xy[1] / (0.5 * CLUSTER_M)) as f32,
        p,
    );
    let detail = (0.5 * CLUSTER_M / footprint.max(1e-6)).min(1.0) as f32;
    beam_on_ground * ((i as u8 as f32) - p) * detail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_thresholds_select_the_fraction() {
        let q = NoiseQuantiles::new();
        for p in [0.1f32, 0.35, 0.8] {
            let mut hit = 0;
            let n = 40_000;
            for i in 0..n {
                let x = (i % 200) as f32 * 0.37;
                let y = (i / 200) as f32 * 0.41;
                hit += q.in_fraction2(77, x, y, p) as usize;
            }
            let f = hit as f32 / n as f32;
            assert!((f - p).abs() < 0.04, "{p}: {f}");
        }
        assert!(!q.in_fraction3(1, 0.3, 0.2, 0.1, 0.0));
        assert!(q.in_fraction3(1, 0.3, 0.2, 0.1, 1.0));
    }

    #[test]
    fn leaves_keep_the_texel_mean_by_day_and_lose_their_texture_at_night() {
        let q = NoiseQuantiles::new();
        let day = LeafLight {
            shaded: 300.0,
            mean: 301.5,
            beam: 6.0,
        };
        assert!((day.sunlit_fraction() - 0.5).abs() < 1e-6);
        let sun = [0.0, -0.6, 0.8];
        let (mut sum, mut sq, n) = (0.0f64, 0.0f64, 20_000);
        for i in 0..n {
            let p = [(i % 137) as f64 * 0.173, (i / 137) as f64 * 0.191, 5.0];
            let t = day.leaf(&q, 9, p, 0, sun, 0.01, 1.0) as f64;
            sum += t;
            sq += t * t;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!((mean - 301.5).abs() < 0.2, "{mean}");
        assert!(sd > 1.0, "leaf-scale texture by day: {sd} K");
        // A distant pixel sees the mean.
        let far = day.leaf(&q, 9, [1.0, 2.0, 5.0], 0, sun, 10.0, 1.0);
        assert!((far - 301.5).abs() < 0.2, "{far}");
        let night = LeafLight {
            shaded: 295.0,
            mean: 295.0,
            beam: 0.0,
        };
        for i in 0..100 {
            let t = night.leaf(&q, 9, [i as f64 * 0.07, 0.0, 5.0], 0, sun, 0.01, 1.0);
            assert_eq!(t, 295.0);
        }
        // Sunflecks keep the mean: E[I − P] = 0.
        let mut s = 0.0f64;
        for i in 0..40_000 {
            let xy = [(i % 200) as f64 * 0.071, (i / 200) as f64 * 0.067];
            s += fleck_excess(&q, 3, xy, 0.3, 500.0, 0.001) as f64;
        }
        assert!((s / 40_000.0).abs() < 20.0, "{}", s / 40_000.0);
        assert_eq!(fleck_excess(&q, 3, [0.0, 0.0], 0.3, 0.0, 0.01), 0.0);
    }
}
