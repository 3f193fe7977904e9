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

use super::materials::Family;
use super::params::SceneKind;
use super::rng::{hash, Rng};

/// Which way a street runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// A street of constant y, running along x.
    AlongX,
    /// A street of constant x, running along y.
    AlongY,
}

/// The centre-line marking of a street.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CentreLine {
    /// Double yellow line.
    DoubleYellow,
    /// Single dashed white line.
    DashedWhite,
}

/// One street of the grid and its cross-section (symmetric about the centre line).
#[derive(Clone, Debug)]
pub struct Street {
    /// Which way it runs.
    pub axis: Axis,
    /// Its centre line's coordinate (x for `AlongY`, y for `AlongX`).
    pub pos: f64,
    /// Lanes per direction.
    pub lanes: u32,
    /// Lane width, m.
    pub lane_w: f64,
    /// Whether each side has a parking lane.
    pub parking: bool,
    /// Grass verge between kerb and sidewalk, m (0: none).
    pub verge_w: f64,
    /// Sidewalk width, m.
    pub sidewalk_w: f64,
    /// Sidewalk surface (pavers or concrete).
    pub sidewalk: Family,
    /// Centre marking.
    pub centre: CentreLine,
    /// Street trees: spacing (m) if any.
    pub tree_spacing: Option<f64>,
    /// Street lights: spacing (m) if any, and whether on both sides.
    pub lights: Option<(f64, bool)>,
    /// Galvanised (rather than painted) light poles.
    pub galvanised: bool,
    /// A per-street random word.
    pub salt: u64,
}

/// Parking lane width, m.
pub const PARKING_W: f64 = 2.3;
/// Kerb width and height, m.
pub const KERB: f64 = 0.15;

impl Street {
    /// Half width of the carriageway (lanes and parking), m.
    pub fn carriage_half(&self) -> f64 {
        self.lanes as f64 * self.lane_w + if self.parking { PARKING_W } else { 0.0 }
    }

    /// Distance from the centre line to the back of the sidewalk, m.
    pub fn reserve_half(&self) -> f64 {
        self.carriage_half() + KERB + self.verge_w + self.sidewalk_w
    }
}

/// District of a block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum District {
    /// Continuous frontages, shops.
    Downtown,
    /// Small buildings with gaps.
    Residential,
    /// Large set-back buildings and lawns.
    Campus,
}

/// What covers a block's open ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lot {
    /// Grass.
    Lawn,
    /// Concrete or pavers.
    Plaza,
    /// Asphalt with painted bays.
    Parking,
}

/// A block between four streets.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    /// Its district.
    pub district: District,
    /// Its open ground.
    pub lot: Lot,
    /// Whether it is within the populated range of the route.
    pub populated: bool,
}

/// A facade style.
#[derive(Clone, Debug)]
pub struct FacadeStyle {
    /// Wall family.
    pub wall: Family,
    /// Glass family.
    pub glass: Family,
    /// Base texture value of the wall (0 = light variant, 1 = dark).
    pub wall_mix: f32,
    /// Floor height, m.
    pub floor_h: f64,
    /// Ground floor height, m.
    pub ground_h: f64,
    /// Shopfront glazing on the ground floor.
    pub shopfront: bool,
    /// Window column spacing, m.
    pub win_spacing: f64,
    /// Window width, m.
    pub win_w: f64,
    /// Window height, m.
    pub win_h: f64,
    /// Sill height above the floor, m.
    pub sill: f64,
    /// Fully glazed curtain wall (mullion grid) instead of punched windows.
    pub curtain: bool,
    /// Roof family.
    pub roof: Family,
    /// Brick courses or panel joints are drawn.
    pub joints: bool,
}

/// A building: an axis-aligned box.
#[derive(Clone, Debug)]
pub struct Building {
    /// Footprint [x0, y0, x1, y1].
    pub footprint: [f64; 4],
    /// Height, m.
    pub height: f64,
    /// Facade style.
    pub style: FacadeStyle,
    /// Random word for window-by-window variation.
    pub salt: u64,
}

/// A tree: trunk and spheroidal canopy.
#[derive(Clone, Copy, Debug)]
pub struct Tree {
    /// Trunk position.
    pub x: f64,
    /// Trunk position.
    pub y: f64,
    /// Trunk radius, m.
    pub trunk_r: f64,
    /// Canopy centre height, m.
    pub canopy_z: f64,
    /// Canopy horizontal semi-axis, m.
    pub canopy_a: f64,
    /// Canopy vertical semi-axis, m.
    pub canopy_b: f64,
}

