//! Water vapour and surface water: saturation vapour pressure, dew point, wet-bulb
//! temperature, and the latent heat flux of a wet or condensing surface.
//!
//! - Saturation vapour pressure over water, the Magnus form with the WMO coefficients
//!   (WMO Guide to Meteorological Instruments and Methods of Observation, WMO-No. 8, 2008,
//!   Annex 4.B): e_s(T) = 6.112·exp(17.62·T/(243.12 + T)) hPa, T in °C (−45…60 °C).
//! - Dew point from the vapour pressure (the same formula inverted):
//!   T_d = 243.12·γ/(17.62 − γ), γ = ln(e/6.112).
//! - Psychrometric constant γ = c_p·P/(ε_w·L_v) = 1005·1013.25/(0.622·2.45·10⁶) ≈ 0.668 hPa/K
//!   at sea-level pressure (J. L. Monteith & M. H. Unsworth, *Principles of Environmental
//!   Physics*, 4th ed., 2013, §13.1).
//! - Wet-bulb temperature T_w: the root of the psychrometric equation
//!   e_s(T_w) − γ·(T_a − T_w) = e_a (Monteith & Unsworth §13.1), by bisection.
//! - Latent heat flux from a wet surface at temperature T_s into air of vapour pressure e_a,
//!   with the heat–mass transfer analogy (Lewis number ≈ 1, so the vapour conductance equals
//!   the heat conductance): λE = (h_c/γ)·(e_s(T_s) − e_a) W/m² (Monteith & Unsworth §13.2,
//!   the "Penman" form before linearisation). Negative λE is condensation: dew forms, and its
//!   latent heat warms the surface, wherever e_s(T_s) < e_a, i.e. wherever the surface is
//!   below the dew point of the air.

/// Latent heat of vaporisation of water near 20 °C, J/kg.
pub const LATENT_HEAT: f64 = 2.45e6;

/// Specific heat of liquid water, J/(kg·K).
pub const WATER_HEAT_CAPACITY: f64 = 4186.0;

/// The psychrometric constant at sea-level pressure, hPa/K (see the module docs).
pub const PSYCHROMETRIC: f64 = 1005.0 * 1013.25 / (0.622 * LATENT_HEAT);

/// Saturation vapour pressure over water at `t_c` °C, hPa (Magnus, WMO 2008).
pub fn saturation_vapour_pressure(t_c: f64) -> f64 {
    6.112 * (17.62 * t_c / (243.12 + t_c)).exp()
}

/// The slope de_s/dT at `t_c` °C, hPa/K.
pub fn saturation_slope(t_c: f64) -> f64 {
    saturation_vapour_pressure(t_c) * 17.62 * 243.12 / (243.12 + t_c).powi(2)
}

/// The dew point (°C) of air with vapour pressure `e_hpa` hPa.
pub fn dew_point(e_hpa: f64) -> f64 {
    let g = (e_hpa.max(1e-6) / 6.112).ln();
    243.12 * g / (17.62 - g)
}

/// The vapour pressure (hPa) of air at `t_c` °C and relative humidity `rh` (0..1).
pub fn vapour_pressure(t_c: f64, rh: f64) -> f64 {
    rh * saturation_vapour_pressure(t_c)
}

