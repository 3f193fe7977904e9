//! Rendering a frame: which surface each pixel sees, and the radiance it sends to the camera.
//!
//! # Visibility
//! The camera has no roll and a level optical axis; its pitch is applied as a vertical shift
//! of the principal point (cy + fy·tan θ, exact to first order for the small pitch of road
//! unevenness). Every pixel column then looks along one vertical plane, so visibility is
//! solved per column ("column casting", as in 2.5-D renderers): the column's horizontal ray
//! is intersected once with the footprint of every object binned into that column, giving
//! [t_in, t_out], and each row's ray z = z_cam + s·t (s the row's slope) is tested against
//! the object's front face at t_in, its top at z = z_top, its bottom, or — for canopies — the
//! exact spheroid, keeping the nearest hit. Rows that hit nothing see the ground plane at
//! t = z_cam/(−s) or the sky. Objects are binned by the columns their footprint spans, from a
//! 300 m view range (big foliage masses, the valley's hillsides, from 3 km), nearest first.
//! Foliage masses (hillsides, the forest's interior, dense shrubs) are opaque spheroids hit
//! exactly, with a ragged fringe.
//!
//! # Shading
//! The hit surface's texel grid gives temperature and sky view factor (bilinear), its pattern
//! gives the family and texture value over the pixel footprint, and the radiance follows
//! [`Sky::surface`]; overlays (paint, glass) blend by coverage; the atmosphere attenuates
//! with distance. Canopies are porous: gaps open where 3-D noise is low, more often near the
//! silhouette, and then the ray goes on. Cars and pedestrians of the traversal take
//! quasi-steady temperatures for the current sun and their own shadowing; moving cars add
//! engine heat under the hood, warm tyres and a hot exhaust. The ego car's hood fills the
//! bottom of the frame when enabled.

use rayon::prelude::*;

use super::atlas::GridShape;
use super::conditions::SurfaceState;
use super::facade::facade_sample;
use super::foliage::{fleck_excess, LeafLight, NoiseQuantiles};
use super::fresnel::WaterMirror;
use super::ground::ground_sample;
use super::materials::{Channel, Exposure, Family, MaterialId};
use super::moisture::{dew_point, latent_flux, LATENT_HEAT, PSYCHROMETRIC};
use super::pattern::{band, disc, Sample};
use super::radiance::Sky;
use super::rng::{fbm2, hash, noise3, unit32, unit64};
use super::scene::{Axis, Shape, Surface};
use super::surface_water::{capacity, steady_dew, wet_emissivity};
use super::thermal::incident_shortwave;
use super::traversal::{Car, FramePose, Traversal};
use super::world::{ThermalState, World};

/// The view range, m.
pub const VIEW_RANGE: f64 = 300.0;
/// The view range of the ray caster's big foliage masses (hillsides), m (their footprint's
/// bounding box within this distance).
pub const HILL_RANGE: f64 = 3000.0;

const SKY: u32 = u32::MAX;
const GROUND: u32 = u32::MAX - 1;
const HOOD: u32 = u32::MAX - 2;
const FAR: u32 = u32::MAX - 3;

/// Temperatures (K) of one car's parts for a traversal.
#[derive(Clone, Copy, Debug, Default)]
struct CarTemps {
    side: f32,
    front: f32,
    rear: f32,
    hood: f32,
    trunk: f32,
    roof: f32,
    glass_side: f32,
    glass_front: f32,
    glass_rear: f32,
    tyre: f32,
    exhaust: f32,
    /// Water on the horizontal panels and glass (kg/m²).
    water_top: f32,
    /// Water on the sides.
    water_side: f32,
}

/// Per-traversal rendering state: the snapshot, the sky, dynamic objects' temperatures.
pub struct TraversalScene {
    snap: usize,
    sample: usize,
    sky: Sky,
    parked: Vec<CarTemps>,
    moving: Vec<CarTemps>,
    clothing: f32,
    skin: f32,
    hood: f32,
    glass_sens: [f32; 2],
    /// Seed of the leaf-scale foliage of this traversal.
    leaves: u32,
    /// Branch sway of this traversal, m.
    sway: [f64; 3],
    /// Fresnel reflectance of still water.
    water_mirror: WaterMirror,
    /// Air temperature, K.
    air_k: f64,
    /// Quantiles of value noise, for leaf and sunfleck fractions.
    quantiles: NoiseQuantiles,
    /// The sun's direction.
    sun_dir: [f64; 3],
    /// g_b·DNI of the leaves: the warming of a leaf facing the beam, K.
    leaf_beam: f32,
    /// DNI·cos θ on horizontal ground, W/m².
    beam_on_ground: f32,
    /// a(1 − f_L)·g_f of each family's two channels: the sunfleck excess per W/m², K.
    fleck_gain: Vec<(f32, f32)>,
}

/// A dynamic object for one frame.
#[derive(Clone, Copy, Debug)]
enum DynKind {
    Body { temps: CarTemps, car: Car },
    Cabin { temps: CarTemps, car: Car },
    Person { top: f64 },
}

#[derive(Clone, Copy, Debug)]
struct DynPrim {
    shape: Shape,
    kind: DynKind,
}

