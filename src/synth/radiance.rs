//! What the camera measures: band-integrated Planck radiance, the in-band sky, reflections,
//! and the conversion of radiance to counts.
//!
//! - Band radiance B(T) = ∫ 2hc²/λ⁵ / (exp(hc/(λkT)) − 1) dλ over 7.5–13.5 µm (the band of a
//!   FLIR A65-class microbolometer), W m⁻² sr⁻¹, integrated with Simpson's rule (240 panels)
//!   into a table from 180 K to 400 K in 0.05 K steps.
//! - The sky ([`super::atmosphere`]): clear-sky in-band emissivity with the slant-path law,
//!   radiance ε(θ)·B(T_air), plus a cloud base seen through the clear path and fog in front of
//!   both.
//! - A surface seen by the camera: L = ε·B(T) + (1 − ε)·L_refl, with the reflected part split
//!   into a specular share s (glass, metal, car paint) taken along the mirror direction and a
//!   diffuse share 1 − s taken as ψ·L_sky,hemi + (1 − ψ)·B(T_air) (the sky through the sky view
//!   factor, the surroundings at air temperature elsewhere).
//! - The mirror direction sees the sky if it rises above the surface's obstruction elevation
//!   e, estimated from ψ: sin e = 1 − 2ψ for a vertical surface (ψ = (1 − sin e)/2 for an
//!   infinitely long canyon edge), sin e = √(1 − ψ) for a horizontal one (ψ = cos² e), mixed by
//!   |n_z|; else the surroundings at air temperature.
//! - The atmosphere between surface and camera: transmittance τ = exp(−βD), β the window's
//!   vapour extinction ([`super::atmosphere::window_extinction`], 1.5·10⁻⁴ m⁻¹ at 11 hPa,
//!   7.7·10⁻⁴ m⁻¹ at 25 hPa) plus fog's, path radiance (1 − τ)·B(T_air).
//! - Still water (puddles): Fresnel reflectance along the mirror direction
//!   ([`super::fresnel`]), emission (1 − R)·B(T).
//! - Counts are linear in radiance: counts = O + G·L, with G set so that one kelvin at 300 K is
//!   `counts_per_kelvin` counts and O so that a blackbody at 20 °C reads `counts_at_20c`.

use super::atmosphere::{window_extinction, AirState, FOG_DEPTH_M};

/// Planck's constant × c², and hc/k, in SI units.
const C1: f64 = 2.0 * 6.626_070_15e-34 * 299_792_458.0 * 299_792_458.0;
const C2: f64 = 6.626_070_15e-34 * 299_792_458.0 / 1.380_649e-23;

/// Spectral radiance B_λ(T), W m⁻² sr⁻¹ m⁻¹.
fn planck(lambda: f64, t: f64) -> f64 {
    C1 / lambda.powi(5) / ((C2 / (lambda * t)).exp() - 1.0)
}

/// Band radiance (7.5–13.5 µm) by Simpson's rule.
pub fn band_radiance_exact(t: f64) -> f64 {
    let (a, b) = (7.5e-6, 13.5e-6);
    let n = 240;
    let h = (b - a) / n as f64;
    let mut s = planck(a, t) + planck(b, t);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * planck(a + i as f64 * h, t);
    }
    s * h / 3.0
}

/// A table of band radiance by temperature.
#[derive(Clone, Debug)]
pub struct BandTable {
    t0: f32,
    inv_dt: f32,
    values: Vec<f32>,
}

impl Default for BandTable {
    fn default() -> Self {
        Self::new()
    }
}

impl BandTable {
    const T0: f64 = 180.0;
    const DT: f64 = 0.05;
    const N: usize = 4401;

    /// Builds the table (180–400 K).
    pub fn new() -> Self {
        Self {
            t0: Self::T0 as f32,
            inv_dt: (1.0 / Self::DT) as f32,
            values: (0..Self::N)
                .map(|i| band_radiance_exact(Self::T0 + i as f64 * Self::DT) as f32)
                .collect(),
        }
    }

    /// Band radiance at `t` kelvin (clamped to the table).
    #[inline]
    pub fn radiance(&self, t: f32) -> f32 {
        let x = ((t - self.t0) * self.inv_dt).clamp(0.0, (Self::N - 2) as f32);
        let i = x as usize;
        let f = x - i as f32;
        self.values[i] + (self.values[i + 1] - self.values[i]) * f
    }
}

