//! The per-traversal rendering state: the snapshot, the sky, the leaves' light and the
//! dynamic objects' temperatures.

use super::CarTemps;
use crate::synth::conditions::SurfaceState;
use crate::synth::foliage::NoiseQuantiles;
use crate::synth::fresnel::WaterMirror;
use crate::synth::materials::{Channel, Exposure, Family, MaterialId};
use crate::synth::moisture::{dew_point, latent_flux, LATENT_HEAT, PSYCHROMETRIC};
use crate::synth::radiance::Sky;
use crate::synth::rng::{hash, unit64};
use crate::synth::scene::Axis;
use crate::synth::surface_water::{capacity, steady_dew};
use crate::synth::thermal::incident_shortwave;
use crate::synth::traversal::{Car, Traversal};
use crate::synth::world::{ThermalState, World};

/// Per-traversal rendering state: the snapshot, the sky, dynamic objects' temperatures.
pub struct TraversalScene {
    pub(super) snap: usize,
    pub(super) sample: usize,
    pub(super) sky: Sky,
    pub(super) parked: Vec<CarTemps>,
    pub(super) moving: Vec<CarTemps>,
    pub(super) clothing: f32,
    pub(super) skin: f32,
    pub(super) hood: f32,
    pub(super) glass_sens: [f32; 2],
    /// Seed of the leaf-scale foliage of this traversal.
    pub(super) leaves: u32,
    /// Branch sway of this traversal, m.
    pub(super) sway: [f64; 3],
    /// Fresnel reflectance of still water.
    pub(super) water_mirror: WaterMirror,
    /// Air temperature, K.
    pub(super) air_k: f64,
    /// Quantiles of value noise, for leaf and sunfleck fractions.
    pub(super) quantiles: NoiseQuantiles,
    /// The sun's direction.
    pub(super) sun_dir: [f64; 3],
    /// g_b·DNI of the leaves: the warming of a leaf facing the beam, K.
    pub(super) leaf_beam: f32,
    /// DNI·cos θ on horizontal ground, W/m².
    pub(super) beam_on_ground: f32,
    /// a(1 − f_L)·g_f of each family's two channels: the sunfleck excess per W/m², K.
    pub(super) fleck_gain: Vec<(f32, f32)>,
}

