//! Parameters of a synthetic world: seed, route length, site, climate, camera, sensor,
//! driving; and the times of day of the traversals.

use std::fmt;
use std::str::FromStr;

use crate::dataset::CameraIntrinsics;
use crate::error::{Error, Result};

use super::climate::Climate;
use super::sensor::SensorParams;
use super::sun::Site;

/// The thermal camera: STheReO's left 14-bit thermal camera by default
/// (`sthereo_thermal_14bit_left.yaml`: 640×512, fx 429.433, fy 429.531, cx 311.119,
/// cy 266.128), rendered as an ideal pinhole (the written calibration has zero distortion;
/// [`WorldParams::validate`] rejects skew or distortion).
///
/// Serialised flat: `width`, `height`, `fx`, `fy`, `cx`, `cy` (the [`CameraIntrinsics`]),
/// then `height_m` and `hood`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraParams {
    /// Image size, focal lengths and principal point, pixels.
    #[serde(flatten)]
    pub intrinsics: CameraIntrinsics,
    /// Height of the camera above the road, m (default 1.5).
    pub height_m: f64,
    /// Whether the (engine-warmed) hood of the ego car is in view at the bottom.
    pub hood: bool,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            intrinsics: CameraIntrinsics::pinhole(
                640,
                512,
                429.432_887_145_5,
                429.531_427_501_9,
                311.119_236_344_6,
                266.128_175_754_6,
            ),
            height_m: 1.5,
            hood: true,
        }
    }
}

impl CameraParams {
    /// The same camera at `width × height` (intrinsics scaled, [`CameraIntrinsics::scaled`]),
    /// for tests and previews.
    pub fn scaled(&self, width: u32, height: u32) -> Self {
        Self {
            intrinsics: self.intrinsics.scaled(width, height),
            ..self.clone()
        }
    }
}

/// A time of day for a traversal.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum TimeOfDay {
    /// 09:00 local time: the sun low in the south-east, surfaces still warming up.
    Morning,
    /// 15:00: the sun in the south-west, stored heat at its peak.
    Afternoon,
    /// 20:00: two hours after sunset.
    Evening,
    /// Any local clock hour in [0, 24) (rounded to the 5-minute thermal grid).
    Custom(f64),
}

impl TimeOfDay {
    /// The local clock hour.
    pub fn hour(&self) -> f64 {
        match *self {
            TimeOfDay::Morning => 9.0,
            TimeOfDay::Afternoon => 15.0,
            TimeOfDay::Evening => 20.0,
            TimeOfDay::Custom(h) => h,
        }
    }

    /// The name used in sequence folders: `morning`, `afternoon`, `evening`, or `t1630`.
    pub fn name(&self) -> String {
        match *self {
            TimeOfDay::Morning => "morning".into(),
            TimeOfDay::Afternoon => "afternoon".into(),
            TimeOfDay::Evening => "evening".into(),
            TimeOfDay::Custom(h) => {
                let m = (h * 60.0).round() as i64;
                format!("t{:02}{:02}", m / 60, m % 60)
            }
        }
    }

    /// The three standard times.
    pub fn standard() -> Vec<TimeOfDay> {
        vec![TimeOfDay::Morning, TimeOfDay::Afternoon, TimeOfDay::Evening]
    }

    /// Parses a comma-separated list (`morning,afternoon,evening,16:30,7.5`).
    pub fn parse_list(s: &str) -> Result<Vec<TimeOfDay>> {
        let v: Result<Vec<TimeOfDay>> = s
            .split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(TimeOfDay::from_str)
            .collect();
        let v = v?;
        if v.is_empty() {
            return Err(Error::param("times", "no time of day given"));
        }
        Ok(v)
    }
}

impl fmt::Display for TimeOfDay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl FromStr for TimeOfDay {
    type Err = Error;