/// The geometric shapes of the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Axis-aligned box.
    Box {
        /// Minimum corner.
        lo: [f64; 3],
        /// Maximum corner.
        hi: [f64; 3],
    },
    /// Vertical cylinder.
    Cylinder {
        /// Axis position.
        c: [f64; 2],
        /// Radius.
        r: f64,
        /// Bottom.
        z0: f64,
        /// Top.
        z1: f64,
    },
    /// Spheroid with a vertical axis: ((x−cx)² + (y−cy)²)/a² + (z−cz)²/b² ≤ 1.
    Spheroid {
        /// Centre.
        c: [f64; 3],
        /// Horizontal semi-axis.
        a: f64,
        /// Vertical semi-axis.
        b: f64,
    },
}

impl Shape {
    /// The 2-D bounding box [x0, y0, x1, y1].
    pub fn bounds2(&self) -> [f64; 4] {
        match *self {
            Shape::Box { lo, hi } => [lo[0], lo[1], hi[0], hi[1]],
            Shape::Cylinder { c, r, .. } => [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
            Shape::Spheroid { c, a, .. } => [c[0] - a, c[1] - a, c[0] + a, c[1] + a],
        }
    }

    /// Top height.
    pub fn top(&self) -> f64 {
        match *self {
            Shape::Box { hi, .. } => hi[2],
            Shape::Cylinder { z1, .. } => z1,
            Shape::Spheroid { c, b, .. } => c[2] + b,
        }
    }
}

/// What a primitive's surface is made of and how it is patterned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// Building `index` (facades and roof).
    Building(u32),
    /// A kerb stone.
    Kerb,
    /// A hedge.
    Hedge,
    /// A low concrete wall.
    LowWall,
    /// Canopy of tree `index`.
    Canopy(u32),
    /// Tree trunk.
    Trunk,
    /// A pole of the given family.
    Pole(Family),
    /// A street-lamp head.
    Lamp,
    /// A traffic-signal head.
    Signal,
    /// A sign plate.
    Sign,
    /// An air-conditioning unit on a facade (painted steel housing).
    Unit,
    /// A closed mass of foliage drawn as an opaque spheroid with a ragged outline: a forested
    /// hillside, the forest's interior or a dense shrub (leaves, sunlit or shaded; see
    /// [`super::valley`]).
    Foliage,
}

impl Surface {
    /// The families a surface uses (facade: wall, glass, roof).
    pub fn families(&self, buildings: &[Building]) -> Vec<Family> {
        match *self {
            Surface::Building(i) => {
                let s = &buildings[i as usize].style;
                vec![s.wall, s.glass, s.roof, Family::Sign]
            }
            Surface::Kerb | Surface::LowWall => vec![Family::Concrete],
            Surface::Hedge | Surface::Canopy(_) | Surface::Foliage => vec![Family::Canopy],
            Surface::Trunk => vec![Family::Bark],
            Surface::Pole(f) => vec![f],
            Surface::Lamp => vec![Family::Lamp],
            Surface::Signal => vec![Family::Signal],
            Surface::Sign => vec![Family::Sign],
            Surface::Unit => vec![Family::SteelPainted],
        }
    }
}

/// A static object of the world.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    /// Geometry.
    pub shape: Shape,
    /// Material and pattern.
    pub surface: Surface,
}

impl Primitive {
    /// Whether it blocks light completely (canopies and hedges are porous).
    pub fn opaque(&self) -> bool {
        !matches!(self.surface, Surface::Canopy(_))
    }
}

