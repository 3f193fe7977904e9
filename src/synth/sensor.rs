//! The sensor model: from scene radiance to 14-bit counts.
//!
//! In order, for every frame:
//! 1. optical blur: a separable Gaussian point-spread function of σ = `blur_sigma_px`
//!    (diffraction at f/1.25 and 10 µm is ≈ 1 pixel of 17 µm);
//! 2. responsivity: counts = O + G·(1 + g(t))·V(u, v)·L, with V = 1 − k_v·r² the vignetting
//!    (r = distance from the principal point, 1 at the farthest corner) and g(t) a slow gain
//!    drift;
//! 3. narcissus: + n₀·exp(−r²/0.15), the camera seeing its own cold detector in the optics;
//! 4. fixed-pattern noise: per-column offsets (σ `column_fpn`), per-row offsets (σ `row_fpn`),
//!    and a per-column drift that grows linearly since the last flat-field correction (FFC,
//!    every `ffc_interval_s`) and resets at each FFC;
//! 5. offset drift with the camera's own temperature: a slow sinusoid plus a ramp since the
//!    last FFC;
//! 6. temporal noise, Gaussian with σ `temporal_noise` counts (NETD ≈ 40 mK at 40 counts/K);
//! 7. rounding and clamping to 14 bits (0..16383).
//!
//! Every random draw is a hash of (seed, traversal, FFC interval, column/row or pixel, frame),
//! so frames can be rendered in any order and in parallel with identical results.

use rayon::prelude::*;

use super::rng::{hash, hash32, unit64, NormalTable};

/// Sensor parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorParams {
    /// Counts per kelvin at 300 K (default 40).
    pub counts_per_kelvin: f64,
    /// Counts of a 20 °C blackbody (default 3000).
    pub counts_at_20c: f64,
    /// Temporal noise σ, counts (default 1.5).
    pub temporal_noise: f64,
    /// Column fixed-pattern noise σ, counts (default 3).
    pub column_fpn: f64,
    /// Row fixed-pattern noise σ, counts (default 1).
    pub row_fpn: f64,
    /// Column drift σ reached at the end of one FFC interval, counts (default 2).
    pub fpn_drift: f64,
    /// Time between flat-field corrections, s (default 120).
    pub ffc_interval_s: f64,
    /// Amplitude of the offset drift, counts (default 20).
    pub offset_drift: f64,
    /// Amplitude of the relative gain drift (default 0.005).
    pub gain_drift: f64,
    /// Relative loss of responsivity at the farthest corner (default 0.06).
    pub vignetting: f64,
    /// Narcissus offset at the centre, counts (default −6: a cold reflection).
    pub narcissus: f64,
    /// Gaussian blur σ in pixels (default 0.6; 0 disables).
    pub blur_sigma_px: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            counts_per_kelvin: 40.0,
            counts_at_20c: 3000.0,
            temporal_noise: 1.5,
            column_fpn: 3.0,
            row_fpn: 1.0,
            fpn_drift: 2.0,
            ffc_interval_s: 120.0,
            offset_drift: 20.0,
            gain_drift: 0.005,
            vignetting: 0.06,
            narcissus: -6.0,
            blur_sigma_px: 0.6,
        }
    }
}

/// The sensor of one traversal.
pub struct Sensor {
    params: SensorParams,
    width: usize,
    height: usize,
    seed: u64,
    col_fpn: Vec<f32>,
    row_fpn: Vec<f32>,
    /// Static gain × vignetting and narcissus per pixel.
    vignette: Vec<f32>,
    narcissus: Vec<f32>,
    kernel: Vec<f32>,
    normal: NormalTable,
    gain: f64,
    offset: f64,
}

