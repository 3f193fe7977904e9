//! The sensor model: from scene radiance to 14-bit counts, calibrated on the real camera.
//!
//! In order, for every frame at time t (seconds since the traversal started):
//! 1. optical blur: a separable Gaussian point-spread function of σ = `blur_sigma_px`
//!    (diffraction at f/1.25 and 10 µm is ≈ 1 pixel of 17 µm);
//! 2. responsivity: the signal S = G·(1 + g(t))·V(u, v)·L over the offset O + o(t), with
//!    V = 1 − k_v·r² the vignetting (r = distance from the principal point, 1 at the farthest
//!    corner), g(t) a slow gain drift and o(t) a slow offset drift (a sinusoid of 10 min plus a
//!    ramp since the last FFC: the camera's own temperature, as the radiometric compensation
//!    leaves it); G and O are the radiometric calibration (below);
//! 3. narcissus: + n₀·exp(−r²/0.15), the camera seeing its own cold detector in the optics;
//! 4. the **static pattern** of the camera (the same in every traversal of a world: STheReO
//!    recorded every sequence with one camera):
//!    - per-pixel gain non-uniformity: + δ(p)·(S − S_sh), δ(p) Gaussian of σ `pixel_gain_fpn`
//!      and S_sh the signal of the shutter at the last flat-field correction (FFC). A shutter
//!      FFC is a one-point correction: it makes every pixel read alike on the shutter, so a
//!      pixel whose responsivity is off by δ reads δ·(S − S_sh) off elsewhere. The real camera
//!      shows exactly this: in the sky of `fieldscale-drive`, with sky pixels binned by their
//!      mean count, the static pattern σ falls from 18 counts at 380 counts to 10 at 1 450,
//!      on a line that reaches zero near 2 100–2 900 counts (about where the road reads, the
//!      shutter's level), while the column σ stays at 7.4–7.6 whatever the level;
//!    - per-pixel offsets (σ `pixel_fpn`, counts; 0 by default: the real camera's per-pixel
//!      pattern has no part that does not depend on the level);
//!    - per-column offsets (σ `column_fpn`) and per-row offsets (σ `row_fpn`);
//! 5. the **residual non-uniformity** since the last FFC, which adds
//!    ΔT(t)·(β(p) + γ(p)·(S − S_sh)), with ΔT(t) = T_core(t) − T_core(t_FFC) the change of
//!    the camera core's temperature since the last FFC, β(p) Gaussian of σ
//!    `residual_offset_per_k` (counts per kelvin) and γ(p) Gaussian of σ `residual_gain_per_k`
//!    (relative gain per kelvin): each pixel's offset and responsivity follow the core's
//!    temperature with coefficients of their own, which the FFC zeroes at its temperature. It
//!    grows with the drift since the FFC and resets at each one (every `ffc_interval_s`, at
//!    t = 0, interval, 2·interval, …); a per-column part of it grows linearly with the time
//!    since the FFC (σ `fpn_drift` at the end of an interval);
//! 6. temporal noise, Gaussian with σ `temporal_noise` counts;
//! 7. rounding and clamping to 14 bits (0..16383).
//!
//! **The camera core's temperature** (an assumption, not a measurement: the real frames carry
//! no time stamps and span about 10 s): T_core(t) = T_air + `core_above_air_k` + D(t), the
//! air temperature at the traversal's hour, a self-heating offset (default 10 K: an enclosed
//! core runs warmer than the air around it), and a slow drift D(t) = Σₖ aₖ·sin(2πt/Pₖ + φₖ)
//! over P = 5, 11 and 23 min with phases drawn per traversal and amplitudes
//! aₖ = r·√(2/3)·Pₖ/2π, so that the root-mean-square rate of change is r =
//! `core_drift_k_per_min` (default 0.2 K/min, D within about ±1 K). The rate is of the order
//! Nugent, Shaw and Pust report for uncontrolled microbolometer cameras (up to 0.5 °C/min;
//! "Radiometric calibration of infrared imagers using an internal shutter as an equivalent
//! external blackbody", Optical Engineering 53(12), 2014). The residual coefficients are
//! assumptions too: an uncompensated camera's output moves by about 0.5 K of scene per kelvin
//! of its own temperature (the same paper: 4.0 °C rms over a 7.2 °C range), ≈ 22 counts/K at
//! 40 counts/K; `residual_offset_per_k` = 4 counts/K takes a fifth of that as the spread from
//! pixel to pixel; `residual_gain_per_k` = 0.1 %/K is a few per cent of a bolometer's
//! responsivity change with its substrate temperature. With 0.2 K/min and a 120 s interval
//! the residual pattern reaches about 1.5 counts, the temporal noise, by the next FFC
//! (fixed pattern growing past the temporal noise within minutes of a correction is what
//! makes cameras re-correct that often).
//!
//! **Calibration on the real camera** (`tvpr sensor-stats` on the 100 frames of
//! `../shared/data/thermal/fieldscale-drive` and on a synthetic daytime sequence; the table
//! and the commands are in `data/README.md`): `temporal_noise`, `column_fpn`, `row_fpn` and
//! `pixel_gain_fpn` are fitted so that the synthetic figures match the real temporal, column,
//! row and static-pattern σ; the frame range follows from the scene and the radiometric
//! calibration, and is not fitted.
//!
//! **Radiometric calibration.** Counts are linear in band radiance, counts = O + G·L, with G
//! such that one kelvin at 300 K is `counts_per_kelvin` counts and O such that a 20 °C
//! blackbody reads `counts_at_20c` ([`Radiometry`]).
//! - `counts_per_kelvin` = 40 is kept: the real temporal noise (1.76 counts) is then a NETD of
//!   44 mK, what a 50 mK-class microbolometer (a FLIR A65-class core) delivers; the
//!   frames cannot pin the gain further without a scene of known temperature.
//! - `counts_at_20c` is 2000, not 3000 as before. With 3000 the zero-radiance count O is
//!   +750, and the real frames cannot be read at all: their sky reads 350–550 counts at the
//!   top of the frame and their frame minimum (the median over frames) 26 counts, which would
//!   be negative radiance. O must lie below the frame minimum, i.e. `counts_at_20c` ≤ 2 277 at
//!   40 counts/K. 2000 (O = −250) reads the real frames as plausible temperatures of a sunny
//!   day: the top of the sky −38 °C of brightness temperature (a clear dry sky 30° up), the
//!   road about 40 °C, the hood about 72 °C; it is also the floor of the counts reported for
//!   STheReO's own frames (about 2 000–5 600), where a humid late-August sky at 30° elevation
//!   is nearly a blackbody at air temperature and reads ≈ 1 950. Which value in about
//!   1 500–2 277 is right needs a scene of known temperature; 2000 is a round one in it.
//!
//! Every random draw is a hash of (seed, purpose, pixel, column or row, FFC interval, frame):
//! the static pattern of the camera seed (the world's), the rest of the traversal's seed, so
//! frames can be rendered in any order and in parallel with identical results.

