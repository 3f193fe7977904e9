//! The valley: a two-lane rural road through forested hills, the synthetic counterpart of
//! STheReO's Valley sequences (a wooded valley road at the foot of a forested mountain near
//! Daejeon, about 36.345° N, 127.290° E: vegetation-dominated, few buildings, hills in view;
//! in the real thermal frames the sky fills roughly 14–21 % of the frame).
//!
//! Layout, everything drawn from the seed:
//! - **Road.** A polyline of axis-aligned legs V₀ … V_{m+1}, the first heading in one of the
//!   four directions, the turns alternating left and right (a staircase, which cannot meet
//!   itself). The driven route starts at S, 60 m after V₀, runs through the corners V₁ …
//!   V_{m−1} and ends at E, 100–220 m before the corner V_m; the road goes on through V_m
//!   for 320 m more, so the end of the route looks at a bend, not at the end of the road.
//!   Route legs are 220–380 m (the last one whatever is left, at least 120 m), so that the
//!   route's polyline minus what its rounded corners cut ((2 − π/2)·R each) is at least the
//!   requested length. Corners are circular arcs of radius R = 35 m, exactly the arcs the
//!   driven path takes ([`super::traversal::Path`] with [`CORNER_RADIUS`]).
//! - **Cross-section** (one per valley): one lane each way, 3.0–3.3 m wide, a double yellow
//!   centre line, solid white edge lines 0.15 m wide at the lane edges, a paved shoulder of
//!   0.3–0.9 m beyond, a gravel strip of 0.3–0.7 m, a grass verge of 0.5–1.8 m; no kerb, no
//!   sidewalk, no parking (the layout of the ground: [`super::valley_ground`]).
//! - **Roadside zones.** Each side of the road is cut along the road into zones: forest
//!   (80–350 m); after a forest, with probability 0.7, a field (30–110 m; a rice paddy after
//!   harvest, crop rows or meadow with probabilities 0.5, 0.25, 0.25, 35–100 m deep, forest
//!   behind it) or, with probability 0.35 where the zone lies beside a straight leg and at most
//!   once per 700 m of route, a farmstead instead (50–90 m: a yard 22–34 m deep with 1–3
//!   buildings facing the road, a farmhouse of 1–2 floors in render or brick and metal-clad
//!   sheds, and up to two yard trees), else more forest. A zone has a concrete ditch 0.6 m
//!   wide at the back of the verge with probability 0.4.
//! - **Forest edge.** The forest starts 0.3–2 m behind the verge (and the ditch), varying
//!   along the road with 2-D noise at a 30 m scale, or 1 m behind a field or yard. Trees
//!   stand on a jittered 4.8 m grid from there to 10 m deeper, kept with probability 0.85,
//!   except in clearings where 2-D noise at a 45 m scale is below 0.22: 30 % conifers
//!   (crowns 1.5–2.8 m in radius, 1.8–2.6 times as deep), the others broadleaf (2.5–5 m,
//!   0.9–1.4 times as deep), crowns starting 1.5–5 m up in the outer 6 m and 4–10 m up
//!   behind, so trees are 6.5–24 m tall; a crown that would reach over the asphalt starts at
//!   4.5 m or higher. The crowns of the outer 4 m are porous canopies; those behind them are
//!   opaque foliage. Shrubs (0.6–1.5 m, opaque foliage, no trunk) line the forest edge every
//!   2.6 m with probability 0.55, on the verge at most.
//! - **Forest interior.** Behind the band of trees, 8 m behind the forest edge, the forest is
//!   a row of opaque foliage domes ([`Surface::Foliage`]: spheroids centred on the ground,
//!   radius 7–10 m, 9–15 m tall) every 0.9 radius along the road, except in clearings; so a
//!   ray through the gaps of the edge's crowns ends on foliage, as in a real forest edge.
//!   Only trees and domes within 280 m of the route are placed.
//! - **Roadside objects.** Concrete utility poles (10–11 m, with a cross-arm) every 45–55 m
//!   along one side of a straight leg with probability 0.7; a curve-warning sign 70–110 m
//!   before each corner; a sign every 300–500 m; galvanised guard rails (posts every 4 m)
//!   along fields beside straight legs with probability 0.35; concrete retaining walls
//!   (1.2–2.5 m high, 30–120 m long) at the back of the verge along forest zones beside
//!   straight legs with probability 0.25.
//! - **Hills.** Forested hills are opaque foliage spheroids with a vertical axis whose centre
//!   lies below the ground (z_c = −0.3·b), so that each is a dome 0.7·b high: along both
//!   sides of every leg every 250–500 m, their equator 120–400 m from the leg
//!   (a = 200–500 m, b = 100–300 m: 70–210 m high), and a spur beyond every corner and beyond
//!   the road's end, on the line of the leg that arrives there, its equator 100–300 m beyond
//!   (a = 250–600 m, b = 120–300 m). A hill is shrunk (a and b alike) until its equator keeps
//!   60 m from the road's centre line, and dropped if that leaves a < 50 m; no tree stands
//!   inside a hill's foot. Hills are drawn out to 3 km ([`super::render::HILL_RANGE`]), the
//!   rest of the world to 300 m.
//!
//! The route is a [`Town`] like the street grid's: `xs` and `ys` are the distinct x and y
//! coordinates of the route's points (sorted; each with the valley's cross-section as its
//! [`Street`]), `route_nodes` index them, and the ground, trees and objects are laid out from
//! [`Valley`] along the road's real centre line, not from the grid.

use std::f64::consts::{FRAC_PI_2, TAU};

use super::materials::Family;
use super::rng::{hash, noise2, Rng};
use super::scene::{
    polyline_distance, Axis, Building, CentreLine, FacadeStyle, Primitive, Shape, Street, Surface,
    Town, Tree,
};

/// Radius of the road's corners, m.
pub const CORNER_RADIUS: f64 = 35.0;
/// Width of the edge lines, m.
pub const EDGE_LINE: f64 = 0.15;
/// Distance behind the start of the route where the road begins, m.
const ROAD_BEFORE: f64 = 60.0;
/// Length of the road beyond the bend that follows the end of the route, m.
const ROAD_AFTER: f64 = 320.0;
/// Depth of the band of single trees in front of the forest's interior, m.
pub const EDGE_BAND: f64 = 8.0;
/// Trees in the outer `FRONT_ROW` metres of the forest have porous canopies; the crowns behind
/// them are opaque foliage (rays through the front crowns' gaps meet them).
pub const FRONT_ROW: f64 = 4.0;
/// Trees stand from the forest edge to this far behind it (the last ones reach into the
/// forest mass), m.
pub const FOREST_DEPTH: f64 = EDGE_BAND + 2.0;
/// Trees are placed within this distance of the route, m.
const TREE_REACH: f64 = 280.0;
/// Points farther than this from the road are "far" (forest floor), m.
pub const ROAD_REACH: f64 = 150.0;
/// A hill's equator keeps this distance from the road's centre line, m.
const HILL_CLEARANCE: f64 = 60.0;
/// Cell size of the road's piece index, m.
const INDEX_CELL: f64 = 100.0;