fn car_boxes(car: &Car) -> (Shape, Shape) {
    let [l, w, h] = car.size;
    let zb = 0.62 * h;
    let (hl, hw) = (0.5 * l, 0.5 * w);
    let cab_l = 0.5 * 0.55 * l;
    let cab_off = -0.05 * l * car.front;
    let cab_w = hw - 0.07;
    let c = car.centre;
    match car.axis {
        Axis::AlongX => (
            Shape::Box {
                lo: [c[0] - hl, c[1] - hw, 0.0],
                hi: [c[0] + hl, c[1] + hw, zb],
            },
            Shape::Box {
                lo: [c[0] + cab_off - cab_l, c[1] - cab_w, zb],
                hi: [c[0] + cab_off + cab_l, c[1] + cab_w, h],
            },
        ),
        Axis::AlongY => (
            Shape::Box {
                lo: [c[0] - hw, c[1] - hl, 0.0],
                hi: [c[0] + hw, c[1] + hl, zb],
            },
            Shape::Box {
                lo: [c[0] - cab_w, c[1] + cab_off - cab_l, zb],
                hi: [c[0] + cab_w, c[1] + cab_off + cab_l, h],
            },
        ),
    }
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
                        let s = super::moisture::saturation_slope(t as f64 - 273.15);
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

#[derive(Clone, Copy)]
struct Hit {
    t: f32,
    id: u32,
    face: u8,
}

/// Per-frame view geometry.
struct View {
    cam: [f64; 3],
    fwd: [f64; 2],
    right: [f64; 2],
    fx: f64,
    fy: f64,
    cx: f64,
    cy_eff: f64,
    w: usize,
    h: usize,
    hood: bool,
}

impl View {
    #[inline]
    fn column_dir(&self, u: usize) -> ([f64; 2], f64) {
        let xu = (u as f64 - self.cx) / self.fx;
        let d = [
            self.fwd[0] + xu * self.right[0],
            self.fwd[1] + xu * self.right[1],
        ];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        ([d[0] / l, d[1] / l], 1.0 / l)
    }

    #[inline]
    fn slope(&self, v: usize, inv: f64) -> f64 {
        (self.cy_eff - v as f64) / self.fy * inv
    }

    /// The first hood row of column u (h if no hood).
    fn hood_row(&self, u: usize) -> usize {
        if !self.hood {
            return self.h;
        }
        let x = (u as f64 - 0.5 * self.w as f64) / (0.5 * self.w as f64);
        let top = self.h as f64 * (1.0 - 0.125 * (1.0 - 0.4 * x * x));
        top.round() as usize
    }
}

/// 2-D interval of the column ray with a footprint: (t_in, t_out, entry face for boxes).
#[inline]
fn footprint_interval(shape: &Shape, o: [f64; 2], d: [f64; 2]) -> Option<(f64, f64, u8)> {
    match *shape {
        Shape::Box { lo, hi } => {
            let mut t0 = f64::NEG_INFINITY;
            let mut t1 = f64::INFINITY;
            let mut face = 0u8;
            for k in 0..2 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                } else {
                    let inv = 1.0 / d[k];
                    let (a, b) = ((lo[k] - o[k]) * inv, (hi[k] - o[k]) * inv);
                    let (a, b, f) = if a < b {
                        (a, b, 2 * k as u8)
                    } else {
                        (b, a, 2 * k as u8 + 1)
                    };
                    if a > t0 {
                        t0 = a;
                        face = f;
                    }
                    t1 = t1.min(b);
                }
            }
            (t0 <= t1).then_some((t0, t1, face))
        }
        Shape::Cylinder { r, .. } => circle_interval(shape, o, d, r),
        Shape::Spheroid { a, .. } => circle_interval(shape, o, d, a),
    }
}

#[inline]
fn circle_interval(shape: &Shape, o: [f64; 2], d: [f64; 2], r: f64) -> Option<(f64, f64, u8)> {
    let c = match *shape {
        Shape::Cylinder { c, .. } => c,
        Shape::Spheroid { c, .. } => [c[0], c[1]],
        Shape::Box { .. } => return None,
    };
    let (px, py) = (o[0] - c[0], o[1] - c[1]);
    let b = px * d[0] + py * d[1];
    let cc = px * px + py * py - r * r;
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((-b - s, -b + s, 0))
}

/// Where the ray o + t·d (t = horizontal distance) first meets foliage in a canopy spheroid:
/// leaf density 0.6·n(p/0.9 m) + 0.4·n(p/0.28 m) (3-D value noise) must exceed a threshold
/// that rises towards the spheroid's surface (0.2 + 0.6·r⁶, r the normalised radius), so the
/// outline is ragged and gaps open mostly near the edge. Foliage moves in the wind between
/// drives: the leaf-scale octave is drawn per traversal (`leaves`) and the branch-scale
/// octave is displaced by the traversal's sway `sway` (≈ 0.1–0.2 m). Marches 7 steps over
/// the front 80 % of the chord; returns (t, depth step).
#[inline]
#[allow(clippy::too_many_arguments)]
fn canopy_hit(
    c: [f64; 3],
    a: f64,
    b: f64,
    o: [f64; 3],
    d: [f64; 3],
    seed: u32,
    leaves: u32,
    sway: [f64; 3],
) -> Option<(f64, u8)> {
    let shape = Shape::Spheroid { c, a, b };
    let (a0, a1) = super::raycast::intersect(&shape, o, d)?;
    if a1 <= 0.05 {
        return None;
    }
    let t0 = a0.max(0.05);
    const STEPS: usize = 7;
    for k in 0..STEPS {
        let t = t0 + (a1 - t0) * 0.8 * k as f64 / STEPS as f64;
        let p = [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
        let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
        let r2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        let thr = 0.2 + 0.6 * (r2 * r2 * r2).min(1.0);
        let branch = 0.6
            * noise3(
                seed ^ 0x1eaf,
                ((p[0] + sway[0]) / 0.9) as f32,
                ((p[1] + sway[1]) / 0.9) as f32,
                ((p[2] + sway[2]) / 0.9) as f32,
            );
        // The leaf octave decides only when the branch octave alone does not: the density
        // branch + 0.4·n lies in [branch, branch + 0.4·(1 + 2⁻¹⁶)] (n ≤ 1 up to rounding of the
        // interpolation, and f32 rounding is monotone), so either bound may settle the test
        // with the same outcome as the full sum, and the output is unchanged.
        if branch as f64 > thr {
            return Some((t, k as u8));
        }
        if (branch + 0.4 * (1.0 + 1.0 / 65_536.0)) as f64 <= thr {
            continue;
        }
        let dens = branch
            + 0.4
                * noise3(
                    leaves ^ 0x2eaf,
                    (p[0] / 0.28) as f32,
                    (p[1] / 0.28) as f32,
                    (p[2] / 0.28) as f32,
                );
        if dens as f64 > thr {
            return Some((t, k as u8));
        }
    }
    None
}

/// Whether the ray o + t·d (t horizontal distance), which crosses a foliage spheroid
/// (semi-axes `a`, `b`) over [t0, t1], passes through a gap of its fringe: the
/// crowns along a forested outline. With u the depth of the ray's closest approach below the
/// surface (a − δ, δ the ray's distance from the centre with heights scaled by a/b) and
/// F = clamp(a/4, 0.3 m, 8 m) the fringe's depth, a ray with u < F passes where
/// 0.65·n(p/F) + 0.35·n(p/0.4F) > 0.35 + 0.65·u/F (n 3-D value noise at the chord's midpoint
/// p). The ray caster treats the spheroid as solid.
#[inline]
#[allow(clippy::too_many_arguments)]
fn foliage_fringe_gap(
    a: f64,
    b: f64,
    o: [f64; 2],
    zc: f64,
    d: [f64; 3],
    t0: f64,
    t1: f64,
    seed: u32,
) -> bool {
    let k = a / b;
    let e = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] * k * k).sqrt();
    let half = 0.5 * (t1 - t0) * e;
    let u = a - (a * a - half * half).max(0.0).sqrt();
    let f = (0.25 * a).clamp(0.3, 8.0);
    if u >= f {
        return false;
    }
    let tm = 0.5 * (t0 + t1);
    let p = [o[0] + d[0] * tm, o[1] + d[1] * tm, zc + d[2] * tm];
    let n =
        0.65 * noise3(
            seed ^ 0xf41,
            (p[0] / f) as f32,
            (p[1] / f) as f32,
            (p[2] / f) as f32,
        ) + 0.35
            * noise3(
                seed ^ 0xf42,
                (p[0] / (0.4 * f)) as f32,
                (p[1] / (0.4 * f)) as f32,
                (p[2] / (0.4 * f)) as f32,
            );
    (n as f64) > 0.35 + 0.65 * u / f
}