use rayon::prelude::*;

use crate::error::{Error, Result};

use super::radiance::{band_radiance_exact, Radiometry};
use super::rng::{hash, hash32, mix64, unit64, NormalTable};

/// Sensor parameters. Fields missing from a serialised set (a `world.json` written before
/// they existed) take their default.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Counts per kelvin at 300 K (default 40).
    pub counts_per_kelvin: f64,
    /// Counts of a 20 °C blackbody (default 2000).
    pub counts_at_20c: f64,
    /// Temporal noise σ, counts (default 1.73, fitted on the real camera).
    pub temporal_noise: f64,
    /// Column fixed-pattern noise σ, counts (default 9, fitted).
    pub column_fpn: f64,
    /// Row fixed-pattern noise σ, counts (default 1.9, fitted).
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
    /// Per-pixel gain non-uniformity σ, relative, acting on the signal's distance from the
    /// shutter's (default 0.0079, fitted).
    pub pixel_gain_fpn: f64,
    /// Per-pixel offset σ, counts (default 0).
    pub pixel_fpn: f64,
    /// Camera core temperature above the air, K (default 10).
    pub core_above_air_k: f64,
    /// Root-mean-square rate of the core temperature's drift, K/min (default 0.2).
    pub core_drift_k_per_min: f64,
    /// Residual per-pixel offset σ per kelvin of core drift since the last FFC, counts/K
    /// (default 4).
    pub residual_offset_per_k: f64,
    /// Residual per-pixel relative gain σ per kelvin of core drift since the last FFC, 1/K
    /// (default 0.001).
    pub residual_gain_per_k: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            counts_per_kelvin: 40.0,
            counts_at_20c: 2000.0,
            temporal_noise: 1.73,
            column_fpn: 9.0,
            row_fpn: 1.9,
            fpn_drift: 2.0,
            ffc_interval_s: 120.0,
            offset_drift: 20.0,
            gain_drift: 0.005,
            vignetting: 0.06,
            narcissus: -6.0,
            blur_sigma_px: 0.6,
            pixel_gain_fpn: 0.0079,
            pixel_fpn: 0.0,
            core_above_air_k: 10.0,
            core_drift_k_per_min: 0.2,
            residual_offset_per_k: 4.0,
            residual_gain_per_k: 0.001,
        }
    }
}

