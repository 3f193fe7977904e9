//! The sun: position for a site, a day and a clock time, and clear-sky irradiance.
//!
//! Position: the NOAA general solar position formulas (NOAA Global Monitoring Division,
//! "General Solar Position Calculations", after Spencer 1971): with the fractional year
//! γ = 2π/365·(doy − 1 + (hour − 12)/24),
//! - equation of time (min) = 229.18·(0.000075 + 0.001868 cos γ − 0.032077 sin γ
//!   − 0.014615 cos 2γ − 0.040849 sin 2γ),
//! - declination δ = 0.006918 − 0.399912 cos γ + 0.070257 sin γ − 0.006758 cos 2γ
//!   + 0.000907 sin 2γ − 0.002697 cos 3γ + 0.00148 sin 3γ,
//! - true solar time (min) = clock·60 + EoT + 4·longitude − 60·utc_offset, hour angle
//!   H = tst/4 − 180°.
//!
//! The unit vector towards the sun in east-north-up coordinates follows from spherical
//! trigonometry: (−cos δ sin H, sin δ cos φ − cos δ cos H sin φ, sin δ sin φ + cos δ cos H cos φ).
//!
//! Irradiance (cloudless sky): extraterrestrial I₀ = 1361·(1 + 0.033 cos(2π·doy/365)) W/m²;
//! relative air mass from the Kasten & Young (1989) formula
//! AM = 1/(sin α + 0.50572·(α° + 6.07995)^−1.6364); direct normal irradiance from Meinel &
//! Meinel (1976), DNI = I₀·0.7^(AM^0.678); diffuse horizontal irradiance as a fixed share of the
//! light removed from the beam, DHI = 0.3·(I₀ − DNI)·sin α (about 100 W/m² at a 45° sun, in the
//! range of clear-sky measurements). All irradiance is zero with the sun below the horizon.

use std::f64::consts::PI;

/// Where the world is, and the calendar year of its time stamps (the date comes from the
/// climate: [`super::climate::Climate::day0_of_year`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Site {
    /// Latitude in degrees north (default 36.37°, KAIST, Daejeon: the STheReO campus).
    pub latitude_deg: f64,
    /// Longitude in degrees east (default 127.36°).
    pub longitude_deg: f64,
    /// Local clock offset from UTC in hours (default +9, Korea Standard Time).
    pub utc_offset_h: f64,
    /// Calendar year, for the file time stamps (default 2021).
    pub year: i32,
}

impl Default for Site {
    fn default() -> Self {
        Self {
            latitude_deg: 36.37,
            longitude_deg: 127.36,
            utc_offset_h: 9.0,
            year: 2021,
        }
    }
}

/// The sun at one moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunState {
    /// Unit vector towards the sun (east, north, up).
    pub direction: [f64; 3],
    /// Elevation above the horizon in degrees (negative at night).
    pub elevation_deg: f64,
    /// Azimuth in degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Direct normal irradiance, W/m².
    pub dni: f64,
    /// Diffuse horizontal irradiance, W/m².
    pub dhi: f64,
}

impl SunState {
    /// Global horizontal irradiance DNI·sin α + DHI, W/m².
    pub fn ghi(&self) -> f64 {
        self.dni * self.direction[2].max(0.0) + self.dhi
    }

    /// Whether the sun is above the horizon.
    pub fn is_up(&self) -> bool {
        self.direction[2] > 0.0
    }
}

