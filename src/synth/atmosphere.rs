//! The atmosphere between the surfaces, the camera and space: clear-sky emission (broadband
//! and in the camera's window), clouds, radiation fog, and the extinction of the window along
//! horizontal paths.
//!
//! # Clear sky
//! - Broadband downwelling longwave: W. Brutsaert, "On a derivable formula for long-wave
//!   radiation from clear skies", Water Resources Research 11 (1975):
//!   ε = 1.24·(e_a/T_a)^(1/7) (e_a in hPa, T_a in K), L↓ = ε·σT_a⁴.
//! - Hemispherical emissivity in the 8–14 µm window: S. B. Idso, "A set of equations for full
//!   spectrum and 8- to 14-µm and 10.5- to 12.5-µm thermal radiation from cloudless skies",
//!   Water Resources Research 17 (1981): ε_w = 0.24 + 2.98·10⁻⁸·e_a²·exp(3000/T_a)
//!   (about 0.36 at 11 hPa and 15 °C, 0.67 at 25 hPa and 25 °C).
//! - Its angular distribution: the slant-path law ε(θ) = 1 − (1 − ε₀)^(1/cos θ), with the
//!   zenith value ε₀ chosen so that the cosine-weighted hemispherical mean is ε_w.
//!
//! # Clouds
//! A cloud layer of base height z_c radiates as a grey body at the temperature of its base,
//! T_c = T_a − Γ·z_c with the standard-atmosphere lapse rate Γ = 6.5 K/km, with emissivity ε_c
//! (1 for a thick water cloud). It is seen through the window's own emission:
//! - broadband, after B. A. Kimball, S. B. Idso & J. K. Aase, "A model of thermal radiation
//!   from partly cloudy and overcast skies", Water Resources Research 18 (1982):
//!   L↓ = L↓_clear + τ₈·ε_c·f₈(T_c)·σT_c⁴, with τ₈ = 1 − ε_w the clear window's transmittance
//!   and f₈(T) = −0.6732 + 0.6240·10⁻²·T − 0.9140·10⁻⁵·T² the share of blackbody emission
//!   in 8–14 µm;
//! - in the camera's band, along a direction of zenith cosine μ:
//!   L(μ) = ε(μ)·B(T_a) + (1 − ε(μ))·ε_c(μ)·B(T_c), ε_c(μ) = 1 − (1 − ε_c)^(1/μ).
//!
//! Overcast: a low water cloud, base 500 m by default (T_c ≈ T_a − 3 K), ε_c = 1. Thin cirrus:
//! base 9 km (T_c ≈ T_a − 58 K), visible optical depth τ = 0.3 and infrared emissivity
//! ε_c = 1 − exp(−τ/2) ≈ 0.14 (the absorption optical depth of ice cloud in the window is
//! about half its visible extinction optical depth).
//!
//! # Radiation fog
//! A fog layer of depth H (100 m) at air temperature, of visibility V:
//! - visible extinction from the visibility (Koschmieder, 2 % contrast): β_vis = 3.912/V;
//! - liquid water content from it: β_vis = 144.7·LWC^0.88 (β in km⁻¹, LWC in g/m³;
//!   R. G. Kunkel, "Parameterization of droplet terminal velocity and extinction coefficient
//!   in fog models", J. Climate Appl. Meteor. 23, 1984);
//! - in-band absorption, linear in the liquid water content (P. Chýlek, "Extinction and liquid
//!   water content of fogs and clouds", J. Atmos. Sci. 35, 1978, shows the relation is linear
//!   at 11 µm, independent of the droplet sizes of non-precipitating fogs): β_IR = κ·LWC,
//!   with the mass absorption coefficient of small droplets κ = 6π/(λρ_w)·Im((m² − 1)/(m² + 2))
//!   averaged over the band with the Planck derivative at 300 K, m the refractive index of
//!   water (G. M. Hale & M. R. Querry, "Optical constants of water in the 200-nm to 200-µm
//!   wavelength region", Applied Optics 12, 1973). Scattering is left out: inside an
//!   isothermal fog it mostly exchanges radiance of the same temperature.
//! - The fog emits what it absorbs: a path of length D through it transmits τ = e^(−β_IR·D)
//!   and adds (1 − τ)·B(T_a); the sky seen from inside it is
//!   (1 − t(μ))·B(T_a) + t(μ)·L_clear(μ), t(μ) = e^(−β_IR·H/μ); broadband,
//!   L↓ = σT_a⁴·(1 − t_f·(1 − ε)) with t_f = e^(−1.66·β_IR·H) (1.66: the diffusivity factor).
//!
//! # The window along the ground
//! Water-vapour continuum absorption in 8–13 µm is dominated by self-broadening and grows
//! with the square of the vapour pressure (D. E. Burch, "Continuum absorption by H₂O",
//! AFGL-TR-81-0300, 1981; R. E. Roberts, J. E. A. Selby & L. M. Biberman, Applied Optics 15,
//! 1976): β = 1.5·10⁻⁴·(e_a/11 hPa)² m⁻¹, which gives a 1-km horizontal transmittance of
//! about 0.86 in dry autumn air (11 hPa) and 0.47 in humid summer air (25 hPa), the range of
//! mid-latitude winter and tropical atmospheres.