impl SensorParams {
    /// Checks the ranges (written as `!(in range)` so that NaN fails every check): a positive
    /// gain of at most 1000 counts/K, the 20 °C count within 14 bits, σ's and drifts finite and
    /// not negative, relative gains below 0.5, an FFC interval of 1 s to 1 day, vignetting in
    /// [0, 1), blur at most 10 px, the core within 60 K of the air.
    #[allow(clippy::nonminimal_bool, clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, v: f64, range: &str| {
            Err(Error::param(name, format!("{v} is not in {range}")))
        };
        if !(self.counts_per_kelvin > 0.0 && self.counts_per_kelvin <= 1000.0) {
            return bad(
                "sensor.counts_per_kelvin",
                self.counts_per_kelvin,
                "(0, 1000]",
            );
        }
        if !(self.counts_at_20c >= 0.0 && self.counts_at_20c <= 16383.0) {
            return bad("sensor.counts_at_20c", self.counts_at_20c, "[0, 16383]");
        }
        let counts: [(&'static str, f64); 8] = [
            ("sensor.temporal_noise", self.temporal_noise),
            ("sensor.column_fpn", self.column_fpn),
            ("sensor.row_fpn", self.row_fpn),
            ("sensor.fpn_drift", self.fpn_drift),
            ("sensor.offset_drift", self.offset_drift),
            ("sensor.pixel_fpn", self.pixel_fpn),
            ("sensor.residual_offset_per_k", self.residual_offset_per_k),
            ("sensor.core_drift_k_per_min", self.core_drift_k_per_min),
        ];
        for (name, v) in counts {
            if !(0.0..=1000.0).contains(&v) {
                return bad(name, v, "[0, 1000]");
            }
        }
        let relative: [(&'static str, f64); 3] = [
            ("sensor.gain_drift", self.gain_drift),
            ("sensor.pixel_gain_fpn", self.pixel_gain_fpn),
            ("sensor.residual_gain_per_k", self.residual_gain_per_k),
        ];
        for (name, v) in relative {
            if !(0.0..0.5).contains(&v) {
                return bad(name, v, "[0, 0.5)");
            }
        }
        if !(self.ffc_interval_s >= 1.0 && self.ffc_interval_s <= 86_400.0) {
            return bad("sensor.ffc_interval_s", self.ffc_interval_s, "[1, 86400] s");
        }
        if !(self.vignetting >= 0.0 && self.vignetting < 1.0) {
            return bad("sensor.vignetting", self.vignetting, "[0, 1)");
        }
        if !(self.narcissus.abs() <= 1000.0) {
            return bad("sensor.narcissus", self.narcissus, "[-1000, 1000]");
        }
        if !(self.blur_sigma_px >= 0.0 && self.blur_sigma_px <= 10.0) {
            return bad("sensor.blur_sigma_px", self.blur_sigma_px, "[0, 10] px");
        }
        if !(self.core_above_air_k.abs() <= 60.0) {
            return bad(
                "sensor.core_above_air_k",
                self.core_above_air_k,
                "[-60, 60] K",
            );
        }
        Ok(())
    }
}

