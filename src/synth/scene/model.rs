//! The scene model: the street grid's streets and blocks, buildings, trees and the static
//! primitives (shapes with their surfaces) that the ray caster and the renderer see; [`Town`]
//! holds them all.

use super::streets::{cell_of, polyline_distance};
use crate::synth::materials::Family;
use crate::synth::params::SceneKind;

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
    /// `synth::valley`).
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
/// ([`crate::synth::valley`]).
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
    pub valley: Option<crate::synth::valley::Valley>,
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