    /// `morning`, `afternoon`, `evening`, `HH:MM` or a decimal hour.
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            Error::param(
                "times",
                format!("{s:?} is not morning, afternoon, evening, HH:MM or an hour in [0, 24)"),
            )
        };
        let h = match s.to_ascii_lowercase().as_str() {
            "morning" => return Ok(TimeOfDay::Morning),
            "afternoon" => return Ok(TimeOfDay::Afternoon),
            "evening" => return Ok(TimeOfDay::Evening),
            t => {
                if let Some((a, b)) = t.split_once(':') {
                    let hh: u32 = a.parse().map_err(|_| bad())?;
                    let mm: u32 = b.parse().map_err(|_| bad())?;
                    if mm >= 60 {
                        return Err(bad());
                    }
                    hh as f64 + mm as f64 / 60.0
                } else {
                    t.parse::<f64>().map_err(|_| bad())?
                }
            }
        };
        if !(0.0..24.0).contains(&h) {
            return Err(bad());
        }
        Ok(TimeOfDay::Custom(h))
    }
}

/// Which kind of scene the world is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// A town on a street grid (`scene`).
    #[default]
    Town,
    /// A two-lane road through a forested valley, like STheReO's Valley (`valley`).
    Valley,
}

impl SceneKind {
    /// The name used on the command line and in `world.json`: `town` or `valley`.
    pub fn name(&self) -> &'static str {
        match self {
            SceneKind::Town => "town",
            SceneKind::Valley => "valley",
        }
    }
}

impl fmt::Display for SceneKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SceneKind {
    type Err = Error;

    /// `town` or `valley` (any case).
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "town" => Ok(SceneKind::Town),
            "valley" => Ok(SceneKind::Valley),
            _ => Err(Error::param(
                "scene",
                format!("{s:?} is not town or valley"),
            )),
        }
    }
}

/// Everything that defines a synthetic world. Same parameters → byte-identical output.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldParams {
    /// Seed of every random choice.
    pub seed: u64,
    /// Minimum route length, m (default 1500).
    pub length_m: f64,
    /// Site.
    pub site: Site,
    /// Climate: the date of day 0, the normals of its days and how the days vary.
    #[serde(default)]
    pub climate: Climate,
    /// Camera.
    pub camera: CameraParams,
    /// Sensor.
    pub sensor: SensorParams,
    /// Frame rate, Hz (default 10, STheReO's thermal rate).
    pub frame_rate_hz: f64,
    /// Mean cruise speed, m/s (default 8 ≈ 29 km/h).
    pub speed_m_s: f64,
    /// The kind of scene (default: the town; parameters written before scenes existed read
    /// as the town).
    #[serde(default)]
    pub scene: SceneKind,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            seed: 1,
            length_m: 1500.0,
            site: Site::default(),
            climate: Climate::default(),
            camera: CameraParams::default(),
            sensor: SensorParams::default(),
            frame_rate_hz: 10.0,
            speed_m_s: 8.0,
            scene: SceneKind::Town,
        }
    }
}

impl WorldParams {
    /// The default world with `seed`.
    pub fn with_seed(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }

    /// The "demo" size: a 1 km route, frames about every 2 m (4 Hz at 8 m/s), full resolution.
    pub fn demo(seed: u64) -> Self {
        Self {
            seed,
            length_m: 1000.0,
            frame_rate_hz: 4.0,
            ..Self::default()
        }
    }

