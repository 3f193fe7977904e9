//! Surface temperatures: the linearised surface energy balance with exact one-dimensional
//! conduction into the body behind each surface, driven by a drive's weather history.
//!
//! # The energy balance
//! At a surface of absorptance a, emissivity ε, sky view factor ψ and incident shortwave S(t)
//! (direct beam × cos θ × unshadowed fraction + diffuse sky × ψ + light reflected by the
//! surroundings × (1 − ψ), see [`incident_shortwave`]), the flux into the body is
//!
//! G = a(1 − f_L)·S + ε[ψ·L↓_sky + (1 − ψ)·σT_air⁴ − σT_s⁴] − h·(T_s − T_air) + Q_int,
//!
//! with f_L the latent (evapotranspiration) share, h the convection coefficient
//! ([`Weather::convection`] × the material's factor), L↓_sky the broadband downwelling
//! longwave of the hour's sky ([`super::atmosphere::AirState::downwelling_longwave`]: clear,
//! cloudy or foggy) and the surroundings seen instead of the sky taken at air temperature.
//! σT_s⁴ is linearised about the climate's mean air temperature T_ref:
//! σT_s⁴ ≈ σT_ref⁴ + 4σT_ref³(T_s − T_ref) (error ≈ 6σT_ref²ΔT², about 0.5 K for a surface
//! 20 K above T_ref). Water on the surface (dew, rain) adds fluxes that are not linear in
//! T_s; [`super::surface_water`] solves them on top of the linear response computed here.
//!
//! # Conduction
//! Each body is a stack of homogeneous layers ([`Body`]) ending either in a semi-infinite
//! layer (the ground) or in a film to a back temperature (indoor air, outdoor air, an engine
//! bay). For a harmonic of angular frequency ω, a layer of thickness L, conductivity λ and
//! diffusivity κ has the transfer ("quadrupole") matrix
//! [[cosh kL, sinh(kL)/(λk)], [λk·sinh kL, cosh kL]], k = √(iω/κ), relating temperature and
//! flux on its two faces (H. S. Carslaw & J. C. Jaeger, *Conduction of Heat in Solids*, §3.7;
//! D. Maillet et al., *Thermal Quadrupoles*, 2000). Chaining the layers gives the surface
//! admittance Z(ω) (flux into the body per kelvin of surface oscillation) and the
//! transmittance Y(ω) of the back temperature; a semi-infinite medium has Z = √(λρc)·√(iω).
//! The surface-temperature response to a surface flux is H(ω) = 1/(h + 4εσT_ref³ + Z(ω)),
//! and to the back temperature Y(ω)·H(ω).
//!
//! # A drive's history
//! The day is sampled every 5 minutes (N = 288). A drive integrates the weather of the
//! [`HISTORY_DAYS`] days ending with its own ([`super::conditions::History`]), preceded by
//! the first of them repeated for ever. With g the impulse response of H on the 5-minute grid,
//! the temperature at window sample n is
//!
//! T[n] = Σ_{days j ≥ 1} Σ_k g[n − jN − k]·x_j[k] + Σ_k G₀[n − k]·x₀[k],
//!
//! where x_j is the forcing on day j and G₀[L] = Σ_{r ≥ 0} g[L + rN] gathers the first day
//! and its endless repetitions. G₀ is exact: it is the day-periodic kernel g_N (the inverse
//! DFT of H on the N-point grid, the periodic steady state of one repeated day) less the lags
//! that belong to the later days of the window. The aperiodic g itself is the inverse DFT of
//! H on a 16-day grid (its aliasing is the response 16 days later, negligible). Without
//! weather differences between the days this is the periodic steady state of one repeated
//! day, exactly.
//!
//! A texel's temperature is then, by linearity,
//!
//! T[n] = T_base[n] + ψ·(T_svf[n] + T_d1[n]) + T_d0[n] + Σ_k K_n[k]·b[k],
//!
//! - T_base: the response to air temperature, internal heat and the back temperature;
//! - T_svf: per unit ψ, to the sky's longwave deficit ε(L↓ − σT_air⁴);
//! - T_d0, T_d1: to the diffuse and reflected shortwave a(1 − f_L)·(ρ_s·G + ψ·(D − ρ_s·G))
//!   (G global, D diffuse horizontal irradiance, ρ_s the surroundings' albedo);
//! - b[k]: the texel's beam geometry on the sun's (shared) path: cos θ × unshadowed fraction;
//! - K_n[k] = a(1 − f_L)·Σ_j DNI_j[k]·(the lag kernel of day j): the history's beam folded
//!   into one kernel over the daylight samples of a day, so that a texel costs one dot
//!   product per time whatever the number of days.