/// A piece of the road's centre line: a straight part of a leg or a corner arc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// From `a` along the unit direction `d` for `len` metres.
    Straight {
        /// Start.
        a: [f64; 2],
        /// Unit direction of travel.
        d: [f64; 2],
        /// Length, m.
        len: f64,
        /// Road arc length at `a`.
        s0: f64,
    },
    /// A quarter circle about `c` of radius `r`, starting at angle `a0` (rad, from +x) and
    /// turning by π/2 in the sense of `turn` (+1 counter-clockwise: a left turn; −1 a right).
    Arc {
        /// Centre.
        c: [f64; 2],
        /// Radius, m.
        r: f64,
        /// Start angle, rad.
        a0: f64,
        /// +1 left, −1 right.
        turn: f64,
        /// Road arc length at the start.
        s0: f64,
    },
}

/// Where a point lies relative to the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadPoint {
    /// Road arc length of the nearest centre-line point, m (from V₀).
    pub s: f64,
    /// Signed offset from the centre line, m, positive to the right of the direction of
    /// travel.
    pub lat: f64,
    /// Distance to the centre line, m (|lat| except beyond the road's two ends).
    pub dist: f64,
    /// Index of the nearest piece.
    pub piece: usize,
}

impl Piece {
    /// (distance, s, lat) of `p` relative to this piece; `None` for a point outside an arc's
    /// angular range (the neighbouring straight pieces are nearer there) or, for an arc, at
    /// least `beat` away from its circle (a nearer piece is known).
    #[inline]
    fn locate(&self, p: [f64; 2], beat: f64) -> Option<(f64, f64, f64)> {
        match *self {
            Piece::Straight { a, d, len, s0 } => {
                let (rx, ry) = (p[0] - a[0], p[1] - a[1]);
                let u = rx * d[0] + ry * d[1];
                let lat = rx * d[1] - ry * d[0];
                let uc = u.clamp(0.0, len);
                let du = u - uc;
                Some(((du * du + lat * lat).sqrt(), s0 + uc, lat))
            }
            Piece::Arc { c, r, a0, turn, s0 } => {
                let (rx, ry) = (p[0] - c[0], p[1] - c[1]);
                let rho = (rx * rx + ry * ry).sqrt();
                if (rho - r).abs() >= beat {
                    return None;
                }
                // φ − a0 lies in [−2π, 2π]: one turn brings w into [0, 2π).
                let mut w = turn * (ry.atan2(rx) - a0);
                if w < 0.0 {
                    w += TAU;
                }
                if w > FRAC_PI_2 {
                    return None;
                }
                let lat = turn * (rho - r);
                Some(((rho - r).abs(), s0 + r * w, lat))
            }
        }
    }

    /// The road arc length at the piece's end.
    pub fn s_end(&self) -> f64 {
        match *self {
            Piece::Straight { len, s0, .. } => s0 + len,
            Piece::Arc { r, s0, .. } => s0 + r * FRAC_PI_2,
        }
    }

    /// Bounding box [x0, y0, x1, y1] of the centre line.
    fn bounds(&self) -> [f64; 4] {
        match *self {
            Piece::Straight { a, d, len, .. } => {
                let b = [a[0] + d[0] * len, a[1] + d[1] * len];
                [
                    a[0].min(b[0]),
                    a[1].min(b[1]),
                    a[0].max(b[0]),
                    a[1].max(b[1]),
                ]
            }
            Piece::Arc { c, r, .. } => [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
        }
    }

    /// The centre-line point at road arc length `s` (clamped to the piece).
    pub fn point(&self, s: f64) -> [f64; 2] {
        match *self {
            Piece::Straight { a, d, len, s0 } => {
                let u = (s - s0).clamp(0.0, len);
                [a[0] + d[0] * u, a[1] + d[1] * u]
            }
            Piece::Arc { c, r, a0, turn, s0 } => {
                let w = ((s - s0) / r).clamp(0.0, FRAC_PI_2);
                let ang = a0 + turn * w;
                [c[0] + r * ang.cos(), c[1] + r * ang.sin()]
            }
        }
    }
}

/// What lies beside the road along one zone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZoneKind {
    /// Forest from its edge.
    Forest,
    /// A field, forest behind it.
    Field(FieldKind),
    /// A farmstead's yard with buildings, forest behind it.
    Farm,
}

/// The crop of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// A rice paddy after harvest: stubble rows 0.3 m apart, earth bunds every 25–40 m.
    Paddy,
    /// Crop rows 0.9 m apart on bare soil.
    Rows,
    /// Meadow grass.
    Meadow,
}

/// A stretch of one side of the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zone {
    /// Road arc length where it starts, m.
    pub s0: f64,
    /// Road arc length where it ends, m.
    pub s1: f64,
    /// What is there.
    pub kind: ZoneKind,
    /// Depth of the field or yard behind the verge (0 for forest), m.
    pub depth: f64,
    /// A concrete ditch at the back of the verge.
    pub ditch: bool,
    /// A random word for textures.
    pub salt: u32,
}

/// The valley's road and roadside layout (see the module documentation).
#[derive(Clone, Debug)]
pub struct Valley {
    /// The road's vertices V₀ … V_{m+1}.
    pub road_points: Vec<[f64; 2]>,
    /// The road's centre line, in order.
    pub pieces: Vec<Piece>,
    /// Road arc lengths of the route's start S and end E.
    pub route_s: (f64, f64),
    /// Lane width, m.
    pub lane_w: f64,
    /// Paved shoulder beyond the edge line, m.
    pub shoulder_w: f64,
    /// Gravel strip beyond the asphalt, m.
    pub gravel_w: f64,
    /// Grass verge beyond the gravel, m.
    pub verge_w: f64,
    /// Zones of the right side (index 0) and the left side (index 1), in order along the road.
    pub sides: [Vec<Zone>; 2],
    /// A random word for textures.
    pub salt: u32,
    index: PieceIndex,
}

/// A uniform grid of cells listing the pieces within [`ROAD_REACH`] of each cell.
#[derive(Clone, Debug)]
struct PieceIndex {
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u16>,
}

