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
//! Pipeline (one module each):
//! - [`scene`]: street grid, route, buildings, kerbs, trees, poles, lamps, signals, hedges;
//! - [`valley`]: the other scene: a two-lane road through forested hills, fields, farmsteads;
//! - [`ground`], [`valley_ground`], [`facade`], [`pattern`]: material layout of the ground
//!   (town and valley) and the facades;
//! - [`sun`], [`weather`]: solar position and irradiance; air temperature, sky, wind;
//! - [`materials`]: absorptance, emissivity, layered bodies, latent heat;
//! - [`thermal`]: periodic solution of the surface energy balance per material;
//! - [`raycast`], [`atlas`]: shadows and sky view factors per texel; temperature snapshots;
//! - [`traversal`]: the driven path, lateral offsets, speed profiles, cars and pedestrians;
//! - [`radiance`], [`render`]: band radiance, sky, reflections; per-column visibility;
//! - [`sensor`]: blur, vignetting, the camera's static pattern, core temperature drift and
//!   the residual non-uniformity it leaves between flat-field corrections, temporal noise, 14
//!   bits (calibrated on the real camera);
//! - [`sthereo_writer`]: the STheReO folder layout;
//! - [`contact_sheet`]: the same places at each time of day, side by side.
//!
//! ```no_run
//! use thermal_vpr::synth::{write_sthereo, TimeOfDay, World, WorldParams};
//! let world = World::generate(&WorldParams::demo(7))?;
//! write_sthereo(&world, "out".as_ref(), &TimeOfDay::standard(), "synth", &|_| {})?;
//! # Ok::<(), thermal_vpr::Error>(())
//! ```
//!
//! What is modelled and what is not is listed in `src/synth/README.md`.

pub mod atlas;
pub mod atmosphere;
pub mod climate;
pub mod conditions;
pub mod contact_sheet;
pub mod facade;
mod floor;
pub mod foliage;
pub mod fresnel;
pub mod ground;
pub mod materials;
pub mod moisture;
pub mod params;
pub mod pattern;
pub mod radiance;
pub mod raycast;
pub mod render;
pub(crate) mod rng;
pub mod scene;
pub mod sensor;
pub mod sthereo_writer;
pub mod sun;
pub mod surface_water;
pub mod thermal;
pub mod traversal;
pub mod valley;
pub mod valley_ground;
pub mod weather;
pub mod world;

/// The revision of the world model: raised whenever the same parameters render different
/// frames (new physics), so that caches keyed by the parameters are not reused across it.
pub const MODEL_REVISION: u32 = 2;

pub use climate::{Climate, ClimateName};
pub use conditions::{Drive, SkyState, SurfaceState};
pub use params::{CameraParams, SceneKind, TimeOfDay, WorldParams};
pub use sensor::SensorParams;
pub use sthereo_writer::{write_sthereo, Progress, SequenceSummary, WriteSummary};
pub use sun::Site;
pub use traversal::{FramePose, Traversal};
pub use weather::Weather;
pub use world::{ThermalState, World};