use num_complex::Complex64;
use rayon::prelude::*;

use super::climate::Climate;
use super::conditions::{History, HISTORY_DAYS};
use super::materials::{Back, BackTemperature, Body, Channel, Exposure, InternalHeat, MaterialId};
use super::sun::{sun_at, Site, SunState};
use super::weather::{Weather, KELVIN, SIGMA};

/// Samples per day of the thermal time grid.
pub const SAMPLES_PER_DAY: usize = 288;

/// Seconds between samples.
pub const SAMPLE_SECONDS: f64 = 86_400.0 / SAMPLES_PER_DAY as f64;

/// Albedo of the surroundings that reflect sunlight onto partly obstructed surfaces.
pub const SURROUNDINGS_ALBEDO: f64 = 0.2;

/// Length of the long grid of the aperiodic kernel, days.
const LONG_DAYS: usize = 16;

/// The local hour of sample `k`.
pub fn sample_hour(k: usize) -> f64 {
    k as f64 * 24.0 / SAMPLES_PER_DAY as f64
}

/// The sample nearest to local hour `h` (wrapping within the day).
pub fn sample_index(h: f64) -> usize {
    ((h.rem_euclid(24.0) * SAMPLES_PER_DAY as f64 / 24.0).round() as usize) % SAMPLES_PER_DAY
}

/// Shortwave irradiance incident on a surface (W/m²): direct beam on the surface times its
/// unshadowed fraction `lit`, isotropic diffuse sky times the sky view factor `psi`, and light
/// reflected by the surroundings (albedo [`SURROUNDINGS_ALBEDO`]) times 1 − ψ. Without the
/// beam for [`Exposure::DiffuseOnly`].
pub fn incident_shortwave(
    sun: &SunState,
    normal: [f64; 3],
    lit: f64,
    psi: f64,
    exposure: Exposure,
) -> f64 {
    if !sun.is_up() {
        return 0.0;
    }
    let diffuse = sun.dhi * psi + SURROUNDINGS_ALBEDO * sun.ghi() * (1.0 - psi);
    match exposure {
        Exposure::DiffuseOnly => diffuse,
        Exposure::Full => {
            let c = normal[0] * sun.direction[0]
                + normal[1] * sun.direction[1]
                + normal[2] * sun.direction[2];
            sun.dni * c.max(0.0) * lit + diffuse
        }
    }
}

/// The sun's path (clear-sky irradiance) on the climate's day 0, sampled on the day grid.
#[derive(Clone, Debug)]
pub struct DayGrid {
    /// The sun at each sample.
    pub sun: Vec<SunState>,
    /// The linearisation temperature (the climate's mean air), K.
    pub t_ref: f64,
    /// The climate.
    pub climate: Climate,
    /// First and last sample with the sun up (`None` in polar night).
    pub daylight: Option<(usize, usize)>,
}

impl DayGrid {
    /// Samples the sun for `site` on `climate`'s day 0.
    pub fn new(site: &Site, climate: &Climate) -> Self {
        let sun: Vec<SunState> = (0..SAMPLES_PER_DAY)
            .map(|k| sun_at(site, climate.day0_of_year, sample_hour(k)))
            .collect();
        let up: Vec<usize> = (0..SAMPLES_PER_DAY).filter(|&k| sun[k].is_up()).collect();
        let daylight = up.first().map(|&a| (a, *up.last().unwrap_or(&a)));
        Self {
            sun,
            t_ref: KELVIN + climate.normals.air_mean_c,
            climate: climate.clone(),
            daylight,
        }
    }

