//! Water on the surfaces: dew where a surface falls below the dew point, rain, and their
//! evaporation, solved on top of the linear energy balance of [`super::thermal`].
//!
//! # The fluxes
//! With W the water held on the surface (kg/m² = mm), three fluxes join the linear balance:
//! - latent heat, λE = (h_c/γ)·(e_s(T_s) − e_a) ([`latent_flux`]): condensation
//!   (λE < 0, dew) wherever the surface is below the dew point, whether it is wet or not;
//!   evaporation (λE > 0) only while water is left, and never more than the water there;
//! - the change of emissivity of a wetted surface: a film of droplets raises it towards that
//!   of water, ε_w(W) = ε + (ε_water − ε)·(1 − e^(−W/W_c)), ε_water = 0.96, W_c = 0.1 mm (a
//!   night's dew, 0.1–0.3 mm, brings metal, glass and paint to 0.8–0.9, the range of
//!   condensation studies in `sthereo-conditions.md` §3), which adds
//!   −(ε_w − ε)·(σT_s⁴ − ψL↓ − (1 − ψ)σT_air⁴) to the balance;
//! - rain: water at the wet-bulb temperature T_w arriving at r kg/m²s brings
//!   r·c_w·(T_w − T_s) W/m².
//!
//! The water balance is dW/dt = r·x − λE/L_v, capped at the surface's capacity (the rest runs
//! off), where x is the texel's exposure to rain: (max(n_z, 0) + 0.15·(1 − |n_z|))·ψ (a
//! horizontal surface open to the sky takes all of it, a wall the wind-driven 15 %, sheltered
//! texels in proportion to their sky view).
//!
//! # The solution
//! The surface temperature is the linear response plus the response to these fluxes through
//! the same kernel g ([`ChannelKernel::lag`]):
//! T[i] = T_lin[i] + Σ_{j ≤ i} R[i − j]·Q[j], on steps of [`STEP_SAMPLES`] samples (30
//! minutes) with the flux held over each step (R[d] sums g over a step's samples). Because
//! R[0] > 0, each step is implicit: T[i] = A[i] + R[0]·Q(T[i]) with A[i] what the earlier
//! steps left, a monotone scalar equation solved by Newton's method (Q decreases with T).
//! The solver runs over the [`WINDOW_STEPS`] steps (24 h) before the drive, from dry.

use super::materials::MaterialId;
use super::moisture::{
    saturation_slope, saturation_vapour_pressure, LATENT_HEAT, PSYCHROMETRIC, WATER_HEAT_CAPACITY,
};
use super::thermal::{ChannelKernel, SAMPLE_SECONDS};
use super::weather::{KELVIN, SIGMA};

/// Samples of the thermal grid per solver step (30 minutes).
pub const STEP_SAMPLES: usize = 6;

/// Steps of the solver window (24 h, the drive's sample last).
pub const WINDOW_STEPS: usize = 49;

/// Emissivity of a water film (8–14 µm, near normal incidence).
pub const WATER_EMISSIVITY: f64 = 0.96;

/// Water (kg/m²) at which a surface is 63 % covered by droplets.
pub const DROPLET_COVER_KG: f64 = 0.1;

/// How much water (kg/m² = mm) a surface holds before it runs off: impervious ground ~1.5 mm
/// (a film in the texture plus depression storage), grass 1.5 mm, bare soil 2 mm, roofs
/// 1 mm, walls 0.3 mm, leaves 0.2 mm, smooth glass, metal and paint 0.1 mm (estimates from
/// urban-hydrology depression storage and canopy interception figures).
pub fn capacity(m: MaterialId) -> f64 {
    use MaterialId as M;
    match m {
        M::AsphaltAged
        | M::AsphaltFresh
        | M::PaintWhite
        | M::PaintYellow
        | M::ConcreteLight
        | M::ConcreteDark
        | M::PaverGrey
        | M::PaverRed => 1.5,
        M::GrassDry | M::GrassGreen => 1.5,
        M::Soil => 2.0,
        M::CastIron => 1.0,
        M::RoofLight | M::RoofDark => 1.0,
        M::Mortar
        | M::Brick
        | M::ConcreteWallLight
        | M::ConcreteWallDark
        | M::RenderLight
        | M::RenderDark
        | M::CladdingLight
        | M::CladdingDark
        | M::Bark => 0.3,
        M::Leaf => 0.2,
        _ => 0.1,
    }
}

