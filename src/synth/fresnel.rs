//! The reflectance of a still water surface in the camera's band: puddles, which mirror the
//! sky at the grazing angles a car's camera sees the road at.
//!
//! Fresnel's equations for a smooth interface from air into an absorbing medium of complex
//! index m = n + ik (M. Born & E. Wolf, *Principles of Optics*, §14.4): with
//! cos θ_t = √(1 − sin²θ/m²),
//! r_s = (cos θ − m cos θ_t)/(cos θ + m cos θ_t), r_p = (m cos θ − cos θ_t)/(m cos θ + cos θ_t),
//! and the unpolarised reflectance R = (|r_s|² + |r_p|²)/2, averaged over the band with the
//! Planck derivative at 300 K as the weight, using water's index from
//! [`super::atmosphere::WATER_INDEX`] (Hale & Querry 1973). The emissivity of the water is
//! 1 − R (Kirchhoff): about 0.99 at normal incidence, falling steeply towards grazing
//! incidence (K. Masuda, T. Takashima & Y. Takayama, "Emissivity of pure and sea waters for
//! the model sea surface in the infrared window regions", Remote Sensing of Environment 24,
//! 1988).

use num_complex::Complex64;

use super::atmosphere::WATER_INDEX;

/// Unpolarised reflectance of a smooth interface to index `m` at incidence cosine `cos_i`.
pub fn reflectance(m: Complex64, cos_i: f64) -> f64 {
    let c = Complex64::new(cos_i.clamp(0.0, 1.0), 0.0);
    let s2 = Complex64::new(1.0 - cos_i * cos_i, 0.0);
    let ct = (Complex64::new(1.0, 0.0) - s2 / (m * m)).sqrt();
    let rs = (c - m * ct) / (c + m * ct);
    let rp = (m * c - ct) / (m * c + ct);
    0.5 * (rs.norm_sqr() + rp.norm_sqr())
}

/// Band-averaged reflectance of water at incidence cosine `cos_i`.
pub fn water_reflectance(cos_i: f64) -> f64 {
    let weight = |lambda_um: f64| {
        let x = 14_387.77 / (lambda_um * 300.0);
        x.powi(6) * x.exp() / (x.exp() - 1.0).powi(2)
    };
    let (mut num, mut den) = (0.0, 0.0);
    for &(lam, n, k) in &WATER_INDEX {
        let w = weight(lam);
        num += w * reflectance(Complex64::new(n, k), cos_i);
        den += w;
    }
    num / den
}

/// A table of [`water_reflectance`] over the incidence cosine.
#[derive(Clone, Debug)]
pub struct WaterMirror {
    table: Vec<f32>,
}

impl Default for WaterMirror {
    fn default() -> Self {
        Self::new()
    }
}

impl WaterMirror {
    const N: usize = 257;

    /// Builds the table.
    pub fn new() -> Self {
        Self {
            table: (0..Self::N)
                .map(|i| water_reflectance(i as f64 / (Self::N - 1) as f64) as f32)
                .collect(),
        }
    }

    /// The reflectance at incidence cosine `cos_i` (linear interpolation).
    #[inline]
    pub fn reflectance(&self, cos_i: f32) -> f32 {
        let x = cos_i.clamp(0.0, 1.0) * (Self::N - 1) as f32;
        let i = (x as usize).min(Self::N - 2);
        let f = x - i as f32;
        self.table[i] + (self.table[i + 1] - self.table[i]) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_is_nearly_black_at_normal_incidence_and_a_mirror_at_grazing() {
        // Normal incidence: emissivity ≈ 0.99 (Masuda et al. 1988: 0.98–0.99 in 8–13 µm).
        let e0 = 1.0 - water_reflectance(1.0);
        assert!((0.975..0.995).contains(&e0), "{e0}");
        // 60°: still above 0.95; then falling: at 85° (a road 17 m ahead of a camera 1.5 m
        // up) more than a third of the radiance is the mirrored sky.
        let e60 = 1.0 - water_reflectance(60f64.to_radians().cos());
        assert!((0.95..0.985).contains(&e60), "{e60}");
        let r85 = water_reflectance(85f64.to_radians().cos());
        assert!(r85 > 0.33, "{r85}");
        assert!((water_reflectance(0.0) - 1.0).abs() < 1e-9);
        let mut last = 0.0;
        for i in 0..=90 {
            let r = water_reflectance((i as f64).to_radians().cos());
            assert!(r >= last - 1e-12, "{i}°");
            last = r;
        }
        // A lossless glass-like index at normal incidence: ((n − 1)/(n + 1))².
        let r = reflectance(Complex64::new(1.5, 0.0), 1.0);
        assert!((r - 0.04).abs() < 1e-12);
        let t = WaterMirror::new();
        assert!((t.reflectance(0.5) as f64 - water_reflectance(0.5)).abs() < 1e-3);
    }
}