impl TraversalScene {
    /// Prepares the traversal's dynamic temperatures at snapshot `snap` of `thermal`.
    pub fn new(world: &World, thermal: &ThermalState, snap: usize, trav: &Traversal) -> Self {
        let field = &thermal.field;
        let snapshot = &field.snapshots[snap];
        let sample = snapshot.sample;
        let sun = snapshot.sun;
        let air_k = snapshot.air.air_k;
        let sky = Sky::new(&world.band, &snapshot.air);
        let resp = |m: MaterialId| {
            let i = world
                .atlas
                .channel_index
                .get(&Channel::full(m))
                .expect("material channel");
            &snapshot.responses[i]
        };
        let steady = |m: MaterialId, normal: [f64; 3], lit: f64, psi: f64, extra: f64| -> f32 {
            let s = incident_shortwave(&sun, normal, lit, psi, Exposure::Full);
            resp(m).steady(0, psi as f32, s as f32, extra as f32)
        };
        // Water on a parked car's panel (thin sheets: quasi-steady): dew below the dew point,
        // accumulating since sunset; after rain, the shower's water less what has evaporated.
        let drive = snapshot.drive;
        let dew_c = dew_point(snapshot.air.vapour_hpa);
        let wet = |m: MaterialId, t: f32| -> (f32, f32) {
            let r = resp(m);
            let mm = m.get();
            let h_c = world.params.climate.normals.convection() * mm.convection_factor;
            let cap = capacity(m);
            match drive.surface {
                SurfaceState::Dry => (t, 0.0),
                SurfaceState::Natural => {
                    let (tw, rate) = steady_dew(t as f64, 1.0 / r.dc_gain as f64, h_c, dew_c);
                    let w = (rate * snapshot.hours_since_sunset * 3600.0).min(cap);
                    (tw as f32, w as f32)
                }
                SurfaceState::WetAfterRain { end_hour } => {
                    let le = latent_flux(h_c, t as f64 - 273.15, snapshot.air.vapour_hpa);
                    let since = (drive.time.hour() - end_hour).max(0.0) * 3600.0;
                    let w = (cap - le.max(0.0) / LATENT_HEAT * since).max(0.0);
                    if w > 0.0 {
                        // Evaporative cooling, linearised: T = T_dry − H(0)·λE/(1 + H(0)·h_e·s).
                        let s = crate::synth::moisture::saturation_slope(t as f64 - 273.15);
                        let dc = r.dc_gain as f64;
                        let tw = t as f64 - dc * le / (1.0 + dc * h_c / PSYCHROMETRIC * s);
                        (tw as f32, w as f32)
                    } else {
                        (t, 0.0)
                    }
                }
            }
        };
        let car_temps = |car: &Car, lit: f64| -> CarTemps {
            let f = car.front;
            let (fwd, side) = match car.axis {
                Axis::AlongX => ([f, 0.0, 0.0], [0.0, 1.0, 0.0]),
                Axis::AlongY => ([0.0, f, 0.0], [1.0, 0.0, 0.0]),
            };
            let back = [-fwd[0], -fwd[1], 0.0];
            let up = [0.0, 0.0, 1.0];
            let side_t = 0.5
                * (steady(car.paint, side, lit, 0.45, 0.0)
                    + steady(car.paint, [-side[0], -side[1], 0.0], lit, 0.45, 0.0));
            let glass_side = 0.5
                * (steady(MaterialId::CarGlass, side, lit, 0.45, 0.0)
                    + steady(
                        MaterialId::CarGlass,
                        [-side[0], -side[1], 0.0],
                        lit,
                        0.45,
                        0.0,
                    ));
            let tyre_extra = if car.moving { 120.0 } else { 0.0 };
            let mut t = CarTemps {
                side: side_t,
                front: steady(car.paint, fwd, lit, 0.45, car.engine * 0.5),
                rear: steady(car.paint, back, lit, 0.45, 0.0),
                hood: steady(car.paint, up, lit, 0.85, car.engine),
                trunk: steady(car.paint, up, lit, 0.85, 0.0),
                roof: steady(car.paint, up, lit, 0.9, 0.0),
                glass_side,
                glass_front: steady(
                    MaterialId::CarGlass,
                    [0.5 * fwd[0], 0.5 * fwd[1], 0.87],
                    lit,
                    0.7,
                    0.0,
                ),
                glass_rear: steady(
                    MaterialId::CarGlass,
                    [0.5 * back[0], 0.5 * back[1], 0.87],
                    lit,
                    0.7,
                    0.0,
                ),
                tyre: steady(MaterialId::Tyre, side, lit, 0.3, tyre_extra),
                exhaust: if car.moving {
                    273.15 + 70.0
                } else {
                    air_k as f32
                },
                water_top: 0.0,
                water_side: 0.0,
            };
            if !car.moving {
                let (roof, w_top) = wet(car.paint, t.roof);
                t.roof = roof;
                t.trunk = wet(car.paint, t.trunk).0;
                if car.engine <= 0.0 {
                    t.hood = wet(car.paint, t.hood).0;
                }
                t.glass_front = wet(MaterialId::CarGlass, t.glass_front).0;
                t.glass_rear = wet(MaterialId::CarGlass, t.glass_rear).0;
                let (side, w_side) = wet(car.paint, t.side);
                t.side = side;
                t.glass_side = wet(MaterialId::CarGlass, t.glass_side).0;
                t.water_top = w_top;
                t.water_side = 0.5 * w_side;
            }
            t
        };
        let lit_at = |x: f64, y: f64| -> f64 {
            if !sun.is_up() {
                return 0.0;
            }
            world.accel.transmission(
                &world.town.primitives,
                world.town.texture_seed,
                [x, y, 1.3],
                sun.direction,
                f64::INFINITY,
            ) as f64
        };
        let parked = trav
            .parked
            .iter()
            .map(|c| car_temps(c, lit_at(c.centre[0], c.centre[1])))
            .collect();
        let moving = trav
            .moving
            .iter()
            .map(|m| {
                let (p, _) = world.path.at(0.5 * (m.span.0 + m.span.1));
                car_temps(&m.car, lit_at(p[0], p[1]))
            })
            .collect();
        let person_s = |lit: f64| {
            if !sun.is_up() {
                return 0.0;
            }
            sun.dni * lit * sun.direction[2].max(0.0).sqrt() / std::f64::consts::PI
                + sun.dhi * 0.5
                + 0.1 * sun.ghi()
        };
        let clothing = resp(MaterialId::Clothing).steady(0, 0.5, person_s(0.6) as f32, 0.0);
        let skin = resp(MaterialId::Skin).steady(0, 0.5, person_s(0.6) as f32, 0.0);
        let hood = steady(MaterialId::HoodPaint, [0.0, 0.0, 1.0], 1.0, 0.9, 0.0);
        let sens = |m: MaterialId| {
            let i = world
                .atlas
                .channel_index
                .get(&Channel::full(m))
                .expect("material channel");
            field.kernels[i].back_sensitivity
        };
        let leaf = resp(MaterialId::Leaf);
        let kernel_of = |c: Channel| {
            let i = world.atlas.channel_index.get(&c).expect("family channel");
            &field.kernels[i]
        };
        let fleck_gain = Family::ALL
            .iter()
            .map(|f| {
                let (a, b) = f.channels();
                let g = |c: Channel| {
                    let k = kernel_of(c);
                    k.solar_gain * k.fast_gain
                };
                (g(a), g(b))
            })
            .collect();
        Self {
            air_k,
            quantiles: NoiseQuantiles::new(),
            sun_dir: sun.direction,
            leaf_beam: if sun.is_up() {
                leaf.solar_gain * leaf.dc_gain * sun.dni as f32
            } else {
                0.0
            },
            beam_on_ground: if sun.is_up() {
                (sun.dni * sun.direction[2]) as f32
            } else {
                0.0
            },
            fleck_gain,
            snap,
            sample,
            sky,
            parked,
            moving,
            clothing,
            skin,
            hood,
            glass_sens: [sens(MaterialId::GlassSingle), sens(MaterialId::GlassDouble)],
            water_mirror: WaterMirror::new(),
            leaves: (hash(&[trav.seed, 0x1ea7]) >> 32) as u32,
            sway: {
                let h = |k: u64| (unit64(hash(&[trav.seed, 0x5a7, k])) - 0.5) * 0.4;
                [h(0), h(1), 0.5 * h(2)]
            },
        }
    }

    /// The day-grid sample of this traversal's snapshot.
    pub fn sample(&self) -> usize {
        self.sample
    }

    /// The air temperature at the drive's time, K.
    pub fn air_k(&self) -> f64 {
        self.air_k
    }
}