use super::weather::{KELVIN, SIGMA};

/// The standard-atmosphere lapse rate, K/m.
pub const LAPSE_RATE: f64 = 6.5e-3;

/// Depth of a radiation-fog layer, m.
pub const FOG_DEPTH_M: f64 = 100.0;

/// Window extinction at 11 hPa of vapour, m⁻¹ (see the module docs).
pub const WINDOW_EXTINCTION_11HPA: f64 = 1.5e-4;

/// Broadband clear-sky emissivity (Brutsaert 1975) for vapour pressure `e_hpa` and air
/// temperature `t_k`.
pub fn clear_sky_emissivity(e_hpa: f64, t_k: f64) -> f64 {
    (1.24 * (e_hpa.max(0.0) / t_k).powf(1.0 / 7.0)).min(1.0)
}

/// Hemispherical clear-sky emissivity in the 8–14 µm window (Idso 1981).
pub fn window_emissivity(e_hpa: f64, t_k: f64) -> f64 {
    (0.24 + 2.98e-8 * e_hpa * e_hpa * (3000.0 / t_k).exp()).clamp(0.0, 1.0)
}

/// Emissivity of a path with zenith emissivity `eps0` at zenith cosine `mu` (slant-path law;
/// 1 at and below the horizon).
#[inline]
pub fn slant_emissivity(eps0: f64, mu: f64) -> f64 {
    if mu <= 1e-3 {
        return 1.0;
    }
    1.0 - (1.0 - eps0.clamp(0.0, 1.0)).powf(1.0 / mu)
}

/// Cosine-weighted hemispherical mean 2∫ε(μ)μ dμ of the slant-path law for zenith value
/// `eps0` (midpoint rule, 400 steps).
pub fn hemispherical_mean(eps0: f64) -> f64 {
    let n = 400;
    (0..n)
        .map(|i| {
            let mu = (i as f64 + 0.5) / n as f64;
            slant_emissivity(eps0, mu) * mu
        })
        .sum::<f64>()
        * 2.0
        / n as f64
}