fn gauss(seed: u64, words: &[u64]) -> f64 {
    // Box–Muller from two hashed uniforms.
    let mut w = vec![seed];
    w.extend_from_slice(words);
    let h1 = hash(&w);
    w.push(0x5eed);
    let h2 = hash(&w);
    let u1 = 1.0 - unit64(h1);
    let u2 = unit64(h2);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Sensor {
    /// The sensor for a traversal with `seed`, frames of `width × height`, principal point
    /// (`cx`, `cy`), and the radiometric calibration `gain`, `offset`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: &SensorParams,
        width: usize,
        height: usize,
        cx: f64,
        cy: f64,
        seed: u64,
        gain: f64,
        offset: f64,
    ) -> Self {
        let col_fpn = (0..width)
            .map(|u| (params.column_fpn * gauss(seed, &[1, u as u64])) as f32)
            .collect();
        let row_fpn = (0..height)
            .map(|v| (params.row_fpn * gauss(seed, &[2, v as u64])) as f32)
            .collect();
        let rmax2 = (cx.max(width as f64 - cx)).powi(2) + (cy.max(height as f64 - cy)).powi(2);
        let mut vignette = Vec::with_capacity(width * height);
        let mut narcissus = Vec::with_capacity(width * height);
        for v in 0..height {
            for u in 0..width {
                let r2 = ((u as f64 - cx).powi(2) + (v as f64 - cy).powi(2)) / rmax2;
                vignette.push((1.0 - params.vignetting * r2) as f32);
                narcissus.push((params.narcissus * (-r2 / 0.15).exp()) as f32);
            }
        }
        let sigma = params.blur_sigma_px.max(0.0);
        let kernel = if sigma < 0.05 {
            vec![1.0]
        } else {
            let r = (3.0 * sigma).ceil() as i64;
            let k: Vec<f64> = (-r..=r)
                .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
                .collect();
            let s: f64 = k.iter().sum();
            k.iter().map(|v| (v / s) as f32).collect()
        };
        Self {
            params: params.clone(),
            width,
            height,
            seed,
            col_fpn,
            row_fpn,
            vignette,
            narcissus,
            kernel,
            normal: NormalTable::new(),
            gain,
            offset,
        }
    }

    /// Time-dependent offset (counts), relative gain, and per-column drift at time `t` s.
    fn drift(&self, t: f64) -> (f64, f64, u64, f64) {
        let p = &self.params;
        let interval = p.ffc_interval_s.max(1.0);
        let seg = (t / interval).floor().max(0.0) as u64;
        let since = (t - seg as f64 * interval) / interval;
        let phase = unit64(hash(&[self.seed, 3])) * std::f64::consts::TAU;
        let ramp = gauss(self.seed, &[4, seg]) * 0.3;
        let offset =
            p.offset_drift * ((std::f64::consts::TAU * t / 600.0 + phase).sin() + ramp * since);
        let gain = p.gain_drift * (std::f64::consts::TAU * t / 900.0 + phase * 0.7).sin();
        (offset, gain, seg, since)
    }

    /// Converts a row-major radiance image into 14-bit counts for the frame at time `t`
    /// (seconds since the traversal started) with index `frame`.
    pub fn expose(&self, radiance: &[f32], t: f64, frame: u64) -> Vec<u16> {
        let (w, h) = (self.width, self.height);
        let k = &self.kernel;
        let r = (k.len() / 2) as i64;
        // Separable blur with clamped borders.
        let mut tmp = vec![0.0f32; w * h];
        // Away from the borders the taps need no clamping; the sums run in the same order
        // either way, so the values are the same.
        let inner = |n: usize, at: usize| at >= r as usize && at + (r as usize) < n;
        tmp.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            let src = &radiance[v * w..(v + 1) * w];
            for (u, out) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                if inner(w, u) {
                    for (&kv, &x) in k.iter().zip(&src[u - r as usize..]) {
                        acc += kv * x;
                    }
                } else {
                    for (i, &kv) in k.iter().enumerate() {
                        let uu = (u as i64 + i as i64 - r).clamp(0, w as i64 - 1) as usize;
                        acc += kv * src[uu];
                    }
                }
                *out = acc;
            }
        });
        let (offset_drift, gain_drift, seg, since) = self.drift(t);
        let col_drift: Vec<f32> = (0..w)
            .map(|u| (self.params.fpn_drift * since * gauss(self.seed, &[5, seg, u as u64])) as f32)
            .collect();
        let g = (self.gain * (1.0 + gain_drift)) as f32;
        let base = (self.offset + offset_drift) as f32;
        let noise = self.params.temporal_noise as f32;
        let fseed = (hash(&[self.seed, 6, frame]) >> 32) as u32;
        let mut out = vec![0u16; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            let rows_inner = inner(h, v);
            for u in 0..w {
                let mut acc = 0.0;
                if rows_inner {
                    let top = (v - r as usize) * w + u;
                    for (i, &kv) in k.iter().enumerate() {
                        acc += kv * tmp[top + i * w];
                    }
                } else {
                    for (i, &kv) in k.iter().enumerate() {
                        let vv = (v as i64 + i as i64 - r).clamp(0, h as i64 - 1) as usize;
                        acc += kv * tmp[vv * w + u];
                    }
                }
                let idx = v * w + u;
                let n = self
                    .normal
                    .sample(hash32(fseed ^ (idx as u32).wrapping_mul(0x9E37_79B1)));
                let c = base
                    + g * self.vignette[idx] * acc
                    + self.narcissus[idx]
                    + self.col_fpn[u]
                    + col_drift[u]
                    + self.row_fpn[v]
                    + noise * n;
                row[u] = count_of(c);
            }
        });
        out
    }
}

