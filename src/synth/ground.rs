//! The ground's material layout: carriageway (asphalt with patches, repairs, wheel tracks,
//! centre lines, lane lines, edge lines, parking bays, zebra crossings, stop lines and
//! manhole lids), kerb, grass verge, sidewalk (pavers in running bond or concrete slabs) and
//! the block's open ground (lawn, plaza or a parking lot with bays).
//!
//! Dimensions follow common Korean/European practice: lane lines 0.15 m wide, dashed 3 m on
//! 6 m off; double yellow centre lines 0.15 m each, 0.16 m apart; zebra stripes 0.5 m on
//! 0.5 m off over 3.5 m; stop line 0.45 m; parking bays 6 m; manhole lids 0.7 m across.

use super::floor::floor_f64;
use super::materials::Family;
use super::pattern::{band, detail, disc, stripes, with_detail, Sample};
use super::rng::{fbm2, hash32, noise2, unit32};
use super::scene::{nearest_street, Axis, CentreLine, Lot, Street, Town, KERB};

/// Asphalt texture: large patches of aged/fresh surface, rectangular repairs, utility-trench
/// strips, crack-seal lines (black tar, the darkest variant) and faint wheel tracks.
#[allow(clippy::too_many_arguments)]
pub(super) fn asphalt(
    seed: u32,
    salt: u32,
    x: f64,
    y: f64,
    along: f64,
    lat: f64,
    lane_w: f64,
    fp: f64,
) -> f32 {
    let mut mix = 0.3
        + with_detail(6.0, fp, |d| {
            0.5 * (fbm2(seed ^ 0x51, (x / 6.0) as f32, (y / 6.0) as f32) - 0.5) * 2.0 * d
        });
    // Repairs: one candidate rectangle per 11 m of street.
    let cell = floor_f64(along / 11.0);
    let h = hash32(salt ^ hash32(cell as i32 as u32 ^ 0x9e37));
    if h.is_multiple_of(3) {
        let u0 = cell * 11.0 + 1.0 + unit32(h) as f64 * 5.0;
        let len = 1.2 + unit32(hash32(h)) as f64 * 4.5;
        let l0 = (unit32(hash32(h ^ 7)) as f64 - 0.5) * 2.0 * lane_w;
        let wid = 0.7 + unit32(hash32(h ^ 9)) as f64 * 1.8;
        let cov = band(along, u0, u0 + len, fp) * band(lat, l0, l0 + wid, fp);
        let target = if h & 0x40 != 0 { 0.95 } else { 0.05 };
        mix += cov * (target - mix);
    }
    // Utility trenches: long narrow strips, one candidate per 60 m.
    let cell = floor_f64(along / 60.0);
    let h = hash32(salt ^ 0x7e ^ hash32(cell as i32 as u32));
    if h.is_multiple_of(2) {
        let u0 = cell * 60.0 + unit32(h) as f64 * 30.0;
        let len = 8.0 + unit32(hash32(h)) as f64 * 25.0;
        let l0 = (unit32(hash32(h ^ 3)) as f64 - 0.5) * 1.6 * lane_w;
        let cov = band(along, u0, u0 + len, fp) * band(lat, l0, l0 + 0.6, fp);
        mix += cov * (0.9 - mix);
    }
    // Crack seals: thin tar lines along a level set of a noise field.
    let crack = with_detail(0.4, fp, |d| {
        let n = fbm2(seed ^ 0xc4ac, (x / 3.5) as f32, (y / 3.5) as f32) as f64;
        band(n, 0.495, 0.505, (fp / 3.5 * 0.6).max(1e-4)) * d
    });
    mix += crack * (1.0 - mix);
    // Faint polished wheel tracks 0.75 m either side of each lane centre.
    let in_lane = (lat.abs() / lane_w).fract() * lane_w - 0.5 * lane_w;
    mix -= 0.06 * band(in_lane.abs(), 0.55, 0.95, fp);
    mix.clamp(0.0, 1.0)
}

