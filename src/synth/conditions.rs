//! A drive's conditions: the day it is on, its clock time, the day's sky and the state of the
//! surfaces; and the weather history that the thermal model integrates for it.
//!
//! # The sky of a day
//! - `clear`: a cloudless day and night.
//! - `cirrus`: thin cirrus all day ([`Cloud::cirrus`]): the beam is attenuated by
//!   e^(−0.3/sin α) (visible optical depth 0.3) and 80 % of what it loses reaches the ground as
//!   diffuse light (ice crystals scatter mostly forward; thin cirrus reflects 10–20 %).
//! - `overcast[:BASE_M]`: a low water cloud all day, base 500 m by default
//!   ([`Cloud::overcast`]): no beam, and global irradiance a quarter of the clear sky's, all of
//!   it diffuse (F. Kasten & G. Czeplak, "Solar and terrestrial radiation dependent on the
//!   amount and type of cloud", Solar Energy 24, 1980: G/G_clear = 1 − 0.75·(N/8)^3.4).
//! - `fog[:VIS_M]`: a clear day with radiation fog from 21:00 of the day before until 08:00
//!   and again from 21:00 ([`Fog`], visibility 200 m by default), the air saturated inside it;
//!   sunlight through it loses e^(−β_vis·H/sin α) of its beam, 80 % of which is scattered down
//!   as diffuse light.
//!
//! # The surfaces
//! - `natural`: water as the energy balance leaves it (dew where a surface falls below the
//!   dew point, see [`super::surface_water`]);
//! - `dry`: no condensation, a counterfactual for comparison;
//! - `wet:HH:MM`: a shower of 4 mm/h for the two hours before HH:MM on the drive's day, under
//!   an overcast base at 500 m and in saturated air; clear afterwards. Rain wets what it falls
//!   on and the surfaces dry by evaporation ([`super::surface_water`]).
//!
//! # The history
//! The thermal model integrates the [`HISTORY_DAYS`] days ending with the drive's day; the
//! days before the drive's are clear, dry days of the same climate, each with its own air
//! and humidity, and before the first of them the first day repeats (its periodic state).
//! The sun follows the path of the climate's day 0 on every day (its declination changes by
//! at most 0.4° a day, so a history's shadows move by less than 1.2°).

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};

use super::atmosphere::{AirState, Cloud, Fog};
use super::climate::{Climate, DayState};
use super::moisture::saturation_vapour_pressure;
use super::params::TimeOfDay;
use super::sun::SunState;
use super::thermal::{sample_hour, SAMPLES_PER_DAY};
use super::weather::KELVIN;

/// Days of weather the thermal model integrates for a drive (the drive's and those before).
pub const HISTORY_DAYS: usize = 4;

/// Onset and end of a fog night, local hours.
pub const FOG_HOURS: (f64, f64) = (21.0, 8.0);

/// A shower: duration (h), rate (mm/h) and the base of its cloud (m).
pub const RAIN: (f64, f64, f64) = (2.0, 4.0, 500.0);

/// The default overcast base (m) and fog visibility (m).
pub const DEFAULTS: (f64, f64) = (500.0, 200.0);

/// The sky of a drive's day.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SkyState {
    /// Cloudless.
    Clear,
    /// Thin cirrus.
    Cirrus,
    /// A low overcast.
    Overcast {
        /// Cloud base height, m.
        base_m: f64,
    },
    /// Radiation fog at night under a clear sky.
    Fog {
        /// Visibility in the fog, m.
        visibility_m: f64,
    },
}

/// The state of the surfaces on a drive.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SurfaceState {
    /// Dew as the energy balance leaves it.
    Natural,
    /// No condensation (counterfactual).
    Dry,
    /// Wet after a shower that ended at `end_hour` on the drive's day.
    WetAfterRain {
        /// Local hour the rain ended.
        end_hour: f64,
    },
}