impl PieceIndex {
    fn new(pieces: &[Piece]) -> Self {
        let mut bb = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in pieces {
            let b = p.bounds();
            bb = [
                bb[0].min(b[0]),
                bb[1].min(b[1]),
                bb[2].max(b[2]),
                bb[3].max(b[3]),
            ];
        }
        let x0 = bb[0] - ROAD_REACH - INDEX_CELL;
        let y0 = bb[1] - ROAD_REACH - INDEX_CELL;
        let nx = ((bb[2] + ROAD_REACH + INDEX_CELL - x0) / INDEX_CELL).ceil() as usize;
        let ny = ((bb[3] + ROAD_REACH + INDEX_CELL - y0) / INDEX_CELL).ceil() as usize;
        let mut lists: Vec<Vec<u16>> = vec![Vec::new(); nx * ny];
        for (k, p) in pieces.iter().enumerate() {
            let b = p.bounds();
            let i0 = ((b[0] - ROAD_REACH - x0) / INDEX_CELL).floor().max(0.0) as usize;
            let i1 = (((b[2] + ROAD_REACH - x0) / INDEX_CELL).floor() as usize).min(nx - 1);
            let j0 = ((b[1] - ROAD_REACH - y0) / INDEX_CELL).floor().max(0.0) as usize;
            let j1 = (((b[3] + ROAD_REACH - y0) / INDEX_CELL).floor() as usize).min(ny - 1);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    lists[j * nx + i].push(k as u16);
                }
            }
        }
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        for l in &lists {
            starts.push(items.len() as u32);
            items.extend_from_slice(l);
        }
        starts.push(items.len() as u32);
        Self {
            x0,
            y0,
            nx,
            ny,
            starts,
            items,
        }
    }

    #[inline]
    fn cell(&self, x: f64, y: f64) -> &[u16] {
        let i = (x - self.x0) / INDEX_CELL;
        let j = (y - self.y0) / INDEX_CELL;
        // Truncation is the floor for the non-negative (and NaN fails the test).
        if !(i >= 0.0 && j >= 0.0 && i < self.nx as f64 && j < self.ny as f64) {
            return &[];
        }
        let c = j as usize * self.nx + i as usize;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }
}

impl Valley {
    /// The point's position relative to the road, if within [`ROAD_REACH`] of its centre line
    /// (nearest piece; ties go to the earlier piece).
    #[inline]
    pub fn locate(&self, x: f64, y: f64) -> Option<RoadPoint> {
        let mut best: Option<RoadPoint> = None;
        for &k in self.index.cell(x, y) {
            let beat = best.map_or(f64::INFINITY, |b| b.dist);
            if let Some((dist, s, lat)) = self.pieces[k as usize].locate([x, y], beat) {
                if dist <= ROAD_REACH && dist < beat {
                    best = Some(RoadPoint {
                        s,
                        lat,
                        dist,
                        piece: k as usize,
                    });
                }
            }
        }
        best
    }

    /// Distance from (x, y) to the road's centre line (infinite beyond [`ROAD_REACH`]).
    pub fn distance_to_road(&self, x: f64, y: f64) -> f64 {
        self.locate(x, y).map_or(f64::INFINITY, |r| r.dist)
    }

    /// Distance from the centre line to the outer edge of the asphalt, m.
    pub fn asphalt_half(&self) -> f64 {
        self.lane_w + EDGE_LINE + self.shoulder_w
    }

    /// Distance from the centre line to the back of the verge (ditch excluded), m.
    pub fn verge_back(&self) -> f64 {
        self.asphalt_half() + self.gravel_w + self.verge_w
    }

    /// The zone of side `side` (0 right, 1 left) at road arc length `s`.
    #[inline]
    pub fn zone(&self, side: usize, s: f64) -> &Zone {
        let z = &self.sides[side];
        let i = z.partition_point(|q| q.s1 <= s).min(z.len() - 1);
        &z[i]
    }

    /// The lateral offset of the forest edge (where trees start) on `side` at `s`, m.
    pub fn forest_edge(&self, side: usize, s: f64) -> f64 {
        let z = self.zone(side, s);
        let n = noise2(self.salt ^ (0x5eed + side as u32), (s / 30.0) as f32, 0.5) as f64;
        self.verge_back() + if z.ditch { 0.6 } else { 0.0 } + 0.3 + 1.7 * n
    }

    /// The lateral offset where the forest starts on `side` at `s`: the forest edge in a
    /// forest zone, 1 m behind the field or yard otherwise, m.
    pub fn forest_start(&self, side: usize, s: f64) -> f64 {
        let z = self.zone(side, s);
        match z.kind {
            ZoneKind::Forest => self.forest_edge(side, s),
            ZoneKind::Field(_) | ZoneKind::Farm => {
                self.verge_back() + if z.ditch { 0.6 } else { 0.0 } + z.depth + 1.0
            }
        }
    }

    /// The road's total length, m.
    pub fn road_length(&self) -> f64 {
        self.pieces.last().map_or(0.0, Piece::s_end)
    }

    /// The piece containing road arc length `s`.
    pub fn piece_at(&self, s: f64) -> &Piece {
        let i = self.pieces.partition_point(|p| p.s_end() < s);
        &self.pieces[i.min(self.pieces.len() - 1)]
    }
}

/// The road as laid out by [`road`].
struct RoadLayout {
    /// The road's vertices V₀ … V_{m+1}.
    road_points: Vec<[f64; 2]>,
    /// The route's points S, V₁ … V_{m−1}, E.
    route_points: Vec<[f64; 2]>,
    /// The road's centre line.
    pieces: Vec<Piece>,
    /// Road arc lengths of S and E.
    route_s: (f64, f64),
}

/// Lays out the road: vertices, pieces and the route's start and end.
fn road(rng: &mut Rng, length_m: f64) -> RoadLayout {
    let dirs: [[f64; 2]; 4] = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
    let mut dir = rng.below(4);
    let mut turn_left = rng.chance(0.5);
    let cut = (2.0 - FRAC_PI_2) * CORNER_RADIUS;
    // Route legs: S → V₁, V₁ → V₂, …, V_{m−1} → E.
    let mut legs: Vec<(usize, f64)> = Vec::new();
    let mut total = 0.0;
    loop {
        let corners = legs.len() as f64;
        let need = length_m + 2.0 + corners * cut - total;
        let l = rng.range(220.0, 380.0);
        if need <= l {
            legs.push((dir, need.max(120.0)));
            break;
        }
        legs.push((dir, l));
        total += l;
        dir = if turn_left {
            (dir + 1) % 4
        } else {
            (dir + 3) % 4
        };
        turn_left = !turn_left;
    }
    let after = rng.range(100.0, 220.0);
    // Road vertices.
    let start = [0.0, 0.0];
    let d0 = dirs[legs[0].0];
    let mut road_pts = vec![[
        start[0] - d0[0] * ROAD_BEFORE,
        start[1] - d0[1] * ROAD_BEFORE,
    ]];
    let mut route_pts = vec![start];
    let mut p = start;
    for (k, &(d, l)) in legs.iter().enumerate() {
        let v = dirs[d];
        p = [p[0] + v[0] * l, p[1] + v[1] * l];
        if k + 1 < legs.len() {
            road_pts.push(p);
        }
        route_pts.push(p);
    }
    let dl = dirs[legs.last().expect("a leg").0];
    let vm = [p[0] + dl[0] * after, p[1] + dl[1] * after];
    road_pts.push(vm);
    let dn = if turn_left {
        (legs.last().expect("a leg").0 + 1) % 4
    } else {
        (legs.last().expect("a leg").0 + 3) % 4
    };
    let vn = dirs[dn];
    road_pts.push([vm[0] + vn[0] * ROAD_AFTER, vm[1] + vn[1] * ROAD_AFTER]);
    let pieces = pieces_of(&road_pts);
    let s_start = ROAD_BEFORE;
    // The route's end: its distance along the road (straight parts and arcs as driven).
    let route_len = route_path_length(&route_pts);
    RoadLayout {
        road_points: road_pts,
        route_points: route_pts,
        pieces,
        route_s: (s_start, s_start + route_len),
    }
}