/// The in-band sky, the surroundings and the air path at one moment.
#[derive(Clone, Copy, Debug)]
pub struct Sky {
    /// B(T_air).
    pub air: f32,
    /// In-band emissivity of the clear sky at zenith.
    pub eps0: f32,
    /// A cloud layer: (emissivity at zenith, B(T_base)).
    pub cloud: Option<(f32, f32)>,
    /// Fog: its in-band absorption coefficient (m⁻¹) and layer depth (m).
    pub fog: Option<(f32, f32)>,
    /// Extinction of the air path by water vapour, m⁻¹.
    pub vapour_extinction: f32,
    /// Cosine-weighted hemispherical mean sky radiance.
    pub hemi: f32,
}

impl Sky {
    /// The sky of the air state `air` (see [`super::atmosphere`]).
    pub fn new(table: &BandTable, air: &AirState) -> Self {
        let b_air = table.radiance(air.air_k as f32);
        let cloud = air.cloud.map(|c| {
            (
                c.emissivity as f32,
                table.radiance(c.base_temperature(air.air_k) as f32),
            )
        });
        let fog = air
            .fog
            .map(|f| (f.band_extinction() as f32, FOG_DEPTH_M as f32));
        let mut sky = Self {
            air: b_air,
            eps0: air.window_zenith_emissivity() as f32,
            cloud,
            fog,
            vapour_extinction: window_extinction(air.vapour_hpa) as f32,
            hemi: 0.0,
        };
        let n = 200;
        sky.hemi = (0..n)
            .map(|i| {
                let mu = (i as f32 + 0.5) / n as f32;
                sky.radiance(mu) * mu
            })
            .sum::<f32>()
            * 2.0
            / n as f32;
        sky
    }

    /// Sky radiance in a direction with vertical component `dz` (unit vector).
    #[inline]
    pub fn radiance(&self, dz: f32) -> f32 {
        if dz <= 1e-3 {
            return self.air;
        }
        let inv = 1.0 / dz;
        let eps = 1.0 - (1.0 - self.eps0).powf(inv);
        let mut l = eps * self.air;
        if let Some((ec, bc)) = self.cloud {
            let ecs = 1.0 - (1.0 - ec).powf(inv);
            l += (1.0 - eps) * ecs * bc;
        }
        if let Some((beta, depth)) = self.fog {
            let t = (-beta * depth * inv).exp();
            l = (1.0 - t) * self.air + t * l;
        }
        l
    }

    /// Transmittance of the air (vapour and fog) over `dist` metres.
    #[inline]
    pub fn transmittance(&self, dist: f32) -> f32 {
        let beta = self.vapour_extinction + self.fog.map_or(0.0, |f| f.0);
        (-beta * dist).exp()
    }

    /// Diffusely reflected radiance for sky view factor `psi`.
    #[inline]
    pub fn diffuse(&self, psi: f32) -> f32 {
        psi * self.hemi + (1.0 - psi) * self.air
    }

    /// Radiance reflected along the mirror direction `r` (unit) off a surface of normal `n`
    /// and sky view factor `psi`.
    #[inline]
    pub fn mirror(&self, r: [f32; 3], n: [f32; 3], psi: f32) -> f32 {
        let nz = n[2].abs().min(1.0);
        let sin_v = (1.0 - 2.0 * psi).clamp(0.0, 1.0);
        let sin_h = (1.0 - psi).max(0.0).sqrt();
        let sin_obs = sin_v + (sin_h - sin_v) * nz;
        if r[2] > sin_obs {
            self.radiance(r[2])
        } else {
            self.air
        }
    }

    /// Radiance leaving a surface of temperature `t_rad` (already B(T)), emissivity `eps`,
    /// specular share `spec`, seen along `view` (unit, from the camera), normal `n`.
    #[inline]
    pub fn surface(
        &self,
        b_t: f32,
        eps: f32,
        spec: f32,
        psi: f32,
        view: [f32; 3],
        n: [f32; 3],
    ) -> f32 {
        let refl = if spec > 0.0 {
            spec * self.mirror(reflect(view, n), n, psi) + (1.0 - spec) * self.diffuse(psi)
        } else {
            self.diffuse(psi)
        };
        eps * b_t + (1.0 - eps) * refl
    }