/// Column range [u0, u1] covered by a 2-D bounding box, if in front of the camera.
fn column_range(view: &View, b: [f64; 4]) -> Option<(usize, usize)> {
    let corners = [[b[0], b[1]], [b[2], b[1]], [b[0], b[3]], [b[2], b[3]]];
    let mut umin = f64::INFINITY;
    let mut umax = f64::NEG_INFINITY;
    let mut any_front = false;
    for c in corners {
        let (rx, ry) = (c[0] - view.cam[0], c[1] - view.cam[1]);
        let f = rx * view.fwd[0] + ry * view.fwd[1];
        let l = rx * view.right[0] + ry * view.right[1];
        if f > 0.05 {
            any_front = true;
            let u = view.cx + view.fx * l / f;
            umin = umin.min(u);
            umax = umax.max(u);
        } else if l >= 0.0 {
            umax = f64::INFINITY;
        } else {
            umin = f64::NEG_INFINITY;
        }
    }
    if !any_front {
        return None;
    }
    // A box around the camera: all columns.
    let inside =
        view.cam[0] >= b[0] && view.cam[0] <= b[2] && view.cam[1] >= b[1] && view.cam[1] <= b[3];
    if inside {
        return Some((0, view.w - 1));
    }
    if umax < 0.0 || umin > (view.w - 1) as f64 {
        return None;
    }
    let u0 = umin.floor().max(0.0) as usize;
    let u1 = (umax.ceil().min((view.w - 1) as f64)) as usize;
    Some((u0, u1))
}

fn dist_to_rect(p: [f64; 3], b: [f64; 4]) -> f64 {
    let dx = (b[0] - p[0]).max(0.0).max(p[0] - b[2]);
    let dy = (b[1] - p[1]).max(0.0).max(p[1] - b[3]);
    (dx * dx + dy * dy).sqrt()
}

/// One frame's view, dynamic objects and per-column candidate bins.
struct FrameSetup {
    view: View,
    dyns: Vec<DynPrim>,
    /// Candidate ids of column u: `bins[offs[u]..offs[u + 1]]`.
    bins: Vec<u32>,
    offs: Vec<usize>,
}

/// Renders the scene radiance (W m⁻² sr⁻¹, row-major) of frame `frame` of `trav`.
pub fn render_radiance(
    world: &World,
    thermal: &ThermalState,
    scene: &TraversalScene,
    trav: &Traversal,
    frame: usize,
) -> Vec<f32> {
    let f = setup(world, scene, trav, frame);
    let (w, h) = (f.view.w, f.view.h);
    let snap = &thermal.field.snapshots[scene.snap];
    let ctx = Ctx {
        world,
        scene,
        temps: &snap.temps,
        water: snap.water.as_deref(),
        sun_fraction: &snap.sun_fraction,
        psi: &thermal.field.psi,
        view: &f.view,
        dyns: &f.dyns,
        n_static: world.town.primitives.len(),
    };
    let columns: Vec<Vec<f32>> = (0..w)
        .into_par_iter()
        .map(|u| ctx.column(u, &f.bins[f.offs[u]..f.offs[u + 1]]))
        .collect();
    let mut out = vec![0.0f32; w * h];
    for (u, col) in columns.iter().enumerate() {
        for (v, &l) in col.iter().enumerate() {
            out[v * w + u] = l;
        }
    }
    out
}

/// The fraction of the pixels of frame `frame` of `trav` that see the sky (rows above the
/// horizon that meet no object; the hood and ground beyond the view range are not sky), by the
/// same visibility pass as [`render_radiance`].
pub fn sky_fraction(world: &World, scene: &TraversalScene, trav: &Traversal, frame: usize) -> f64 {
    let f = setup(world, scene, trav, frame);
    let ctx = Ctx {
        world,
        scene,
        temps: &[],
        water: None,
        sun_fraction: &[],
        psi: &[],
        view: &f.view,
        dyns: &f.dyns,
        n_static: world.town.primitives.len(),
    };
    let sky: usize = (0..f.view.w)
        .into_par_iter()
        .map(|u| {
            let (hits, _) = ctx.visibility(u, &f.bins[f.offs[u]..f.offs[u + 1]]);
            hits.iter().filter(|h| h.id == SKY).count()
        })
        .sum();
    sky as f64 / (f.view.w * f.view.h) as f64
}