/// The corner radius the driven path takes at interior vertex `i` of `pts` (0 if straight on).
fn corner_radius(pts: &[[f64; 2]], i: usize) -> f64 {
    if i == 0 || i + 1 >= pts.len() {
        return 0.0;
    }
    let dir = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = (dx * dx + dy * dy).sqrt();
        ([dx / l, dy / l], l)
    };
    let (d1, l1) = dir(pts[i - 1], pts[i]);
    let (d2, l2) = dir(pts[i], pts[i + 1]);
    if (d1[0] * d2[1] - d1[1] * d2[0]).abs() > 0.5 {
        CORNER_RADIUS.min(0.45 * l1.min(l2))
    } else {
        0.0
    }
}

/// Length of the polyline `pts` with its corners rounded as the driven path rounds them.
fn route_path_length(pts: &[[f64; 2]]) -> f64 {
    let mut len = 0.0;
    for w in pts.windows(2) {
        len += ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
    }
    for i in 1..pts.len().saturating_sub(1) {
        len -= (2.0 - FRAC_PI_2) * corner_radius(pts, i);
    }
    len
}

/// The centre line of the polyline `pts`: straight parts and quarter-circle corners, the same
/// construction as the driven path's.
fn pieces_of(pts: &[[f64; 2]]) -> Vec<Piece> {
    let n = pts.len();
    let radius: Vec<f64> = (0..n).map(|i| corner_radius(pts, i)).collect();
    let mut pieces = Vec::new();
    let mut s = 0.0;
    for i in 0..n - 1 {
        let (dx, dy) = (pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]);
        let l = (dx * dx + dy * dy).sqrt();
        let d = [dx / l, dy / l];
        let (u0, u1) = (radius[i], l - radius[i + 1]);
        let a = [pts[i][0] + d[0] * u0, pts[i][1] + d[1] * u0];
        pieces.push(Piece::Straight {
            a,
            d,
            len: u1 - u0,
            s0: s,
        });
        s += u1 - u0;
        let r = radius[i + 1];
        if r > 0.0 {
            let (ex, ey) = (pts[i + 2][0] - pts[i + 1][0], pts[i + 2][1] - pts[i + 1][1]);
            let turn = (d[0] * ey - d[1] * ex).signum();
            let t1 = [pts[i + 1][0] - d[0] * r, pts[i + 1][1] - d[1] * r];
            let nrm = if turn > 0.0 {
                [-d[1], d[0]]
            } else {
                [d[1], -d[0]]
            };
            let c = [t1[0] + nrm[0] * r, t1[1] + nrm[1] * r];
            pieces.push(Piece::Arc {
                c,
                r,
                a0: (t1[1] - c[1]).atan2(t1[0] - c[0]),
                turn,
                s0: s,
            });
            s += r * FRAC_PI_2;
        }
    }
    pieces
}

/// Cuts one side of the road into zones.
fn zones(rng: &mut Rng, pieces: &[Piece], road_len: f64, farms_left: &mut usize) -> Vec<Zone> {
    let straight_span = |s0: f64, s1: f64| {
        pieces.iter().any(|p| match *p {
            Piece::Straight { len, s0: a, .. } => s0 >= a + 5.0 && s1 <= a + len - 5.0,
            Piece::Arc { .. } => false,
        })
    };
    let mut out = Vec::new();
    let mut s = 0.0;
    let mut forest = true;
    while s < road_len {
        let ditch = rng.chance(0.4);
        let salt = rng.next_u64() as u32;
        let (kind, len, depth) = if forest {
            (ZoneKind::Forest, rng.range(80.0, 350.0), 0.0)
        } else {
            let len = rng.range(50.0, 90.0);
            if *farms_left > 0 && rng.chance(0.35) && straight_span(s, s + len) {
                *farms_left -= 1;
                (ZoneKind::Farm, len, rng.range(22.0, 34.0))
            } else {
                let k = [FieldKind::Paddy, FieldKind::Rows, FieldKind::Meadow]
                    [rng.weighted(&[0.5, 0.25, 0.25])];
                (
                    ZoneKind::Field(k),
                    rng.range(30.0, 110.0),
                    rng.range(35.0, 100.0),
                )
            }
        };
        let s1 = (s + len).min(road_len);
        out.push(Zone {
            s0: s,
            s1,
            kind,
            depth,
            ditch,
            salt,
        });
        s = s1;
        // After a forest, a field or farmstead with probability 0.7, else more forest.
        forest = !forest || rng.chance(0.3);
    }
    if let Some(z) = out.last_mut() {
        z.s1 = f64::INFINITY;
    }
    if let Some(z) = out.first_mut() {
        z.s0 = f64::NEG_INFINITY;
    }
    out
}

/// The facade of a farmhouse (render or brick, 1–2 floors) or a shed (metal cladding).
fn rural_style(rng: &mut Rng, shed: bool) -> FacadeStyle {
    if shed {
        let floor_h = rng.range(3.5, 5.0);
        return FacadeStyle {
            wall: Family::Cladding,
            glass: Family::GlassSingle,
            wall_mix: rng.range(0.2, 0.8) as f32,
            floor_h,
            ground_h: floor_h,
            shopfront: false,
            win_spacing: rng.range(6.0, 9.0),
            win_w: rng.range(0.8, 1.2),
            win_h: 0.8,
            sill: floor_h - 1.3,
            curtain: false,
            roof: Family::Roof,
            joints: true,
        };
    }
    let wall = [Family::Render, Family::Brick][rng.weighted(&[0.6, 0.4])];
    let floor_h = rng.range(2.7, 3.1);
    let win_spacing = rng.range(2.6, 4.0);
    FacadeStyle {
        wall,
        glass: if rng.chance(0.5) {
            Family::GlassSingle
        } else {
            Family::GlassDouble
        },
        wall_mix: rng.range(0.1, 0.9) as f32,
        floor_h,
        ground_h: floor_h,
        shopfront: false,
        win_spacing,
        win_w: win_spacing * rng.range(0.35, 0.55),
        win_h: floor_h * rng.range(0.4, 0.5),
        sill: rng.range(0.8, 1.0),
        curtain: false,
        roof: Family::Roof,
        joints: wall == Family::Brick,
    }
}

