//! The normals of a climate's day: air temperature and its range, humidity, wind, the
//! buildings' indoor air; and the convection they give.
//!
//! - Vapour pressure e_a from the mean relative humidity at the mean temperature
//!   ([`super::moisture::vapour_pressure`], Magnus/WMO 2008).
//! - Convection: h = 5.7 + 3.8·U (McAdams' flat-plate correlation), U the wind speed.
//!
//! The day-by-day weather drawn around these normals is [`super::climate`]'s, and the sky's
//! emission [`super::atmosphere`]'s.

/// The Stefan–Boltzmann constant, W m⁻² K⁻⁴.
pub const SIGMA: f64 = 5.670_374_419e-8;

/// 0 °C in kelvin.
pub const KELVIN: f64 = 273.15;

/// The normals of a climate's day.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weather {
    /// Daily mean air temperature, °C (default 15: mid-October in Daejeon).
    pub air_mean_c: f64,
    /// Half the daily air-temperature range, K (default 6).
    pub air_amplitude_k: f64,
    /// Daily mean relative humidity at the mean temperature, 0..1 (default 0.65).
    pub relative_humidity: f64,
    /// Wind speed near the surfaces, m/s (default 2).
    pub wind_m_s: f64,
    /// Indoor air temperature of the buildings, °C (default 21).
    pub interior_c: f64,
}

impl Default for Weather {
    fn default() -> Self {
        Self {
            air_mean_c: 15.0,
            air_amplitude_k: 6.0,
            relative_humidity: 0.65,
            wind_m_s: 2.0,
            interior_c: 21.0,
        }
    }
}

impl Weather {
    /// The mean vapour pressure in hPa.
    pub fn vapour_pressure_hpa(&self) -> f64 {
        super::moisture::vapour_pressure(self.air_mean_c, self.relative_humidity)
    }

    /// Convective heat-transfer coefficient of a flat surface, W/m²K.
    pub fn convection(&self) -> f64 {
        5.7 + 3.8 * self.wind_m_s.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn october_normals() {
        let w = Weather::default();
        assert!((w.vapour_pressure_hpa() - 11.08).abs() < 0.02);
        assert!((w.convection() - 13.3).abs() < 1e-9);
    }
}
