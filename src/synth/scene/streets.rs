//! Streets: each street's cross-section, the grid of irregularly spaced streets, the route's
//! self-avoiding walk over its intersections, the blocks between the streets and their
//! districts, and distances to streets and polylines.

use super::model::{Axis, Block, CentreLine, District, Lot, Street, Town};
use crate::synth::materials::Family;
use crate::synth::rng::Rng;

/// Distance from point (x, y) to the segment a–b.
pub fn point_segment_distance(x: f64, y: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (px, py) = (a[0] + t * dx - x, a[1] + t * dy - y);
    (px * px + py * py).sqrt()
}

/// Distance from (x, y) to a polyline.
pub fn polyline_distance(poly: &[[f64; 2]], x: f64, y: f64) -> f64 {
    if poly.len() == 1 {
        return ((x - poly[0][0]).powi(2) + (y - poly[0][1]).powi(2)).sqrt();
    }
    poly.windows(2)
        .map(|w| point_segment_distance(x, y, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// The index of the street in `lines` nearest to coordinate `v` and the signed offset of `v`
/// from it.
#[inline]
pub fn nearest_street(lines: &[Street], v: f64) -> (usize, f64) {
    let i = lines.partition_point(|s| s.pos < v);
    let cand = |k: usize| (k, v - lines[k].pos);
    if i == 0 {
        cand(0)
    } else if i >= lines.len() {
        cand(lines.len() - 1)
    } else {
        let (a, b) = (cand(i - 1), cand(i));
        if a.1.abs() <= b.1.abs() {
            a
        } else {
            b
        }
    }
}

/// The cell index k such that lines[k].pos ≤ v < lines[k+1].pos, if inside the grid.
pub fn cell_of(lines: &[Street], v: f64) -> Option<usize> {
    let i = lines.partition_point(|s| s.pos <= v);
    (i >= 1 && i < lines.len()).then(|| i - 1)
}

pub(super) fn make_street(rng: &mut Rng, axis: Axis, pos: f64, major: bool) -> Street {
    let lanes = if major { 2 } else { 1 };
    let lane_w = if major {
        rng.range(3.1, 3.5)
    } else {
        rng.range(2.9, 3.3)
    };
    let parking = !major && rng.chance(0.55) || major && rng.chance(0.2);
    let verge_w = if rng.chance(0.4) {
        rng.range(1.0, 2.5)
    } else {
        0.0
    };
    let sidewalk_w = rng.range(2.0, 4.5);
    let sidewalk = if rng.chance(0.6) {
        Family::Pavers
    } else {
        Family::Concrete
    };
    let centre = if major || rng.chance(0.6) {
        CentreLine::DoubleYellow
    } else {
        CentreLine::DashedWhite
    };
    let tree_spacing = rng
        .chance(if major { 0.85 } else { 0.65 })
        .then(|| rng.range(7.0, 11.0));
    let lights = rng
        .chance(0.85)
        .then(|| (rng.range(24.0, 36.0), major && rng.chance(0.6)));
    Street {
        axis,
        pos,
        lanes,
        lane_w,
        parking,
        verge_w,
        sidewalk_w,
        sidewalk,
        centre,
        tree_spacing,
        lights,
        galvanised: rng.chance(0.5),
        salt: rng.next_u64(),
    }
}

pub(super) fn street_lines(rng: &mut Rng, axis: Axis, half_extent: f64) -> Vec<Street> {
    let mut positions = vec![0.0];
    let mut p = 0.0;
    while p < half_extent {
        p += rng.range(70.0, 150.0);
        positions.push(p);
    }
    let mut p = 0.0;
    while p > -half_extent {
        p -= rng.range(70.0, 150.0);
        positions.push(p);
    }
    positions.sort_by(f64::total_cmp);
    positions
        .into_iter()
        .map(|pos| {
            let major = rng.chance(0.35);
            make_street(rng, axis, pos, major)
        })
        .collect()
}

pub(super) fn route_walk(
    rng: &mut Rng,
    xs: &[Street],
    ys: &[Street],
    length_m: f64,
) -> Vec<(usize, usize)> {
    let start = (
        xs.iter().position(|s| s.pos == 0.0).unwrap_or(xs.len() / 2),
        ys.iter().position(|s| s.pos == 0.0).unwrap_or(ys.len() / 2),
    );
    let dirs: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    let mut best: Vec<(usize, usize)> = vec![start];
    for _attempt in 0..200 {
        let mut nodes = vec![start];
        let mut dir = rng.below(4);
        let mut len = 0.0;
        let mut stuck = false;
        while len < length_m {
            let cur = *nodes.last().unwrap();
            // Options: straight, left, right, with weights 0.55, 0.225, 0.225.
            let options = [(dir, 0.55), ((dir + 1) % 4, 0.225), ((dir + 3) % 4, 0.225)];
            let valid: Vec<(usize, f64, (usize, usize))> = options
                .iter()
                .filter_map(|&(d, w)| {
                    let nx = cur.0 as i64 + dirs[d].0;
                    let ny = cur.1 as i64 + dirs[d].1;
                    // Keep one grid line of margin so every leg has blocks on both sides.
                    if nx < 1 || ny < 1 || nx >= xs.len() as i64 - 1 || ny >= ys.len() as i64 - 1 {
                        return None;
                    }
                    let n = (nx as usize, ny as usize);
                    (!nodes.contains(&n)).then_some((d, w, n))
                })
                .collect();
            if valid.is_empty() {
                stuck = true;
                break;
            }
            let weights: Vec<f64> = valid.iter().map(|v| v.1).collect();
            let (d, _, n) = valid[rng.weighted(&weights)];
            let (a, b) = ([xs[cur.0].pos, ys[cur.1].pos], [xs[n.0].pos, ys[n.1].pos]);
            len += (a[0] - b[0]).abs() + (a[1] - b[1]).abs();
            dir = d;
            nodes.push(n);
        }
        if !stuck {
            return nodes;
        }
        if nodes.len() > best.len() {
            best = nodes;
        }
    }
    best
}

pub(super) fn make_blocks(rng: &mut Rng, town: &Town) -> Vec<Block> {
    let nx = town.xs.len() - 1;
    let ny = town.ys.len() - 1;
    let dseed = rng.next_u64() as u32;
    let mut blocks = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let cx = 0.5 * (town.xs[ix].pos + town.xs[ix + 1].pos);
            let cy = 0.5 * (town.ys[iy].pos + town.ys[iy + 1].pos);
            let n = crate::synth::rng::noise2(dseed, (cx / 350.0) as f32, (cy / 350.0) as f32);
            let district = if n < 0.25 {
                District::Downtown
            } else if n < 0.5 {
                District::Residential
            } else {
                District::Campus
            };
            let lot = match district {
                District::Downtown => {
                    if rng.chance(0.5) {
                        Lot::Plaza
                    } else {
                        Lot::Parking
                    }
                }
                District::Residential => {
                    if rng.chance(0.6) {
                        Lot::Lawn
                    } else {
                        Lot::Parking
                    }
                }
                District::Campus => {
                    if rng.chance(0.8) {
                        Lot::Lawn
                    } else {
                        Lot::Plaza
                    }
                }
            };
            // Populated if the block's rectangle comes within 180 m of the route.
            let (x0, x1, y0, y1) = (
                town.xs[ix].pos,
                town.xs[ix + 1].pos,
                town.ys[iy].pos,
                town.ys[iy + 1].pos,
            );
            let near = [
                [x0, y0],
                [x1, y0],
                [x0, y1],
                [x1, y1],
                [cx, cy],
                [cx, y0],
                [cx, y1],
                [x0, cy],
                [x1, cy],
            ]
            .iter()
            .any(|p| town.distance_to_route(p[0], p[1]) < 180.0)
                || town.route_polyline().iter().any(|p| {
                    p[0] >= x0 - 1.0 && p[0] <= x1 + 1.0 && p[1] >= y0 - 1.0 && p[1] <= y1 + 1.0
                });
            blocks.push(Block {
                district,
                lot,
                populated: near,
            });
        }
    }
    blocks
}

pub(super) fn overlaps(a: &[f64; 4], b: &[f64; 4], margin: f64) -> bool {
    a[0] < b[2] + margin && b[0] < a[2] + margin && a[1] < b[3] + margin && b[1] < a[3] + margin
}