/// Where a sensor is used: the frame, the seeds, the calibration and the ambient air.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSetup {
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
    /// Seed of the camera's static pattern (the same for every traversal of a world).
    pub camera_seed: u64,
    /// Seed of the traversal (drift, FFC residuals, temporal noise).
    pub traversal_seed: u64,
    /// The radiance-to-counts calibration.
    pub radiometry: Radiometry,
    /// Air temperature at the traversal's hour, K (the camera core runs above it).
    pub air_k: f64,
}

/// The static terms of one pixel, packed so that a frame reads one stream.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct PixelTerms {
    /// Vignetting factor V.
    vig: f32,
    /// Static relative gain deviation δ(p).
    gain_nu: f32,
    /// Residual relative gain per kelvin, γ(p).
    gain_res: f32,
    /// Narcissus, column, row and pixel offsets, counts.
    offset: f32,
    /// Residual offset per kelvin, β(p), counts/K.
    offset_res: f32,
}

/// The sensor of one traversal.
pub struct Sensor {
    params: SensorParams,
    width: usize,
    height: usize,
    traversal_seed: u64,
    gain: f64,
    offset: f64,
    air_k: f64,
    pixels: Vec<PixelTerms>,
    kernel: Vec<f32>,
    normal: NormalTable,
}

/// A standard normal sample (Box–Muller, cosine branch) from the hash of `seed` and `words`.
/// (The same value as `hash(&[seed, words…])` and `hash(&[seed, words…, 0x5eed])` give, without
/// building the word list.)
fn gauss(seed: u64, words: &[u64]) -> f64 {
    let mut h = mix64(0x243F_6A88_85A3_08D3 ^ seed);
    for &w in words {
        h = mix64(h ^ w);
    }
    let u1 = 1.0 - unit64(h);
    let u2 = unit64(mix64(h ^ 0x5eed));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Periods of the core temperature's drift components, s.
const CORE_PERIODS_S: [f64; 3] = [300.0, 660.0, 1380.0];

/// The per-frame scalars of the sensor at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FrameState {
    /// O + o(t), counts.
    base: f64,
    /// G·(1 + g(t)), counts per W m⁻² sr⁻¹.
    gain: f64,
    /// The FFC interval t falls in.
    segment: u64,
    /// Share of the interval elapsed, in [0, 1).
    since: f64,
    /// Core temperature change since the FFC, K.
    core_change_k: f64,
    /// The shutter's signal at the FFC (G·(1 + g(t))·B(T_core(t_FFC))), counts.
    shutter: f64,
}

impl Sensor {
    /// The sensor for `params` (expected to pass [`SensorParams::validate`]; out-of-range
    /// values give meaningless counts, never a panic) used as `setup` says.
    pub fn new(params: &SensorParams, setup: &SensorSetup) -> Self {
        let (width, height) = (setup.width, setup.height);
        let (cx, cy) = (setup.cx, setup.cy);
        let cam = setup.camera_seed;
        let col: Vec<f64> = (0..width)
            .map(|u| params.column_fpn * gauss(cam, &[1, u as u64]))
            .collect();
        let row: Vec<f64> = (0..height)
            .map(|v| params.row_fpn * gauss(cam, &[2, v as u64]))
            .collect();
        let rmax2 = (cx.max(width as f64 - cx)).powi(2) + (cy.max(height as f64 - cy)).powi(2);
        let mut pixels = vec![PixelTerms::default(); width * height];
        pixels
            .par_chunks_mut(width.max(1))
            .enumerate()
            .for_each(|(v, line)| {
                for (u, px) in line.iter_mut().enumerate() {
                    let p = (v * width + u) as u64;
                    let r2 = ((u as f64 - cx).powi(2) + (v as f64 - cy).powi(2)) / rmax2;
                    // σ·N(0, 1) of purpose `k` (no draw for a zero σ).
                    let draw = |sigma: f64, k: u64| {
                        if sigma == 0.0 {
                            0.0
                        } else {
                            sigma * gauss(cam, &[k, p])
                        }
                    };
                    let narcissus = params.narcissus * (-r2 / 0.15).exp();
                    let offset = narcissus + col[u] + row[v] + draw(params.pixel_fpn, 7);
                    *px = PixelTerms {
                        vig: (1.0 - params.vignetting * r2) as f32,
                        gain_nu: draw(params.pixel_gain_fpn, 8) as f32,
                        gain_res: draw(params.residual_gain_per_k, 9) as f32,
                        offset: offset as f32,
                        offset_res: draw(params.residual_offset_per_k, 10) as f32,
                    };
                }
            });
        let sigma = params.blur_sigma_px.clamp(0.0, 10.0);
        let kernel = if sigma.is_nan() || sigma < 0.05 {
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
            traversal_seed: setup.traversal_seed,
            gain: setup.radiometry.gain,
            offset: setup.radiometry.offset,
            air_k: setup.air_k,
            pixels,
            kernel,
            normal: NormalTable::new(),
        }
    }

