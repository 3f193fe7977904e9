//! Street furniture and vegetation: trees in lots and along streets, hedges and low walls,
//! kerbs, poles, lamps, signals and signs.

use super::model::{Axis, District, Primitive, Shape, Street, Surface, Town, Tree, KERB};
use super::streets::{overlaps, polyline_distance};
use crate::synth::materials::Family;
use crate::synth::rng::Rng;

pub(super) fn free_spot(footprints: &[[f64; 4]], x: f64, y: f64, r: f64) -> bool {
    let b = [x - r, y - r, x + r, y + r];
    !footprints.iter().any(|f| overlaps(f, &b, 0.0))
}

pub(super) fn random_tree(rng: &mut Rng, x: f64, y: f64) -> Tree {
    let conifer = rng.chance(0.15);
    let a = if conifer {
        rng.range(1.2, 2.2)
    } else {
        rng.range(1.6, 3.8)
    };
    let b = if conifer {
        a * rng.range(1.8, 2.5)
    } else {
        a * rng.range(0.75, 1.2)
    };
    let bottom = rng.range(1.8, 3.2);
    Tree {
        x,
        y,
        trunk_r: rng.range(0.1, 0.22),
        canopy_z: bottom + b,
        canopy_a: a,
        canopy_b: b,
    }
}

pub(super) fn place_lot_trees(
    rng: &mut Rng,
    town: &mut Town,
    district: District,
    inner: [f64; 4],
    footprints: &[[f64; 4]],
) {
    let density = match district {
        District::Downtown => 0.0004,
        District::Residential => 0.0025,
        District::Campus => 0.003,
    };
    let area = (inner[2] - inner[0]) * (inner[3] - inner[1]);
    let n = (area * density).round() as usize;
    for _ in 0..n {
        let x = rng.range(inner[0] + 1.5, inner[2] - 1.5);
        let y = rng.range(inner[1] + 1.5, inner[3] - 1.5);
        if free_spot(footprints, x, y, 2.5) {
            let t = random_tree(rng, x, y);
            town.trees.push(t);
        }
    }
}

pub(super) fn place_hedges(
    rng: &mut Rng,
    district: District,
    inner: [f64; 4],
    footprints: &[[f64; 4]],
    prims: &mut Vec<Primitive>,
) {
    let p = match district {
        District::Downtown => 0.1,
        District::Residential => 0.55,
        District::Campus => 0.35,
    };
    for side in 0..4 {
        if !rng.chance(p) {
            continue;
        }
        let wall = rng.chance(0.35);
        let h = if wall {
            rng.range(0.6, 1.2)
        } else {
            rng.range(0.8, 1.6)
        };
        let t = if wall { 0.25 } else { rng.range(0.6, 1.0) };
        let off = 0.6;
        // Segments with gaps for entrances.
        let len = if side < 2 {
            inner[2] - inner[0]
        } else {
            inner[3] - inner[1]
        };
        let mut s = 0.0;
        while s < len - 2.0 {
            let seg = rng.range(6.0, 20.0).min(len - s);
            let fp = match side {
                0 => [
                    inner[0] + s,
                    inner[1] + off,
                    inner[0] + s + seg,
                    inner[1] + off + t,
                ],
                1 => [
                    inner[0] + s,
                    inner[3] - off - t,
                    inner[0] + s + seg,
                    inner[3] - off,
                ],
                2 => [
                    inner[0] + off,
                    inner[1] + s,
                    inner[0] + off + t,
                    inner[1] + s + seg,
                ],
                _ => [
                    inner[2] - off - t,
                    inner[1] + s,
                    inner[2] - off,
                    inner[1] + s + seg,
                ],
            };
            if !footprints.iter().any(|f| overlaps(f, &fp, 0.3)) {
                prims.push(Primitive {
                    shape: Shape::Box {
                        lo: [fp[0], fp[1], 0.0],
                        hi: [fp[2], fp[3], h],
                    },
                    surface: if wall {
                        Surface::LowWall
                    } else {
                        Surface::Hedge
                    },
                });
            }
            s += seg + rng.range(1.5, 4.0);
        }
    }
}