/// The zenith emissivity whose slant-path distribution has hemispherical mean `eps_hemi`
/// (bisection).
pub fn zenith_emissivity(eps_hemi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if hemispherical_mean(mid) < eps_hemi {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Kimball et al. (1982): the share of blackbody emission at `t_k` that lies in 8–14 µm.
pub fn window_fraction(t_k: f64) -> f64 {
    (-0.6732 + 0.6240e-2 * t_k - 0.9140e-5 * t_k * t_k).clamp(0.0, 1.0)
}

/// A cloud layer.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cloud {
    /// Base height above the ground, m.
    pub base_m: f64,
    /// Infrared emissivity of the layer (normal incidence).
    pub emissivity: f64,
}

impl Cloud {
    /// A low overcast water cloud with its base at `base_m` metres (ε_c = 1).
    pub fn overcast(base_m: f64) -> Self {
        Self {
            base_m,
            emissivity: 1.0,
        }
    }

    /// Thin cirrus: base 9 km, visible optical depth 0.3, ε_c = 1 − e^(−0.15).
    pub fn cirrus() -> Self {
        Self {
            base_m: 9000.0,
            emissivity: 1.0 - (-0.15f64).exp(),
        }
    }

    /// The temperature of the cloud base (K) above air at `t_air_k`.
    pub fn base_temperature(&self, t_air_k: f64) -> f64 {
        t_air_k - LAPSE_RATE * self.base_m
    }

    /// Its emissivity along a path of zenith cosine `mu`.
    pub fn slant_emissivity(&self, mu: f64) -> f64 {
        slant_emissivity(self.emissivity, mu)
    }
}

/// A radiation-fog layer at air temperature.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fog {
    /// Visibility, m.
    pub visibility_m: f64,
}

/// Water's refractive index n + ik in the window (Hale & Querry 1973, Table 1):
/// (wavelength µm, n, k).
pub const WATER_INDEX: [(f64, f64, f64); 6] = [
    (8.0, 1.291, 0.0343),
    (9.0, 1.262, 0.0399),
    (10.0, 1.218, 0.0508),
    (11.0, 1.153, 0.0968),
    (12.0, 1.111, 0.199),
    (13.0, 1.146, 0.305),
];

/// Im((m² − 1)/(m² + 2)) for m = n + ik.
fn im_lorentz(n: f64, k: f64) -> f64 {
    let (a, b) = (n * n - k * k, 2.0 * n * k);
    let (nr, ni) = (a - 1.0, b);
    let (dr, di) = (a + 2.0, b);
    (ni * dr - nr * di) / (dr * dr + di * di)
}

/// Mass absorption coefficient of small water droplets averaged over 8–13 µm with the
/// Planck derivative at 300 K as the weight, m²/g (see the module docs).
pub fn droplet_absorption_m2_per_g() -> f64 {
    let weight = |lambda_um: f64| {
        // dB/dT at 300 K ∝ x⁶·eˣ/(eˣ − 1)² with x = hc/(λkT), up to constants.
        let x = 14_387.77 / (lambda_um * 300.0);
        x.powi(6) * x.exp() / (x.exp() - 1.0).powi(2)
    };
    let (mut num, mut den) = (0.0, 0.0);
    for w in WATER_INDEX.windows(2) {
        for (lam, n, k) in [w[0], w[1]] {
            let kappa = 6.0 * std::f64::consts::PI / (lam * 1e-6 * 1e6) * im_lorentz(n, k);
            num += 0.5 * kappa * weight(lam) * (w[1].0 - w[0].0);
            den += 0.5 * weight(lam) * (w[1].0 - w[0].0);
        }
    }
    num / den
}

impl Fog {
    /// Visible extinction coefficient (Koschmieder), m⁻¹.
    pub fn visible_extinction(&self) -> f64 {
        3.912 / self.visibility_m
    }

    /// Liquid water content (Kunkel 1984), g/m³.
    pub fn liquid_water_content(&self) -> f64 {
        let beta_km = self.visible_extinction() * 1000.0;
        (beta_km / 144.7).powf(1.0 / 0.88)
    }

    /// In-band absorption coefficient, m⁻¹.
    pub fn band_extinction(&self) -> f64 {
        droplet_absorption_m2_per_g() * self.liquid_water_content()
    }

    /// Transmittance of the layer seen from the ground along zenith cosine `mu`.
    pub fn layer_transmittance(&self, mu: f64) -> f64 {
        if mu <= 1e-3 {
            return 0.0;
        }
        (-self.band_extinction() * FOG_DEPTH_M / mu).exp()
    }
}