fn setup(world: &World, scene: &TraversalScene, trav: &Traversal, frame: usize) -> FrameSetup {
    let pose: &FramePose = &trav.frames[frame];
    let cam = &world.params.camera.intrinsics;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let view = View {
        cam: pose.position,
        fwd: [pose.yaw.cos(), pose.yaw.sin()],
        right: [pose.yaw.sin(), -pose.yaw.cos()],
        fx: cam.fx,
        fy: cam.fy,
        cx: cam.cx,
        cy_eff: cam.cy + cam.fy * pose.pitch.tan(),
        w,
        h,
        hood: world.params.camera.hood,
    };
    // Dynamic objects of this frame.
    let mut dyns: Vec<DynPrim> = Vec::new();
    for (c, t) in trav.parked.iter().zip(&scene.parked) {
        let (b, cab) = car_boxes(c);
        dyns.push(DynPrim {
            shape: b,
            kind: DynKind::Body { temps: *t, car: *c },
        });
        dyns.push(DynPrim {
            shape: cab,
            kind: DynKind::Cabin { temps: *t, car: *c },
        });
    }
    for (m, t) in trav.moving.iter().zip(&scene.moving) {
        if let Some(p) = m.position(&world.path, pose) {
            let mut car = m.car;
            car.centre = p;
            let (b, cab) = car_boxes(&car);
            dyns.push(DynPrim {
                shape: b,
                kind: DynKind::Body { temps: *t, car },
            });
            dyns.push(DynPrim {
                shape: cab,
                kind: DynKind::Cabin { temps: *t, car },
            });
        }
    }
    for p in &trav.pedestrians {
        dyns.push(DynPrim {
            shape: Shape::Cylinder {
                c: p.xy,
                r: 0.22,
                z0: 0.0,
                z1: p.height,
            },
            kind: DynKind::Person { top: p.height },
        });
    }
    // Candidates and column bins.
    let prims = &world.town.primitives;
    let n_static = prims.len();
    let half_fov = ((w as f64 - cam.cx).max(cam.cx) / cam.fx).atan() + 0.05;
    let reach = VIEW_RANGE / half_fov.cos().max(0.2);
    let pts = [
        [view.cam[0], view.cam[1]],
        [
            view.cam[0] + reach * (half_fov.cos() * view.fwd[0] + half_fov.sin() * view.right[0]),
            view.cam[1] + reach * (half_fov.cos() * view.fwd[1] + half_fov.sin() * view.right[1]),
        ],
        [
            view.cam[0] + reach * (half_fov.cos() * view.fwd[0] - half_fov.sin() * view.right[0]),
            view.cam[1] + reach * (half_fov.cos() * view.fwd[1] - half_fov.sin() * view.right[1]),
        ],
    ];
    let rect = [
        pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - 5.0,
        pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) - 5.0,
        pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + 5.0,
        pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max) + 5.0,
    ];
    let mut seen = vec![false; n_static];
    let mut cands: Vec<(u32, usize, usize, f64)> = Vec::new();
    world.accel.for_each_in_rect(rect, |id| {
        let i = id as usize;
        if seen[i] {
            return;
        }
        seen[i] = true;
        let b = prims[i].shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > VIEW_RANGE {
            return;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push((id, u0, u1, dist));
        }
    });
    // The ray caster's big foliage masses (hillsides) are not binned; they are drawn out to
    // HILL_RANGE.
    for &id in world.accel.big() {
        let b = prims[id as usize].shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > HILL_RANGE {
            continue;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push((id, u0, u1, dist));
        }
    }
    for (k, d) in dyns.iter().enumerate() {
        let b = d.shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > VIEW_RANGE {
            continue;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push(((n_static + k) as u32, u0, u1, dist));
        }
    }
    // Near objects first (a stable sort by the distance to their footprint's bounding box):
    // the nearest hit wins whatever the order, but canopies and foliage behind an earlier
    // hit are skipped, so front-to-back order saves most of their work.
    cands.sort_by(|a, b| a.3.total_cmp(&b.3));
    // Difference array (signed: a column may end more ranges than it starts) → per-column
    // counts → prefix sums.
    let mut start = vec![0i64; w + 1];
    for &(_, u0, u1, _) in &cands {
        start[u0] += 1;
        start[u1 + 1] -= 1;
    }
    let mut counts = vec![0u32; w];
    let mut run = 0i64;
    for u in 0..w {
        run += start[u];
        counts[u] = run as u32;
    }
    let mut offs = vec![0usize; w + 1];
    for u in 0..w {
        offs[u + 1] = offs[u] + counts[u] as usize;
    }
    let mut fill = offs.clone();
    let mut bins = vec![0u32; offs[w]];
    for &(id, u0, u1, _) in &cands {
        for u in u0..=u1 {
            bins[fill[u]] = id;
            fill[u] += 1;
        }
    }
    FrameSetup {
        view,
        dyns,
        bins,
        offs,
    }
}

/// Water (kg/m²) above which the ground's film overflows into puddles.
const PUDDLE_FILM: f32 = 0.5;

/// Whether the ground at `xy` holding `water` kg/m² is under a puddle: the relief's
/// depressions are where a smooth value-noise field (features of about 1.5 m) exceeds 0.6,
/// about an eighth of the surface; they fill from the deepest up as the water beyond the film
/// (0.5 mm) grows towards the surface's capacity (1.5 mm).
#[inline]
fn puddle(seed: u32, xy: [f64; 2], water: f32) -> bool {
    let fill = ((water - PUDDLE_FILM) / (1.5 - PUDDLE_FILM)).clamp(0.0, 1.0);
    let depth = (fbm2(seed ^ 0x9dd1, (xy[0] / 1.5) as f32, (xy[1] / 1.5) as f32) - 0.6) / 0.4;
    depth > 1.0 - fill
}

struct Ctx<'a> {
    world: &'a World,
    scene: &'a TraversalScene,
    temps: &'a [f32],
    water: Option<&'a [f32]>,
    sun_fraction: &'a [u8],
    psi: &'a [f32],
    view: &'a View,
    dyns: &'a [DynPrim],
    n_static: usize,
}

