//! Buildings: the facade style of a district's buildings, their placement along a block's
//! frontages, and the facade units (shopfronts, entrances) on the street side.

use super::model::{Building, District, FacadeStyle, Primitive, Shape, Surface, Town};
use super::streets::overlaps;
use crate::synth::materials::Family;
use crate::synth::rng::Rng;

pub(super) fn facade_style(rng: &mut Rng, district: District, floors: u32) -> FacadeStyle {
    let wall = match district {
        District::Downtown => [
            Family::ConcreteWall,
            Family::Cladding,
            Family::Render,
            Family::Brick,
        ][rng.weighted(&[0.35, 0.3, 0.2, 0.15])],
        District::Residential => {
            [Family::Brick, Family::Render, Family::ConcreteWall][rng.weighted(&[0.45, 0.4, 0.15])]
        }
        District::Campus => [
            Family::Brick,
            Family::ConcreteWall,
            Family::Cladding,
            Family::Render,
        ][rng.weighted(&[0.35, 0.3, 0.15, 0.2])],
    };
    let glass = if rng.chance(if district == District::Residential {
        0.45
    } else {
        0.25
    }) {
        Family::GlassSingle
    } else {
        Family::GlassDouble
    };
    let floor_h = rng.range(2.9, 3.8);
    let shopfront = district == District::Downtown && rng.chance(0.8)
        || district == District::Residential && rng.chance(0.15);
    let ground_h = if shopfront {
        rng.range(4.0, 4.8)
    } else {
        floor_h
    };
    let win_spacing = rng.range(2.2, 4.2);
    let ribbon = rng.chance(0.2);
    let win_w = if ribbon {
        win_spacing * rng.range(0.85, 0.95)
    } else {
        win_spacing * rng.range(0.35, 0.7)
    };
    let win_h = (floor_h * rng.range(0.35, 0.6)).min(floor_h - 0.9);
    let curtain = district == District::Downtown && floors >= 5 && rng.chance(0.25);
    FacadeStyle {
        wall,
        glass,
        wall_mix: rng.range(0.1, 0.9) as f32,
        floor_h,
        ground_h,
        shopfront,
        win_spacing,
        win_w,
        win_h,
        sill: rng.range(0.7, 1.0).min(floor_h - win_h - 0.2),
        curtain,
        roof: Family::Roof,
        joints: wall == Family::Brick || wall == Family::Cladding || rng.chance(0.5),
    }
}

pub(super) fn place_buildings(
    rng: &mut Rng,
    town: &mut Town,
    district: District,
    inner: [f64; 4],
    footprints: &mut Vec<[f64; 4]>,
) {
    // Walk each of the four sides of the block; the building's front faces the street.
    for side in 0..4 {
        let (len, _) = match side {
            0 | 1 => (inner[2] - inner[0], ()),
            _ => (inner[3] - inner[1], ()),
        };
        let mut s = rng.range(0.0, 4.0);
        while s < len - 6.0 {
            let (w, d, setback, gap, floors) = match district {
                District::Downtown => (
                    rng.range(10.0, 30.0),
                    rng.range(12.0, 24.0),
                    if rng.chance(0.7) {
                        0.0
                    } else {
                        rng.range(0.5, 3.0)
                    },
                    if rng.chance(0.6) {
                        rng.range(0.0, 1.0)
                    } else {
                        rng.range(3.0, 9.0)
                    },
                    3 + rng.below(8) as u32,
                ),
                District::Residential => (
                    rng.range(8.0, 18.0),
                    rng.range(8.0, 14.0),
                    rng.range(2.0, 6.0),
                    rng.range(3.0, 11.0),
                    2 + rng.below(4) as u32,
                ),
                District::Campus => (
                    rng.range(25.0, 60.0),
                    rng.range(14.0, 24.0),
                    rng.range(6.0, 18.0),
                    rng.range(8.0, 25.0),
                    3 + rng.below(4) as u32,
                ),
            };
            let w = w.min(len - s);
            if w < 6.0 {
                break;
            }
            let fp = match side {
                0 => [
                    inner[0] + s,
                    inner[1] + setback,
                    inner[0] + s + w,
                    inner[1] + setback + d,
                ],
                1 => [
                    inner[0] + s,
                    inner[3] - setback - d,
                    inner[0] + s + w,
                    inner[3] - setback,
                ],
                2 => [
                    inner[0] + setback,
                    inner[1] + s,
                    inner[0] + setback + d,
                    inner[1] + s + w,
                ],
                _ => [
                    inner[2] - setback - d,
                    inner[1] + s,
                    inner[2] - setback,
                    inner[1] + s + w,
                ],
            };
            let inside = fp[0] >= inner[0] - 1e-9
                && fp[1] >= inner[1] - 1e-9
                && fp[2] <= inner[2] + 1e-9
                && fp[3] <= inner[3] + 1e-9;
            if inside && !footprints.iter().any(|f| overlaps(f, &fp, 0.5)) {
                let style = facade_style(rng, district, floors);
                let height =
                    style.ground_h + (floors - 1) as f64 * style.floor_h + rng.range(0.3, 1.2);
                footprints.push(fp);
                town.buildings.push(Building {
                    footprint: fp,
                    height,
                    style,
                    salt: rng.next_u64(),
                });
            }
            s += w + gap;
        }
    }
}

/// Air-conditioning units under some windows of buildings near the route (residential and
/// downtown), 0.8 × 0.55 × 0.3 m boxes against the facade.
pub(super) fn facade_units(rng: &mut Rng, town: &Town, prims: &mut Vec<Primitive>) {
    for b in &town.buildings {
        let st = &b.style;
        if st.curtain || st.wall == Family::Cladding {
            continue;
        }
        let f = b.footprint;
        let cx = 0.5 * (f[0] + f[2]);
        let cy = 0.5 * (f[1] + f[3]);
        if town.distance_to_route(cx, cy) > 70.0 {
            continue;
        }
        let p = 0.07;
        let floors = ((b.height - st.ground_h) / st.floor_h).floor().max(0.0) as usize;
        // Faces: (axis of the face plane, plane coordinate, outward sign, start, length).
        let faces = [
            (0usize, f[0], -1.0, f[1], f[3] - f[1]),
            (0, f[2], 1.0, f[1], f[3] - f[1]),
            (1, f[1], -1.0, f[0], f[2] - f[0]),
            (1, f[3], 1.0, f[0], f[2] - f[0]),
        ];
        for (axis, plane, out, start, len) in faces {
            let n = ((len - 1.0) / st.win_spacing).floor();
            if n < 1.0 {
                continue;
            }
            let margin = 0.5 * (len - n * st.win_spacing);
            for col in 0..n as usize {
                for fl in 0..floors {
                    if !rng.chance(p) {
                        continue;
                    }
                    let u = start + margin + (col as f64 + 0.5) * st.win_spacing;
                    let z0 = st.ground_h + fl as f64 * st.floor_h + st.sill - 0.7;
                    let (w, d) = (0.4, 0.3);
                    let (lo, hi) = if axis == 0 {
                        let x = if out > 0.0 {
                            [plane, plane + d]
                        } else {
                            [plane - d, plane]
                        };
                        ([x[0], u - w, z0], [x[1], u + w, z0 + 0.55])
                    } else {
                        let y = if out > 0.0 {
                            [plane, plane + d]
                        } else {
                            [plane - d, plane]
                        };
                        ([u - w, y[0], z0], [u + w, y[1], z0 + 0.55])
                    };
                    prims.push(Primitive {
                        shape: Shape::Box { lo, hi },
                        surface: Surface::Unit,
                    });
                }
            }
        }
    }
}