/// One drive of the route: a day, a clock time and the conditions of that day.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// The day (0 = the climate's day 0; may be negative).
    pub day: i32,
    /// The clock time.
    pub time: TimeOfDay,
    /// The day's sky.
    pub sky: SkyState,
    /// The surfaces.
    pub surface: SurfaceState,
}

impl From<TimeOfDay> for Drive {
    fn from(time: TimeOfDay) -> Self {
        Drive::new(0, time)
    }
}

fn hhmm(h: f64) -> String {
    let m = (h * 60.0).round() as i64;
    format!("{:02}{:02}", m / 60, m % 60)
}

impl Drive {
    /// A clear, natural drive on `day` at `time`.
    pub fn new(day: i32, time: TimeOfDay) -> Self {
        Self {
            day,
            time,
            sky: SkyState::Clear,
            surface: SurfaceState::Natural,
        }
    }

    /// The same drive with `sky`.
    pub fn with_sky(mut self, sky: SkyState) -> Self {
        self.sky = sky;
        self
    }

    /// The same drive with `surface`.
    pub fn with_surface(mut self, surface: SurfaceState) -> Self {
        self.surface = surface;
        self
    }

    /// The sequence-name suffix: the time's name (`morning`, `t2315`), then `_d<day>` unless
    /// the day is 0, then the sky unless clear, then the surfaces unless natural
    /// (`t2315_d2_overcast`, `t2300_d3_fog`, `t2300_d3_wet2100`).
    pub fn name(&self) -> String {
        let mut s = self.time.name();
        if self.day != 0 {
            s.push_str(&format!("_d{}", self.day));
        }
        match self.sky {
            SkyState::Clear => {}
            SkyState::Cirrus => s.push_str("_cirrus"),
            SkyState::Overcast { base_m } => {
                s.push_str("_overcast");
                if base_m != DEFAULTS.0 {
                    s.push_str(&format!("{}", base_m.round() as i64));
                }
            }
            SkyState::Fog { visibility_m } => {
                s.push_str("_fog");
                if visibility_m != DEFAULTS.1 {
                    s.push_str(&format!("{}", visibility_m.round() as i64));
                }
            }
        }
        match self.surface {
            SurfaceState::Natural => {}
            SurfaceState::Dry => s.push_str("_dry"),
            SurfaceState::WetAfterRain { end_hour } => {
                s.push_str("_wet");
                s.push_str(&hhmm(end_hour));
            }
        }
        s
    }

