//! Dynamic objects: the cars and pedestrians of a traversal, their parts' temperatures and
//! the radiance they send to the camera.
//!
//! Cars and pedestrians take quasi-steady temperatures for the current sun and their own
//! shadowing; moving cars add engine heat under the hood, warm tyres and a hot exhaust.

use super::{Ctx, Hit};
use crate::synth::materials::MaterialId;
use crate::synth::pattern::{band, disc};
use crate::synth::scene::{Axis, Shape};
use crate::synth::surface_water::wet_emissivity;
use crate::synth::traversal::Car;

/// Temperatures (K) of one car's parts for a traversal.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct CarTemps {
    pub(super) side: f32,
    pub(super) front: f32,
    pub(super) rear: f32,
    pub(super) hood: f32,
    pub(super) trunk: f32,
    pub(super) roof: f32,
    pub(super) glass_side: f32,
    pub(super) glass_front: f32,
    pub(super) glass_rear: f32,
    pub(super) tyre: f32,
    pub(super) exhaust: f32,
    /// Water on the horizontal panels and glass (kg/m²).
    pub(super) water_top: f32,
    /// Water on the sides.
    pub(super) water_side: f32,
}

/// A dynamic object for one frame.
#[derive(Clone, Copy, Debug)]
pub(super) enum DynKind {
    Body { temps: CarTemps, car: Car },
    Cabin { temps: CarTemps, car: Car },
    Person { top: f64 },
}

#[derive(Clone, Copy, Debug)]
pub(super) struct DynPrim {
    pub(super) shape: Shape,
    pub(super) kind: DynKind,
}

pub(super) fn car_boxes(car: &Car) -> (Shape, Shape) {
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

impl Ctx<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dynamic(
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