/// The emissivity of a surface of dry emissivity `eps` holding `water` kg/m².
#[inline]
pub fn wet_emissivity(eps: f32, water: f32) -> f32 {
    if water <= 0.0 {
        return eps;
    }
    let c = 1.0 - (-(water as f64) / DROPLET_COVER_KG).exp();
    (eps as f64 + (WATER_EMISSIVITY - eps as f64) * c) as f32
}

/// The rain exposure of a texel with upward normal component `nz` and sky view `psi`.
pub fn rain_exposure(nz: f64, psi: f64) -> f64 {
    (nz.max(0.0) + 0.15 * (1.0 - nz.abs())) * psi.clamp(0.0, 1.0)
}

/// The weather at one solver step.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepWeather {
    /// Air temperature, °C.
    pub air_c: f64,
    /// Vapour pressure, hPa.
    pub vapour_hpa: f64,
    /// Rain, kg/m²s.
    pub rain: f64,
    /// The rain's temperature (the wet bulb), °C.
    pub rain_c: f64,
    /// Broadband downwelling longwave, W/m².
    pub sky_lw: f64,
    /// The dew point, °C.
    pub dew_c: f64,
}

/// A channel's step kernel R[d], d in 0..WINDOW_STEPS.
#[derive(Clone, Debug)]
pub struct StepKernel {
    r: Vec<f64>,
    convection: f64,
    emissivity: f64,
}

impl StepKernel {
    /// From a channel's kernel.
    pub fn new(k: &ChannelKernel) -> Self {
        let r = (0..WINDOW_STEPS)
            .map(|d| (0..STEP_SAMPLES).map(|s| k.lag(d * STEP_SAMPLES + s)).sum())
            .collect();
        Self {
            r,
            convection: k.convection,
            emissivity: k.emissivity,
        }
    }
}

/// What the solver needs of a texel.
#[derive(Clone, Copy, Debug)]
pub struct Texel {
    /// Sky view factor.
    pub psi: f64,
    /// Rain exposure ([`rain_exposure`]).
    pub exposure: f64,
    /// Water capacity, kg/m².
    pub capacity: f64,
}