    /// The camera core's temperature at time `t` s, K (module documentation).
    pub fn core_temperature_k(&self, t: f64) -> f64 {
        let p = &self.params;
        let rate = p.core_drift_k_per_min / 60.0;
        let tau = std::f64::consts::TAU;
        let drift: f64 = CORE_PERIODS_S
            .iter()
            .enumerate()
            .map(|(k, &period)| {
                let phase = tau * unit64(hash(&[self.traversal_seed, 11, k as u64]));
                rate * (2.0f64 / 3.0).sqrt() * period / tau * (tau * t / period + phase).sin()
            })
            .sum();
        self.air_k + p.core_above_air_k + drift
    }

    /// The start of the FFC interval that time `t` s falls in (an FFC happens then).
    pub fn last_ffc_s(&self, t: f64) -> f64 {
        let interval = self.params.ffc_interval_s.max(1.0);
        (t / interval).floor().max(0.0) * interval
    }

    /// The sensor's scalars at time `t` s.
    fn state(&self, t: f64) -> FrameState {
        let p = &self.params;
        let interval = p.ffc_interval_s.max(1.0);
        let t_ffc = self.last_ffc_s(t);
        let segment = (t_ffc / interval).round() as u64;
        let since = ((t - t_ffc) / interval).clamp(0.0, 1.0);
        let tau = std::f64::consts::TAU;
        let phase = unit64(hash(&[self.traversal_seed, 3])) * tau;
        let ramp = gauss(self.traversal_seed, &[4, segment]) * 0.3;
        let offset_drift = p.offset_drift * ((tau * t / 600.0 + phase).sin() + ramp * since);
        let gain_drift = p.gain_drift * (tau * t / 900.0 + phase * 0.7).sin();
        let gain = self.gain * (1.0 + gain_drift);
        let core_ffc = self.core_temperature_k(t_ffc);
        FrameState {
            base: self.offset + offset_drift,
            gain,
            segment,
            since,
            core_change_k: self.core_temperature_k(t) - core_ffc,
            shutter: gain * band_radiance_exact(core_ffc),
        }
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
        let st = self.state(t);
        let col_drift: Vec<f32> = (0..w)
            .map(|u| {
                (self.params.fpn_drift
                    * st.since
                    * gauss(self.traversal_seed, &[5, st.segment, u as u64])) as f32
            })
            .collect();
        let g = st.gain as f32;
        let base = st.base as f32;
        let dt = st.core_change_k as f32;
        let shutter = st.shutter as f32;
        let noise = self.params.temporal_noise as f32;
        let fseed = (hash(&[self.traversal_seed, 6, frame]) >> 32) as u32;
        let mut out = vec![0u16; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            let rows_inner = inner(h, v);
            let pixels = &self.pixels[v * w..(v + 1) * w];
            for (u, (out, px)) in row.iter_mut().zip(pixels).enumerate() {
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
                let signal = g * px.vig * acc;
                let gain_nu = px.gain_nu + dt * px.gain_res;
                let c = base
                    + signal
                    + gain_nu * (signal - shutter)
                    + px.offset
                    + dt * px.offset_res
                    + col_drift[u]
                    + noise * n;
                *out = count_of(c);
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
    use crate::dataset::SensorStats;
    use crate::frame::ThermalFrame;

    /// Every term off: blur, vignetting, narcissus, patterns, drifts, noise.
    fn quiet() -> SensorParams {
        SensorParams {
            temporal_noise: 0.0,
            column_fpn: 0.0,
            row_fpn: 0.0,
            fpn_drift: 0.0,
            offset_drift: 0.0,
            gain_drift: 0.0,
            vignetting: 0.0,
            narcissus: 0.0,
            blur_sigma_px: 0.0,
            pixel_gain_fpn: 0.0,
            pixel_fpn: 0.0,
            core_drift_k_per_min: 0.0,
            residual_offset_per_k: 0.0,
            residual_gain_per_k: 0.0,
            ..SensorParams::default()
        }
    }

    fn setup(width: usize, height: usize, camera_seed: u64, traversal_seed: u64) -> SensorSetup {
        SensorSetup {
            width,
            height,
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
            camera_seed,
            traversal_seed,
            radiometry: Radiometry::new(40.0, 2000.0),
            air_k: 293.15,
        }
    }

    fn flat(sensor: &Sensor, l: f32, t: f64, frame: u64) -> Vec<u16> {
        sensor.expose(&vec![l; sensor.width * sensor.height], t, frame)
    }

    /// A scene with a cold "sky" (radiance `sky`) in the top `rows` rows over a warm ground
    /// (radiance 60: about 40 °C) with a texture that moves from frame to frame.
    fn scene(w: usize, h: usize, rows: usize, sky: f32, frame: u64) -> Vec<f32> {
        (0..w * h)
            .map(|p| {
                let (u, v) = (p % w, p / w);
                if v < rows {
                    sky
                } else {
                    60.0 + ((u + v + 3 * frame as usize) % 5) as f32
                }
            })
            .collect()
    }

    fn frames_of(sensor: &Sensor, rows: usize, sky: f32, n: u64) -> Vec<ThermalFrame> {
        let (w, h) = (sensor.width, sensor.height);
        (0..n)
            .map(|i| {
                let c = sensor.expose(&scene(w, h, rows, sky, i), 0.1 * i as f64, i);
                ThermalFrame::new(w as u32, h as u32, 16, c).unwrap()
            })
            .collect()
    }

    fn spread(v: &[u16]) -> f64 {
        let mut x: Vec<f64> = v.iter().map(|&c| c as f64).collect();
        crate::dataset::sensor_stats::robust_sigma(&mut x)
    }

    #[test]
    fn temporal_noise_has_the_requested_spread() {
        let p = SensorParams {
            temporal_noise: 1.75,
            ..quiet()
        };
        let s = Sensor::new(&p, &setup(200, 100, 1, 9));
        let a = flat(&s, 20.0, 10.0, 1);
        let b = flat(&s, 20.0, 10.0, 2);
        let d: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(&x, &y)| x as f64 - y as f64)
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64;
        // The difference of two frames: σ_d² = 2(σ_t² + 1/12) with the rounding.
        let sigma_t = (var / 2.0 - 1.0 / 12.0).sqrt();
        assert!((sigma_t - 1.75).abs() < 0.06, "{sigma_t}");
        // Same frame index and time: identical.
        assert_eq!(a, flat(&s, 20.0, 10.0, 1));
    }

    #[test]
    fn sensor_stats_recover_the_patterns_the_sensor_draws() {
        // Column, row and temporal σ as given, read back by the statistics of the camera;
        // the column and row σ through the 7×7 median read ≈ 0.93 of theirs.
        let p = SensorParams {
            temporal_noise: 1.75,
            column_fpn: 9.0,
            row_fpn: 3.0,
            ..quiet()
        };
        let s = Sensor::new(&p, &setup(320, 400, 3, 4));
        let st = SensorStats::of_frames(&frames_of(&s, 300, 15.0, 24)).unwrap();
        assert!((st.temporal_sigma - 1.75).abs() < 0.1, "{st:?}");
        assert!((st.column_sigma / 9.0 - 0.93).abs() < 0.1, "{st:?}");
        assert!((st.row_sigma / 3.0 - 0.93).abs() < 0.1, "{st:?}");
    }

    #[test]
    fn the_static_pattern_is_a_gain_pattern_about_the_shutter() {
        // Only the per-pixel gain pattern: in the sky it reads σ_δ·(S_sh − S_sky), twice as
        // much where the sky is twice as far below the shutter.
        let p = SensorParams {
            pixel_gain_fpn: 0.008,
            temporal_noise: 0.5,
            ..quiet()
        };
        let su = setup(320, 200, 5, 6);
        let s = Sensor::new(&p, &su);
        let shutter = su.radiometry.gain * band_radiance_exact(293.15 + 10.0);
        for sky in [15.0f32, 37.5] {
            let st = SensorStats::of_frames(&frames_of(&s, 150, sky, 22)).unwrap();
            let want = 0.008 * (shutter - su.radiometry.gain * sky as f64);
            assert!(
                (st.static_sigma / want - 1.0).abs() < 0.08,
                "sky {sky}: {} vs {want}",
                st.static_sigma
            );
            assert!(st.column_sigma < 0.1 * want, "{st:?}");
        }
        // At the shutter's own radiance there is no pattern left.
        let at = flat(&s, band_radiance_exact(303.15) as f32, 0.0, 0);
        assert!(spread(&at) < 1.0, "{}", spread(&at));
    }

    #[test]
    fn the_static_pattern_is_the_cameras_and_frames_render_in_any_order() {
        let p = SensorParams {
            pixel_gain_fpn: 0.01,
            column_fpn: 5.0,
            ..quiet()
        };
        // Two traversals of one camera: the same pattern; another camera: another pattern.
        let a = Sensor::new(&p, &setup(64, 48, 1, 10));
        let b = Sensor::new(&p, &setup(64, 48, 1, 11));
        let c = Sensor::new(&p, &setup(64, 48, 2, 10));
        assert_eq!(flat(&a, 15.0, 0.0, 0), flat(&b, 15.0, 0.0, 0));
        assert_ne!(flat(&a, 15.0, 0.0, 0), flat(&c, 15.0, 0.0, 0));
        // All terms on: a frame is a function of (camera, traversal, time, index) alone.
        let full = Sensor::new(&SensorParams::default(), &setup(64, 48, 1, 10));
        let times: Vec<(f64, u64)> = (0..12).map(|i| (37.0 * i as f64, i)).collect();
        let forward: Vec<Vec<u16>> = times
            .iter()
            .map(|&(t, i)| flat(&full, 15.0, t, i))
            .collect();
        let again = Sensor::new(&SensorParams::default(), &setup(64, 48, 1, 10));
        for (k, &(t, i)) in times.iter().enumerate().rev() {
            assert_eq!(flat(&again, 15.0, t, i), forward[k]);
        }
        assert_ne!(forward[0], forward[1]);
    }

    #[test]
    fn the_residual_pattern_grows_with_the_core_drift_and_resets_at_each_ffc() {
        let p = SensorParams {
            residual_offset_per_k: 40.0,
            core_drift_k_per_min: 1.0,
            ffc_interval_s: 120.0,
            ..quiet()
        };
        let s = Sensor::new(&p, &setup(200, 100, 7, 8));
        let mut grew = 0;
        for k in 0..6 {
            let t0 = 120.0 * k as f64;
            // Right after an FFC: no pattern.
            assert!(spread(&flat(&s, 15.0, t0, 0)) < 0.5, "FFC {k}");
            // Before the next one: the pattern of the drift since this one.
            let t1 = t0 + 119.0;
            let change = s.core_temperature_k(t1) - s.core_temperature_k(t0);
            let got = spread(&flat(&s, 15.0, t1, 0));
            let want = 40.0 * change.abs();
            assert!(
                (got - want).abs() < 0.6 + 0.06 * want,
                "interval {k}: {got} vs {want} (ΔT {change:.3} K)"
            );
            grew += usize::from(want > 5.0);
            assert_eq!(s.last_ffc_s(t1), t0);
        }
        assert!(grew >= 3, "the core drifted too little to test: {grew}");
    }

    #[test]
    fn the_core_drifts_at_the_requested_rate() {
        let p = SensorParams {
            core_drift_k_per_min: 0.3,
            ..SensorParams::default()
        };
        let s = Sensor::new(&p, &setup(16, 16, 1, 5));
        // Root-mean-square rate over three hours, K/min.
        let n = 10_800;
        let ms: f64 = (0..n)
            .map(|i| {
                let t = i as f64;
                (s.core_temperature_k(t + 1.0) - s.core_temperature_k(t)) * 60.0
            })
            .map(|r| r * r)
            .sum::<f64>()
            / n as f64;
        assert!((ms.sqrt() - 0.3).abs() < 0.03, "{}", ms.sqrt());
        let mean = (0..n).map(|i| s.core_temperature_k(i as f64)).sum::<f64>() / n as f64;
        assert!((mean - 303.15).abs() < 0.5, "{mean}");
    }

    #[test]
    fn columns_carry_a_fixed_pattern_and_counts_fit_14_bits() {
        let p = SensorParams {
            column_fpn: 3.0,
            ..quiet()
        };
        let s = Sensor::new(&p, &setup(200, 10, 4, 4));
        let f = flat(&s, 20.0, 0.0, 0);
        let cols: Vec<f64> = (0..200).map(|u| f[u] as f64).collect();
        let mean = cols.iter().sum::<f64>() / 200.0;
        let sd = (cols.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / 200.0).sqrt();
        assert!((sd - 3.0).abs() < 0.8, "{sd}");
        // Every row repeats the column pattern.
        assert!((0..200).all(|u| f[u] == f[5 * 200 + u]));
        let full = Sensor::new(&SensorParams::default(), &setup(200, 10, 4, 4));
        assert!(flat(&full, 1e6, 0.0, 0).iter().all(|&c| c == 16383));
        assert!(flat(&full, -1e6, 0.0, 0).iter().all(|&c| c == 0));
    }

    #[test]
    fn vignetting_darkens_the_corners() {
        let p = SensorParams {
            vignetting: 0.06,
            ..quiet()
        };
        let s = Sensor::new(&p, &setup(64, 48, 1, 1));
        let f = flat(&s, 20.0, 0.0, 0);
        assert!(f[24 * 64 + 32] > f[0] + 30);
    }

    #[test]
    fn parameters_out_of_range_are_errors_and_old_ones_load() {
        assert!(SensorParams::default().validate().is_ok());
        let cases = [
            SensorParams {
                counts_per_kelvin: 0.0,
                ..SensorParams::default()
            },
            SensorParams {
                temporal_noise: f64::NAN,
                ..SensorParams::default()
            },
            SensorParams {
                column_fpn: -1.0,
                ..SensorParams::default()
            },
            SensorParams {
                pixel_gain_fpn: 0.7,
                ..SensorParams::default()
            },
            SensorParams {
                residual_offset_per_k: f64::INFINITY,
                ..SensorParams::default()
            },
            SensorParams {
                ffc_interval_s: 0.0,
                ..SensorParams::default()
            },
            SensorParams {
                blur_sigma_px: 1e9,
                ..SensorParams::default()
            },
        ];
        for p in cases {
            assert!(
                matches!(p.validate(), Err(Error::InvalidParameter { .. })),
                "{p:?}"
            );
        }
        // A world.json written before the static pattern and the core existed.
        let old = r#"{"counts_per_kelvin":40.0,"counts_at_20c":3000.0,"temporal_noise":1.5,
            "column_fpn":3.0,"row_fpn":1.0,"fpn_drift":2.0,"ffc_interval_s":120.0,
            "offset_drift":20.0,"gain_drift":0.005,"vignetting":0.06,"narcissus":-6.0,
            "blur_sigma_px":0.6}"#;
        let p: SensorParams = serde_json::from_str(old).unwrap();
        assert_eq!(p.counts_at_20c, 3000.0);
        assert_eq!(p.pixel_gain_fpn, SensorParams::default().pixel_gain_fpn);
        let text = serde_json::to_string(&SensorParams::default()).unwrap();
        assert_eq!(
            serde_json::from_str::<SensorParams>(&text).unwrap(),
            SensorParams::default()
        );
    }
}