/// The wet-bulb temperature (°C) of air at `t_c` °C with vapour pressure `e_hpa` hPa
/// (the psychrometric equation solved by bisection; `e_hpa` above saturation is clamped to it).
pub fn wet_bulb(t_c: f64, e_hpa: f64) -> f64 {
    let e = e_hpa.min(saturation_vapour_pressure(t_c));
    let f = |tw: f64| saturation_vapour_pressure(tw) - PSYCHROMETRIC * (t_c - tw) - e;
    let (mut lo, mut hi) = (t_c - 40.0, t_c);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Latent heat flux λE (W/m², positive = evaporation, cooling the surface) of a wet surface
/// at `t_surface_c` °C under a convective coefficient `h_c` (W/m²K) into air of vapour
/// pressure `e_air_hpa` hPa. Negative values are condensation (see the module docs).
pub fn latent_flux(h_c: f64, t_surface_c: f64, e_air_hpa: f64) -> f64 {
    h_c / PSYCHROMETRIC * (saturation_vapour_pressure(t_surface_c) - e_air_hpa)
}

/// The same in mm (kg/m²) of water per hour (positive = evaporation). Only the tests use it.
#[cfg(test)]
pub fn flux_to_mm_per_hour(latent_w_m2: f64) -> f64 {
    latent_w_m2 / LATENT_HEAT * 3600.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_vapour_pressure_matches_tables() {
        // WMO/Smithsonian tables: 6.11 hPa at 0 °C, 23.39 at 20 °C, 31.69 at 25 °C, 42.46 at
        // 30 °C (over water).
        for (t, e) in [(0.0, 6.112), (20.0, 23.39), (25.0, 31.69), (30.0, 42.46)] {
            let v = saturation_vapour_pressure(t);
            assert!((v - e).abs() / e < 0.005, "{t} °C: {v} hPa, table {e}");
        }
        // The slope by finite differences.
        let d = (saturation_vapour_pressure(20.01) - saturation_vapour_pressure(19.99)) / 0.02;
        assert!((saturation_slope(20.0) - d).abs() < 1e-4);
    }

    #[test]
    fn dew_point_from_relative_humidity_magnus() {
        // Published (Magnus, e.g. the WMO/NOAA calculators): 25 °C at 80 % → 21.3 °C;
        // 15 °C at 65 % → 8.5 °C; 30 °C at 50 % → 18.4 °C.
        for (t, rh, td) in [(25.0, 0.80, 21.3), (15.0, 0.65, 8.5), (30.0, 0.5, 18.4)] {
            let v = dew_point(vapour_pressure(t, rh));
            assert!((v - td).abs() < 0.1, "{t} °C {rh}: {v}, published {td}");
        }
        // Saturated air: the dew point is the air temperature.
        assert!((dew_point(saturation_vapour_pressure(12.0)) - 12.0).abs() < 1e-9);
        // The STheReO late-summer figures: dew point 21 °C ↔ about 24.9 hPa.
        assert!((saturation_vapour_pressure(21.0) - 24.9).abs() < 0.1);
    }

    #[test]
    fn wet_bulb_matches_the_psychrometric_chart() {
        // Psychrometric chart at sea level: 25 °C / 50 % → 18.0 °C; 30 °C / 80 % → 27.2 °C;
        // 20 °C / 100 % → 20 °C.
        for (t, rh, tw) in [(25.0, 0.5, 18.0), (30.0, 0.8, 27.2), (20.0, 1.0, 20.0)] {
            let v = wet_bulb(t, vapour_pressure(t, rh));
            assert!((v - tw).abs() < 0.35, "{t} °C {rh}: {v}, chart {tw}");
        }
        assert!((PSYCHROMETRIC - 0.668).abs() < 0.002);
    }

    #[test]
    fn condensation_flux_has_the_right_sign_and_size() {
        // A grass surface at 15 °C under air with a dew point of 18 °C (3 K below it), with
        // h_c = 10 W/m²K: condensation. Its size: (h/γ)·(e_s(15) − e_s(18)) ≈ −53 W/m², i.e.
        // 0.078 mm/h, at the physical limit of dew rates on clear, calm nights
        // (≈ 0.07–0.08 mm/h, Monteith 1957, "Dew", Q. J. R. Meteorol. Soc. 83; a night's
        // dew rarely exceeds 0.5 mm).
        let e_air = saturation_vapour_pressure(18.0);
        let le = latent_flux(10.0, 15.0, e_air);
        assert!(le < 0.0, "condensation is a negative latent flux: {le}");
        assert!((-60.0..-45.0).contains(&le), "{le} W/m²");
        let mm = -flux_to_mm_per_hour(le);
        assert!((0.06..0.09).contains(&mm), "{mm} mm/h");
        // Above the dew point a wet surface evaporates.
        assert!(latent_flux(10.0, 20.0, e_air) > 0.0);
        assert!(latent_flux(10.0, 18.0, e_air).abs() < 1e-9);
    }
}