    /// The daylight samples as a range (empty in polar night).
    pub fn daylight_range(&self) -> std::ops::Range<usize> {
        match self.daylight {
            Some((a, b)) => a..b + 1,
            None => 0..0,
        }
    }

    /// The climate's normals.
    pub fn weather(&self) -> &Weather {
        &self.climate.normals
    }
}

/// A response kernel on the day grid: the periodic one and the aperiodic lags.
#[derive(Clone, Debug)]
struct Kernel {
    /// g_N[m], m in 0..N.
    periodic: Vec<f64>,
    /// g[ℓ] for ℓ in −(N−1)..HISTORY_DAYS·N, at index ℓ + N − 1.
    lagged: Vec<f64>,
    /// G₀[L] for L in 0..HISTORY_DAYS·N.
    first: Vec<f64>,
}

impl Kernel {
    fn new(spec_day: &[Complex64], spec_long: &[Complex64]) -> Self {
        let n = SAMPLES_PER_DAY;
        let periodic = inverse_real_dft(spec_day, n, 0..n as i64);
        let lo = -(n as i64 - 1);
        let hi = (HISTORY_DAYS * n) as i64;
        let lagged = inverse_real_dft(spec_long, LONG_DAYS * n, lo..hi);
        let mut k = Self {
            periodic,
            lagged,
            first: Vec::new(),
        };
        k.first = (0..hi)
            .map(|l| {
                let mut g = k.periodic[l.rem_euclid(n as i64) as usize];
                for j in 1..HISTORY_DAYS as i64 {
                    g -= k.lag(l - j * n as i64);
                }
                g
            })
            .collect();
        k
    }

    #[inline]
    fn lag(&self, l: i64) -> f64 {
        let i = l + SAMPLES_PER_DAY as i64 - 1;
        if i < 0 || i >= self.lagged.len() as i64 {
            0.0
        } else {
            self.lagged[i as usize]
        }
    }

    /// The weight of window sample `w` (day j, sample k) in the response at window sample
    /// `at`.
    #[inline]
    fn weight(&self, at: usize, w: usize) -> f64 {
        let n = SAMPLES_PER_DAY;
        let l = at as i64 - w as i64;
        if w < n {
            if l < 0 {
                // A later sample of the first day: the acausal part, from its repetitions.
                self.periodic[l.rem_euclid(n as i64) as usize]
            } else {
                self.first[l as usize]
            }
        } else {
            self.lag(l)
        }
    }

    /// The response at window sample `at` to the window series `x`.
    fn respond(&self, at: usize, x: &[f64]) -> f64 {
        x.iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(w, v)| self.weight(at, w) * v)
            .sum()
    }
}

/// One channel's response kernels.
#[derive(Clone, Debug)]
pub struct ChannelKernel {
    /// The channel.
    pub channel: Channel,
    flux: Kernel,
    /// The response to the back temperature, when it follows the air.
    back_air: Option<Kernel>,
    /// The steady response to a constant back temperature, K.
    back_const: f64,
    /// a·(1 − f_L): the share of incident shortwave that heats the surface.
    pub solar_gain: f32,
    /// H(0): the steady temperature rise per W/m² absorbed.
    pub dc_gain: f32,
    /// Y(0)·H(0): the steady change of surface temperature per kelvin of back temperature
    /// (for glazing, per kelvin of room temperature).
    pub back_sensitivity: f32,
    /// The convection coefficient of the surface, W/m²K (for its latent flux).
    pub convection: f64,
    /// Its emissivity.
    pub emissivity: f64,
    /// Σ g[m] over the [`super::foliage::FLECK_DWELL_SAMPLES`] samples a sunfleck rests: the
    /// temperature excess per W/m² of a sunfleck.
    pub fast_gain: f32,
}