impl Ctx<'_> {
    fn shape(&self, id: u32) -> &Shape {
        let i = id as usize;
        if i < self.n_static {
            &self.world.town.primitives[i].shape
        } else {
            &self.dyns[i - self.n_static].shape
        }
    }

    /// The nearest hit of every row of column u (and the rows' slopes).
    fn visibility(&self, u: usize, bin: &[u32]) -> (Vec<Hit>, Vec<f64>) {
        let v = self.view;
        let (d, inv) = v.column_dir(u);
        let o = [v.cam[0], v.cam[1]];
        let zc = v.cam[2];
        let hood_row = v.hood_row(u).min(v.h);
        let slopes: Vec<f64> = (0..v.h).map(|r| v.slope(r, inv)).collect();
        let mut hits: Vec<Hit> = slopes
            .iter()
            .enumerate()
            .map(|(r, &s)| {
                if r >= hood_row {
                    Hit {
                        t: 0.0,
                        id: HOOD,
                        face: 0,
                    }
                } else if s < -1e-6 {
                    let t = zc / -s;
                    if t < VIEW_RANGE {
                        Hit {
                            t: t as f32,
                            id: GROUND,
                            face: 0,
                        }
                    } else {
                        Hit {
                            t: f32::INFINITY,
                            id: FAR,
                            face: 0,
                        }
                    }
                } else {
                    Hit {
                        t: f32::INFINITY,
                        id: SKY,
                        face: 0,
                    }
                }
            })
            .collect();
        let row_of = |s: f64| v.cy_eff - s * v.fy / inv;
        let seed = self.world.town.texture_seed;
        for &id in bin {
            let shape = *self.shape(id);
            let Some((t_in, t_out, face)) = footprint_interval(&shape, o, d) else {
                continue;
            };
            let foliage = (id as usize) < self.n_static
                && self.world.town.primitives[id as usize].surface == Surface::Foliage;
            if t_out < 0.05 || (t_in > VIEW_RANGE && !foliage) {
                continue;
            }
            let ti = t_in.max(0.05);
            let (z0, z1) = match shape {
                Shape::Box { lo, hi } => (lo[2], hi[2]),
                Shape::Cylinder { z0, z1, .. } => (z0, z1),
                // Foliage below the ground is never nearer than the ground.
                Shape::Spheroid { c, b, .. } if foliage => ((c[2] - b).max(0.0), c[2] + b),
                Shape::Spheroid { c, b, .. } => (c[2] - b, c[2] + b),
            };
            let s_lo = ((z0 - zc) / ti).min((z0 - zc) / t_out);
            let s_hi = ((z1 - zc) / ti).max((z1 - zc) / t_out);
            let r0 = row_of(s_hi).floor().max(0.0) as usize;
            let r1 = (row_of(s_lo).ceil().max(-1.0) as i64).min(hood_row as i64 - 1);
            if r1 < 0 || r0 as i64 > r1 {
                continue;
            }
            for r in r0..=r1 as usize {
                let s = slopes[r];
                let hit = match shape {
                    Shape::Spheroid { a, b, .. } if foliage => {
                        // Foliage: the spheroid's entry point (beyond the footprint's entry
                        // `ti`), with a ragged fringe.
                        if hits[r].t <= (ti - 1e-3) as f32 {
                            continue;
                        }
                        let dd = [d[0], d[1], s];
                        super::raycast::intersect(&shape, [o[0], o[1], zc], dd).and_then(
                            |(t0, t1)| {
                                (t0 >= 0.05 && !foliage_fringe_gap(a, b, o, zc, dd, t0, t1, seed))
                                    .then_some((t0, 0u8))
                            },
                        )
                    }
                    Shape::Spheroid { c, a, b } => {
                        // The march can only return a t beyond the spheroid's entry, which is
                        // beyond its footprint's entry `ti` (up to rounding, far below 1 mm):
                        // when the ray already stops nearer (the ground, or an object of the
                        // bin before this one), the canopy cannot win and is not marched.
                        if hits[r].t <= (ti - 1e-3) as f32 {
                            continue;
                        }
                        let sc = self.scene;
                        canopy_hit(
                            c,
                            a,
                            b,
                            [o[0], o[1], zc],
                            [d[0], d[1], s],
                            seed,
                            sc.leaves,
                            sc.sway,
                        )
                    }
                    _ => {
                        let zi = zc + s * ti;
                        if t_in >= 0.05 && zi >= z0 && zi <= z1 {
                            Some((ti, face))
                        } else if zi > z1 && s < 0.0 {
                            let t = (z1 - zc) / s;
                            (t <= t_out).then_some((t, 4u8))
                        } else if zi < z0 && s > 0.0 {
                            let t = (z0 - zc) / s;
                            (t <= t_out).then_some((t, 5u8))
                        } else {
                            None
                        }
                    }
                };
                if let Some((t, f)) = hit {
                    let t = t as f32;
                    if t < hits[r].t {
                        hits[r] = Hit { t, id, face: f };
                    }
                }
            }
        }
        (hits, slopes)
    }

    fn column(&self, u: usize, bin: &[u32]) -> Vec<f32> {
        let (hits, slopes) = self.visibility(u, bin);
        let v = self.view;
        let (d, inv) = v.column_dir(u);
        let o = [v.cam[0], v.cam[1]];
        let zc = v.cam[2];
        let sky = &self.scene.sky;
        hits.iter()
            .enumerate()
            .map(|(r, hit)| {
                let s = slopes[r];
                let vl = (1.0 + s * s).sqrt();
                let view3 = [(d[0] / vl) as f32, (d[1] / vl) as f32, (s / vl) as f32];
                match hit.id {
                    SKY => sky.radiance(view3[2]),
                    FAR => sky.air,
                    HOOD => self.hood(r, view3),
                    _ => {
                        let t = hit.t as f64;
                        let p = [o[0] + d[0] * t, o[1] + d[1] * t, zc + s * t];
                        let l = if hit.id == GROUND {
                            self.ground(p, t, inv, d, view3)
                        } else {
                            self.object(hit, p, t, inv, d, view3)
                        };
                        let tau = sky.transmittance((t * vl) as f32);
                        tau * l + (1.0 - tau) * sky.air
                    }
                }
            })
            .collect()
    }

    fn hood(&self, r: usize, view3: [f32; 3]) -> f32 {
        let sky = &self.scene.sky;
        let b = self.world.band.radiance(self.scene.hood);
        // A glossy hood curving down towards the bottom of the frame: its normal tilts
        // forward with the row, so the mirror direction climbs from the horizon to the sky.
        let frac = ((r as f64 - 0.87 * self.view.h as f64) / (0.13 * self.view.h as f64))
            .clamp(0.0, 1.0) as f32;
        let tilt = 0.15 + 0.5 * frac;
        let n = [view3[0] * tilt, view3[1] * tilt, 1.0];
        let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = [n[0] / nl, n[1] / nl, n[2] / nl];
        let m = MaterialId::HoodPaint.get();
        sky.surface(b, m.emissivity as f32, m.specular as f32, 0.9, view3, n)
    }

    /// Radiance of a sample on a grid, given fractional texel coordinates. On the ground
    /// (`ground` = the point's x, y), water beyond the film fills the relief's depressions
    /// into puddles, which mirror the sky by Fresnel reflection.
    #[allow(clippy::too_many_arguments)]
    fn radiance_of(
        &self,
        grid: u32,
        fi: f64,
        fj: f64,
        s: &Sample,
        view3: [f32; 3],
        n: [f32; 3],
        fallback_open: bool,
        ground: Option<[f64; 2]>,
        fleck: f32,
    ) -> f32 {
        let sky = &self.scene.sky;
        let atlas = &self.world.atlas;
        let g = &atlas.grids[grid as usize];
        let one = |fam: Family, mix: f32| -> Option<f32> {
            let (mut t, psi, w) =
                match g.lookup_wet(self.temps, self.psi, self.water, fi, fj, fam, mix) {
                    Some(v) => v,
                    None if fallback_open => atlas.grids[atlas.open_grid as usize]
                        .lookup_wet(self.temps, self.psi, self.water, 0.0, 0.0, fam, mix)?,
                    None => return None,
                };
            if s.tag != 0 {
                let k = match fam {
                    Family::GlassSingle => self.scene.glass_sens[0],
                    Family::GlassDouble => self.scene.glass_sens[1],
                    _ => 0.0,
                };
                t += k * (unit32(s.tag) - 0.4) * 5.0;
            }
            if fleck != 0.0 {
                let (ga, gb) = self.scene.fleck_gain[fam as usize];
                t += fleck * (ga + (gb - ga) * mix);
            }
            let b = self.world.band.radiance(t);
            if w > PUDDLE_FILM {
                if let Some(xy) = ground {
                    if fam.impervious() && puddle(self.world.town.texture_seed, xy, w) {
                        let r = self.scene.water_mirror.reflectance(-view3[2]);
                        return Some(sky.water(b, r, psi, view3, n));
                    }
                }
            }
            let eps = wet_emissivity(fam.emissivity(mix), w);
            Some(sky.surface(b, eps, fam.specular(mix), psi, view3, n))
        };
        let base = one(s.base, s.base_mix).unwrap_or(sky.air);
        if s.cover > 0.0 {
            if let Some(o) = one(s.over, s.over_mix) {
                return base + (o - base) * s.cover;
            }
        }
        base
    }

    fn ground(&self, p: [f64; 3], t: f64, inv: f64, d: [f64; 2], view3: [f32; 3]) -> f32 {
        let v = self.view;
        let fp_r = (t * t * inv / (v.cam[2] * v.fy)).min(30.0);
        let fp_l = t * inv / v.fx;
        let fpx = d[0].abs() * fp_r + d[1].abs() * fp_l;
        let fpy = d[1].abs() * fp_r + d[0].abs() * fp_l;
        let s = ground_sample(&self.world.town, p[0], p[1], fpx, fpy);
        let atlas = &self.world.atlas;
        let (grid, fi, fj) = match atlas.tiles.at(p[0], p[1]) {
            Some(gi) => match atlas.grids[gi as usize].shape {
                GridShape::Ground { x0, y0, texel } => {
                    (gi, (p[0] - x0) / texel + 0.5, (p[1] - y0) / texel + 0.5)
                }
                _ => (atlas.open_grid, 0.0, 0.0),
            },
            None => (atlas.open_grid, 0.0, 0.0),
        };
        let sc = self.scene;
        let fleck = if sc.beam_on_ground > 0.0 && grid != atlas.open_grid {
            let texel = atlas.grids[grid as usize].nearest_texel(fi, fj);
            let frac = self.sun_fraction[texel] as f32 / 255.0;
            fleck_excess(
                &sc.quantiles,
                self.world.town.texture_seed ^ sc.leaves,
                [p[0], p[1]],
                frac,
                sc.beam_on_ground,
                fpx.max(fpy),
            )
        } else {
            0.0
        };
        self.radiance_of(
            grid,
            fi,
            fj,
            &s,
            view3,
            [0.0, 0.0, 1.0],
            true,
            Some([p[0], p[1]]),
            fleck,
        )
    }

    /// Radiance of the leaf a pixel sees in a crown or hedge texel (see [`super::foliage`]).
    #[allow(clippy::too_many_arguments)]
    fn leaves(
        &self,
        grid: u32,
        fi: f64,
        fj: f64,
        p: [f64; 3],
        depth: u8,
        footprint: f64,
        exposure: f32,
        view3: [f32; 3],
        n: [f32; 3],
    ) -> f32 {
        let sky = &self.scene.sky;
        let g = &self.world.atlas.grids[grid as usize];
        let fam = Family::Canopy;
        let lookup = |mix: f32| g.lookup_wet(self.temps, self.psi, self.water, fi, fj, fam, mix);
        let (Some((shaded, psi, w)), Some((mean, _, _))) = (lookup(0.0), lookup(1.0)) else {
            return sky.air;
        };
        let sc = self.scene;
        let light = LeafLight {
            shaded,
            mean,
            beam: sc.leaf_beam,
        };
        let t = light.leaf(
            &sc.quantiles,
            sc.leaves,
            p,
            depth,
            sc.sun_dir,
            footprint,
            exposure,
        );
        let eps = wet_emissivity(fam.emissivity(1.0), w);
        sky.surface(self.world.band.radiance(t), eps, 0.0, psi, view3, n)
    }

    fn object(
        &self,
        hit: &Hit,
        p: [f64; 3],
        t: f64,
        inv: f64,
        d: [f64; 2],
        view3: [f32; 3],
    ) -> f32 {
        let i = hit.id as usize;
        if i >= self.n_static {
            return self.dynamic(&self.dyns[i - self.n_static], hit, p, t, inv, d, view3);
        }
        let world = self.world;
        let prim = &world.town.primitives[i];
        let g0 = world.atlas.prim_grid[i];
        let seed = world.town.texture_seed;
        let v = self.view;
        if let (Surface::Foliage, Shape::Spheroid { c, a, b }) = (prim.surface, prim.shape) {
            return self.foliage(g0, c, a, b, p, t * inv / v.fx, view3);
        }
        match prim.shape {
            Shape::Box { .. } => {
                let face = hit.face.min(4);
                let gi = g0 + face as u32;
                let g = &world.atlas.grids[gi as usize];
                let GridShape::Face {
                    origin,
                    u_axis,
                    v_axis,
                    normal,
                    len_u,
                    len_v,
                } = g.shape
                else {
                    return self.scene.sky.air;
                };
                let rel = [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]];
                let uu = rel[0] * u_axis[0] + rel[1] * u_axis[1] + rel[2] * u_axis[2];
                let vv = rel[0] * v_axis[0] + rel[1] * v_axis[1] + rel[2] * v_axis[2];
                let fi = uu / (len_u / g.nu as f64) - 0.5;
                let fj = vv / (len_v / g.nv as f64) - 0.5;
                let mut n = [normal[0] as f32, normal[1] as f32, normal[2] as f32];
                if hit.face == 5 {
                    n[2] = -1.0;
                }
                let (fu, fz) = if face == 4 {
                    let fp_r = (t * t * inv / ((v.cam[2] - p[2]).abs().max(0.1) * v.fy)).min(30.0);
                    (fp_r, fp_r)
                } else {
                    let c = (d[0] * normal[0] + d[1] * normal[1]).abs().max(0.05);
                    (t * inv / (v.fx * c), t * inv / v.fy)
                };
                let s = match prim.surface {
                    Surface::Building(b) => {
                        let bld = &world.town.buildings[b as usize];
                        if face == 4 {
                            let nn = super::rng::fbm2(
                                seed ^ 0x700f,
                                (p[0] / 3.0) as f32,
                                (p[1] / 3.0) as f32,
                            );
                            Sample::plain(bld.style.roof, 0.5 + nn - 0.5)
                        } else {
                            facade_sample(seed, bld, face, len_u, uu, vv, fu, fz)
                        }
                    }
                    Surface::Kerb => {
                        let j = super::pattern::stripes(uu, 1.0, 0.02, 0.0, fu);
                        Sample::plain(Family::Concrete, 0.3 + 0.5 * j)
                    }
                    Surface::LowWall => Sample::plain(Family::Concrete, 0.5),
                    Surface::Hedge => {
                        let nn = noise3(
                            seed ^ 0x4ed,
                            (p[0] / 0.5) as f32,
                            (p[1] / 0.5) as f32,
                            (p[2] / 0.5) as f32,
                        );
                        Sample::plain(Family::Canopy, nn * 1.4 - 0.2)
                    }
                    Surface::Lamp => Sample::plain(Family::Lamp, 0.0),
                    Surface::Signal => Sample::plain(Family::Signal, 0.0),
                    Surface::Sign => Sample::plain(Family::Sign, 0.0),
                    Surface::Unit => Sample::plain(Family::SteelPainted, 0.0),
                    Surface::Pole(f) => Sample::plain(f, 0.0),
                    Surface::Trunk => Sample::plain(Family::Bark, 0.5),
                    Surface::Canopy(_) | Surface::Foliage => Sample::plain(Family::Canopy, 0.5),
                };
                if matches!(prim.surface, Surface::Hedge) {
                    return self.leaves(gi, fi, fj, p, 0, fu.max(fz), 1.0, view3, n);
                }
                self.radiance_of(gi, fi, fj, &s, view3, n, false, None, 0.0)
            }
            Shape::Cylinder { c, z0, z1, .. } => {
                let g = &world.atlas.grids[g0 as usize];
                let ang = (p[1] - c[1])
                    .atan2(p[0] - c[0])
                    .rem_euclid(std::f64::consts::TAU);
                let fi = ang / std::f64::consts::TAU * g.nu as f64 - 0.5;
                let fj = (p[2] - z0) / ((z1 - z0) / g.nv as f64) - 0.5;
                let n = [ang.cos() as f32, ang.sin() as f32, 0.0];
                let s = match prim.surface {
                    Surface::Pole(f) => Sample::plain(f, 0.0),
                    _ => {
                        let nn = noise3(
                            seed ^ 0xba,
                            (p[0] / 0.2) as f32,
                            (p[1] / 0.2) as f32,
                            (p[2] / 0.4) as f32,
                        );
                        Sample::plain(Family::Bark, nn)
                    }
                };
                self.radiance_of(g0, fi, fj, &s, view3, n, false, None, 0.0)
            }
            Shape::Spheroid { c, a, b } => {
                let g = &world.atlas.grids[g0 as usize];
                let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
                let az = q[1].atan2(q[0]).rem_euclid(std::f64::consts::TAU);
                let ql = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt().max(1e-6);
                let el = (q[2] / ql).clamp(-1.0, 1.0).asin();
                let fi = az / std::f64::consts::TAU * g.nu as f64 - 0.5;
                let fj =
                    (el + std::f64::consts::FRAC_PI_2) / std::f64::consts::PI * g.nv as f64 - 0.5;
                let nn = [q[0] / ql, q[1] / ql, q[2] / ql];
                let footprint = t * inv / v.fx.min(v.fy);
                self.leaves(
                    g0,
                    fi,
                    fj,
                    p,
                    hit.face,
                    footprint,
                    1.0,
                    view3,
                    [nn[0] as f32, nn[1] as f32, nn[2] as f32],
                )
            }
        }
    }

    /// A foliage mass: a hillside, the forest's interior, a shrub (an opaque spheroid, `fp` the
    /// pixel footprint in m): temperature and sky view factor from the spheroid's azimuth ×
    /// elevation texels as for canopies, its leaves as [`super::foliage`] has them, with the
    /// crowns of the mass (value noise on a 6 m scale) facing the sun more or less than the
    /// texel's mean; the normal is the spheroid's.
    #[allow(clippy::too_many_arguments)]
    fn foliage(
        &self,
        g0: u32,
        c: [f64; 3],
        a: f64,
        b: f64,
        p: [f64; 3],
        fp: f64,
        view3: [f32; 3],
    ) -> f32 {
        let g = &self.world.atlas.grids[g0 as usize];
        let seed = self.world.town.texture_seed;
        let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
        let mut az = q[1].atan2(q[0]);
        if az < 0.0 {
            az += std::f64::consts::TAU;
        }
        let ql = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt().max(1e-6);
        let el = (q[2] / ql).clamp(-1.0, 1.0).asin();
        let fi = az / std::f64::consts::TAU * g.nu as f64 - 0.5;
        let fj = (el + std::f64::consts::FRAC_PI_2) / std::f64::consts::PI * g.nv as f64 - 0.5;
        let nrm = [q[0] / a, q[1] / a, q[2] / b];
        let nl = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2])
            .sqrt()
            .max(1e-12);
        let n = [
            (nrm[0] / nl) as f32,
            (nrm[1] / nl) as f32,
            (nrm[2] / nl) as f32,
        ];
        let crowns = noise3(
            seed ^ 0x4111,
            (p[0] / 6.0) as f32,
            (p[1] / 6.0) as f32,
            (p[2] / 6.0) as f32,
        );
        self.leaves(g0, fi, fj, p, 0, fp, 0.3 + 1.4 * crowns, view3, n)
    }

    #[allow(clippy::too_many_arguments)]
    fn dynamic(
        &self,
        dp: &DynPrim,
        hit: &Hit,
        p: [f64; 3],
        t: f64,
        inv: f64,
        d: [f64; 2],
        view3: [f32; 3],
    ) -> f32 {
        let sky = &self.scene.sky;
        let table = &self.world.band;
        let v = self.view;
        let face_normal = |f: u8| -> [f32; 3] {
            match f {
                0 => [-1.0, 0.0, 0.0],
                1 => [1.0, 0.0, 0.0],
                2 => [0.0, -1.0, 0.0],
                3 => [0.0, 1.0, 0.0],
                4 => [0.0, 0.0, 1.0],
                _ => [0.0, 0.0, -1.0],
            }
        };
        let emit_wet = |m: MaterialId, temp: f32, n: [f32; 3], psi: f32, water: f32| -> f32 {
            let mm = m.get();
            sky.surface(
                table.radiance(temp),
                wet_emissivity(mm.emissivity as f32, water),
                mm.specular as f32,
                psi,
                view3,
                n,
            )
        };
        let emit = |m: MaterialId, temp: f32, n: [f32; 3], psi: f32| emit_wet(m, temp, n, psi, 0.0);
        match dp.kind {
            DynKind::Person { top } => {
                let (m, temp) = if p[2] > top - 0.25 {
                    (MaterialId::Skin, self.scene.skin)
                } else {
                    (MaterialId::Clothing, self.scene.clothing)
                };
                let Shape::Cylinder { c, .. } = dp.shape else {
                    return sky.air;
                };
                let a = (p[1] - c[1]).atan2(p[0] - c[0]);
                emit(m, temp, [a.cos() as f32, a.sin() as f32, 0.0], 0.5)
            }
            DynKind::Body { temps, car } | DynKind::Cabin { temps, car } => {
                let cabin = matches!(dp.kind, DynKind::Cabin { .. });
                let n = face_normal(hit.face);
                let (along_axis, lat_axis) = match car.axis {
                    Axis::AlongX => (0usize, 1usize),
                    Axis::AlongY => (1, 0),
                };
                // Position along the car from its rear (m) and across.
                let l = car.size[0];
                let u = (p[along_axis] - car.centre[along_axis]) * car.front + 0.5 * l;
                let side_face = (hit.face < 4) && (hit.face as usize / 2 == lat_axis);
                let front_face = (hit.face < 4) && (hit.face as usize / 2 == along_axis) && {
                    let sgn = if hit.face % 2 == 1 { 1.0 } else { -1.0 };
                    sgn * car.front > 0.0
                };
                let paint = car.paint;
                let fp = t * inv / v.fx.min(v.fy);
                let _ = d;
                if cabin {
                    if hit.face >= 4 {
                        return emit_wet(paint, temps.roof, n, 0.9, temps.water_top);
                    }
                    let zb = 0.62 * car.size[2];
                    let zrel = p[2] - zb;
                    let hgt = car.size[2] - zb;
                    let (glass_t, paint_t) = if side_face {
                        (temps.glass_side, temps.side)
                    } else if front_face {
                        (temps.glass_front, temps.front)
                    } else {
                        (temps.glass_rear, temps.rear)
                    };
                    let g = band(zrel, 0.06, hgt - 0.07, fp);
                    let w = if side_face {
                        temps.water_side
                    } else {
                        temps.water_top
                    };
                    let lp = emit_wet(paint, paint_t, n, 0.45, w);
                    let lg = emit_wet(MaterialId::CarGlass, glass_t, n, 0.45, w);
                    return lp + (lg - lp) * g;
                }
                if hit.face >= 4 {
                    // Hood in front of the cabin, trunk behind.
                    let temp = if u > 0.6 * l { temps.hood } else { temps.trunk };
                    return emit_wet(paint, temp, n, 0.85, temps.water_top);
                }
                if side_face {
                    let lp = emit_wet(paint, temps.side, n, 0.45, temps.water_side);
                    let wheel = disc(
                        ((u - 0.18 * l).powi(2) + (p[2] - 0.32).powi(2)).sqrt(),
                        0.32,
                        fp,
                    )
                    .max(disc(
                        ((u - 0.8 * l).powi(2) + (p[2] - 0.32).powi(2)).sqrt(),
                        0.32,
                        fp,
                    ));
                    let lt = emit(MaterialId::Tyre, temps.tyre, n, 0.3);
                    return lp + (lt - lp) * wheel;
                }
                if front_face {
                    return emit(paint, temps.front, n, 0.45);
                }
                let lp = emit(paint, temps.rear, n, 0.45);
                let lat = (p[lat_axis] - car.centre[lat_axis]).abs();
                let ex = disc(
                    ((lat - 0.45).powi(2) + (p[2] - 0.28).powi(2)).sqrt(),
                    0.06,
                    fp,
                );
                let le = emit(MaterialId::SteelPainted, temps.exhaust, n, 0.3);
                lp + (le - lp) * ex
            }
        }
    }
}