/// Coverage of a straight-ahead arrow in a lane: shaft 0.15 m × 3 m, head 0.9 m wide × 1.5 m,
/// tip towards the intersection. `l` is the offset from the lane centre, `c` the distance
/// from the intersection's carriageway edge.
fn arrow(l: f64, c: f64, fp_lat: f64, fp_along: f64) -> f32 {
    let shaft = band(l, -0.075, 0.075, fp_lat) * band(c, 13.5, 16.5, fp_along);
    let head = if (12.0..=13.5).contains(&c) {
        let hw = 0.45 * (c - 12.0) / 1.5;
        band(l, -hw, hw, fp_lat)
    } else {
        0.0
    };
    (shaft + head * band(c, 12.0, 13.5, fp_along)).min(1.0)
}

/// A point on the carriageway of `st`; `lat` is the signed offset from its centre line,
/// `along` the coordinate along it, `cross` the distance beyond the nearest crossing
/// carriageway (negative inside the intersection), `side` the sign of the offset from that
/// crossing street (which end of the block the point is at).
#[allow(clippy::too_many_arguments)]
fn carriageway(
    seed: u32,
    st: &Street,
    lat: f64,
    along: f64,
    cross: f64,
    side: f64,
    x: f64,
    y: f64,
    fp_lat: f64,
    fp_along: f64,
) -> Sample {
    let salt = (st.salt >> 16) as u32;
    let fp = fp_lat.max(fp_along);
    let mut s = Sample::plain(
        Family::Asphalt,
        asphalt(seed, salt, x, y, along, lat, st.lane_w, fp),
    );
    if cross < 0.0 {
        return s;
    }
    let a = lat.abs();
    let lanes_w = st.lanes as f64 * st.lane_w;
    // Right-hand traffic: on a street along y the lanes at lat > 0 carry +y traffic; along x
    // the lanes at lat < 0 carry +x traffic. A lane approaches the crossing ahead of it.
    let approach = match st.axis {
        Axis::AlongY => lat * side < 0.0,
        Axis::AlongX => lat * side > 0.0,
    };
    if (1.0..=4.6).contains(&cross) {
        // Zebra crossing: stripes across the street, 0.5 m on, 0.5 m off.
        let c = stripes(lat, 1.0, 0.5, 0.25, fp_lat)
            * band(cross, 1.0, 4.5, fp_along)
            * band(a, 0.0, lanes_w - 0.2, fp_lat);
        return s.overlay(Family::Paint, 0.0, c);
    }
    if (5.0..=5.6).contains(&cross) && approach {
        let c = band(cross, 5.05, 5.5, fp_along) * band(a, 0.2, lanes_w, fp_lat);
        s = s.overlay(Family::Paint, 0.0, c);
    }
    if cross > 5.0 {
        match st.centre {
            CentreLine::DoubleYellow => {
                let c = band(a, 0.08, 0.23, fp_lat);
                s = s.overlay(Family::Paint, 1.0, c);
            }
            CentreLine::DashedWhite => {
                let phase = (st.salt % 97) as f64 * 0.1;
                let c =
                    band(a, 0.0, 0.075, fp_lat) * stripes(along, 9.0, 1.0 / 3.0, phase, fp_along);
                s = s.overlay(Family::Paint, 0.0, c);
            }
        }
        for k in 1..st.lanes {
            let p = k as f64 * st.lane_w;
            let phase = (st.salt % 89) as f64 * 0.1;
            let c = band(a, p - 0.075, p + 0.075, fp_lat)
                * stripes(along, 9.0, 1.0 / 3.0, phase, fp_along);
            s = s.overlay(Family::Paint, 0.0, c);
        }
        if approach && (12.0..=16.5).contains(&cross) {
            for k in 0..st.lanes {
                let lc = (k as f64 + 0.5) * st.lane_w;
                s = s.overlay(Family::Paint, 0.0, arrow(a - lc, cross, fp_lat, fp_along));
            }
        }
        if st.parking {
            let c = band(a, lanes_w, lanes_w + 0.15, fp_lat);
            s = s.overlay(Family::Paint, 0.0, c);
            if a > lanes_w + 0.15 {
                let phase = (st.salt % 53) as f64 * 0.1;
                let c = stripes(along, 6.0, 0.12 / 6.0, phase, fp_along);
                s = s.overlay(Family::Paint, 0.0, c);
            }
        }
    }
    // Drain gratings 0.4 × 0.9 m at the kerb, one candidate per 25 m and side.
    let cell = floor_f64(along / 25.0);
    let h = hash32(salt ^ 0xd7a ^ hash32(cell as i32 as u32));
    if h.is_multiple_of(2) {
        let cu = cell * 25.0 + 3.0 + unit32(h) as f64 * 19.0;
        let edge = st.carriage_half();
        let c = band(along, cu, cu + 0.9, fp_along) * band(a, edge - 0.45, edge - 0.05, fp_lat);
        s = s.overlay(Family::Iron, 0.0, c);
    }
    // Manhole lids: at most one per 23 m of street, in a lane.
    let cell = floor_f64(along / 23.0);
    let h = hash32(salt ^ 0xa11 ^ hash32(cell as i32 as u32));
    if h.is_multiple_of(2) {
        let cu = cell * 23.0 + 4.0 + unit32(h) as f64 * 15.0;
        let side = if h & 0x100 != 0 { 1.0 } else { -1.0 };
        let cl = side * st.lane_w * (0.5 + 0.3 * (unit32(hash32(h)) as f64 - 0.5));
        let d = ((along - cu).powi(2) + (lat - cl).powi(2)).sqrt();
        let c = disc(d, 0.35, fp);
        s = s.overlay(Family::Iron, 0.5, c);
    }
    s
}