    /// Checks the ranges (written as `!(in range)` so that NaN fails every check).
    #[allow(clippy::nonminimal_bool, clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<()> {
        let c = &self.camera.intrinsics;
        if !(self.length_m >= 100.0 && self.length_m <= 50_000.0) {
            return Err(Error::param(
                "length_m",
                format!("{} is not in 100..=50000 m", self.length_m),
            ));
        }
        if c.width < 16 || c.height < 16 || c.width > 8192 || c.height > 8192 {
            return Err(Error::param(
                "camera",
                format!("size {}x{} is not in 16..=8192", c.width, c.height),
            ));
        }
        if !(c.fx > 0.0 && c.fy > 0.0 && c.cx.is_finite() && c.cy.is_finite()) {
            return Err(Error::param("camera", "focal lengths must be positive"));
        }
        if !c.is_ideal_pinhole() {
            return Err(Error::param(
                "camera",
                "skew and distortion must be 0 (the synthetic camera is an ideal pinhole)",
            ));
        }
        if !(self.camera.height_m > 0.2 && self.camera.height_m < 10.0) {
            return Err(Error::param(
                "camera",
                format!("height {} m is not in 0.2..10", self.camera.height_m),
            ));
        }
        if !(self.frame_rate_hz > 0.05 && self.frame_rate_hz <= 100.0) {
            return Err(Error::param(
                "frame_rate_hz",
                format!("{} is not in 0.05..=100", self.frame_rate_hz),
            ));
        }
        if !(self.speed_m_s >= 1.0 && self.speed_m_s <= 30.0) {
            return Err(Error::param(
                "speed_m_s",
                format!("{} is not in 1..=30", self.speed_m_s),
            ));
        }
        self.climate.validate()?;
        let s = &self.site;
        if !(s.latitude_deg.abs() <= 66.0) || !s.longitude_deg.is_finite() {
            return Err(Error::param(
                "site",
                "latitude must be within ±66° and the longitude finite",
            ));
        }
        self.sensor.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_parse_and_name() {
        let v = TimeOfDay::parse_list("morning, Afternoon,evening,16:30,7.25").unwrap();
        assert_eq!(v[0], TimeOfDay::Morning);
        assert_eq!(v[3], TimeOfDay::Custom(16.5));
        assert_eq!(v[3].name(), "t1630");
        assert_eq!(v[4].name(), "t0715");
        assert!(TimeOfDay::parse_list("noon").is_err());
        assert!(TimeOfDay::parse_list("25").is_err());
        assert!(TimeOfDay::parse_list("").is_err());
    }

    #[test]
    fn defaults_validate_and_bad_values_do_not() {
        assert!(WorldParams::default().validate().is_ok());
        assert!(WorldParams::demo(3).validate().is_ok());
        let p = WorldParams {
            length_m: 10.0,
            ..WorldParams::default()
        };
        assert!(p.validate().is_err());
        let p = WorldParams {
            frame_rate_hz: f64::NAN,
            ..WorldParams::default()
        };
        assert!(p.validate().is_err());
    }

    #[test]
    fn scene_kinds_parse_and_old_params_read_as_the_town() {
        assert_eq!("valley".parse::<SceneKind>().unwrap(), SceneKind::Valley);
        assert_eq!(" Town".parse::<SceneKind>().unwrap(), SceneKind::Town);
        assert!("forest".parse::<SceneKind>().is_err());
        let p = WorldParams {
            scene: SceneKind::Valley,
            ..WorldParams::demo(4)
        };
        let mut v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["scene"], "valley");
        let back: WorldParams = serde_json::from_value(v.clone()).unwrap();
        assert_eq!(back, p);
        v.as_object_mut().unwrap().remove("scene");
        let old: WorldParams = serde_json::from_value(v).unwrap();
        assert_eq!(old.scene, SceneKind::Town);
    }

    #[test]
    fn camera_json_is_flat_and_exact_and_distortion_is_rejected() {
        let c = CameraParams::default().scaled(160, 128);
        let text = serde_json::to_string(&c).unwrap();
        assert!(
            text.starts_with(r#"{"width":160,"height":128,"fx":"#)
                && text.ends_with(r#","height_m":1.5,"hood":true}"#),
            "{text}"
        );
        let keys: Vec<String> =
            serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&text)
                .unwrap()
                .keys()
                .cloned()
                .collect();
        assert_eq!(keys.len(), 8, "{keys:?}");
        let back: CameraParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.intrinsics.fx.to_bits(), c.intrinsics.fx.to_bits());
        let mut p = WorldParams::default();
        p.camera.intrinsics.distortion = vec![0.1, 0.0, 0.0, 0.0, 0.0];
        assert!(p.validate().is_err());
        p.camera.intrinsics.distortion = vec![0.0; 5];
        assert!(p.validate().is_ok());
    }
}