/// Extinction of the window along a horizontal path, m⁻¹, for vapour pressure `e_hpa`.
pub fn window_extinction(e_hpa: f64) -> f64 {
    WINDOW_EXTINCTION_11HPA * (e_hpa.max(0.0) / 11.0).powi(2)
}

/// The state of the air at one moment, as far as radiation is concerned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirState {
    /// Air temperature, K.
    pub air_k: f64,
    /// Vapour pressure, hPa.
    pub vapour_hpa: f64,
    /// A cloud layer, if any.
    pub cloud: Option<Cloud>,
    /// Fog, if any.
    pub fog: Option<Fog>,
}

impl AirState {
    /// Broadband downwelling longwave irradiance, W/m².
    pub fn downwelling_longwave(&self) -> f64 {
        let t = self.air_k;
        let e = self.vapour_hpa;
        let eps = clear_sky_emissivity(e, t);
        let mut l = eps * SIGMA * t.powi(4);
        if let Some(c) = self.cloud {
            let tc = c.base_temperature(t);
            let tau8 = 1.0 - window_emissivity(e, t);
            l += tau8 * c.emissivity * window_fraction(tc) * SIGMA * tc.powi(4);
        }
        if let Some(f) = self.fog {
            let tf = (-1.66 * f.band_extinction() * FOG_DEPTH_M).exp();
            let above = l;
            l = (1.0 - tf) * SIGMA * t.powi(4) + tf * above;
        }
        l.min(SIGMA * t.powi(4))
    }

    /// The clear sky's zenith emissivity in the window.
    pub fn window_zenith_emissivity(&self) -> f64 {
        zenith_emissivity(window_emissivity(self.vapour_hpa, self.air_k))
    }