/// Solves the water balance of one texel channel over the window, from step `start` (the
/// surface is dry and above the dew point before it). `t_lin(i)` is its linear temperature
/// (K) at the end of step `i`, evaluated only where needed; `weather` the weather of each
/// step; `t_ref` the linearisation temperature (K). Returns the temperature (K) and the
/// water (kg/m²) at the last step.
pub fn solve(
    kernel: &StepKernel,
    texel: &Texel,
    start: usize,
    t_lin: &mut dyn FnMut(usize) -> f32,
    weather: &[StepWeather],
    t_ref: f64,
) -> (f32, f32) {
    let m = weather.len().min(kernel.r.len());
    if m == 0 {
        return (f32::NAN, 0.0);
    }
    let dt = STEP_SAMPLES as f64 * SAMPLE_SECONDS;
    let he = kernel.convection / PSYCHROMETRIC;
    let r0 = kernel.r[0];
    let lin4 = 4.0 * SIGMA * t_ref.powi(3);
    let mut q = vec![0.0f64; m];
    let mut water = 0.0f64;
    let mut t = f64::NAN;
    let mut first_active = None;
    for i in start.min(m - 1)..m {
        let w = &weather[i];
        let mut a = t_lin(i) as f64;
        if let Some(j0) = first_active {
            for (j, &qj) in q.iter().enumerate().take(i).skip(j0) {
                a += kernel.r[i - j] * qj;
            }
        }
        let rain = w.rain * texel.exposure;
        let available = water + rain * dt;
        // Nothing to do while the surface stays dry and above the dew point.
        if available <= 0.0 && a - KELVIN >= w.dew_c {
            t = a;
            continue;
        }
        first_active.get_or_insert(i);
        let e_a = w.vapour_hpa;
        let d_eps =
            wet_emissivity(kernel.emissivity as f32, water as f32) as f64 - kernel.emissivity;
        let l_in = texel.psi * w.sky_lw + (1.0 - texel.psi) * SIGMA * (w.air_c + KELVIN).powi(4);
        let limit = available * LATENT_HEAT / dt;
        // Q(T) and dQ/dT (the latent flux capped at the water there).
        let flux = |tk: f64| -> (f64, f64) {
            let tc = tk - KELVIN;
            let es = saturation_vapour_pressure(tc);
            let le = he * (es - e_a);
            let (le, dle) = if le > 0.0 && le >= limit {
                (limit, 0.0)
            } else {
                (le, he * es * 17.62 * 243.12 / (243.12 + tc).powi(2))
            };
            let qe = -d_eps * (SIGMA * t_ref.powi(4) + lin4 * (tk - t_ref) - l_in);
            let qr = rain * WATER_HEAT_CAPACITY * (w.rain_c - tc);
            (
                -le + qe + qr,
                -dle - d_eps * lin4 - rain * WATER_HEAT_CAPACITY,
            )
        };
        // Newton's method on T − A − R₀·Q(T) = 0 (monotone: dQ/dT ≤ 0).
        let mut x = a;
        let mut f = 0.0;
        for _ in 0..3 {
            let (fx, df) = flux(x);
            let g = x - a - r0 * fx;
            x -= g / (1.0 - r0 * df);
            f = fx;
        }
        q[i] = f;
        t = x;
        let le = he * (saturation_vapour_pressure(x - KELVIN) - e_a);
        let le = if le > 0.0 { le.min(limit) } else { le };
        water = (available - le / LATENT_HEAT * dt).clamp(0.0, texel.capacity);
    }
    (t as f32, water as f32)
}