    /// Checks the conditions against the drive (NaN fails).
    #[allow(clippy::nonminimal_bool, clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<()> {
        if !(-10_000..=10_000).contains(&self.day) {
            return Err(Error::param(
                "days",
                format!("day {} is not in ±10000", self.day),
            ));
        }
        match self.sky {
            SkyState::Overcast { base_m } if !(50.0..=3000.0).contains(&base_m) => {
                return Err(Error::param(
                    "sky",
                    format!("overcast base {base_m} m is not in 50..=3000 (a low cloud)"),
                ))
            }
            SkyState::Fog { visibility_m } if !(20.0..1000.0).contains(&visibility_m) => {
                return Err(Error::param(
                    "sky",
                    format!("fog visibility {visibility_m} m is not in 20..1000"),
                ))
            }
            _ => {}
        }
        if let SurfaceState::WetAfterRain { end_hour } = self.surface {
            if !(end_hour >= 0.0 && end_hour <= self.time.hour()) {
                return Err(Error::param(
                    "surface",
                    format!(
                        "the rain must end on the drive's day before the drive ({} ends at {}, the drive is at {})",
                        self.name(),
                        hhmm(end_hour),
                        hhmm(self.time.hour())
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The drives described by comma-separated lists of times (`morning`, `HH:MM`, …), days,
/// skies and surfaces: each list other than the times has either one entry (for every drive)
/// or one per time; empty lists take the defaults (day 0, clear, natural).
pub fn parse_drives(times: &str, days: &str, skies: &str, surfaces: &str) -> Result<Vec<Drive>> {
    let times = TimeOfDay::parse_list(times)?;
    fn spread<T: Copy>(
        what: &'static str,
        list: &str,
        n: usize,
        default: T,
        parse: impl Fn(&str) -> Result<T>,
    ) -> Result<Vec<T>> {
        let items: Vec<&str> = list
            .split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .collect();
        match items.len() {
            0 => Ok(vec![default; n]),
            1 => Ok(vec![parse(items[0])?; n]),
            k if k == n => items.iter().map(|t| parse(t)).collect(),
            k => Err(Error::param(
                what,
                format!("{k} values for {n} times: give one value, or one per time"),
            )),
        }
    }
    let n = times.len();
    let days = spread("days", days, n, 0i32, |t| {
        t.parse::<i32>()
            .map_err(|_| Error::param("days", format!("{t:?} is not a whole number of days")))
    })?;
    let skies = spread("sky", skies, n, SkyState::Clear, SkyState::from_str)?;
    let surfaces = spread(
        "surface",
        surfaces,
        n,
        SurfaceState::Natural,
        SurfaceState::from_str,
    )?;
    let drives: Vec<Drive> = (0..n)
        .map(|i| Drive {
            day: days[i],
            time: times[i],
            sky: skies[i],
            surface: surfaces[i],
        })
        .collect();
    for d in &drives {
        d.validate()?;
    }
    Ok(drives)
}

impl FromStr for SkyState {
    type Err = Error;

    /// `clear`, `cirrus`, `overcast[:BASE_M]`, `fog[:VIS_M]`.
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        let (kind, arg) = match t.split_once(':') {
            Some((k, a)) => (k.to_string(), Some(a.to_string())),
            None => (t.clone(), None),
        };
        let num = |a: Option<String>, default: f64| -> Result<f64> {
            match a {
                None => Ok(default),
                Some(a) => a.parse::<f64>().map_err(|_| {
                    Error::param("sky", format!("{s:?}: {a:?} is not a number of metres"))
                }),
            }
        };
        let v = match (kind.as_str(), &arg) {
            ("clear", None) => SkyState::Clear,
            ("cirrus", None) => SkyState::Cirrus,
            ("overcast", _) => SkyState::Overcast {
                base_m: num(arg, DEFAULTS.0)?,
            },
            ("fog", _) => SkyState::Fog {
                visibility_m: num(arg, DEFAULTS.1)?,
            },
            _ => {
                return Err(Error::param(
                    "sky",
                    format!("{s:?} is not clear, cirrus, overcast[:BASE_M] or fog[:VIS_M]"),
                ))
            }
        };
        Ok(v)
    }
}

impl FromStr for SurfaceState {
    type Err = Error;

    /// `natural`, `dry` or `wet:HH:MM`.
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "natural" => return Ok(SurfaceState::Natural),
            "dry" => return Ok(SurfaceState::Dry),
            _ => {}
        }
        if let Some(rest) = t.strip_prefix("wet:") {
            let end = TimeOfDay::from_str(rest)
                .map_err(|_| Error::param("surface", format!("{s:?}: {rest:?} is not HH:MM")))?;
            return Ok(SurfaceState::WetAfterRain {
                end_hour: end.hour(),
            });
        }
        Err(Error::param(
            "surface",
            format!("{s:?} is not natural, dry or wet:HH:MM (the hour the rain ended)"),
        ))
    }
}

impl fmt::Display for Drive {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// The weather of a drive's history on the thermal time grid: [`HISTORY_DAYS`] days of
/// [`SAMPLES_PER_DAY`] samples, the drive's day last.
#[derive(Clone, Debug)]
pub struct History {
    /// The drive.
    pub drive: Drive,
    /// Each day's state (the first day first).
    pub days: Vec<DayState>,
    /// Air temperature, K.
    pub air_k: Vec<f64>,
    /// Vapour pressure, hPa.
    pub vapour_hpa: Vec<f64>,
    /// Broadband downwelling longwave, W/m².
    pub sky_lw: Vec<f64>,
    /// Direct normal irradiance, W/m².
    pub dni: Vec<f64>,
    /// Diffuse horizontal irradiance, W/m².
    pub dhi: Vec<f64>,
    /// Rain, mm/h.
    pub rain_mm_h: Vec<f64>,
    /// Cloud layer at each sample.
    pub cloud: Vec<Option<Cloud>>,
    /// Fog at each sample.
    pub fog: Vec<Option<Fog>>,
}

impl History {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.air_k.len()
    }

    /// Whether empty (never).
    pub fn is_empty(&self) -> bool {
        self.air_k.is_empty()
    }

    /// The window index of the drive's sample `n` of its own day.
    pub fn last_day(n: usize) -> usize {
        (HISTORY_DAYS - 1) * SAMPLES_PER_DAY + n
    }

    /// The air at window sample `w`.
    pub fn air_state(&self, w: usize) -> AirState {
        AirState {
            air_k: self.air_k[w],
            vapour_hpa: self.vapour_hpa[w],
            cloud: self.cloud[w],
            fog: self.fog[w],
        }
    }

    /// The sun at window sample `w` with this history's irradiance (direction from `nominal`,
    /// the sun of the day grid at the same clock sample).
    pub fn sun_at(&self, w: usize, nominal: &SunState) -> SunState {
        SunState {
            dni: self.dni[w],
            dhi: self.dhi[w],
            ..*nominal
        }
    }

    /// Samples the history of `drive` in `climate` (world seed `seed`) with the sun path
    /// `sun` (one day of the thermal grid).
    pub fn new(climate: &Climate, seed: u64, drive: &Drive, sun: &[SunState]) -> Self {
        let n = SAMPLES_PER_DAY;
        let first = drive.day - (HISTORY_DAYS as i32 - 1);
        // Day states from the day before the first to the day after the drive's, for the
        // noon-to-noon interpolation.
        let states: Vec<DayState> = (first - 1..=drive.day + 1)
            .map(|d| climate.day(seed, d))
            .collect();
        let sky_of = |d: i32| {
            if d == drive.day {
                drive.sky
            } else {
                SkyState::Clear
            }
        };
        let amp_factor = |d: i32| match sky_of(d) {
            SkyState::Overcast { .. } => 0.5,
            SkyState::Cirrus => 0.9,
            _ => 1.0,
        };
        let total = HISTORY_DAYS * n;
        let mut h = History {
            drive: *drive,
            days: states[1..=HISTORY_DAYS].to_vec(),
            air_k: Vec::with_capacity(total),
            vapour_hpa: Vec::with_capacity(total),
            sky_lw: Vec::with_capacity(total),
            dni: Vec::with_capacity(total),
            dhi: Vec::with_capacity(total),
            rain_mm_h: Vec::with_capacity(total),
            cloud: Vec::with_capacity(total),
            fog: Vec::with_capacity(total),
        };
        let rain = match drive.surface {
            SurfaceState::WetAfterRain { end_hour } => Some((
                (HISTORY_DAYS - 1) as f64 * 24.0 + end_hour - RAIN.0,
                (HISTORY_DAYS - 1) as f64 * 24.0 + end_hour,
            )),
            _ => None,
        };
        for j in 0..HISTORY_DAYS {
            let day = first + j as i32;
            #[allow(clippy::needless_range_loop)] // k indexes the samples of several arrays
            for k in 0..n {
                let hour = sample_hour(k);
                // Noon-to-noon interpolation of the mean, the range and the vapour.
                let (a, b, f) = if hour < 12.0 {
                    (&states[j], &states[j + 1], (hour + 12.0) / 24.0)
                } else {
                    (&states[j + 1], &states[j + 2], (hour - 12.0) / 24.0)
                };
                let (da, db) = (a.day, b.day);
                let lerp = |x: f64, y: f64| x + (y - x) * f;
                let mean = lerp(a.air_mean_c, b.air_mean_c);
                let amp = lerp(
                    a.air_amplitude_k * amp_factor(da),
                    b.air_amplitude_k * amp_factor(db),
                );
                let air_c = mean + amp * (std::f64::consts::TAU * (hour - 15.0) / 24.0).cos();
                let mut vapour = lerp(a.vapour_hpa, b.vapour_hpa);
                let t_abs = j as f64 * 24.0 + hour;
                let raining = rain.is_some_and(|(r0, r1)| t_abs > r0 && t_abs <= r1 + 1e-9);
                let mut cloud = match sky_of(day) {
                    SkyState::Overcast { base_m } => Some(Cloud::overcast(base_m)),
                    SkyState::Cirrus => Some(Cloud::cirrus()),
                    _ => None,
                };
                let fog = match sky_of(day) {
                    SkyState::Fog { visibility_m }
                        if !(FOG_HOURS.1..FOG_HOURS.0).contains(&hour) =>
                    {
                        Some(Fog { visibility_m })
                    }
                    _ => None,
                };
                if raining {
                    cloud = Some(Cloud::overcast(RAIN.2));
                }
                if raining || fog.is_some() {
                    vapour = saturation_vapour_pressure(air_c);
                }
                let air = AirState {
                    air_k: air_c + KELVIN,
                    vapour_hpa: vapour,
                    cloud,
                    fog,
                };
                let s = &sun[k];
                let (mut dni, mut dhi) = (s.dni, s.dhi);
                if s.is_up() {
                    let sin_a = s.direction[2];
                    if raining || matches!(sky_of(day), SkyState::Overcast { .. }) {
                        dhi = 0.25 * s.ghi();
                        dni = 0.0;
                    } else {
                        let tau = match (sky_of(day), fog) {
                            (SkyState::Cirrus, _) => 0.3,
                            (_, Some(f)) => f.visible_extinction() * super::atmosphere::FOG_DEPTH_M,
                            _ => 0.0,
                        };
                        if tau > 0.0 {
                            let beam = dni * (-tau / sin_a.max(0.02)).exp();
                            dhi += 0.8 * (dni - beam) * sin_a;
                            dni = beam;
                        }
                    }
                }
                h.sky_lw.push(air.downwelling_longwave());
                h.air_k.push(air.air_k);
                h.vapour_hpa.push(vapour);
                h.dni.push(dni);
                h.dhi.push(dhi);
                h.rain_mm_h.push(if raining { RAIN.1 } else { 0.0 });
                h.cloud.push(cloud);
                h.fog.push(fog);
            }
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::climate::ClimateName;
    use crate::synth::sun::{sun_at, Site};

    fn sun(doy: u32) -> Vec<SunState> {
        let site = Site::default();
        (0..SAMPLES_PER_DAY)
            .map(|k| sun_at(&site, doy, sample_hour(k)))
            .collect()
    }

    #[test]
    fn drive_lists() {
        let v = parse_drives("08:30,15:00,23:15", "1,2,0", "", "").unwrap();
        assert_eq!(v.len(), 3);
        assert_eq!((v[0].day, v[2].day), (1, 0));
        assert_eq!(v[1].name(), "t1500_d2");
        let v = parse_drives("23:00,23:00", "3", "clear,fog", "natural,wet:21:00").unwrap();
        assert_eq!(v[1].name(), "t2300_d3_fog_wet2100");
        assert!(parse_drives("08:30,15:00", "1,2,3", "", "").is_err());
        assert!(parse_drives("08:30", "x", "", "").is_err());
        assert!(parse_drives("08:30", "", "", "wet:09:00").is_err());
    }

    #[test]
    fn names_and_parsing() {
        let d = Drive::new(3, TimeOfDay::Custom(23.0))
            .with_sky("fog".parse().unwrap())
            .with_surface(SurfaceState::Natural);
        assert_eq!(d.name(), "t2300_d3_fog");
        assert_eq!(Drive::from(TimeOfDay::Morning).name(), "morning");
        let w = Drive::new(3, TimeOfDay::Custom(23.0)).with_surface("wet:21:00".parse().unwrap());
        assert_eq!(w.name(), "t2300_d3_wet2100");
        w.validate().unwrap();
        let late =
            Drive::new(3, TimeOfDay::Custom(20.0)).with_surface("wet:21:00".parse().unwrap());
        assert!(late.validate().is_err());
        assert_eq!(
            "overcast:800".parse::<SkyState>().unwrap(),
            SkyState::Overcast { base_m: 800.0 }
        );
        assert!("overcast:x".parse::<SkyState>().is_err());
        assert!("rain".parse::<SkyState>().is_err());
        assert!("wet".parse::<SurfaceState>().is_err());
        let bad = Drive::new(0, TimeOfDay::Morning).with_sky(SkyState::Fog {
            visibility_m: f64::NAN,
        });
        assert!(bad.validate().is_err());
    }

    #[test]
    fn the_history_runs_continuously_and_the_sky_acts_by_day_and_night() {
        let c = Climate::named(ClimateName::SthereoAugust);
        let s = sun(c.day0_of_year);
        let clear = History::new(&c, 1, &Drive::new(3, TimeOfDay::Custom(23.0)), &s);
        assert_eq!(clear.len(), HISTORY_DAYS * SAMPLES_PER_DAY);
        // No jump at midnight larger than the diurnal slope allows.
        for w in 1..clear.len() {
            assert!((clear.air_k[w] - clear.air_k[w - 1]).abs() < 0.3, "{w}");
        }
        let over = History::new(
            &c,
            1,
            &Drive::new(3, TimeOfDay::Custom(23.0)).with_sky(SkyState::Overcast { base_m: 500.0 }),
            &s,
        );
        let noon = History::last_day(144);
        let night = History::last_day(276);
        // Less sunlight by day, no beam; a warmer sky at night; a smaller range.
        assert!(over.dni[noon] == 0.0 && over.dhi[noon] < 0.5 * clear.dni[noon]);
        assert!(over.sky_lw[night] > clear.sky_lw[night] + 30.0);
        let range = |h: &History| {
            let d = &h.air_k[History::last_day(0)..];
            d.iter().cloned().fold(f64::MIN, f64::max) - d.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert!(range(&over) < 0.8 * range(&clear));
        // The days before the drive's are the same clear days.
        assert_eq!(
            over.air_k[..SAMPLES_PER_DAY],
            clear.air_k[..SAMPLES_PER_DAY]
        );
        // A shower ending at 21:00: rain from 19:00 to 21:00, saturated air, clear after.
        let wet = History::new(
            &c,
            1,
            &Drive::new(3, TimeOfDay::Custom(23.0))
                .with_surface(SurfaceState::WetAfterRain { end_hour: 21.0 }),
            &s,
        );
        let at = |h: f64| History::last_day((h * 12.0) as usize);
        assert_eq!(wet.rain_mm_h[at(20.0)], RAIN.1);
        assert_eq!(wet.rain_mm_h[at(22.0)], 0.0);
        assert!(wet.cloud[at(20.0)].is_some() && wet.cloud[at(22.0)].is_none());
        let e_s = saturation_vapour_pressure(wet.air_k[at(20.0)] - KELVIN);
        assert!((wet.vapour_hpa[at(20.0)] - e_s).abs() < 1e-9);
        // Fog from 21:00.
        let fog = History::new(
            &c,
            1,
            &Drive::new(3, TimeOfDay::Custom(23.0)).with_sky(SkyState::Fog {
                visibility_m: 200.0,
            }),
            &s,
        );
        assert!(fog.fog[at(23.0)].is_some() && fog.fog[at(20.0)].is_none());
        assert!(fog.fog[at(7.0)].is_some() && fog.fog[at(9.0)].is_none());
    }
}
