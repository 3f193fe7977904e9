//! Climates and their days: the normals of a named climate and the weather of each day drawn
//! around them.
//!
//! A climate is a date (its day 0), a textbook diurnal cycle of the air and a humidity:
//! - `october-dry`: the world's original day, KAIST (Daejeon) on 15 October: daily mean
//!   15 °C, ±6 K, relative humidity 65 % at the mean (vapour pressure 11.1 hPa, dew point
//!   8.5 °C), wind 2 m/s, buildings heated to 21 °C;
//! - `sthereo-august`: late August in Daejeon, when STheReO was recorded
//!   (`sthereo-conditions.md` §1): day 0 is 27 August (the date of the Valley evening
//!   sequence), daily mean 25.5 °C, ±4.3 K (normals of late August: about 30 °C by day and
//!   21.5 °C at night), dew point 21 °C (vapour pressure 24.9 hPa, relative humidity 76 % at
//!   the mean), wind 2 m/s, buildings cooled to 26 °C (the Korean public-building guideline
//!   for summer).
//!
//! The air follows T(t) = M(t) + A(t)·cos(2π(h − 15)/24) (maximum at 15:00,
//! `thermal-physics.md`), where the daily mean M and half-range A of each day hold at its
//! noon and are interpolated linearly between consecutive noons, so that the curve runs on
//! from one day into the next without a jump. The vapour pressure of each day is constant
//! and interpolated between noons the same way.
//!
//! Days differ: day n's mean is the climate's plus δM, its half-range plus δA and its dew
//! point plus δT_d, each a normal draw seeded by (world seed, climate, n) with standard
//! deviations of 1.2 K, 0.8 K and 1.0 K in late summer and 2.0 K, 0.8 K and 2.0 K in autumn.
//! These are estimates of the interdiurnal variability of a mid-latitude station (the day-
//! to-day standard deviation of the daily mean is about 1–1.5 K in the summer monsoon and
//! 2–2.5 K in autumn), fixed before any study was run and fitted to nothing. The dew point of
//! a day never exceeds its nightly minimum less 0.5 K: air that cools to its dew point forms
//! dew and fog, whose latent heat stops it cooling further.
//!
//! The day's sky scales its half-range: overcast days have about half the diurnal range of
//! clear ones and thin cirrus about 0.9 of it (A. Dai, K. E. Trenberth & T. R. Karl, "Effects
//! of clouds, soil moisture, precipitation, and water vapor on diurnal temperature range",
//! J. Climate 12, 1999: clouds cut the range by 25–50 %).

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};

use super::moisture::{dew_point, saturation_vapour_pressure, vapour_pressure};
use super::rng::{hash, unit64};
use super::weather::Weather;

/// A named climate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClimateName {
    /// Mid-October in Daejeon, dry and mild (the world's original day).
    OctoberDry,
    /// Late August in Daejeon, humid (STheReO's recording days).
    SthereoAugust,
}

impl ClimateName {
    /// Both climates.
    pub const ALL: [ClimateName; 2] = [ClimateName::OctoberDry, ClimateName::SthereoAugust];

    /// The name on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            ClimateName::OctoberDry => "october-dry",
            ClimateName::SthereoAugust => "sthereo-august",
        }
    }
}

impl fmt::Display for ClimateName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ClimateName {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "october-dry" => Ok(ClimateName::OctoberDry),
            "sthereo-august" => Ok(ClimateName::SthereoAugust),
            _ => Err(Error::param(
                "climate",
                format!("{s:?} is not october-dry or sthereo-august"),
            )),
        }
    }
}

/// Standard deviations of the day-to-day draws.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DayVariability {
    /// Of the daily mean air temperature, K.
    pub air_mean_k: f64,
    /// Of the half-range, K.
    pub amplitude_k: f64,
    /// Of the dew point, K.
    pub dew_point_k: f64,
}

/// A climate: the date of its day 0, its normals and how its days vary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Climate {
    /// Which climate.
    pub name: ClimateName,
    /// Day of the year of day 0 (1 = 1 January); it also fixes the sun's path.
    pub day0_of_year: u32,
    /// The normals (the mean day).
    pub normals: Weather,
    /// Day-to-day variability.
    pub variability: DayVariability,
}

impl Default for Climate {
    fn default() -> Self {
        Climate::named(ClimateName::OctoberDry)
    }
}

/// The weather of one day: what holds at its noon.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DayState {
    /// The day's index (0 = the climate's day 0).
    pub day: i32,
    /// Daily mean air temperature, °C.
    pub air_mean_c: f64,
    /// Half the diurnal range, K (before the sky's factor).
    pub air_amplitude_k: f64,
    /// Vapour pressure, hPa.
    pub vapour_hpa: f64,
}

impl DayState {
    /// The day's dew point, °C.
    pub fn dew_point_c(&self) -> f64 {
        dew_point(self.vapour_hpa)
    }
}