    /// Air temperature in °C.
    pub fn air_c(&self) -> f64 {
        self.air_k - KELVIN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::moisture::saturation_vapour_pressure;
    use crate::synth::radiance::band_radiance_exact;

    #[test]
    fn window_emissivity_at_11_and_25_hpa_follows_idso() {
        // The reference figures (Idso 1981): about 0.35 at 11 hPa and about 0.68 at 25 hPa.
        let dry = window_emissivity(11.0, 288.15);
        let humid = window_emissivity(25.0, 298.65);
        assert!((dry - 0.36).abs() < 0.02, "{dry}");
        assert!((humid - 0.67).abs() < 0.02, "{humid}");
        // Zenith values from the slant-path law, and their hemispherical means.
        let (z_dry, z_humid) = (zenith_emissivity(dry), zenith_emissivity(humid));
        assert!((hemispherical_mean(z_dry) - dry).abs() < 1e-6);
        assert!(z_dry < dry && z_humid < humid && z_humid > 2.0 * z_dry);
        assert_eq!(slant_emissivity(z_dry, 0.0), 1.0);
    }

    #[test]
    fn humidity_cuts_the_sky_line_contrast_several_fold() {
        // The sky line: the in-band deficit of the sky just above the roofs and canopies
        // (20° elevation) below a surface at air temperature, dry (11 hPa, 15 °C) against humid
        // (25 hPa, 25.5 °C) air.
        let deficit = |e: f64, t: f64| {
            let z = zenith_emissivity(window_emissivity(e, t));
            (1.0 - slant_emissivity(z, 20f64.to_radians().sin())) * band_radiance_exact(t)
        };
        let dry = deficit(11.0, 288.15);
        let humid = deficit(25.0, 298.65);
        assert!(dry > 2.5 * humid, "dry {dry}, humid {humid}");
    }

    #[test]
    fn broadband_clear_sky_matches_brutsaert() {
        // Brutsaert at 15 °C and 11 hPa: ε ≈ 0.78; net longwave of a surface at air
        // temperature −86 W/m² (the reference range −90…−130 on clear nights).
        let a = AirState {
            air_k: 288.15,
            vapour_hpa: 11.0,
            cloud: None,
            fog: None,
        };
        let eps = clear_sky_emissivity(11.0, 288.15);
        assert!((eps - 0.777).abs() < 0.005, "{eps}");
        let net = a.downwelling_longwave() - SIGMA * 288.15f64.powi(4);
        assert!((-95.0..-75.0).contains(&net), "{net}");
    }

    #[test]
    fn overcast_cancels_the_net_longwave_and_cloud_base_radiance_is_its_blackbody() {
        // Overcast, base 500 m: net longwave near zero (the reference: "overcast: net
        // longwave near 0").
        for (t, e) in [(288.15, 11.0), (298.65, 25.0)] {
            let a = AirState {
                air_k: t,
                vapour_hpa: e,
                cloud: Some(Cloud::overcast(500.0)),
                fog: None,
            };
            let net = a.downwelling_longwave() - SIGMA * t.powi(4);
            assert!(net > -15.0 && net <= 0.0, "{t} K: {net} W/m²");
        }
        // The base of a 500 m cloud radiates about 3 K below the air (the reference).
        let c = Cloud::overcast(500.0);
        assert!((c.base_temperature(298.0) - 294.75).abs() < 1e-9);
        // Its in-band radiance is that of a blackbody at that temperature, which holds
        // Kimball's 8–14 µm share of σT⁴/π (the band here is 7.5–13.5 µm: within 8 %).
        let tc = c.base_temperature(298.0);
        let kimball = window_fraction(tc) * SIGMA * tc.powi(4) / std::f64::consts::PI;
        let ours = band_radiance_exact(tc);
        assert!(
            (ours - kimball).abs() / kimball < 0.08,
            "{ours} vs {kimball}"
        );
    }

    #[test]
    fn thin_cirrus_adds_a_few_radiance_units_at_zenith() {
        // The reference: thin cirrus adds 1–10 W m⁻² sr⁻¹ at zenith.
        let t = 298.65;
        let eps0 = zenith_emissivity(window_emissivity(25.0, t));
        let c = Cloud::cirrus();
        let added = (1.0 - eps0) * c.emissivity * band_radiance_exact(c.base_temperature(t));
        assert!((1.0..10.0).contains(&added), "{added}");
    }

    #[test]
    fn fog_extinction_at_a_given_visibility() {
        // Visibility 200 m: β_vis = 19.6 km⁻¹, LWC ≈ 0.10 g/m³ (Kunkel 1984).
        let f = Fog {
            visibility_m: 200.0,
        };
        assert!((f.visible_extinction() - 0.01956).abs() < 1e-4);
        let lwc = f.liquid_water_content();
        assert!((0.09..0.12).contains(&lwc), "{lwc}");
        // Small-droplet absorption in the window: about 0.1 m²/g (Chýlek's linear relation
        // at 11 µm is 0.1–0.16 m²/g including scattering).
        let kappa = droplet_absorption_m2_per_g();
        assert!((0.05..0.16).contains(&kappa), "{kappa}");
        // The thermal camera sees farther than the eye in fog, but a 100 m path is mostly
        // fog radiance.
        let b = f.band_extinction();
        assert!(b < f.visible_extinction(), "{b}");
        assert!((-b * 100.0).exp() < 0.6, "{}", (-b * 100.0).exp());
        // A fog layer makes the sky nearly a blackbody at air temperature.
        let a = AirState {
            air_k: 296.0,
            vapour_hpa: saturation_vapour_pressure(22.85),
            cloud: None,
            fog: Some(f),
        };
        let net = a.downwelling_longwave() - SIGMA * 296.0f64.powi(4);
        assert!(net > -20.0, "{net}");
    }

    #[test]
    fn window_extinction_grows_with_the_square_of_vapour() {
        let dry = (-window_extinction(11.0) * 1000.0).exp();
        let humid = (-window_extinction(25.0) * 1000.0).exp();
        assert!((0.83..0.89).contains(&dry), "{dry}");
        assert!((0.40..0.55).contains(&humid), "{humid}");
    }
}