/// A forest tree at (x, y); `edge`: in the outer 6 m of the forest (lower crowns).
fn forest_tree(rng: &mut Rng, x: f64, y: f64, edge: bool) -> Tree {
    let conifer = rng.chance(0.3);
    let (a, b) = if conifer {
        let a = rng.range(1.5, 2.8);
        (a, a * rng.range(1.8, 2.6))
    } else {
        let a = rng.range(2.5, 5.0);
        (a, a * rng.range(0.9, 1.4))
    };
    let base = if edge {
        rng.range(1.5, 5.0)
    } else {
        rng.range(4.0, 10.0)
    };
    Tree {
        x,
        y,
        trunk_r: rng.range(0.12, 0.3),
        canopy_z: base + b,
        canopy_a: a,
        canopy_b: b,
    }
}

/// A shrub (a crown on the ground, no trunk: `trunk_r` 0; drawn as opaque foliage).
fn shrub(rng: &mut Rng, x: f64, y: f64) -> Tree {
    let a = rng.range(0.6, 1.5);
    let b = a * rng.range(0.7, 1.0);
    Tree {
        x,
        y,
        trunk_r: 0.0,
        canopy_z: 0.8 * b,
        canopy_a: a,
        canopy_b: b,
    }
}

/// The world position of road arc length `s` offset `lat` to the right, on piece `p`.
fn offset_point(p: &Piece, s: f64, lat: f64) -> [f64; 2] {
    let c = p.point(s);
    let h = heading(p, s);
    [c[0] + lat * h[1], c[1] - lat * h[0]]
}

/// The unit direction of travel on piece `p` at `s`.
fn heading(p: &Piece, s: f64) -> [f64; 2] {
    match *p {
        Piece::Straight { d, .. } => d,
        Piece::Arc {
            r, a0, turn, s0, ..
        } => {
            let ang = a0 + turn * ((s - s0) / r).clamp(0.0, FRAC_PI_2);
            // Tangent of a counter-clockwise circle is (−sin, cos); clockwise the opposite.
            [-turn * ang.sin(), turn * ang.cos()]
        }
    }
}

fn pole_prims(x: f64, y: f64, h: f64, along_x: bool, prims: &mut Vec<Primitive>) {
    prims.push(Primitive {
        shape: Shape::Cylinder {
            c: [x, y],
            r: 0.17,
            z0: 0.0,
            z1: h,
        },
        surface: Surface::Pole(Family::Concrete),
    });
    // Cross-arm across the road.
    let (hx, hy) = if along_x { (0.06, 0.9) } else { (0.9, 0.06) };
    prims.push(Primitive {
        shape: Shape::Box {
            lo: [x - hx, y - hy, h - 0.7],
            hi: [x + hx, y + hy, h - 0.6],
        },
        surface: Surface::Pole(Family::SteelGalvanized),
    });
}

fn sign_prims(x: f64, y: f64, along_x: bool, size: f64, prims: &mut Vec<Primitive>) {
    prims.push(Primitive {
        shape: Shape::Cylinder {
            c: [x, y],
            r: 0.04,
            z0: 0.0,
            z1: 2.6,
        },
        surface: Surface::Pole(Family::SteelGalvanized),
    });
    let h = 0.5 * size;
    let (hx, hy) = if along_x { (0.03, h) } else { (h, 0.03) };
    prims.push(Primitive {
        shape: Shape::Box {
            lo: [x - hx, y - hy, 2.6 - size],
            hi: [x + hx, y + hy, 2.6],
        },
        surface: Surface::Sign,
    });
}

