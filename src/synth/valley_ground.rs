//! The valley's ground: the material layout of a point from its position across and along the
//! road ([`Valley::locate`]).
//!
//! Across the road from the centre line (distance a): asphalt to the ragged asphalt edge
//! (lane width + edge line + shoulder, ±0.08 m of 2-D noise at a 1.5 m scale), with the double
//! yellow centre line (0.15 m lines 0.16 m apart) and a solid white edge line 0.15 m wide at
//! the lane edge; a gravel strip (soil with light pebbles, 30–75 % cover); a grass verge,
//! drier towards the road; a concrete ditch 0.6 m wide where the zone has one; then the
//! zone's ground:
//! - forest floor: leaf litter (soil, 2-D noise at 1.5 m) with grass where 2-D noise at a 6 m
//!   scale exceeds 0.6;
//! - a paddy after harvest: dry stubble rows 0.3 m apart on soil, green grass bunds 0.6 m wide
//!   every 25–40 m along the road;
//! - crop rows: green rows 0.45 m wide every 0.9 m along the road on bare soil;
//! - meadow: grass with 2-D noise at a 4 m scale;
//! - a farm yard: stained concrete with patches of bare soil;
//!
//! and forest floor beyond the field or yard and beyond [`super::valley::ROAD_REACH`].
//! Patterns are box-filtered over the pixel footprint as in [`super::ground`].

use super::ground::asphalt;
use super::materials::Family;
use super::pattern::{band, stripes, with_detail, Sample};
use super::rng::{fbm2, noise2, unit32};
use super::valley::{FieldKind, Piece, Valley, ZoneKind, EDGE_LINE};

/// Leaf litter with grass patches.
fn forest_floor(seed: u32, x: f64, y: f64, fp: f64) -> Sample {
    let n = noise2(seed ^ 0xf10, (x / 6.0) as f32, (y / 6.0) as f32) as f64;
    let grass = band(n, 0.6, 1.0, (fp / 6.0 * 0.3).max(1e-4));
    let litter = with_detail(1.5, fp, |d| {
        (noise2(seed ^ 0x11e, (x / 1.5) as f32, (y / 1.5) as f32) - 0.5) * d
    });
    Sample::plain(Family::Soil, 0.5 + litter).overlay(Family::Grass, 0.25, grass)
}