    /// Radiance leaving still water of temperature `b_t` (B(T)) with Fresnel reflectance
    /// `r` along the mirror direction, seen along `view` over a surface of normal `n`.
    #[inline]
    pub fn water(&self, b_t: f32, r: f32, psi: f32, view: [f32; 3], n: [f32; 3]) -> f32 {
        (1.0 - r) * b_t + r * self.mirror(reflect(view, n), n, psi)
    }
}

/// The mirror direction of `view` about the normal `n`.
#[inline]
pub fn reflect(view: [f32; 3], n: [f32; 3]) -> [f32; 3] {
    let d = view[0] * n[0] + view[1] * n[1] + view[2] * n[2];
    [
        view[0] - 2.0 * d * n[0],
        view[1] - 2.0 * d * n[1],
        view[2] - 2.0 * d * n[2],
    ]
}

/// The linear radiance-to-counts calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radiometry {
    /// Counts per W m⁻² sr⁻¹.
    pub gain: f64,
    /// Counts at zero radiance.
    pub offset: f64,
}

impl Radiometry {
    /// The calibration for `counts_per_kelvin` at 300 K and `counts_at_20c`.
    pub fn new(counts_per_kelvin: f64, counts_at_20c: f64) -> Self {
        let d = (band_radiance_exact(300.05) - band_radiance_exact(299.95)) / 0.1;
        let gain = counts_per_kelvin / d;
        let offset = counts_at_20c - gain * band_radiance_exact(293.15);
        Self { gain, offset }
    }

    /// Counts for radiance `l`.
    #[inline]
    pub fn counts(&self, l: f64) -> f64 {
        self.offset + self.gain * l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_radiance_is_plausible_and_monotonic() {
        // A 300 K blackbody emits σT⁴/π ≈ 146 W m⁻² sr⁻¹ in all; about 38 % of it lies in
        // 7.5–13.5 µm (spectral radiance ≈ 9–10 W m⁻² sr⁻¹ µm⁻¹ over 6 µm) → about 55.
        let b300 = band_radiance_exact(300.0);
        assert!((50.0..60.0).contains(&b300), "{b300}");
        let total = 5.670_374e-8 * 300f64.powi(4) / std::f64::consts::PI;
        assert!((0.34..0.42).contains(&(b300 / total)), "{}", b300 / total);
        let t = BandTable::new();
        let mut last = 0.0;
        for k in 0..200 {
            let v = t.radiance(200.0 + k as f32);
            assert!(v > last);
            last = v;
        }
        assert!((t.radiance(300.0) as f64 - b300).abs() < 1e-4);
    }

    #[test]
    fn calibration_gives_the_requested_slope() {
        let r = Radiometry::new(40.0, 3000.0);
        let c20 = r.counts(band_radiance_exact(293.15));
        assert!((c20 - 3000.0).abs() < 1e-6);
        let slope = r.counts(band_radiance_exact(300.5)) - r.counts(band_radiance_exact(299.5));
        assert!((slope - 40.0).abs() < 0.1, "{slope}");
        // The clear sky at zenith reads far below the ground.
        let table = BandTable::new();
        let air = AirState {
            air_k: 290.0,
            vapour_hpa: 11.0,
            cloud: None,
            fog: None,
        };
        let sky = Sky::new(&table, &air);
        let zen = r.counts(sky.radiance(1.0) as f64);
        assert!(zen < 2000.0, "{zen}");
        assert!(sky.radiance(0.01) > sky.radiance(0.5));
        // An overcast hides it; fog makes the sky the air.
        let over = Sky::new(
            &table,
            &AirState {
                cloud: Some(super::super::atmosphere::Cloud::overcast(500.0)),
                ..air
            },
        );
        assert!(over.radiance(1.0) > 0.9 * over.air && over.radiance(1.0) <= over.air);
        let fog = Sky::new(
            &table,
            &AirState {
                fog: Some(super::super::atmosphere::Fog {
                    visibility_m: 100.0,
                }),
                ..air
            },
        );
        assert!(fog.radiance(1.0) > 0.9 * fog.air);
        assert!(fog.transmittance(100.0) < 0.3 && sky.transmittance(100.0) > 0.98);
    }
}