impl ChannelKernel {
    /// The flux kernel g[ℓ] (K per W/m² held over one sample) for lag ℓ ≥ 0, on the aperiodic
    /// grid (for the water solver).
    pub fn lag(&self, l: usize) -> f64 {
        self.flux.lag(l as i64)
    }
}

/// Surface admittance Z(ω) and back transmittance Y(ω) of `body` (see the module docs).
pub fn body_response(body: &Body, omega: f64) -> (Complex64, Complex64) {
    let one = Complex64::new(1.0, 0.0);
    let zero = Complex64::new(0.0, 0.0);
    // Chain matrix [[a, b], [c, d]] of the finite layers, surface first.
    let (mut a, mut b, mut c, mut d) = (one, zero, zero, one);
    let mut semi = None;
    for layer in body.layers {
        if layer.thickness.is_infinite() {
            semi = Some(layer);
            break;
        }
        let (la, lb, lc, ld) = if omega == 0.0 {
            (
                one,
                Complex64::new(layer.thickness / layer.conductivity, 0.0),
                zero,
                one,
            )
        } else {
            let kappa = layer.conductivity / layer.heat_capacity;
            let k = (Complex64::new(0.0, omega / kappa)).sqrt();
            let kl = k * layer.thickness;
            let (ch, sh) = (kl.cosh(), kl.sinh());
            let lk = k * layer.conductivity;
            (ch, sh / lk, lk * sh, ch)
        };
        let (na, nb, nc, nd) = (
            a * la + b * lc,
            a * lb + b * ld,
            c * la + d * lc,
            c * lb + d * ld,
        );
        a = na;
        b = nb;
        c = nc;
        d = nd;
    }
    match semi {
        Some(layer) => {
            let zb = if omega > 0.0 {
                Complex64::new(0.0, omega).sqrt() * layer.effusivity()
            } else {
                zero
            };
            ((c + d * zb) / (a + b * zb), zero)
        }
        None => match body.back {
            // No semi-infinite layer although one was announced: treat the back as adiabatic.
            Back::SemiInfinite => (c / a, zero),
            Back::Film {
                conductance: hb, ..
            } => {
                let den = a + b * hb;
                ((c + d * hb) / den, Complex64::new(hb, 0.0) / den)
            }
        },
    }
}

/// The real periodic sequence of period `n` whose one-sided spectrum is `spec`
/// (f = 0..=n/2), at the (possibly negative) indices `range` (an inverse FFT of the
/// Hermitian spectrum).
fn inverse_real_dft(spec: &[Complex64], n: usize, range: std::ops::Range<i64>) -> Vec<f64> {
    let mut full: Vec<rustfft::num_complex::Complex<f64>> = (0..n)
        .map(|f| {
            let s = if f <= n / 2 {
                spec[f]
            } else {
                spec[n - f].conj()
            };
            rustfft::num_complex::Complex::new(s.re, s.im)
        })
        .collect();
    // The Nyquist term of a real sequence is real.
    if n.is_multiple_of(2) {
        full[n / 2].im = 0.0;
    }
    rustfft::FftPlanner::new()
        .plan_fft_inverse(n)
        .process(&mut full);
    range
        .map(|m| full[m.rem_euclid(n as i64) as usize].re / n as f64)
        .collect()
}

