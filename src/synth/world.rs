//! A generated world: the town, the route path, the texel atlas and the ray-casting
//! structure; its thermal state at chosen times; traversals; frames.

use crate::error::{Error, Result};
use crate::frame::ThermalFrame;

use super::atlas::{compute_field, Atlas, Snapshot, ThermalField};
use super::conditions::{Drive, History};
use super::params::{SceneKind, WorldParams};
use super::radiance::{BandTable, Radiometry};
use super::raycast::Accel;
use super::render::{render_radiance, TraversalScene};
use super::scene::{generate, Town};
use super::sensor::{Sensor, SensorSetup};
use super::thermal::DayGrid;
use super::traversal::{plan, Path, Traversal};

/// A synthetic world (geometry and surfaces; see [`World::thermal`] for temperatures).
pub struct World {
    /// The parameters it was generated from.
    pub params: WorldParams,
    /// The town.
    pub town: Town,
    /// The route's centre-line path.
    pub path: Path,
    /// Texel grids of every surface.
    pub atlas: Atlas,
    /// Ray-casting structure over the static primitives.
    pub accel: Accel,
    /// Band-radiance table.
    pub band: BandTable,
    /// Radiance-to-counts calibration.
    pub radiometry: Radiometry,
}

/// The world's surface temperatures and water on a set of drives.
pub struct ThermalState {
    /// Drives, in snapshot order.
    pub drives: Vec<Drive>,
    /// The computed field.
    pub field: ThermalField,
}

impl ThermalState {
    /// The snapshot index of `drive`, if computed.
    pub fn snapshot_of(&self, drive: &Drive) -> Option<usize> {
        self.field
            .snapshots
            .iter()
            .position(|sn| sn.drive == *drive)
    }

    /// The snapshot of `drive`, if computed.
    pub fn snapshot(&self, drive: &Drive) -> Option<&Snapshot> {
        self.snapshot_of(drive).map(|i| &self.field.snapshots[i])
    }
}

impl World {
    /// Generates the world for `params` (no thermal state yet).
    pub fn generate(params: &WorldParams) -> Result<Self> {
        params.validate()?;
        let town = match params.scene {
            SceneKind::Town => generate(params.seed, params.length_m),
            SceneKind::Valley => super::valley::generate(params.seed, params.length_m),
        };
        if town.route_nodes.len() < 2 {
            return Err(Error::param(
                "length_m",
                "could not lay out a route on the street grid",
            ));
        }
        let path = Path::new(&town);
        let atlas = Atlas::build(&town);
        let accel = Accel::new(&town.primitives, 8.0);
        let radiometry =
            Radiometry::new(params.sensor.counts_per_kelvin, params.sensor.counts_at_20c);
        Ok(Self {
            params: params.clone(),
            town,
            path,
            atlas,
            accel,
            band: BandTable::new(),
            radiometry,
        })
    }

    /// The route length along the driven path, m.
    pub fn route_length(&self) -> f64 {
        self.path.length()
    }

    /// The sun's path and the climate of this world.
    pub fn day_grid(&self) -> DayGrid {
        DayGrid::new(&self.params.site, &self.params.climate)
    }

    /// The weather history of `drive` in this world.
    pub fn history(&self, drive: &Drive) -> Result<History> {
        drive.validate()?;
        let grid = self.day_grid();
        Ok(History::new(
            &self.params.climate,
            self.params.seed,
            drive,
            &grid.sun,
        ))
    }

    /// Computes the temperature and water of every surface texel on each of `drives` (each
    /// distinct drive once).
    pub fn thermal<D: Into<Drive> + Copy>(&self, drives: &[D]) -> Result<ThermalState> {
        if drives.is_empty() {
            return Err(Error::param("times", "no drive given"));
        }
        let mut unique: Vec<Drive> = Vec::new();
        for d in drives {
            let d: Drive = (*d).into();
            if !unique.contains(&d) {
                unique.push(d);
            }
        }
        let histories = unique
            .iter()
            .map(|d| self.history(d))
            .collect::<Result<Vec<_>>>()?;
        let day = self.day_grid();
        let field = compute_field(&self.town, &self.atlas, &self.accel, &day, &histories);
        Ok(ThermalState {
            drives: unique,
            field,
        })
    }

    /// Plans traversal number `index` on `drive`.
    pub fn traversal<D: Into<Drive>>(&self, drive: D, index: u32) -> Traversal {
        let drive: Drive = drive.into();
        let p = &self.params;
        plan(
            &self.town,
            &self.path,
            p.seed,
            drive.time.hour(),
            index,
            p.frame_rate_hz,
            p.speed_m_s,
            p.camera.height_m,
        )
    }