/// Kerb stones along the four carriageway edges that bound block (ix, iy).
pub(super) fn kerbs_of_block(town: &Town, ix: usize, iy: usize, prims: &mut Vec<Primitive>) {
    let (sw, se) = (&town.xs[ix], &town.xs[ix + 1]);
    let (ss, sn) = (&town.ys[iy], &town.ys[iy + 1]);
    let x0 = sw.pos + sw.carriage_half();
    let x1 = se.pos - se.carriage_half();
    let y0 = ss.pos + ss.carriage_half();
    let y1 = sn.pos - sn.carriage_half();
    if x1 - x0 < 2.0 * KERB || y1 - y0 < 2.0 * KERB {
        return;
    }
    let boxes = [
        [x0, y0, x1, y0 + KERB],
        [x0, y1 - KERB, x1, y1],
        [x0, y0 + KERB, x0 + KERB, y1 - KERB],
        [x1 - KERB, y0 + KERB, x1, y1 - KERB],
    ];
    for b in boxes {
        prims.push(Primitive {
            shape: Shape::Box {
                lo: [b[0], b[1], 0.0],
                hi: [b[2], b[3], KERB],
            },
            surface: Surface::Kerb,
        });
    }
}

/// Positions along a street between intersections, `spacing` apart, starting `phase` in,
/// keeping `margin` from each intersection's carriageway; calls `f(along)`.
pub(super) fn along_street(
    lines_cross: &[Street],
    spacing: f64,
    phase: f64,
    margin: f64,
    mut f: impl FnMut(f64),
) {
    for w in lines_cross.windows(2) {
        let a = w[0].pos + w[0].carriage_half() + margin;
        let b = w[1].pos - w[1].carriage_half() - margin;
        let mut s = a + phase.rem_euclid(spacing);
        while s < b {
            f(s);
            s += spacing;
        }
    }
}