fn sidewalk(seed: u32, st: &Street, lat_in: f64, along: f64, fp_lat: f64, fp_along: f64) -> Sample {
    let fp = fp_lat.max(fp_along);
    match st.sidewalk {
        Family::Pavers => {
            // Pavers 0.2 × 0.1 m in running bond; joints 1 cm, per-paver colour.
            let row = floor_f64(lat_in / 0.1);
            let off = if (row as i64) % 2 == 0 { 0.0 } else { 0.1 };
            let col = floor_f64((along + off) / 0.2);
            let h = hash32(seed ^ hash32(row as i64 as u32 ^ hash32(col as i64 as u32)));
            let paver = 0.3 + 0.6 * unit32(h);
            let d = detail(0.2, fp);
            let joint = 1.0
                - (1.0 - stripes(lat_in, 0.1, 0.1, -0.005, fp_lat))
                    * (1.0 - stripes(along + off, 0.2, 0.05, -0.005, fp_along));
            let mean = 0.55;
            let mix = mean + d * ((paver - mean) * (1.0 - joint) + (0.1 - mean) * joint);
            Sample::plain(Family::Pavers, mix)
        }
        _ => {
            // Concrete slabs 1.5 m with dark joints and stains.
            let joint = 1.0
                - (1.0 - stripes(lat_in, 1.5, 0.01, -0.0075, fp_lat))
                    * (1.0 - stripes(along, 1.5, 0.01, -0.0075, fp_along));
            let stain = with_detail(2.0, fp, |d| {
                (fbm2(seed ^ 0x77, (lat_in / 2.0) as f32, (along / 2.0) as f32) - 0.5) * d
            });
            Sample::plain(Family::Concrete, 0.35 + 0.5 * stain + 0.6 * joint)
        }
    }
}

fn lot(seed: u32, town: &Town, x: f64, y: f64, fp: f64) -> Sample {
    let kind = town.block_at(x, y).map(|b| b.lot).unwrap_or(Lot::Lawn);
    match kind {
        Lot::Lawn => {
            let n = with_detail(4.0, fp, |d| {
                (fbm2(seed ^ 0x6a, (x / 4.0) as f32, (y / 4.0) as f32) - 0.5) * 1.6 * d
            });
            Sample::plain(Family::Grass, 0.5 + n)
        }
        Lot::Plaza => {
            let joint = 1.0
                - (1.0 - stripes(x, 0.6, 0.02, 0.0, fp)) * (1.0 - stripes(y, 0.6, 0.02, 0.0, fp));
            let n = noise2(seed ^ 0x3c, (x / 3.0) as f32, (y / 3.0) as f32) - 0.5;
            Sample::plain(
                Family::Pavers,
                0.4 + 0.4 * n * detail(3.0, fp) - 0.3 * joint,
            )
        }
        Lot::Parking => {
            let base = 0.3
                + 0.5
                    * (fbm2(seed ^ 0x52, (x / 5.0) as f32, (y / 5.0) as f32) - 0.5)
                    * detail(5.0, fp);
            let c = stripes(x, 2.5, 0.12 / 2.5, 0.0, fp) * stripes(y, 6.0, 5.0 / 6.0, 0.5, fp);
            Sample::plain(Family::Asphalt, base).overlay(Family::Paint, 0.0, c)
        }
    }
}