/// The generated scene: the town's street grid, route and objects, or, with `valley` set, the
/// valley's road and objects, its route laid out on the grid of its points' coordinates
/// ([`super::valley`]).
#[derive(Clone, Debug)]
pub struct Town {
    /// Streets of constant x, sorted by position.
    pub xs: Vec<Street>,
    /// Streets of constant y, sorted by position.
    pub ys: Vec<Street>,
    /// Blocks, index `ix + iy·(xs.len() − 1)`.
    pub blocks: Vec<Block>,
    /// The route's intersections, as (ix, iy) grid indices.
    pub route_nodes: Vec<(usize, usize)>,
    /// The route's intersection points (the centre-line polyline).
    pub route_points: Vec<[f64; 2]>,
    /// Buildings.
    pub buildings: Vec<Building>,
    /// Trees.
    pub trees: Vec<Tree>,
    /// Every static primitive.
    pub primitives: Vec<Primitive>,
    /// 32-bit seed for textures.
    pub texture_seed: u32,
    /// Largest radius of the route's rounded corners, m (the driven path takes
    /// min(this, 0.45 × the shorter adjacent leg)): 14 in the town.
    pub corner_radius: f64,
    /// The valley's road and roadside layout when the scene is a valley (`None`: the town).
    pub valley: Option<super::valley::Valley>,
}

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

fn make_street(rng: &mut Rng, axis: Axis, pos: f64, major: bool) -> Street {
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

fn street_lines(rng: &mut Rng, axis: Axis, half_extent: f64) -> Vec<Street> {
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

impl Town {
    /// Which kind of scene this is.
    pub fn kind(&self) -> SceneKind {
        if self.valley.is_some() {
            SceneKind::Valley
        } else {
            SceneKind::Town
        }
    }

    /// The intersection point of grid node (ix, iy).
    pub fn node_point(&self, n: (usize, usize)) -> [f64; 2] {
        [self.xs[n.0].pos, self.ys[n.1].pos]
    }

    /// The route's centre-line polyline through its intersections.
    pub fn route_polyline(&self) -> &[[f64; 2]] {
        &self.route_points
    }

    /// Distance from (x, y) to the route polyline.
    pub fn distance_to_route(&self, x: f64, y: f64) -> f64 {
        polyline_distance(&self.route_points, x, y)
    }

    /// The block containing (x, y), if inside the grid.
    pub fn block_at(&self, x: f64, y: f64) -> Option<&Block> {
        let ix = cell_of(&self.xs, x)?;
        let iy = cell_of(&self.ys, y)?;
        self.blocks.get(ix + iy * (self.xs.len() - 1))
    }

    /// The street a route leg from node `a` to node `b` runs along.
    pub fn leg_street(&self, a: (usize, usize), b: (usize, usize)) -> &Street {
        if a.0 == b.0 {
            &self.xs[a.0]
        } else {
            &self.ys[a.1]
        }
    }

    /// The highest point of any primitive.
    pub fn max_height(&self) -> f64 {
        self.primitives
            .iter()
            .map(|p| p.shape.top())
            .fold(0.0, f64::max)
    }
}

fn route_walk(rng: &mut Rng, xs: &[Street], ys: &[Street], length_m: f64) -> Vec<(usize, usize)> {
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

fn make_blocks(rng: &mut Rng, town: &Town) -> Vec<Block> {
    let nx = town.xs.len() - 1;
    let ny = town.ys.len() - 1;
    let dseed = rng.next_u64() as u32;
    let mut blocks = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let cx = 0.5 * (town.xs[ix].pos + town.xs[ix + 1].pos);
            let cy = 0.5 * (town.ys[iy].pos + town.ys[iy + 1].pos);
            let n = super::rng::noise2(dseed, (cx / 350.0) as f32, (cy / 350.0) as f32);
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

fn overlaps(a: &[f64; 4], b: &[f64; 4], margin: f64) -> bool {
    a[0] < b[2] + margin && b[0] < a[2] + margin && a[1] < b[3] + margin && b[1] < a[3] + margin
}

fn facade_style(rng: &mut Rng, district: District, floors: u32) -> FacadeStyle {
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

fn place_buildings(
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
fn facade_units(rng: &mut Rng, town: &Town, prims: &mut Vec<Primitive>) {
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

fn free_spot(footprints: &[[f64; 4]], x: f64, y: f64, r: f64) -> bool {
    let b = [x - r, y - r, x + r, y + r];
    !footprints.iter().any(|f| overlaps(f, &b, 0.0))
}

fn random_tree(rng: &mut Rng, x: f64, y: f64) -> Tree {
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

fn place_lot_trees(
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

fn place_hedges(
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
fn kerbs_of_block(town: &Town, ix: usize, iy: usize, prims: &mut Vec<Primitive>) {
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
fn along_street(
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

fn street_furniture(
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

#[cfg(test)]
mod tests {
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