/// Computes the kernels of every channel the world uses.
pub fn channel_kernels(grid: &DayGrid, channels: &[Channel]) -> Vec<ChannelKernel> {
    let n = SAMPLES_PER_DAY;
    let w = grid.weather();
    let t_ref = grid.t_ref;
    channels
        .par_iter()
        .map(|&channel| {
            let m = channel.material.get();
            let eps = m.emissivity;
            let h = w.convection() * m.convection_factor;
            let hr = 4.0 * eps * SIGMA * t_ref.powi(3);
            let spectra = |period_samples: usize| -> Vec<(Complex64, Complex64)> {
                (0..=period_samples / 2)
                    .map(|f| {
                        let omega = std::f64::consts::TAU * f as f64
                            / (period_samples as f64 * SAMPLE_SECONDS);
                        let (z, y) = body_response(&m.body, omega);
                        let hresp = 1.0 / (Complex64::new(h + hr, 0.0) + z);
                        (hresp, y)
                    })
                    .collect()
            };
            let (day, long) = (spectra(n), spectra(LONG_DAYS * n));
            let flux = Kernel::new(
                &day.iter().map(|s| s.0).collect::<Vec<_>>(),
                &long.iter().map(|s| s.0).collect::<Vec<_>>(),
            );
            let (back_air, back_const) = match m.body.back {
                Back::SemiInfinite => (None, 0.0),
                Back::Film { temperature, .. } => {
                    let dc = (day[0].0 * day[0].1).re;
                    match temperature {
                        BackTemperature::Air => (
                            Some(Kernel::new(
                                &day.iter().map(|s| s.0 * s.1).collect::<Vec<_>>(),
                                &long.iter().map(|s| s.0 * s.1).collect::<Vec<_>>(),
                            )),
                            0.0,
                        ),
                        BackTemperature::Interior => (None, dc * (KELVIN + w.interior_c - t_ref)),
                        BackTemperature::DailyMeanAir => (None, 0.0),
                        BackTemperature::Fixed(c) => (None, dc * (KELVIN + c - t_ref)),
                    }
                }
            };
            let fast_gain = (0..super::foliage::FLECK_DWELL_SAMPLES as i64)
                .map(|m| flux.lag(m))
                .sum::<f64>() as f32;
            ChannelKernel {
                channel,
                fast_gain,
                flux,
                back_air,
                back_const,
                solar_gain: (m.absorptance * (1.0 - m.latent_fraction)) as f32,
                dc_gain: day[0].0.re as f32,
                back_sensitivity: (day[0].0 * day[0].1).re as f32,
                convection: h,
                emissivity: eps,
            }
        })
        .collect()
}

/// A channel's response to one drive's history at a set of window samples.
#[derive(Clone, Debug)]
pub struct ChannelResponse {
    /// The channel.
    pub channel: Channel,
    /// T_base at each time, K (absolute).
    pub base_k: Vec<f32>,
    /// T_svf at each time, K per unit ψ.
    pub per_svf: Vec<f32>,
    /// T_d0 at each time, K.
    pub diffuse0: Vec<f32>,
    /// T_d1 at each time, K per unit ψ.
    pub diffuse1: Vec<f32>,
    /// K_n over the daylight samples, one row per time.
    pub beam: Vec<Vec<f32>>,
    /// a·(1 − f_L).
    pub solar_gain: f32,
    /// H(0).
    pub dc_gain: f32,
}

impl ChannelResponse {
    /// The temperature (K) at time index `t` of a texel with sky view factor `psi` and beam
    /// geometry `b` over the daylight samples.
    #[inline]
    pub fn temperature(&self, t: usize, psi: f32, b: &[f32]) -> f32 {
        self.base_k[t]
            + psi * (self.per_svf[t] + self.diffuse1[t])
            + self.diffuse0[t]
            + dot(&self.beam[t], b)
    }

    /// A quasi-steady temperature (K) at time index `t` for a surface that has seen shortwave
    /// `s` (W/m²) and an extra absorbed flux `extra` (W/m²) long enough to settle (cars,
    /// people).
    pub fn steady(&self, t: usize, psi: f32, s: f32, extra: f32) -> f32 {
        self.base_k[t] + psi * self.per_svf[t] + self.dc_gain * (self.solar_gain * s + extra)
    }
}

/// Σ a[i]·b[i] over the shorter length, in eight lanes (so that it vectorises).
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut part = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            part[j] += x[j] * y[j];
        }
    }
    for (x, y) in ra.iter().zip(rb) {
        part[0] += x * y;
    }
    part.iter().sum()
}