/// The ground sample at (x, y), with pixel footprints `fpx`, `fpy` (m) along x and y (in a
/// valley, [`super::valley_ground::valley_ground`]).
pub fn ground_sample(town: &Town, x: f64, y: f64, fpx: f64, fpy: f64) -> Sample {
    let seed = town.texture_seed;
    if let Some(v) = &town.valley {
        return super::valley_ground::valley_ground(seed, v, x, y, fpx, fpy);
    }
    let (i, dx) = nearest_street(&town.xs, x);
    let (j, dy) = nearest_street(&town.ys, y);
    let (sx, sy) = (&town.xs[i], &town.ys[j]);
    let ex = dx.abs() - sx.carriage_half();
    let ey = dy.abs() - sy.carriage_half();
    if ex < 0.0 && ey < 0.0 {
        let salt = ((sx.salt ^ sy.salt) >> 16) as u32;
        let fp = fpx.max(fpy);
        return Sample::plain(
            Family::Asphalt,
            asphalt(seed, salt, x, y, x + y, dx, sx.lane_w, fp),
        );
    }
    if ex < 0.0 {
        return carriageway(seed, sx, dx, y, ey, dy.signum(), x, y, fpx, fpy);
    }
    if ey < 0.0 {
        return carriageway(seed, sy, dy, x, ex, dx.signum(), x, y, fpy, fpx);
    }
    let (st, e, along, fp_lat, fp_along) = if ex <= ey {
        (sx, ex, y, fpx, fpy)
    } else {
        (sy, ey, x, fpy, fpx)
    };
    if e < KERB {
        return Sample::plain(Family::Concrete, 0.3);
    }
    let e2 = e - KERB;
    if e2 < st.verge_w {
        let n = with_detail(2.0, fp_lat.max(fp_along), |d| {
            (fbm2(seed ^ 0x6b, (x / 2.0) as f32, (y / 2.0) as f32) - 0.5) * 1.2 * d
        });
        return Sample::plain(Family::Grass, 0.55 + n);
    }
    let e3 = e2 - st.verge_w;
    if e3 < st.sidewalk_w {
        return sidewalk(seed ^ (st.salt as u32), st, e3, along, fp_lat, fp_along);
    }
    lot(seed, town, x, y, fpx.max(fpy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::generate;

    #[test]
    fn street_cross_section_is_laid_out_in_order() {
        let town = generate(5, 600.0);
        // Walk east from a point on a y-street's centre, between two cross streets.
        let st = &town.xs[town.xs.len() / 2];
        let mid_y = 0.5 * (town.ys[1].pos + town.ys[2].pos);
        let mut seen = Vec::new();
        let mut x = st.pos + 0.5;
        while x < st.pos + st.reserve_half() - 0.05 {
            let s = ground_sample(&town, x, mid_y, 0.0, 0.0);
            let f = if s.cover > 0.5 { s.over } else { s.base };
            if seen.last() != Some(&f) {
                seen.push(f);
            }
            x += 0.05;
        }
        assert_eq!(seen.first(), Some(&Family::Asphalt), "{seen:?}");
        assert!(seen.contains(&Family::Concrete), "{seen:?}");
        assert!(seen.contains(&st.sidewalk), "{seen:?}");
        let concrete = seen.iter().position(|f| *f == Family::Concrete).unwrap();
        let asphalt_last = seen.iter().rposition(|f| *f == Family::Asphalt).unwrap();
        assert!(asphalt_last < concrete, "{seen:?}");
    }

    #[test]
    fn markings_exist_and_fade_with_distance() {
        let town = generate(5, 600.0);
        let st = &town.xs[town.xs.len() / 2];
        let y0 = 0.5 * (town.ys[1].pos + town.ys[2].pos);
        // Scan across the carriageway: some paint near, averaged coverage at a big footprint.
        let mut paint = 0;
        let mut x = st.pos - st.carriage_half();
        while x < st.pos + st.carriage_half() {
            let s = ground_sample(&town, x, y0, 0.0, 0.0);
            if s.cover > 0.5 && s.over == Family::Paint {
                paint += 1;
            }
            x += 0.01;
        }
        assert!(paint > 10, "no markings across the street");
        let far = ground_sample(&town, st.pos + 0.15, y0, 5.0, 5.0);
        assert!(far.cover < 0.2, "{far:?}");
    }
}