/// The valley ground sample at (x, y), pixel footprints `fpx`, `fpy` (m) along x and y.
pub fn valley_ground(seed: u32, v: &Valley, x: f64, y: f64, fpx: f64, fpy: f64) -> Sample {
    let fp = fpx.max(fpy);
    let Some(rp) = v.locate(x, y) else {
        return forest_floor(seed, x, y, fp);
    };
    let (fp_lat, fp_along) = match v.pieces[rp.piece] {
        Piece::Straight { d, .. } => {
            if d[1] == 0.0 {
                (fpy, fpx)
            } else {
                (fpx, fpy)
            }
        }
        Piece::Arc { .. } => (fp, fp),
    };
    let a = rp.dist;
    let s = rp.s;
    let side = usize::from(rp.lat < 0.0);
    let salt = v.salt ^ (side as u32).wrapping_mul(0x9e37_79b9);
    let rag = if a < v.asphalt_half() + 0.08 + v.gravel_w {
        with_detail(1.5, fp_along, |d| {
            (noise2(salt ^ 0xed6e, (s / 1.5) as f32, 0.5) - 0.5) * 0.16 * d
        }) as f64
    } else {
        0.0
    };
    let edge = v.asphalt_half() + rag;
    if a < edge {
        let mut smp = Sample::plain(
            Family::Asphalt,
            asphalt(seed, v.salt, x, y, s, rp.lat, v.lane_w, fp),
        );
        let paint = if a < 1.0 {
            (band(a, 0.08, 0.23, fp_lat), 1.0)
        } else {
            (band(a, v.lane_w, v.lane_w + EDGE_LINE, fp_lat), 0.0)
        };
        smp = smp.overlay(Family::Paint, paint.1, paint.0);
        return smp;
    }
    let gravel_end = edge + v.gravel_w;
    if a < gravel_end {
        let n = with_detail(0.3, fp, |d| {
            (noise2(seed ^ 0x9a7e, (x / 0.3) as f32, (y / 0.3) as f32) - 0.5) * 0.5 * d
        });
        return Sample::plain(Family::Soil, 0.5).overlay(Family::Concrete, 0.3, 0.55 + n);
    }
    let vb = v.verge_back();
    if a < vb {
        let dry = ((vb - a) / v.verge_w.max(0.1)).clamp(0.0, 1.0) as f32;
        let n = with_detail(2.0, fp, |d| {
            (fbm2(seed ^ 0x6b, (x / 2.0) as f32, (y / 2.0) as f32) - 0.5) * 1.2 * d
        });
        return Sample::plain(Family::Grass, 0.65 - 0.3 * dry + n);
    }
    let z = v.zone(side, s);
    let ditch = if z.ditch { 0.6 } else { 0.0 };
    if a < vb + ditch {
        let joint = stripes(s, 1.0, 0.02, 0.0, fp_along);
        let wall = band(a, vb + 0.08, vb + ditch - 0.08, fp_lat);
        return Sample::plain(Family::Concrete, 0.3 + 0.4 * wall + 0.3 * joint);
    }
    let inside = a < vb + ditch + z.depth;
    match z.kind {
        ZoneKind::Field(kind) if inside => {
            let u = a - vb - ditch;
            match kind {
                FieldKind::Paddy => {
                    let period = 25.0 + 15.0 * unit32(z.salt) as f64;
                    let bund = stripes(s, period, 0.6 / period, 0.0, fp_along)
                        .max(band(u, 0.0, 0.6, fp_lat));
                    let rows = stripes(u, 0.3, 0.5, 0.0, fp_lat);
                    Sample::plain(Family::Grass, 0.15 + 0.65 * bund).overlay(
                        Family::Soil,
                        0.0,
                        (1.0 - bund) * (1.0 - rows) * 0.6,
                    )
                }
                FieldKind::Rows => {
                    let rows = stripes(u, 0.9, 0.5, 0.0, fp_lat);
                    Sample::plain(Family::Soil, 0.0).overlay(Family::Grass, 0.7, rows)
                }
                FieldKind::Meadow => {
                    let n = with_detail(4.0, fp, |d| {
                        (fbm2(seed ^ z.salt, (x / 4.0) as f32, (y / 4.0) as f32) - 0.5) * 1.4 * d
                    });
                    Sample::plain(Family::Grass, 0.45 + n)
                }
            }
        }
        ZoneKind::Farm if inside => {
            let stain = with_detail(3.0, fp, |d| {
                (fbm2(seed ^ 0x7a4d, (x / 3.0) as f32, (y / 3.0) as f32) - 0.5) * d
            });
            let soil = fbm2(seed ^ 0x501, (x / 8.0) as f32, (y / 8.0) as f32) as f64;
            Sample::plain(Family::Concrete, 0.45 + 0.6 * stain).overlay(
                Family::Soil,
                0.0,
                band(soil, 0.6, 1.0, (fp / 8.0 * 0.3).max(1e-4)),
            )
        }
        _ => forest_floor(seed, x, y, fp),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::valley::generate;

    fn family(s: &Sample) -> Family {
        if s.cover > 0.5 {
            s.over
        } else {
            s.base
        }
    }

    #[test]
    fn the_cross_section_is_asphalt_paint_gravel_verge_then_the_roadside() {
        let town = generate(3, 800.0);
        let v = town.valley.as_ref().unwrap();
        // Walk to the right across the middle of the route's first piece.
        let Piece::Straight { a, d, len, .. } = v.pieces[0] else {
            panic!("the road starts straight");
        };
        let c = [a[0] + d[0] * 0.6 * len, a[1] + d[1] * 0.6 * len];
        let right = [d[1], -d[0]];
        let mut seen: Vec<(f64, Family, f32)> = Vec::new();
        let mut lat = 0.0;
        while lat < 20.0 {
            let p = [c[0] + right[0] * lat, c[1] + right[1] * lat];
            let s = valley_ground(town.texture_seed, v, p[0], p[1], 0.0, 0.0);
            let f = family(&s);
            if seen.last().map(|l| l.1) != Some(f) {
                seen.push((lat, f, s.over_mix));
            }
            lat += 0.01;
        }
        let fams: Vec<Family> = seen.iter().map(|q| q.1).collect();
        assert_eq!(fams[0], Family::Asphalt, "{seen:?}");
        // Centre line (yellow), lane, edge line (white), asphalt, gravel, grass.
        assert_eq!(fams[1], Family::Paint, "{seen:?}");
        assert!(
            (seen[1].0 - 0.08).abs() < 0.02 && seen[1].2 == 1.0,
            "{seen:?}"
        );
        let edge = seen
            .iter()
            .find(|q| q.1 == Family::Paint && q.0 > 1.0)
            .unwrap();
        assert!(
            (edge.0 - v.lane_w).abs() < 0.02 && edge.2 == 0.0,
            "{seen:?}"
        );
        let grass = seen.iter().position(|q| q.1 == Family::Grass).unwrap();
        assert!(
            seen[..grass]
                .iter()
                .any(|q| q.1 == Family::Concrete || q.1 == Family::Soil),
            "gravel before the verge: {seen:?}"
        );
        assert!(
            (seen[grass].0 - (v.asphalt_half() + v.gravel_w)).abs() < 0.1,
            "{seen:?}"
        );
        // No paint in the lane between the centre line and the edge line.
        let lane: Vec<_> = seen
            .iter()
            .filter(|q| q.0 > 0.3 && q.0 < v.lane_w - 0.05)
            .collect();
        assert!(lane.iter().all(|q| q.1 == Family::Asphalt), "{seen:?}");
    }
}