/// The responses of every channel to `history` at window samples `times`.
pub fn drive_responses(
    grid: &DayGrid,
    kernels: &[ChannelKernel],
    history: &History,
    times: &[usize],
) -> Vec<ChannelResponse> {
    let n = SAMPLES_PER_DAY;
    let t_ref = grid.t_ref;
    let len = history.len();
    let daylight = grid.daylight_range();
    let ghi: Vec<f64> = (0..len)
        .map(|w| {
            let s = &grid.sun[w % n];
            if s.is_up() {
                history.dni[w] * s.direction[2] + history.dhi[w]
            } else {
                0.0
            }
        })
        .collect();
    kernels
        .par_iter()
        .map(|kern| {
            let m = kern.channel.material.get();
            let eps = m.emissivity;
            let h = kern.convection;
            let gain = kern.solar_gain as f64;
            let forcing: Vec<f64> = (0..len)
                .map(|w| {
                    let ta = history.air_k[w];
                    let q = match m.internal {
                        InternalHeat::None => 0.0,
                        InternalHeat::Constant(q) => q,
                        InternalHeat::Night(q) => {
                            if grid.sun[w % n].is_up() {
                                0.0
                            } else {
                                q
                            }
                        }
                    };
                    eps * SIGMA * (ta.powi(4) - t_ref.powi(4)) + h * (ta - t_ref) + q
                })
                .collect();
            let svf: Vec<f64> = (0..len)
                .map(|w| eps * (history.sky_lw[w] - SIGMA * history.air_k[w].powi(4)))
                .collect();
            let d0: Vec<f64> = (0..len)
                .map(|w| gain * SURROUNDINGS_ALBEDO * ghi[w])
                .collect();
            let d1: Vec<f64> = (0..len)
                .map(|w| {
                    if grid.sun[w % n].is_up() {
                        gain * (history.dhi[w] - SURROUNDINGS_ALBEDO * ghi[w])
                    } else {
                        0.0
                    }
                })
                .collect();
            let back_air: Option<Vec<f64>> = kern
                .back_air
                .as_ref()
                .map(|_| history.air_k.iter().map(|t| t - t_ref).collect());
            let full = kern.channel.exposure == Exposure::Full;
            let mut r = ChannelResponse {
                channel: kern.channel,
                base_k: Vec::with_capacity(times.len()),
                per_svf: Vec::with_capacity(times.len()),
                diffuse0: Vec::with_capacity(times.len()),
                diffuse1: Vec::with_capacity(times.len()),
                beam: Vec::with_capacity(times.len()),
                solar_gain: kern.solar_gain,
                dc_gain: kern.dc_gain,
            };
            for &at in times {
                let mut base = t_ref + kern.back_const + kern.flux.respond(at, &forcing);
                if let (Some(k), Some(x)) = (&kern.back_air, &back_air) {
                    base += k.respond(at, x);
                }
                r.base_k.push(base as f32);
                r.per_svf.push(kern.flux.respond(at, &svf) as f32);
                r.diffuse0.push(kern.flux.respond(at, &d0) as f32);
                r.diffuse1.push(kern.flux.respond(at, &d1) as f32);
                let row: Vec<f32> = if full {
                    daylight
                        .clone()
                        .map(|k| {
                            (0..HISTORY_DAYS)
                                .map(|j| {
                                    let w = j * n + k;
                                    history.dni[w] * kern.flux.weight(at, w)
                                })
                                .sum::<f64>()
                                * gain
                        })
                        .map(|v| v as f32)
                        .collect()
                } else {
                    Vec::new()
                };
                r.beam.push(row);
            }
            r
        })
        .collect()
}

/// A dense index from channels to their position in a response table.
#[derive(Clone, Debug)]
pub struct ChannelIndex {
    slots: Vec<u16>,
}

impl ChannelIndex {
    const NONE: u16 = u16::MAX;