    /// The sensor of a traversal: the world's camera (its static pattern seeded by the
    /// world's seed), the traversal's drift and noise, the air temperature of its drive's hour
    /// (from `scene`, [`World::scene`]).
    pub fn sensor(&self, scene: &TraversalScene, trav: &Traversal) -> Sensor {
        let c = &self.params.camera.intrinsics;
        Sensor::new(
            &self.params.sensor,
            &SensorSetup {
                width: c.width as usize,
                height: c.height as usize,
                cx: c.cx,
                cy: c.cy,
                camera_seed: self.params.seed,
                traversal_seed: trav.seed,
                radiometry: self.radiometry,
                air_k: scene.air_k(),
            },
        )
    }

    /// Prepares rendering of `trav` on `drive` (dynamic objects' temperatures at its time).
    pub fn scene<D: Into<Drive>>(
        &self,
        thermal: &ThermalState,
        drive: D,
        trav: &Traversal,
    ) -> Result<TraversalScene> {
        let drive: Drive = drive.into();
        let snap = thermal.snapshot_of(&drive).ok_or_else(|| {
            Error::param("times", format!("no thermal snapshot for drive {drive}"))
        })?;
        Ok(TraversalScene::new(self, thermal, snap, trav))
    }

    /// Renders frame `frame` of `trav` as 14-bit counts.
    pub fn render_frame(
        &self,
        thermal: &ThermalState,
        scene: &TraversalScene,
        sensor: &Sensor,
        trav: &Traversal,
        frame: usize,
    ) -> Result<ThermalFrame> {
        if frame >= trav.frames.len() {
            return Err(Error::param(
                "frame",
                format!(
                    "{frame} is past the traversal's {} frames",
                    trav.frames.len()
                ),
            ));
        }
        let radiance = render_radiance(self, thermal, scene, trav, frame);
        let counts = sensor.expose(&radiance, trav.frames[frame].t, frame as u64);
        let c = &self.params.camera.intrinsics;
        ThermalFrame::new(c.width, c.height, 16, counts)
    }
}

impl World {
    /// Temperature (K) and sky view factor of `family` (texture value `mix`) on the ground at
    /// (x, y) on `drive`; `None` if that family is not simulated there or `drive` was not
    /// computed. Points outside the detailed ground tiles read the open, unshadowed ground.
    pub fn ground_temperature(
        &self,
        thermal: &ThermalState,
        drive: impl Into<Drive>,
        x: f64,
        y: f64,
        family: super::materials::Family,
        mix: f32,
    ) -> Option<(f32, f32)> {
        let snap = thermal.snapshot(&drive.into())?;
        let atlas = &self.atlas;
        let (g, fi, fj) = match atlas.tiles.at(x, y) {
            Some(gi) => match atlas.grids[gi as usize].shape {
                super::atlas::GridShape::Ground { x0, y0, texel } => {
                    (gi, (x - x0) / texel + 0.5, (y - y0) / texel + 0.5)
                }
                _ => (atlas.open_grid, 0.0, 0.0),
            },
            None => (atlas.open_grid, 0.0, 0.0),
        };
        atlas.grids[g as usize].lookup(&snap.temps, &thermal.field.psi, fi, fj, family, mix)
    }

    /// Mean temperature (K) of channel `channel` (0 or 1: the family's two variants) of
    /// `family` over every texel of static primitive `prim` on `drive`.
    pub fn primitive_mean_temperature(
        &self,
        thermal: &ThermalState,
        drive: impl Into<Drive>,
        prim: usize,
        family: super::materials::Family,
        channel: usize,
    ) -> Option<f32> {
        let snap = thermal.snapshot(&drive.into())?;
        let first = *self.atlas.prim_grid.get(prim)? as usize;
        let last = self
            .atlas
            .prim_grid
            .get(prim + 1)
            .map(|&g| g as usize)
            .unwrap_or(self.atlas.open_grid as usize);
        let mut sum = 0.0f64;
        let mut n = 0usize;
        for g in &self.atlas.grids[first..last] {
            let slot = g.slots[family as usize];
            if slot == 255 || channel >= family.channel_count() {
                continue;
            }
            for t in 0..g.len() {
                sum += snap.temps[g.temp0 as usize + t * g.n_ch as usize + slot as usize + channel]
                    as f64;
                n += 1;
            }
        }
        (n > 0).then(|| (sum / n as f64) as f32)
    }
}
