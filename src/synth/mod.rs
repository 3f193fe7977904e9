//! The synthetic thermal world: a procedurally generated town driven at several times of
//! day, rendered through a physical model of surface temperature and a thermal camera, and
//! written in the STheReO layout.
//!
//! No day/night thermal data of the same places ships with this project, so this generator
//! is what makes cross-time comparisons testable. Its effects *arise* from physics rather
//! than being painted: surfaces follow their energy balance through a repeated cloudless
//! day (solar load with moving shadows, sky and air longwave, convection,
//! evapotranspiration, conduction into layered bodies with their thermal inertia); the camera
//! sees band radiance with emissivity and reflections; the sensor adds its own artefacts.
//! Night scenes come out colder, flatter and with some orderings inverted because of that
//! physics, with no per-time-of-day tuning.
//!
//! Pipeline (one private module each; what users need is re-exported here):
//! - `scene`: street grid, route, buildings, kerbs, trees, poles, lamps, signals, hedges;
//! - `valley`: the other scene: a two-lane road through forested hills, fields, farmsteads;
//! - `ground`, `valley_ground`, `facade`, `pattern`: material layout of the ground
//!   (town and valley) and the facades;
//! - `sun`, `weather`: solar position and irradiance; air temperature, sky, wind;
//! - `materials`: absorptance, emissivity, layered bodies, latent heat;
//! - `thermal`: periodic solution of the surface energy balance per material;
//! - `raycast`, `atlas`: shadows and sky view factors per texel; temperature snapshots;
//! - `traversal`: the driven path, lateral offsets, speed profiles, cars and pedestrians;
//! - `radiance`, `render`: band radiance, sky, reflections; per-column visibility;
//! - `sensor`: blur, vignetting, the camera's static pattern, core temperature drift and
//!   the residual non-uniformity it leaves between flat-field corrections, temporal noise, 14
//!   bits (calibrated on the real camera);
//! - `sthereo_writer`: the STheReO folder layout;
//! - `contact_sheet`: the same places at each time of day, side by side.
//!
//! ```no_run
//! use thermal_vpr::synth::{write_sthereo, TimeOfDay, World, WorldParams};
//! let world = World::generate(&WorldParams::demo(7))?;
//! write_sthereo(&world, "out".as_ref(), &TimeOfDay::standard(), "synth", &thermal_vpr::NoProgress)?;
//! # Ok::<(), thermal_vpr::Error>(())
//! ```
//!
//! What is modelled and what is not is listed in `src/synth/README.md`.

pub(crate) mod atlas;
pub(crate) mod atmosphere;
pub(crate) mod climate;
pub(crate) mod conditions;
pub(crate) mod contact_sheet;
pub(crate) mod facade;
mod floor;
pub(crate) mod foliage;
pub(crate) mod fresnel;
pub(crate) mod ground;
pub(crate) mod materials;
pub(crate) mod moisture;
pub(crate) mod params;
pub(crate) mod pattern;
pub(crate) mod radiance;
pub(crate) mod raycast;
pub(crate) mod render;
pub(crate) mod rng;
pub(crate) mod scene;
pub(crate) mod sensor;
pub(crate) mod sthereo_writer;
pub(crate) mod sun;
pub(crate) mod surface_water;
pub(crate) mod thermal;
pub(crate) mod traversal;
pub(crate) mod valley;
pub(crate) mod valley_ground;
pub(crate) mod weather;
pub(crate) mod world;

/// The revision of the world model: raised whenever the same parameters render different
/// frames (new physics), so that caches keyed by the parameters are not reused across it.
pub const MODEL_REVISION: u32 = 2;

pub use climate::{Climate, ClimateName};
pub use conditions::{parse_drives, Drive, SkyState, SurfaceState};
pub use contact_sheet::{contact_sheet, reference_frames, SheetParams};
pub use materials::Family;
pub use moisture::saturation_vapour_pressure;
pub use params::{CameraParams, SceneKind, TimeOfDay, WorldParams};
pub use render::{render_radiance, sky_fraction, TraversalScene};
pub use scene::Surface;
pub use sensor::{Sensor, SensorParams};
pub use sthereo_writer::{sequence_dir, write_sthereo, SequenceSummary, WriteSummary};
pub use sun::{sun_at, Site, SunState};
pub use traversal::{FramePose, Traversal};
pub use weather::Weather;
pub use world::{ThermalState, World};