    /// An index over `channels`.
    pub fn new(channels: &[Channel]) -> Self {
        let mut slots = vec![Self::NONE; MaterialId::all().count() * 2];
        for (i, c) in channels.iter().enumerate() {
            slots[Self::key(c)] = i as u16;
        }
        Self { slots }
    }

    fn key(c: &Channel) -> usize {
        c.material as usize * 2
            + match c.exposure {
                Exposure::Full => 0,
                Exposure::DiffuseOnly => 1,
            }
    }

    /// The position of `c`, if indexed.
    pub fn get(&self, c: &Channel) -> Option<usize> {
        let s = self.slots[Self::key(c)];
        (s != Self::NONE).then_some(s as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::climate::ClimateName;
    use crate::synth::conditions::{Drive, SkyState};
    use crate::synth::materials::{Channel, MaterialId as M};
    use crate::synth::params::TimeOfDay;

    fn grid(name: ClimateName) -> DayGrid {
        DayGrid::new(&Site::default(), &Climate::named(name))
    }

    /// Temperature (°C) of an open horizontal surface at `hour` of `drive`'s day, unshadowed
    /// all day or shadowed from `shade_from` (hour) on, with sky view factor `psi`.
    fn open_surface(g: &DayGrid, drive: Drive, m: M, psi: f64, shade_from: f64) -> f32 {
        let k = &channel_kernels(g, &[Channel::full(m)])[0];
        let hist = History::new(&g.climate, 1, &drive, &g.sun);
        let at = History::last_day(sample_index(drive.time.hour()));
        let r = &drive_responses(g, std::slice::from_ref(k), &hist, &[at])[0];
        let b: Vec<f32> = g
            .daylight_range()
            .map(|k| {
                let lit = if sample_hour(k) >= shade_from {
                    0.0
                } else {
                    1.0
                };
                (g.sun[k].direction[2].max(0.0) * lit) as f32
            })
            .collect();
        r.temperature(0, psi as f32, &b) - KELVIN as f32
    }

    fn at(day: i32, h: f64) -> Drive {
        Drive::new(day, TimeOfDay::Custom(h))
    }

    fn air_c(g: &DayGrid, d: Drive) -> f32 {
        let hist = History::new(&g.climate, 1, &d, &g.sun);
        (hist.air_k[History::last_day(sample_index(d.time.hour()))] - KELVIN) as f32
    }

    #[test]
    fn the_history_of_identical_days_is_the_periodic_steady_state() {
        // Σ over the window of the weights of one clock sample = the periodic kernel's sum.
        let g = grid(ClimateName::OctoberDry);
        let k = &channel_kernels(&g, &[Channel::full(M::AsphaltFresh)])[0];
        let n = SAMPLES_PER_DAY;
        for at in [History::last_day(10), History::last_day(200)] {
            for k0 in [0usize, 57, 150, 287] {
                let total: f64 = (0..HISTORY_DAYS)
                    .map(|j| k.flux.weight(at, j * n + k0))
                    .sum();
                let lag = (at as i64 - k0 as i64).rem_euclid(n as i64) as usize;
                assert!((total - k.flux.periodic[lag]).abs() < 1e-12, "{total}");
            }
        }
        // The kernel sums to the steady gain and decays into the past.
        let sum: f64 = k.flux.periodic.iter().sum();
        assert!(
            (sum as f32 - k.dc_gain).abs() < 1e-3 * k.dc_gain,
            "{sum} {}",
            k.dc_gain
        );
        assert!(k.lag(0) > k.lag(1) && k.lag(1) > k.lag(12) && k.lag(12) > k.lag(72));
        assert!(k.lag(72) > 0.0);
        // Thermal inertia: the shortwave of more than three hours ago still carries a tenth of
        // the weight (the slow tail of conduction into the ground).
        let old: f64 = (36..n).map(|m| k.flux.periodic[m]).sum();
        assert!(old > 0.1 * k.dc_gain as f64, "{old} of {}", k.dc_gain);
    }

    #[test]
    fn asphalt_in_the_afternoon_is_far_above_air_and_stays_warm_after_sunset() {
        let g = grid(ClimateName::OctoberDry);
        let (d15, d20) = (at(0, 15.0), at(0, 20.0));
        let asphalt15 = open_surface(&g, d15, M::AsphaltFresh, 1.0, 99.0);
        let asphalt20 = open_surface(&g, d20, M::AsphaltFresh, 1.0, 99.0);
        let (air15, air20) = (air_c(&g, d15), air_c(&g, d20));
        assert!(
            asphalt15 - air15 > 8.0 && asphalt15 - air15 < 25.0,
            "{asphalt15} vs {air15}"
        );
        assert!(asphalt20 > air20, "asphalt {asphalt20} air {air20}");
    }

    #[test]
    fn grass_follows_air_by_day_and_falls_below_it_at_night() {
        let g = grid(ClimateName::OctoberDry);
        let (d15, d20) = (at(0, 15.0), at(0, 20.0));
        let g15 = open_surface(&g, d15, M::GrassGreen, 1.0, 99.0);
        let g20 = open_surface(&g, d20, M::GrassGreen, 1.0, 99.0);
        let asphalt15 = open_surface(&g, d15, M::AsphaltFresh, 1.0, 99.0);
        let (a15, a20) = (air_c(&g, d15), air_c(&g, d20));
        assert!(g15 < asphalt15 - 5.0, "grass {g15} asphalt {asphalt15}");
        assert!((g15 - a15).abs() < 8.0, "grass {g15} air {a15}");
        assert!(g20 < a20 - 1.0, "grass {g20} air {a20}");
    }

    #[test]
    fn shadow_since_noon_is_colder_at_three_but_warmer_than_never_lit() {
        let g = grid(ClimateName::OctoberDry);
        let d = at(0, 15.0);
        let lit = open_surface(&g, d, M::AsphaltFresh, 1.0, 99.0);
        let shaded = open_surface(&g, d, M::AsphaltFresh, 1.0, 12.0);
        let never = open_surface(&g, d, M::AsphaltFresh, 1.0, 0.0);
        assert!(lit - shaded > 4.0, "lit {lit} shaded {shaded}");
        // The morning's heat is still there: a thermal ghost.
        assert!(shaded > never + 0.5, "shaded {shaded} never {never}");
    }

    #[test]
    fn thin_metal_swings_more_than_brick() {
        let g = grid(ClimateName::OctoberDry);
        let (d15, d20) = (at(0, 15.0), at(0, 20.0));
        let car15 = open_surface(&g, d15, M::CarBlack, 1.0, 99.0);
        let car20 = open_surface(&g, d20, M::CarBlack, 1.0, 99.0);
        let brick15 = open_surface(&g, d15, M::Brick, 1.0, 99.0);
        let brick20 = open_surface(&g, d20, M::Brick, 1.0, 99.0);
        assert!(car15 > brick15, "sunlit black roof {car15} brick {brick15}");
        assert!(car20 < brick20, "night: roof {car20} brick {brick20}");
    }

    #[test]
    fn an_overcast_day_is_cooler_by_day_and_warmer_at_night_than_a_clear_one() {
        let g = grid(ClimateName::SthereoAugust);
        let over = SkyState::Overcast { base_m: 500.0 };
        let noon = |sky| open_surface(&g, at(3, 13.0).with_sky(sky), M::AsphaltFresh, 1.0, 99.0);
        let night = |sky| open_surface(&g, at(3, 23.0).with_sky(sky), M::GrassGreen, 1.0, 99.0);
        assert!(noon(over) < noon(SkyState::Clear) - 5.0);
        // Grass at night: under clear skies it cools below the air, under an overcast it
        // stays near it.
        let a = air_c(&g, at(3, 23.0).with_sky(over));
        assert!(night(over) > night(SkyState::Clear) + 1.0);
        assert!((night(over) - a).abs() < 1.5, "{} vs {a}", night(over));
    }
}