/// The sun for `site` on day `day_of_year` (1 = 1 January; 288 = 15 October: sun at noon
/// ≈ 45° high, sunrise ≈ 06:35 and sunset ≈ 17:55 local time) at local clock time `hour`
/// (hours after local midnight; values outside 0..24 wrap within the same day).
pub fn sun_at(site: &Site, day_of_year: u32, hour: f64) -> SunState {
    let hour = hour.rem_euclid(24.0);
    let doy = day_of_year.clamp(1, 366) as f64;
    let g = 2.0 * PI / 365.0 * (doy - 1.0 + (hour - 12.0) / 24.0);
    let eqtime = 229.18
        * (0.000075 + 0.001868 * g.cos()
            - 0.032077 * g.sin()
            - 0.014615 * (2.0 * g).cos()
            - 0.040849 * (2.0 * g).sin());
    let decl = 0.006918 - 0.399912 * g.cos() + 0.070257 * g.sin() - 0.006758 * (2.0 * g).cos()
        + 0.000907 * (2.0 * g).sin()
        - 0.002697 * (3.0 * g).cos()
        + 0.00148 * (3.0 * g).sin();
    let tst = hour * 60.0 + eqtime + 4.0 * site.longitude_deg - 60.0 * site.utc_offset_h;
    let ha = (tst / 4.0 - 180.0).to_radians();
    let lat = site.latitude_deg.to_radians();
    let east = -decl.cos() * ha.sin();
    let north = decl.sin() * lat.cos() - decl.cos() * ha.cos() * lat.sin();
    let up = decl.sin() * lat.sin() + decl.cos() * ha.cos() * lat.cos();
    let norm = (east * east + north * north + up * up).sqrt();
    let direction = [east / norm, north / norm, up / norm];
    let elevation_deg = direction[2].asin().to_degrees();
    let azimuth_deg = direction[0]
        .atan2(direction[1])
        .to_degrees()
        .rem_euclid(360.0);
    let (dni, dhi) = clear_sky(doy, elevation_deg);
    SunState {
        direction,
        elevation_deg,
        azimuth_deg,
        dni,
        dhi,
    }
}

/// Clear-sky (DNI, DHI) in W/m² for a sun `elevation_deg` high on day `doy`.
fn clear_sky(doy: f64, elevation_deg: f64) -> (f64, f64) {
    if elevation_deg <= 0.0 {
        return (0.0, 0.0);
    }
    let i0 = 1361.0 * (1.0 + 0.033 * (2.0 * PI * doy / 365.0).cos());
    let sin_a = elevation_deg.to_radians().sin();
    let am = 1.0 / (sin_a + 0.50572 * (elevation_deg + 6.07995).powf(-1.6364));
    let dni = i0 * 0.7f64.powf(am.powf(0.678));
    let dhi = 0.3 * (i0 - dni) * sin_a;
    (dni, dhi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn autumn_noon_in_daejeon() {
        let site = Site::default();
        // Solar noon ≈ 12:16 KST in mid-October (longitude 127.36°E, EoT ≈ +14 min).
        let noon = (0..=120)
            .map(|m| sun_at(&site, 288, 11.5 + m as f64 / 60.0))
            .max_by(|a, b| a.elevation_deg.total_cmp(&b.elevation_deg))
            .unwrap();
        // 90° − 36.37° − 8.3° (declination on 15 October) ≈ 45.3°.
        assert!((noon.elevation_deg - 45.3).abs() < 0.5, "{noon:?}");
        assert!((noon.azimuth_deg - 180.0).abs() < 3.0, "{noon:?}");
        assert!(noon.dni > 750.0 && noon.dni < 950.0, "{noon:?}");
        assert!(noon.ghi() > 550.0 && noon.ghi() < 800.0, "{noon:?}");
    }

    #[test]
    fn morning_sun_in_the_east_afternoon_in_the_west_night_dark() {
        let site = Site::default();
        let m = sun_at(&site, 288, 9.0);
        let a = sun_at(&site, 288, 15.0);
        let e = sun_at(&site, 288, 20.0);
        assert!(m.direction[0] > 0.3 && m.is_up(), "{m:?}");
        assert!(a.direction[0] < -0.3 && a.is_up(), "{a:?}");
        assert!(!e.is_up() && e.dni == 0.0 && e.dhi == 0.0, "{e:?}");
        // Sunset between 17:30 and 18:15.
        assert!(sun_at(&site, 288, 17.5).is_up());
        assert!(!sun_at(&site, 288, 18.25).is_up());
    }
}