/// Minimum distance from a disc (centre, radius) to the road's centre line.
fn disc_clearance(valley: &Valley, c: [f64; 2], a: f64) -> f64 {
    let mut d = f64::INFINITY;
    for p in &valley.pieces {
        let e = match *p {
            Piece::Straight {
                a: pa, d: pd, len, ..
            } => {
                let b = [pa[0] + pd[0] * len, pa[1] + pd[1] * len];
                super::scene::point_segment_distance(c[0], c[1], pa, b)
            }
            Piece::Arc {
                c: pc, r, a0, turn, ..
            } => {
                // Distance to the quarter circle: to the circle where the direction falls in
                // the arc's range, else to the nearer end.
                let (rx, ry) = (c[0] - pc[0], c[1] - pc[1]);
                let w = (turn * (ry.atan2(rx) - a0)).rem_euclid(TAU);
                if w <= FRAC_PI_2 {
                    ((rx * rx + ry * ry).sqrt() - r).abs()
                } else {
                    let e0 = p.point(f64::NEG_INFINITY);
                    let e1 = p.point(f64::INFINITY);
                    let dd = |q: [f64; 2]| ((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt();
                    dd(e0).min(dd(e1))
                }
            }
        };
        d = d.min(e);
    }
    d - a
}

/// Adds a hill dome centred on the ground at `c` (radius `a`, semi-axis `b`), shrunk until its
/// equator keeps [`HILL_CLEARANCE`] from the road; dropped if that leaves a < 50 m.
fn push_hill(valley: &Valley, c: [f64; 2], a: f64, b: f64, prims: &mut Vec<Primitive>) {
    let clear = disc_clearance(valley, c, 0.0);
    let a2 = a.min(clear - HILL_CLEARANCE);
    if a2 < 50.0 {
        return;
    }
    let b2 = b * a2 / a;
    prims.push(Primitive {
        shape: Shape::Spheroid {
            c: [c[0], c[1], -0.3 * b2],
            a: a2,
            b: b2,
        },
        surface: Surface::Foliage,
    });
}

/// Generates the valley for `seed` with a route of at least `length_m` metres.
pub fn generate(seed: u64, length_m: f64) -> Town {
    let mut rng = Rng::new(seed, 0x7a11e7);
    let RoadLayout {
        road_points,
        route_points,
        pieces,
        route_s,
    } = road(&mut rng, length_m);
    let lane_w = rng.range(3.0, 3.3);
    let shoulder_w = rng.range(0.3, 0.9);
    let gravel_w = rng.range(0.3, 0.7);
    let verge_w = rng.range(0.5, 1.8);
    let road_len = pieces.last().map_or(0.0, Piece::s_end);
    let mut farms_left = ((route_s.1 - route_s.0) / 700.0).floor().max(1.0) as usize;
    let right = zones(&mut rng, &pieces, road_len, &mut farms_left);
    let left = zones(&mut rng, &pieces, road_len, &mut farms_left);
    let salt = rng.next_u64() as u32;
    let index = PieceIndex::new(&pieces);
    let valley = Valley {
        road_points,
        pieces,
        route_s,
        lane_w,
        shoulder_w,
        gravel_w,
        verge_w,
        sides: [right, left],
        salt,
        index,
    };
    let mut prims: Vec<Primitive> = Vec::new();
    let mut trees: Vec<Tree> = Vec::new();
    // Whether a tree's crown is drawn as opaque foliage (shrubs, and trees behind the front
    // row) rather than as a porous canopy.
    let mut solid: Vec<bool> = Vec::new();
    let mut buildings: Vec<Building> = Vec::new();
    let near_route = |x: f64, y: f64| polyline_distance(&route_points, x, y) < TREE_REACH;

    let mut hills: Vec<Primitive> = Vec::new();
    // Hills: the valley's walls along every leg of the road, and a spur beyond every corner
    // and beyond the road's end, on the line of the leg that arrives there.
    let rp = valley.road_points.clone();
    for w in rp.windows(2) {
        let (a, b) = (w[0], w[1]);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let d = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        let nrm = [d[1], -d[0]];
        for s in [-1.0, 1.0] {
            let mut u = rng.range(-200.0, 100.0);
            while u < l + 200.0 {
                let ha = rng.range(200.0, 500.0);
                let hb = rng.range(100.0, 300.0);
                let off = rng.range(120.0, 400.0) + ha;
                let c = [
                    a[0] + d[0] * u + s * nrm[0] * off,
                    a[1] + d[1] * u + s * nrm[1] * off,
                ];
                push_hill(&valley, c, ha, hb, &mut hills);
                u += rng.range(250.0, 500.0);
            }
        }
    }
    for k in 1..rp.len() {
        let (a, b) = (rp[k - 1], rp[k]);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let d = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        let dist = rng.range(100.0, 300.0);
        let ha = rng.range(250.0, 600.0);
        let hb = rng.range(120.0, 300.0);
        let c = [b[0] + d[0] * (dist + ha), b[1] + d[1] * (dist + ha)];
        push_hill(&valley, c, ha, hb, &mut hills);
    }
    // Ground circles of the hills (z = 0 at 0.954·a from the axis): no trees inside.
    let hill_feet: Vec<([f64; 2], f64)> = hills
        .iter()
        .filter_map(|h| match h.shape {
            Shape::Spheroid { c, a, b } => {
                Some(([c[0], c[1]], a * (1.0 - (c[2] / b).powi(2)).sqrt()))
            }
            _ => None,
        })
        .collect();
    let in_hill = |x: f64, y: f64| {
        hill_feet
            .iter()
            .any(|(c, r)| (x - c[0]).powi(2) + (y - c[1]).powi(2) < r * r)
    };
    // Farmsteads: buildings in the yard, facing the road.
    let mut footprints: Vec<[f64; 4]> = Vec::new();
    for side in 0..2 {
        let zs: Vec<Zone> = valley.sides[side].clone();
        for z in zs.iter().filter(|z| z.kind == ZoneKind::Farm) {
            let p = *valley.piece_at(0.5 * (z.s0 + z.s1));
            if !matches!(p, Piece::Straight { .. }) {
                continue;
            }
            let sign = if side == 0 { 1.0 } else { -1.0 };
            let n = 1 + rng.below(3);
            let mut s = z.s0 + rng.range(3.0, 10.0);
            for k in 0..n {
                let shed = k > 0 || rng.chance(0.2);
                let (w, dep) = if shed {
                    (rng.range(5.0, 10.0), rng.range(4.0, 7.0))
                } else {
                    (rng.range(9.0, 13.0), rng.range(6.0, 9.0))
                };
                if s + w > z.s1 - 3.0 {
                    break;
                }
                let lat0 = valley.verge_back() + rng.range(8.0, (z.depth - dep - 2.0).max(8.5));
                let c0 = offset_point(&p, s, sign * lat0);
                let c1 = offset_point(&p, s + w, sign * (lat0 + dep));
                let fp = [
                    c0[0].min(c1[0]),
                    c0[1].min(c1[1]),
                    c0[0].max(c1[0]),
                    c0[1].max(c1[1]),
                ];
                let style = rural_style(&mut rng, shed);
                let floors = if shed { 1 } else { 1 + rng.below(2) as u32 };
                let height =
                    style.ground_h + (floors - 1) as f64 * style.floor_h + rng.range(0.3, 0.8);
                footprints.push(fp);
                buildings.push(Building {
                    footprint: fp,
                    height,
                    style,
                    salt: rng.next_u64(),
                });
                s += w + rng.range(3.0, 8.0);
            }
            // A couple of yard trees at the back.
            for _ in 0..rng.below(3) {
                let s = rng.range(z.s0 + 3.0, z.s1 - 3.0);
                let lat = valley.verge_back() + z.depth - rng.range(1.0, 4.0);
                let q = offset_point(&p, s, sign * lat);
                if !footprints.iter().any(|f| {
                    q[0] > f[0] - 3.0 && q[0] < f[2] + 3.0 && q[1] > f[1] - 3.0 && q[1] < f[3] + 3.0
                }) {
                    trees.push(forest_tree(&mut rng, q[0], q[1], true));
                    solid.push(false);
                }
            }
        }
    }

    // Forest: a jittered grid over the road's neighbourhood.
    let mut bb = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in &valley.road_points {
        bb = [
            bb[0].min(p[0]),
            bb[1].min(p[1]),
            bb[2].max(p[0]),
            bb[3].max(p[1]),
        ];
    }
    let reach = 100.0 + 40.0 + FOREST_DEPTH;
    let cell = 4.8;
    let (nx, ny) = (
        ((bb[2] - bb[0] + 2.0 * reach) / cell).ceil() as usize,
        ((bb[3] - bb[1] + 2.0 * reach) / cell).ceil() as usize,
    );
    let gap_seed = valley.salt ^ 0x6a9;
    for j in 0..ny {
        for i in 0..nx {
            let jx = rng.range(0.1, 0.9);
            let jy = rng.range(0.1, 0.9);
            let keep = rng.chance(0.85);
            let x = bb[0] - reach + (i as f64 + jx) * cell;
            let y = bb[1] - reach + (j as f64 + jy) * cell;
            if !keep {
                continue;
            }
            // The cheap tests first (the outcome is the same in any order).
            let Some(rp) = valley.locate(x, y) else {
                continue;
            };
            let side = if rp.lat >= 0.0 { 0 } else { 1 };
            let start = valley.forest_start(side, rp.s);
            let a = rp.dist;
            if a < start || a > start + FOREST_DEPTH || !near_route(x, y) || in_hill(x, y) {
                continue;
            }
            if noise2(gap_seed, (x / 45.0) as f32, (y / 45.0) as f32) < 0.22 {
                continue;
            }
            if footprints
                .iter()
                .any(|f| x > f[0] - 3.0 && x < f[2] + 3.0 && y > f[1] - 3.0 && y < f[3] + 3.0)
            {
                continue;
            }
            let mut t = forest_tree(&mut rng, x, y, a < start + 6.0);
            // Crowns that reach over the asphalt start above 4.5 m (the road's clearance).
            if a - t.canopy_a < valley.asphalt_half() + 0.5 {
                t.canopy_z = t.canopy_z.max(4.5 + t.canopy_b);
            }
            trees.push(t);
            solid.push(a >= start + FRONT_ROW);
        }
    }
    // The forest's interior: opaque canopy domes whose near side is EDGE_BAND behind the
    // forest edge, every 0.9 of their radius along the road.
    let mut mass: Vec<Primitive> = Vec::new();
    for side in 0..2 {
        let sign = if side == 0 { 1.0 } else { -1.0 };
        let mut s = rng.range(0.0, 5.0);
        while s < road_len {
            let ma = rng.range(7.0, 10.0);
            let mb = rng.range(9.0, 15.0);
            let start = valley.forest_start(side, s);
            let p = valley.piece_at(s);
            let c = offset_point(p, s, sign * (start + EDGE_BAND + ma));
            let clear = valley
                .locate(c[0], c[1])
                .is_none_or(|r| r.dist - ma >= valley.verge_back() + 2.0);
            let open = noise2(gap_seed, (c[0] / 45.0) as f32, (c[1] / 45.0) as f32) < 0.22;
            if clear && !open && near_route(c[0], c[1]) && !in_hill(c[0], c[1]) {
                mass.push(Primitive {
                    shape: Shape::Spheroid {
                        c: [c[0], c[1], 0.0],
                        a: ma,
                        b: mb,
                    },
                    surface: Surface::Foliage,
                });
            }
            s += 0.9 * ma;
        }
    }
    // Shrubs along the forest edges, and poles, signs, rails and walls along the road.
    let vb = valley.verge_back();
    let pieces = valley.pieces.clone();
    for side in 0..2 {
        let sign = if side == 0 { 1.0 } else { -1.0 };
        let mut s = rng.range(0.0, 2.6);
        while s < road_len {
            let z = *valley.zone(side, s);
            if z.kind == ZoneKind::Forest && rng.chance(0.55) {
                let p = valley.piece_at(s);
                let mut sh = shrub(&mut rng, 0.0, 0.0);
                // On the verge at most, never over the asphalt.
                let lat = (valley.forest_edge(side, s) + rng.range(-0.5, 2.5))
                    .max(valley.asphalt_half() + 0.3 + sh.canopy_a);
                let q = offset_point(p, s, sign * lat);
                if near_route(q[0], q[1]) {
                    (sh.x, sh.y) = (q[0], q[1]);
                    trees.push(sh);
                    solid.push(true);
                }
            }
            s += 2.6;
        }
        for z in valley.sides[side].clone() {
            let (z0, z1) = (z.s0.max(0.0), z.s1.min(road_len));
            for p in pieces.iter() {
                let Piece::Straight { len, s0, .. } = *p else {
                    continue;
                };
                let (a, b) = (z0.max(s0 + 2.0), z1.min(s0 + len - 2.0));
                if b - a < 20.0 {
                    continue;
                }
                match z.kind {
                    ZoneKind::Forest if rng.chance(0.25) => {
                        let l = (b - a).min(rng.range(30.0, 120.0));
                        let u = rng.range(a, b - l);
                        let h = rng.range(1.2, 2.5);
                        let lat = vb + if z.ditch { 0.6 } else { 0.0 };
                        let c0 = offset_point(p, u, sign * lat);
                        let c1 = offset_point(p, u + l, sign * (lat + 0.4));
                        if near_route(c0[0], c0[1]) {
                            prims.push(Primitive {
                                shape: Shape::Box {
                                    lo: [c0[0].min(c1[0]), c0[1].min(c1[1]), 0.0],
                                    hi: [c0[0].max(c1[0]), c0[1].max(c1[1]), h],
                                },
                                surface: Surface::LowWall,
                            });
                        }
                    }
                    ZoneKind::Field(_) if rng.chance(0.35) => {
                        let lat = valley.asphalt_half() + 0.35;
                        let c0 = offset_point(p, a, sign * lat);
                        let c1 = offset_point(p, b, sign * (lat + 0.1));
                        if near_route(c0[0], c0[1]) || near_route(c1[0], c1[1]) {
                            prims.push(Primitive {
                                shape: Shape::Box {
                                    lo: [c0[0].min(c1[0]), c0[1].min(c1[1]), 0.45],
                                    hi: [c0[0].max(c1[0]), c0[1].max(c1[1]), 0.8],
                                },
                                surface: Surface::Pole(Family::SteelGalvanized),
                            });
                            let mut u = a;
                            while u <= b {
                                let q = offset_point(p, u, sign * (lat + 0.2));
                                prims.push(Primitive {
                                    shape: Shape::Cylinder {
                                        c: q,
                                        r: 0.06,
                                        z0: 0.0,
                                        z1: 0.85,
                                    },
                                    surface: Surface::Pole(Family::SteelGalvanized),
                                });
                                u += 4.0;
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    // Utility poles along one side of straight legs; signs.
    let asphalt = valley.asphalt_half();
    for p in pieces.iter() {
        let Piece::Straight { d, len, s0, .. } = *p else {
            continue;
        };
        let along_x = d[1] == 0.0;
        if rng.chance(0.7) {
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let spacing = rng.range(45.0, 55.0);
            let lat = asphalt + valley.gravel_w + 0.6;
            let mut u = s0 + rng.range(2.0, spacing);
            while u < s0 + len - 2.0 {
                let q = offset_point(p, u, sign * lat);
                if near_route(q[0], q[1]) {
                    pole_prims(q[0], q[1], rng.range(10.0, 11.0), along_x, &mut prims);
                }
                u += spacing;
            }
        }
        // Curve warning before the corner at the end of this straight part (right side).
        if s0 + len < road_len - 1.0 && len > 120.0 {
            let u = s0 + len - rng.range(70.0, 110.0);
            let q = offset_point(p, u, asphalt + valley.gravel_w + 0.5);
            if near_route(q[0], q[1]) {
                sign_prims(q[0], q[1], along_x, 0.9, &mut prims);
            }
        }
        // Other signs, one per 400 m or so, either side.
        let mut u = s0 + rng.range(50.0, 400.0);
        while u < s0 + len - 20.0 {
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let q = offset_point(p, u, sign * (asphalt + valley.gravel_w + 0.5));
            if near_route(q[0], q[1]) {
                sign_prims(q[0], q[1], along_x, 0.7, &mut prims);
            }
            u += rng.range(300.0, 500.0);
        }
    }
    // Hills, buildings and trees become primitives.
    let mut roadside = std::mem::take(&mut prims);
    prims = hills;
    prims.append(&mut mass);
    prims.append(&mut roadside);
    for (i, b) in buildings.iter().enumerate() {
        prims.push(Primitive {
            shape: Shape::Box {
                lo: [b.footprint[0], b.footprint[1], 0.0],
                hi: [b.footprint[2], b.footprint[3], b.height],
            },
            surface: Surface::Building(i as u32),
        });
    }
    for (i, t) in trees.iter().enumerate() {
        if t.trunk_r > 0.0 {
            prims.push(Primitive {
                shape: Shape::Cylinder {
                    c: [t.x, t.y],
                    r: t.trunk_r,
                    z0: 0.0,
                    z1: t.canopy_z,
                },
                surface: Surface::Trunk,
            });
        }
        prims.push(Primitive {
            shape: Shape::Spheroid {
                c: [t.x, t.y, t.canopy_z],
                a: t.canopy_a,
                b: t.canopy_b,
            },
            surface: if solid[i] {
                Surface::Foliage
            } else {
                Surface::Canopy(i as u32)
            },
        });
    }
    // The route as a grid: distinct x and y coordinates of its points.
    let mut xs_pos: Vec<f64> = route_points.iter().map(|p| p[0]).collect();
    let mut ys_pos: Vec<f64> = route_points.iter().map(|p| p[1]).collect();
    xs_pos.sort_by(f64::total_cmp);
    xs_pos.dedup();
    ys_pos.sort_by(f64::total_cmp);
    ys_pos.dedup();
    let street = |axis: Axis, pos: f64| Street {
        axis,
        pos,
        lanes: 1,
        lane_w,
        parking: false,
        verge_w: shoulder_w + EDGE_LINE + gravel_w + verge_w,
        sidewalk_w: 0.0,
        sidewalk: Family::Soil,
        centre: CentreLine::DoubleYellow,
        tree_spacing: None,
        lights: None,
        galvanised: true,
        salt: hash(&[seed, 0x57, pos.to_bits()]),
    };
    let xs: Vec<Street> = xs_pos.iter().map(|&p| street(Axis::AlongY, p)).collect();
    let ys: Vec<Street> = ys_pos.iter().map(|&p| street(Axis::AlongX, p)).collect();
    let route_nodes = route_points
        .iter()
        .map(|p| {
            (
                xs_pos.partition_point(|&v| v < p[0]),
                ys_pos.partition_point(|&v| v < p[1]),
            )
        })
        .collect();
    Town {
        xs,
        ys,
        blocks: Vec::new(),
        route_nodes,
        route_points,
        buildings,
        trees,
        primitives: prims,
        texture_seed: (hash(&[seed, 0x7e8]) >> 32) as u32,
        corner_radius: CORNER_RADIUS,
        valley: Some(valley),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::traversal::Path;

    #[test]
    fn the_driven_path_follows_the_road_centre_line() {
        for seed in 0..4 {
            let town = generate(seed, 1000.0);
            let v = town.valley.as_ref().unwrap();
            let path = Path::new(&town);
            assert!(path.length() >= 1000.0, "seed {seed}: {}", path.length());
            let mut worst: f64 = 0.0;
            let mut along = v.route_s.0;
            for (k, p) in path.xy.iter().enumerate() {
                if k > 0 {
                    let q = path.xy[k - 1];
                    along += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                }
                let r = v.locate(p[0], p[1]).unwrap();
                worst = worst.max(r.dist);
                // Arc length along the road agrees with the distance driven.
                assert!(
                    (r.s - along).abs() < 0.5,
                    "seed {seed}: s {} vs {along}",
                    r.s
                );
            }
            assert!(worst < 1e-6, "seed {seed}: off the centre line by {worst}");
            let end = v.route_s.1 - v.route_s.0;
            assert!(
                (path.length() - end).abs() < 1.5,
                "{} vs {end}",
                path.length()
            );
        }
    }

    #[test]
    fn nothing_low_stands_on_the_asphalt() {
        for seed in [7, 8] {
            let town = generate(seed, 1200.0);
            let v = town.valley.as_ref().unwrap();
            let limit = v.asphalt_half() + 0.2;
            let dist = |x: f64, y: f64| v.locate(x, y).map_or(f64::INFINITY, |r| r.dist);
            for p in &town.primitives {
                // The horizontal distance from the centre line to the object's nearest point,
                // and the object's bottom.
                let (reach, bottom) = match p.shape {
                    Shape::Box { lo, hi } => {
                        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                        let d = [
                            [lo[0], lo[1]],
                            [hi[0], lo[1]],
                            [lo[0], hi[1]],
                            [hi[0], hi[1]],
                            c,
                        ]
                        .iter()
                        .map(|q| dist(q[0], q[1]))
                        .fold(f64::INFINITY, f64::min);
                        (d, lo[2])
                    }
                    Shape::Cylinder { c, r, z0, .. } => (dist(c[0], c[1]) - r, z0),
                    Shape::Spheroid { c, a, b } => (dist(c[0], c[1]) - a, c[2] - b),
                };
                assert!(
                    reach >= limit || bottom >= 4.5 - 1e-9,
                    "seed {seed}: {:?} {:?} reaches {reach} m from the centre line (asphalt to {})",
                    p.surface,
                    p.shape,
                    v.asphalt_half()
                );
            }
        }
    }

    #[test]
    fn short_and_long_routes_are_laid_out() {
        for (seed, len) in [(1, 100.0), (2, 12_000.0)] {
            let town = generate(seed, len);
            let path = Path::new(&town);
            assert!(path.length() >= len, "{len}: {}", path.length());
            assert!(town.route_nodes.len() >= 2);
            for w in town.route_nodes.windows(2) {
                // Consecutive route points share a grid line (the leg runs along it).
                assert!(w[0].0 == w[1].0 || w[0].1 == w[1].1, "{w:?}");
            }
        }
    }

    #[test]
    fn few_buildings_many_trees_hills_and_one_lane_each_way() {
        for seed in 0..4 {
            let town = generate(seed, 1000.0);
            assert!(town.buildings.len() <= 6, "{}", town.buildings.len());
            assert!(town.trees.len() > 600, "{}", town.trees.len());
            let hills = town
                .primitives
                .iter()
                .filter(|p| {
                    p.surface == Surface::Foliage
                        && matches!(p.shape, Shape::Spheroid { a, .. } if a >= 50.0)
                })
                .count();
            assert!(hills >= 4, "seed {seed}: {hills} hills");
            for st in town.xs.iter().chain(&town.ys) {
                assert_eq!(st.lanes, 1);
                assert!(!st.parking);
                assert_eq!(st.sidewalk_w, 0.0);
            }
            let v = town.valley.as_ref().unwrap();
            let forest: f64 = v
                .sides
                .iter()
                .flatten()
                .filter(|z| z.kind == ZoneKind::Forest)
                .map(|z| z.s1.min(v.road_length()) - z.s0.max(0.0))
                .sum();
            let share = forest / (2.0 * v.road_length());
            assert!(
                share > 0.5,
                "seed {seed}: forest along {share:.2} of the road"
            );
        }
        let a = generate(9, 800.0);
        let b = generate(9, 800.0);
        assert_eq!(a.route_points, b.route_points);
        assert_eq!(a.primitives.len(), b.primitives.len());
        assert!(a
            .primitives
            .iter()
            .zip(&b.primitives)
            .all(|(p, q)| p.shape == q.shape && p.surface == q.surface));
        let c = generate(10, 800.0);
        assert_ne!(a.route_points, c.route_points);
    }
}
