//! The procedural town: a street grid, a route along it, and the static objects that line the
//! streets (buildings, kerbs, trees, poles, lamps, signals, signs, hedges and low walls).
//!
//! The town is a "Manhattan" grid with irregular block sizes (70–150 m): streets of constant x
//! and of constant y, each with its own cross-section (1 or 2 lanes per direction, lane width,
//! optional parking lanes, a grass verge, a paved or concrete sidewalk, street trees, street
//! lights). Blocks belong to one of three districts chosen by smooth noise over the town
//! (downtown: continuous frontages of 3–10 floors with shopfronts; residential: 2–5 floors
//! with gaps, hedges and trees; campus: large 3–6-floor buildings set back behind lawns). The
//! route is a self-avoiding walk over the grid's intersections (straight on with probability
//! 0.55, else a turn), long enough for the requested length. Everything is axis-aligned, which
//! keeps the ray caster and the renderer exact and fast; variety comes from the block sizes,
//! cross-sections, districts and facade styles. Only blocks within 180 m of the route are
//! populated.
//!
//! One concern a module: [`model`] (the types), [`streets`] (grid, route, blocks),
//! [`buildings`], [`furniture`] (trees, hedges, kerbs, poles, lamps, signals, signs);
//! [`generate`] builds a town from them in a fixed order of random draws.

mod buildings;
mod furniture;
mod model;
mod streets;

pub use model::{
    Axis, Building, CentreLine, FacadeStyle, Lot, Primitive, Shape, Street, Surface, Town, Tree,
    KERB, PARKING_W,
};
pub use streets::{nearest_street, point_segment_distance, polyline_distance};

use super::rng::{hash, Rng};
use buildings::{facade_units, place_buildings};
use furniture::{kerbs_of_block, place_hedges, place_lot_trees, street_furniture};
use streets::{make_blocks, route_walk, street_lines};

/// Generates the town for `seed`, with a route of at least `length_m` metres.
pub fn generate(seed: u64, length_m: f64) -> Town {
    let mut rng = Rng::new(seed, 0x70_77_6e);
    let half_extent = length_m * 0.5 + 400.0;
    let xs = street_lines(&mut rng, Axis::AlongY, half_extent);
    let ys = street_lines(&mut rng, Axis::AlongX, half_extent);
    let route_nodes = route_walk(&mut rng, &xs, &ys, length_m);
    let texture_seed = (hash(&[seed, 0x7e7]) >> 32) as u32;
    let route_points = route_nodes
        .iter()
        .map(|&(i, j)| [xs[i].pos, ys[j].pos])
        .collect();
    let mut town = Town {
        xs,
        ys,
        blocks: Vec::new(),
        route_nodes,
        route_points,
        buildings: Vec::new(),
        trees: Vec::new(),
        primitives: Vec::new(),
        texture_seed,
        corner_radius: 14.0,
        valley: None,
    };
    town.blocks = make_blocks(&mut rng, &town);
    populate(&mut rng, &mut town);
    town
}

/// Places buildings, trees, kerbs, poles and the rest in every populated block.
fn populate(rng: &mut Rng, town: &mut Town) {
    let nx = town.xs.len() - 1;
    let ny = town.ys.len() - 1;
    let mut footprints: Vec<[f64; 4]> = Vec::new();
    let mut prims: Vec<Primitive> = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let block = town.blocks[ix + iy * nx];
            if !block.populated {
                continue;
            }
            let (sw, se) = (&town.xs[ix], &town.xs[ix + 1]);
            let (ss, sn) = (&town.ys[iy], &town.ys[iy + 1]);
            let inner = [
                sw.pos + sw.reserve_half(),
                ss.pos + ss.reserve_half(),
                se.pos - se.reserve_half(),
                sn.pos - sn.reserve_half(),
            ];
            if inner[2] - inner[0] < 12.0 || inner[3] - inner[1] < 12.0 {
                continue;
            }
            place_buildings(rng, town, block.district, inner, &mut footprints);
            place_lot_trees(rng, town, block.district, inner, &footprints);
            place_hedges(rng, block.district, inner, &footprints, &mut prims);
            kerbs_of_block(town, ix, iy, &mut prims);
        }
    }
    street_furniture(rng, town, &footprints, &mut prims);
    facade_units(rng, town, &mut prims);
    // Buildings and trees become primitives.
    for (i, b) in town.buildings.iter().enumerate() {
        prims.push(Primitive {
            shape: Shape::Box {
                lo: [b.footprint[0], b.footprint[1], 0.0],
                hi: [b.footprint[2], b.footprint[3], b.height],
            },
            surface: Surface::Building(i as u32),
        });
    }
    for (i, t) in town.trees.iter().enumerate() {
        prims.push(Primitive {
            shape: Shape::Cylinder {
                c: [t.x, t.y],
                r: t.trunk_r,
                z0: 0.0,
                z1: t.canopy_z,
            },
            surface: Surface::Trunk,
        });
        prims.push(Primitive {
            shape: Shape::Spheroid {
                c: [t.x, t.y, t.canopy_z],
                a: t.canopy_a,
                b: t.canopy_b,
            },
            surface: Surface::Canopy(i as u32),
        });
    }
    town.primitives = prims;
}

#[cfg(test)]
mod tests {
    use super::streets::overlaps;
    use super::*;

    #[test]
    fn route_is_long_enough_and_self_avoiding() {
        for seed in 0..5 {
            let town = generate(seed, 1000.0);
            let poly = town.route_polyline();
            let len: f64 = poly
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).abs() + (w[1][1] - w[0][1]).abs())
                .sum();
            assert!(len >= 1000.0, "seed {seed}: {len}");
            let mut nodes = town.route_nodes.clone();
            nodes.sort();
            nodes.dedup();
            assert_eq!(nodes.len(), town.route_nodes.len());
            assert!(
                town.buildings.len() > 30,
                "seed {seed}: {}",
                town.buildings.len()
            );
            assert!(town.trees.len() > 30, "seed {seed}: {}", town.trees.len());
        }
    }

    #[test]
    fn buildings_do_not_overlap_and_stay_off_the_streets() {
        let town = generate(3, 800.0);
        for (i, a) in town.buildings.iter().enumerate() {
            for b in &town.buildings[i + 1..] {
                assert!(!overlaps(&a.footprint, &b.footprint, 0.0));
            }
            let cx = 0.5 * (a.footprint[0] + a.footprint[2]);
            let cy = 0.5 * (a.footprint[1] + a.footprint[3]);
            let (ix, dx) = nearest_street(&town.xs, cx);
            let (iy, dy) = nearest_street(&town.ys, cy);
            assert!(
                dx.abs() > town.xs[ix].carriage_half() || dy.abs() > town.ys[iy].carriage_half()
            );
        }
    }

    #[test]
    fn same_seed_same_town() {
        let a = generate(11, 600.0);
        let b = generate(11, 600.0);
        assert_eq!(a.route_nodes, b.route_nodes);
        assert_eq!(a.primitives.len(), b.primitives.len());
        assert_eq!(a.primitives[5].shape, b.primitives[5].shape);
        let c = generate(12, 600.0);
        assert_ne!(a.route_nodes, c.route_nodes);
    }
}