/// The quasi-steady surface temperature (K) of a thin body under dew: a surface that would sit
/// at `t_dry` (K) with steady conductance `conductance` (1/H(0), W/m²K) and convection
/// `h_c`, in air of dew point `dew_c` (°C), held up by the latent heat of condensation
/// (λE linearised about the dew point). Returns the temperature and the condensation rate
/// (kg/m²s); above the dew point, `t_dry` and 0.
pub fn steady_dew(t_dry: f64, conductance: f64, h_c: f64, dew_c: f64) -> (f64, f64) {
    let td = dew_c + KELVIN;
    if t_dry >= td {
        return (t_dry, 0.0);
    }
    let kl = h_c / PSYCHROMETRIC * saturation_slope(dew_c);
    let t = (conductance * t_dry + kl * td) / (conductance + kl);
    (t, kl * (td - t) / LATENT_HEAT)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernel(r0: f64, tau_steps: f64, h: f64, eps: f64) -> StepKernel {
        // A one-pole body: R[d] = r0·e^(−d/τ).
        StepKernel {
            r: (0..WINDOW_STEPS)
                .map(|d| r0 * (-(d as f64) / tau_steps).exp())
                .collect(),
            convection: h,
            emissivity: eps,
        }
    }

    #[test]
    fn dew_forms_below_the_dew_point_and_its_latent_heat_holds_the_surface_up() {
        // Air at 20 °C with a dew point of 18 °C; a thin surface that would fall to 14 °C.
        let k = kernel(0.02, 1.0, 10.0, 0.9);
        let e_a = saturation_vapour_pressure(18.0);
        let weather = vec![
            StepWeather {
                air_c: 20.0,
                vapour_hpa: e_a,
                rain: 0.0,
                rain_c: 20.0,
                sky_lw: 350.0,
                dew_c: 18.0,
            };
            20
        ];
        let t_lin = [(14.0 + KELVIN) as f32; 20];
        let texel = Texel {
            psi: 1.0,
            exposure: 1.0,
            capacity: 1.0,
        };
        let (t, w) = solve(&k, &texel, 0, &mut |i| t_lin[i], &weather, 293.15);
        let tc = t as f64 - KELVIN;
        assert!(tc > 14.5 && tc < 18.0, "{tc}");
        assert!(w > 0.01, "dew {w} kg/m²");
        // 10 h of dew at most at the physical limit (≈ 0.08 mm/h).
        assert!(w < 0.8, "{w}");
        // Above the dew point nothing happens.
        let warm = [(19.0 + KELVIN) as f32; 20];
        let (t2, w2) = solve(&k, &texel, 0, &mut |i| warm[i], &weather, 293.15);
        assert_eq!((t2, w2), (warm[19], 0.0));
    }

    #[test]
    fn a_wet_surface_cools_towards_the_wet_bulb_and_dries() {
        // Rain for 4 steps at the wet-bulb temperature, then dry air.
        let k = kernel(0.02, 3.0, 10.0, 0.95);
        let mut weather = vec![
            StepWeather {
                air_c: 25.0,
                vapour_hpa: saturation_vapour_pressure(25.0),
                rain: 4.0 / 3600.0,
                rain_c: 25.0,
                sky_lw: 440.0,
                dew_c: 25.0,
            };
            4
        ];
        weather.extend(vec![
            StepWeather {
                air_c: 25.0,
                vapour_hpa: saturation_vapour_pressure(18.0),
                rain: 0.0,
                rain_c: 25.0,
                sky_lw: 400.0,
                dew_c: 18.0,
            };
            20
        ]);
        let t_lin = [(28.0 + KELVIN) as f32; 24];
        let texel = Texel {
            psi: 1.0,
            exposure: 1.0,
            capacity: 1.5,
        };
        let (t_wet, w_wet) = solve(&k, &texel, 0, &mut |i| t_lin[i], &weather[..6], 298.15);
        assert!(w_wet > 0.5, "{w_wet}");
        // Evaporation cools it below its dry temperature.
        assert!(
            (t_wet as f64) < 28.0 + KELVIN - 1.0,
            "{}",
            t_wet as f64 - KELVIN
        );
        // Far later it has dried and returned to its dry temperature.
        let long: Vec<f32> = vec![(28.0 + KELVIN) as f32; 49];
        let mut wx = weather.clone();
        wx.extend(vec![weather[10]; 25]);
        let k1 = kernel(0.02, 1.0, 10.0, 0.95);
        let (t_dry, w_dry) = solve(&k1, &texel, 0, &mut |i| long[i], &wx, 298.15);
        assert_eq!(w_dry, 0.0);
        assert!(
            (t_dry as f64 - 28.0 - KELVIN).abs() < 0.2,
            "{}",
            t_dry as f64 - KELVIN
        );
    }

    #[test]
    fn wetting_raises_the_emissivity_of_metal_to_the_condensation_range() {
        assert_eq!(wet_emissivity(0.28, 0.0), 0.28);
        let dew = wet_emissivity(0.28, 0.2);
        assert!((0.8..0.9).contains(&dew), "{dew}");
        assert!((wet_emissivity(0.28, 1.5) - 0.96).abs() < 0.01);
        assert!(rain_exposure(1.0, 1.0) == 1.0 && rain_exposure(0.0, 1.0) < 0.2);
        let (t, rate) = steady_dew(283.0, 10.0, 10.0, 14.0);
        assert!(t > 283.0 && t < 287.15 && rate > 0.0);
        assert_eq!(steady_dew(290.0, 10.0, 10.0, 14.0), (290.0, 0.0));
    }
}