/// A normal draw from two hashed uniforms (Box–Muller).
fn normal(words: &[u64]) -> f64 {
    let h1 = hash(words);
    let h2 = hash(&[h1, 0x6e6f_726d]);
    let u1 = 1.0 - unit64(h1);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * unit64(h2)).cos()
}

impl Climate {
    /// The named climate's parameters (see the module docs).
    pub fn named(name: ClimateName) -> Self {
        match name {
            ClimateName::OctoberDry => Self {
                name,
                day0_of_year: 288,
                normals: Weather::default(),
                variability: DayVariability {
                    air_mean_k: 2.0,
                    amplitude_k: 0.8,
                    dew_point_k: 2.0,
                },
            },
            ClimateName::SthereoAugust => {
                let mean = 25.5;
                Self {
                    name,
                    day0_of_year: 239,
                    normals: Weather {
                        air_mean_c: mean,
                        air_amplitude_k: 4.3,
                        relative_humidity: saturation_vapour_pressure(21.0)
                            / saturation_vapour_pressure(mean),
                        wind_m_s: 2.0,
                        interior_c: 26.0,
                    },
                    variability: DayVariability {
                        air_mean_k: 1.2,
                        amplitude_k: 0.8,
                        dew_point_k: 1.0,
                    },
                }
            }
        }
    }

    /// The weather of day `day` of this climate in the world of seed `seed`.
    pub fn day(&self, seed: u64, day: i32) -> DayState {
        let n = &self.normals;
        let v = &self.variability;
        let key = |what: u64| normal(&[seed, self.name as u64, day as i64 as u64, what]);
        let air_mean_c = n.air_mean_c + v.air_mean_k * key(1);
        let air_amplitude_k = (n.air_amplitude_k + v.amplitude_k * key(2)).max(0.5);
        let dew_normal = dew_point(vapour_pressure(n.air_mean_c, n.relative_humidity));
        let dew = (dew_normal + v.dew_point_k * key(3)).min(air_mean_c - air_amplitude_k - 0.5);
        DayState {
            day,
            air_mean_c,
            air_amplitude_k,
            vapour_hpa: saturation_vapour_pressure(dew),
        }
    }

    /// Checks the ranges (NaN fails).
    #[allow(clippy::nonminimal_bool, clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<()> {
        let v = &self.variability;
        let ok = |x: f64, lo: f64, hi: f64| x >= lo && x <= hi;
        if !(1..=366).contains(&self.day0_of_year) {
            return Err(Error::param("climate", "day0_of_year must be in 1..=366"));
        }
        if !(ok(v.air_mean_k, 0.0, 10.0)
            && ok(v.amplitude_k, 0.0, 10.0)
            && ok(v.dew_point_k, 0.0, 10.0))
        {
            return Err(Error::param("climate", "variabilities must be in 0..=10 K"));
        }
        let w = &self.normals;
        if !(w.relative_humidity > 0.0 && w.relative_humidity <= 1.0)
            || !(w.wind_m_s >= 0.0 && w.wind_m_s < 40.0)
            || !(w.air_mean_c > -40.0 && w.air_mean_c < 50.0)
            || !(w.air_amplitude_k >= 0.0 && w.air_amplitude_k < 25.0)
            || !(w.interior_c > -10.0 && w.interior_c < 40.0)
        {
            return Err(Error::param(
                "climate",
                "a normal is out of its physical range",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn climates_have_their_reference_normals() {
        let oct = Climate::named(ClimateName::OctoberDry);
        assert_eq!(oct.normals, Weather::default());
        let aug = Climate::named(ClimateName::SthereoAugust);
        let e = vapour_pressure(aug.normals.air_mean_c, aug.normals.relative_humidity);
        assert!((dew_point(e) - 21.0).abs() < 1e-9, "{}", dew_point(e));
        assert!((e - 24.9).abs() < 0.1, "{e}");
        assert!((0.75..0.85).contains(&aug.normals.relative_humidity));
        assert_eq!(aug.day0_of_year, 239);
        for c in [oct, aug] {
            c.validate().unwrap();
        }
        assert_eq!(
            "sthereo-august".parse::<ClimateName>().unwrap(),
            ClimateName::SthereoAugust
        );
        assert!("august".parse::<ClimateName>().is_err());
    }

    #[test]
    fn days_differ_deterministically_and_keep_the_dew_point_below_the_night() {
        let aug = Climate::named(ClimateName::SthereoAugust);
        let d1 = aug.day(1, 1);
        assert_eq!(d1, aug.day(1, 1));
        assert_ne!(d1, aug.day(1, 2));
        assert_ne!(d1, aug.day(2, 1));
        let mut means = Vec::new();
        for day in 0..400 {
            let d = aug.day(7, day);
            assert!(d.dew_point_c() <= d.air_mean_c - d.air_amplitude_k - 0.5 + 1e-9);
            means.push(d.air_mean_c);
        }
        let m = means.iter().sum::<f64>() / means.len() as f64;
        let sd = (means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / means.len() as f64).sqrt();
        assert!((m - 25.5).abs() < 0.3, "{m}");
        assert!((sd - 1.2).abs() < 0.2, "{sd}");
    }
}
