//! A generated world: the town, the route path, the texel atlas and the ray-casting
//! structure; its thermal state at chosen times; traversals; frames.

use crate::error::{Error, Result};
use crate::frame::ThermalFrame;

use super::atlas::{compute_field, Atlas, ThermalField};
use super::params::{SceneKind, TimeOfDay, WorldParams};
use super::radiance::{BandTable, Radiometry};
use super::raycast::Accel;
use super::render::{render_radiance, TraversalScene};
use super::scene::{generate, Town};
use super::sensor::Sensor;
use super::thermal::{sample_index, DayGrid};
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

/// The world's surface temperatures at a set of times of day.
pub struct ThermalState {
    /// Times, in snapshot order.
    pub times: Vec<TimeOfDay>,
    /// The computed field.
    pub field: ThermalField,
}

impl ThermalState {
    /// The snapshot index of `time` (matched by clock hour), if computed.
    pub fn snapshot_of(&self, time: TimeOfDay) -> Option<usize> {
        let s = sample_index(time.hour());
        self.field.snapshots.iter().position(|sn| sn.sample == s)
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

    /// Computes the periodic thermal state of every surface texel at each of `times`.
    pub fn thermal(&self, times: &[TimeOfDay]) -> Result<ThermalState> {
        if times.is_empty() {
            return Err(Error::param("times", "no time of day given"));
        }
        let day = DayGrid::new(&self.params.site, &self.params.weather);
        let mut samples: Vec<usize> = times.iter().map(|t| sample_index(t.hour())).collect();
        samples.sort_unstable();
        samples.dedup();
        let field = compute_field(&self.town, &self.atlas, &self.accel, &day, &samples);
        Ok(ThermalState {
            times: times.to_vec(),
            field,
        })
    }

    /// Plans traversal number `index` at `time`.
    pub fn traversal(&self, time: TimeOfDay, index: u32) -> Traversal {
        let p = &self.params;
        plan(
            &self.town,
            &self.path,
            p.seed,
            time.hour(),
            index,
            p.frame_rate_hz,
            p.speed_m_s,
            p.camera.height_m,
        )
    }

    /// The sensor of a traversal.
    pub fn sensor(&self, trav: &Traversal) -> Sensor {
        let c = &self.params.camera;
        Sensor::new(
            &self.params.sensor,
            c.width as usize,
            c.height as usize,
            c.cx,
            c.cy,
            trav.seed,
            self.radiometry.gain,
            self.radiometry.offset,
        )
    }

    /// Prepares rendering of `trav` (dynamic objects' temperatures at its time).
    pub fn scene(&self, thermal: &ThermalState, trav: &Traversal) -> Result<TraversalScene> {
        let time = TimeOfDay::Custom(trav.hour);
        let snap = thermal.snapshot_of(time).ok_or_else(|| {
            Error::param(
                "times",
                format!("no thermal snapshot for {:.2} h", trav.hour),
            )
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
        let c = &self.params.camera;
        ThermalFrame::new(c.width, c.height, 16, counts)
    }
}

impl World {
    /// Temperature (K) and sky view factor of `family` (texture value `mix`) on the ground at
    /// (x, y) at `time`; `None` if that family is not simulated there or `time` was not
    /// computed. Points outside the detailed ground tiles read the open, unshadowed ground.
    pub fn ground_temperature(
        &self,
        thermal: &ThermalState,
        time: TimeOfDay,
        x: f64,
        y: f64,
        family: super::materials::Family,
        mix: f32,
    ) -> Option<(f32, f32)> {
        let snap = &thermal.field.snapshots[thermal.snapshot_of(time)?];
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
    /// `family` over every texel of static primitive `prim` at `time`.
    pub fn primitive_mean_temperature(
        &self,
        thermal: &ThermalState,
        time: TimeOfDay,
        prim: usize,
        family: super::materials::Family,
        channel: usize,
    ) -> Option<f32> {
        let snap = &thermal.field.snapshots[thermal.snapshot_of(time)?];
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