/// `c.round().clamp(0.0, 16383.0) as u16` (round half away from zero, NaN to 0), without the
/// libm call `roundf` is on the x86-64 baseline: truncation and the exact fraction `c − ⌊c⌋`.
#[inline]
fn count_of(c: f32) -> u16 {
    if c >= 16383.0 {
        16383
    } else if c > 0.0 {
        let t = c as u32;
        (t + u32::from(c - t as f32 >= 0.5)) as u16
    } else {
        0 // negative, zero or NaN
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn count_of_is_round_then_clamp() {
        let mut bits = 0u32;
        for _ in 0..3_000_000 {
            let c = f32::from_bits(bits);
            assert_eq!(
                super::count_of(c),
                c.round().clamp(0.0, 16383.0) as u16,
                "{c:e}"
            );
            bits = bits.wrapping_add(1_431);
        }
        for i in -10..=16_400 * 4 {
            for c in [
                i as f32 * 0.25,
                i as f32 * 0.25 + 1e-3,
                i as f32 * 0.25 - 1e-3,
            ] {
                assert_eq!(
                    super::count_of(c),
                    c.round().clamp(0.0, 16383.0) as u16,
                    "{c:e}"
                );
            }
        }
    }

    use super::*;

    fn flat(sensor: &Sensor, l: f32, t: f64, frame: u64) -> Vec<u16> {
        sensor.expose(&vec![l; sensor.width * sensor.height], t, frame)
    }

    #[test]
    fn temporal_noise_has_the_requested_spread() {
        let p = SensorParams {
            vignetting: 0.0,
            narcissus: 0.0,
            ..SensorParams::default()
        };
        let s = Sensor::new(&p, 64, 48, 32.0, 24.0, 9, 250.0, 700.0);
        let a = flat(&s, 9.0, 10.0, 1);
        let b = flat(&s, 9.0, 10.0, 2);
        // Frame difference removes the fixed pattern: σ_diff = √2 σ_t.
        let d: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(&x, &y)| x as f64 - y as f64)
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64;
        let sigma_t = (var / 2.0).sqrt();
        assert!((sigma_t - 1.5).abs() < 0.2, "{sigma_t}");
        // Same frame index and time: identical.
        assert_eq!(a, flat(&s, 9.0, 10.0, 1));
    }

    #[test]
    fn columns_carry_a_fixed_pattern_and_counts_fit_14_bits() {
        let p = SensorParams {
            temporal_noise: 0.0,
            row_fpn: 0.0,
            vignetting: 0.0,
            narcissus: 0.0,
            fpn_drift: 0.0,
            ..SensorParams::default()
        };
        let s = Sensor::new(&p, 200, 10, 100.0, 5.0, 4, 250.0, 700.0);
        let f = flat(&s, 9.0, 0.0, 0);
        let cols: Vec<f64> = (0..200).map(|u| f[u] as f64).collect();
        let mean = cols.iter().sum::<f64>() / 200.0;
        let sd = (cols.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / 200.0).sqrt();
        assert!((sd - 3.0).abs() < 0.8, "{sd}");
        // Every row repeats the column pattern.
        assert!((0..200).all(|u| f[u] == f[5 * 200 + u]));
        let hot = flat(&s, 1e6, 0.0, 0);
        assert!(hot.iter().all(|&c| c == 16383));
        let cold = flat(&s, -1e6, 0.0, 0);
        assert!(cold.iter().all(|&c| c == 0));
    }

    #[test]
    fn vignetting_darkens_the_corners() {
        let p = SensorParams {
            temporal_noise: 0.0,
            column_fpn: 0.0,
            row_fpn: 0.0,
            fpn_drift: 0.0,
            narcissus: 0.0,
            blur_sigma_px: 0.0,
            ..SensorParams::default()
        };
        let s = Sensor::new(&p, 64, 48, 32.0, 24.0, 1, 250.0, 700.0);
        let f = flat(&s, 9.0, 0.0, 0);
        assert!(f[24 * 64 + 32] > f[0] + 50);
    }
}