pub(super) fn street_furniture(
    rng: &mut Rng,
    town: &mut Town,
    footprints: &[[f64; 4]],
    prims: &mut Vec<Primitive>,
) {
    let route = town.route_points.clone();
    let populated = |x: f64, y: f64| polyline_distance(&route, x, y) < 170.0;
    let town_ref = &*town;
    let mut new_trees = Vec::new();
    for axis in [Axis::AlongY, Axis::AlongX] {
        let (lines, cross) = match axis {
            Axis::AlongY => (&town_ref.xs, &town_ref.ys),
            Axis::AlongX => (&town_ref.ys, &town_ref.xs),
        };
        let to_xy = |pos: f64, lat: f64, along: f64| match axis {
            Axis::AlongY => (pos + lat, along),
            Axis::AlongX => (along, pos + lat),
        };
        for st in lines {
            let mut srng = Rng::new(st.salt, 0xf0);
            let kerb_out = st.carriage_half() + KERB;
            // Street trees in the verge or in sidewalk pits.
            if let Some(spacing) = st.tree_spacing {
                let lat = kerb_out
                    + if st.verge_w > 0.0 {
                        st.verge_w * 0.5
                    } else {
                        0.9
                    };
                let phase = srng.range(0.0, spacing);
                for side in [-1.0, 1.0] {
                    along_street(cross, spacing, phase, 8.0, |along| {
                        let (x, y) = to_xy(st.pos, side * lat, along);
                        if populated(x, y) && free_spot(footprints, x, y, 1.0) && !srng.chance(0.08)
                        {
                            new_trees.push(random_tree(&mut srng, x, y));
                        }
                    });
                }
            }
            // Street lights: pole at the kerb, arm over the road, lamp head.
            if let Some((spacing, both)) = st.lights {
                let phase = srng.range(0.0, spacing);
                let family = if st.galvanised {
                    Family::SteelGalvanized
                } else {
                    Family::SteelPainted
                };
                let sides: &[f64] = if both { &[-1.0, 1.0] } else { &[1.0] };
                for &side in sides {
                    let phase = phase + if side < 0.0 { spacing * 0.5 } else { 0.0 };
                    along_street(cross, spacing, phase, 5.0, |along| {
                        let lat = kerb_out + 0.45;
                        let (x, y) = to_xy(st.pos, side * lat, along);
                        if !populated(x, y) {
                            return;
                        }
                        let h = 8.0;
                        prims.push(Primitive {
                            shape: Shape::Cylinder {
                                c: [x, y],
                                r: 0.09,
                                z0: 0.0,
                                z1: h,
                            },
                            surface: Surface::Pole(family),
                        });
                        let arm = 1.8;
                        let (ax, ay) = to_xy(st.pos, side * (lat - arm), along);
                        let (lo, hi) = (
                            [x.min(ax) - 0.04, y.min(ay) - 0.04, h - 0.12],
                            [x.max(ax) + 0.04, y.max(ay) + 0.04, h - 0.04],
                        );
                        prims.push(Primitive {
                            shape: Shape::Box { lo, hi },
                            surface: Surface::Pole(family),
                        });
                        let (lx, ly) = to_xy(st.pos, side * (lat - arm - 0.25), along);
                        prims.push(Primitive {
                            shape: Shape::Box {
                                lo: [lx - 0.3, ly - 0.3, h - 0.3],
                                hi: [lx + 0.3, ly + 0.3, h - 0.1],
                            },
                            surface: Surface::Lamp,
                        });
                    });
                }
            }
        }
    }
    // Traffic signals and signs at the route's intersections and at some others.
    for iy in 1..town_ref.ys.len() - 1 {
        for ix in 1..town_ref.xs.len() - 1 {
            let (sx, sy) = (&town_ref.xs[ix], &town_ref.ys[iy]);
            let (x, y) = (sx.pos, sy.pos);
            if !populated(x, y) {
                continue;
            }
            let major = sx.lanes > 1 || sy.lanes > 1;
            let on_route = town_ref.route_nodes.contains(&(ix, iy));
            if major && rng.chance(if on_route { 0.8 } else { 0.5 }) {
                // Signal poles on two opposite corners.
                for (qx, qy) in [(1.0, 1.0), (-1.0, -1.0)] {
                    let px = x + qx * (sx.carriage_half() + KERB + 0.6);
                    let py = y + qy * (sy.carriage_half() + KERB + 0.6);
                    prims.push(Primitive {
                        shape: Shape::Cylinder {
                            c: [px, py],
                            r: 0.12,
                            z0: 0.0,
                            z1: 5.5,
                        },
                        surface: Surface::Pole(Family::SteelPainted),
                    });
                    prims.push(Primitive {
                        shape: Shape::Box {
                            lo: [px - 0.2, py - 0.2, 4.3],
                            hi: [px + 0.2, py + 0.2, 5.4],
                        },
                        surface: Surface::Signal,
                    });
                }
            }
            if rng.chance(0.5) {
                let (qx, qy) = ([1.0, -1.0][rng.below(2)], [1.0, -1.0][rng.below(2)]);
                let px = x + qx * (sx.carriage_half() + KERB + 0.4);
                let py = y + qy * (sy.carriage_half() + KERB + 4.0);
                prims.push(Primitive {
                    shape: Shape::Cylinder {
                        c: [px, py],
                        r: 0.04,
                        z0: 0.0,
                        z1: 2.6,
                    },
                    surface: Surface::Pole(Family::SteelGalvanized),
                });
                prims.push(Primitive {
                    shape: Shape::Box {
                        lo: [px - 0.35, py - 0.03, 2.0],
                        hi: [px + 0.35, py + 0.03, 2.7],
                    },
                    surface: Surface::Sign,
                });
            }
        }
    }
    town.trees.extend(new_trees);
}
