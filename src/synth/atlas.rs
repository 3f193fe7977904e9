//! The texel atlas: every visible surface of the static world carries a grid of thermal
//! texels, and the precomputation fills each texel's sky view factor and, for every requested
//! time of day, the temperature of each material channel present on that surface.
//!
//! Surfaces and resolutions:
//! - the ground in 16 m tiles, 0.5 m texels within 28 m of the route, 2 m texels within 170 m,
//!   with a one-texel apron so that bilinear lookups never cross tiles; beyond, an open,
//!   unshadowed ground;
//! - box faces (facades, roofs, kerbs, hedges, walls, lamp heads, signs), 0.5 m texels on faces
//!   that face the route within 45 m, 1.5 m within 110 m, else 4 m;
//! - cylinders (trunks, poles) in 6 azimuth sectors × 1 m; canopies (spheroids) in 12 × 8
//!   azimuth × elevation cells.
//!
//! Per texel: the sky view factor ψ from 16 cosine-weighted, stratified rays (the fraction of
//! the cosine-weighted hemisphere that reaches the sky, canopies counting by their
//! transmission); the unshadowed fraction towards the sun every 20 minutes of daylight and at
//! each drive's time, interpolated linearly in between; from those the beam geometry
//! b[k] = cos θ × unshadowed fraction on the 5-minute day grid, shared by every drive (the sun
//! follows one path); and for each drive the temperatures of [`ChannelResponse::temperature`]
//! and, where water may be on the surface, [`surface_water::solve`]. Leaves take the beam with
//! the projection G = 0.5 of a spherical leaf-angle distribution instead of the spheroid's
//! cos θ.

use rayon::prelude::*;

use super::atmosphere::AirState;
use super::conditions::{History, SurfaceState};
use super::floor::floor_f64;
use super::ground::ground_sample;
use super::materials::{Channel, Family, MaterialId};
use super::moisture::{dew_point, wet_bulb};
use super::raycast::Accel;
use super::rng::{hash32, unit32};
use super::scene::{polyline_distance, Shape, Surface, Town};
use super::sun::SunState;
use super::surface_water::{self, StepKernel, StepWeather, STEP_SAMPLES, WINDOW_STEPS};
use super::thermal::{
    channel_kernels, drive_responses, ChannelIndex, ChannelKernel, ChannelResponse, DayGrid,
};
use super::weather::KELVIN;

/// One face of a box for the atlas: its corner, the unit directions of its two edges, its
/// outward normal and the lengths of the two edges.
type BoxFace = ([f64; 3], [f64; 3], [f64; 3], [f64; 3], f64, f64);

/// Number of material families.
pub const N_FAMILIES: usize = Family::ALL.len();

/// Ground tile side, m.
pub const TILE: f64 = 16.0;

/// Where a texel grid lies.
#[derive(Clone, Copy, Debug)]
pub enum GridShape {
    /// A ground tile; texel (i, j) is centred at (x0 + (i − ½)·texel, y0 + (j − ½)·texel).
    Ground {
        /// Tile corner.
        x0: f64,
        /// Tile corner.
        y0: f64,
        /// Texel size.
        texel: f64,
    },
    /// A planar face: point = origin + u·u_axis + v·v_axis, u ∈ [0, len_u], v ∈ [0, len_v].
    Face {
        /// Corner.
        origin: [f64; 3],
        /// Unit u direction.
        u_axis: [f64; 3],
        /// Unit v direction.
        v_axis: [f64; 3],
        /// Outward normal.
        normal: [f64; 3],
        /// Extent along u.
        len_u: f64,
        /// Extent along v.
        len_v: f64,
    },
    /// The side of a vertical cylinder: u = azimuth sector, v = height.
    Cylinder {
        /// Axis.
        c: [f64; 2],
        /// Radius.
        r: f64,
        /// Bottom.
        z0: f64,
        /// Top.
        z1: f64,
    },
    /// A spheroid: u = azimuth, v = elevation.
    Spheroid {
        /// Centre.
        c: [f64; 3],
        /// Horizontal semi-axis.
        a: f64,
        /// Vertical semi-axis.
        b: f64,
    },
    /// The open-ground fallback: one texel, ψ = 1, never shadowed.
    Open,
}

/// A grid of thermal texels on one surface.
#[derive(Clone, Debug)]
pub struct TexelGrid {
    /// Where it lies.
    pub shape: GridShape,
    /// Texels along u.
    pub nu: u32,
    /// Texels along v.
    pub nv: u32,
    /// Index of its first texel in the ψ array.
    pub texel0: u32,
    /// Index of its first temperature in a snapshot.
    pub temp0: u32,
    /// Channels per texel.
    pub n_ch: u8,
    /// Local channel of each family's first variant (255: absent).
    pub slots: [u8; N_FAMILIES],
    /// Global channel index of each local channel.
    pub channels: Vec<u16>,
    /// Leaves: the beam is taken with G = 0.5.
    pub leafy: bool,
}

impl TexelGrid {
    fn new(
        shape: GridShape,
        nu: u32,
        nv: u32,
        families: &[Family],
        index: &ChannelIndex,
        leafy: bool,
    ) -> Self {
        let mut slots = [255u8; N_FAMILIES];
        let mut channels = Vec::new();
        let mut fams: Vec<Family> = families.to_vec();
        fams.sort();
        fams.dedup();
        for f in fams {
            slots[f as usize] = channels.len() as u8;
            let (a, b) = f.channels();
            channels.push(index.get(&a).expect("all channels indexed") as u16);
            if f.channel_count() == 2 {
                channels.push(index.get(&b).expect("all channels indexed") as u16);
            }
        }
        Self {
            shape,
            nu: nu.max(1),
            nv: nv.max(1),
            texel0: 0,
            temp0: 0,
            n_ch: channels.len() as u8,
            slots,
            channels,
            leafy,
        }
    }

    /// Number of texels.
    pub fn len(&self) -> usize {
        self.nu as usize * self.nv as usize
    }

    /// Whether the grid has no texels (never: grids have at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre and outward normal of texel (i, j).
    pub fn texel_geometry(&self, i: u32, j: u32) -> ([f64; 3], [f64; 3]) {
        let (fi, fj) = (i as f64 + 0.5, j as f64 + 0.5);
        match self.shape {
            GridShape::Ground { x0, y0, texel } => (
                [x0 + (fi - 1.0) * texel, y0 + (fj - 1.0) * texel, 0.0],
                [0.0, 0.0, 1.0],
            ),
            GridShape::Face {
                origin,
                u_axis,
                v_axis,
                normal,
                len_u,
                len_v,
            } => {
                let u = fi / self.nu as f64 * len_u;
                let v = fj / self.nv as f64 * len_v;
                let p = [
                    origin[0] + u * u_axis[0] + v * v_axis[0],
                    origin[1] + u * u_axis[1] + v * v_axis[1],
                    origin[2] + u * u_axis[2] + v * v_axis[2],
                ];
                (p, normal)
            }
            GridShape::Cylinder { c, r, z0, z1 } => {
                let ang = fi / self.nu as f64 * std::f64::consts::TAU;
                let z = z0 + fj / self.nv as f64 * (z1 - z0);
                (
                    [c[0] + r * ang.cos(), c[1] + r * ang.sin(), z],
                    [ang.cos(), ang.sin(), 0.0],
                )
            }
            GridShape::Spheroid { c, a, b } => {
                let az = fi / self.nu as f64 * std::f64::consts::TAU;
                let el = -std::f64::consts::FRAC_PI_2 + fj / self.nv as f64 * std::f64::consts::PI;
                let (ce, se) = (el.cos(), el.sin());
                let p = [
                    c[0] + a * ce * az.cos(),
                    c[1] + a * ce * az.sin(),
                    c[2] + b * se,
                ];
                let n = normalize([ce * az.cos() / a, ce * az.sin() / a, se / b]);
                (p, n)
            }
            GridShape::Open => ([0.0; 3], [0.0, 0.0, 1.0]),
        }
    }

    /// Bilinear lookup of (temperature K, ψ) for `family` at texture value `mix`, at
    /// fractional texel coordinates (fi, fj) (texel centres at integers); u wraps for
    /// cylinders and spheroids. `None` if the family is not on this surface.
    #[inline]
    pub fn lookup(
        &self,
        temps: &[f32],
        psi: &[f32],
        fi: f64,
        fj: f64,
        family: Family,
        mix: f32,
    ) -> Option<(f32, f32)> {
        self.lookup_wet(temps, psi, None, fi, fj, family, mix)
            .map(|(t, p, _)| (t, p))
    }

    /// The index (in the ψ array) of the texel nearest to fractional coordinates (fi, fj).
    #[inline]
    pub fn nearest_texel(&self, fi: f64, fj: f64) -> usize {
        let (nu, nv) = (self.nu as i64, self.nv as i64);
        let i = if matches!(
            self.shape,
            GridShape::Cylinder { .. } | GridShape::Spheroid { .. }
        ) {
            (fi.round() as i64).rem_euclid(nu)
        } else {
            (fi.round() as i64).clamp(0, nu - 1)
        };
        let j = (fj.round() as i64).clamp(0, nv - 1);
        self.texel0 as usize + (j * nu + i) as usize
    }

    /// [`TexelGrid::lookup`] with the water on the surface (kg/m², 0 without `water`).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn lookup_wet(
        &self,
        temps: &[f32],
        psi: &[f32],
        water: Option<&[f32]>,
        fi: f64,
        fj: f64,
        family: Family,
        mix: f32,
    ) -> Option<(f32, f32, f32)> {
        let slot = self.slots[family as usize];
        if slot == 255 {
            return None;
        }
        let two = family.channel_count() == 2;
        let wrap = matches!(
            self.shape,
            GridShape::Cylinder { .. } | GridShape::Spheroid { .. }
        );
        let (nu, nv) = (self.nu as i64, self.nv as i64);
        let (ia, ib, fu) = if wrap {
            let (i0, f) = split(fi);
            (i0.rem_euclid(nu), (i0 + 1).rem_euclid(nu), f)
        } else {
            let (i0, f) = split(fi.clamp(0.0, (nu - 1) as f64));
            (i0, (i0 + 1).min(nu - 1), f)
        };
        let (ja, jb, fv) = {
            let (j0, f) = split(fj.clamp(0.0, (nv - 1) as f64));
            (j0, (j0 + 1).min(nv - 1), f)
        };
        let n_ch = self.n_ch as usize;
        let t = |i: i64, j: i64| -> (f32, f32, f32) {
            let texel = (j * nu + i) as usize;
            let base = self.temp0 as usize + texel * n_ch + slot as usize;
            let pick = |v: &[f32]| {
                let a = v[base];
                if two {
                    a + (v[base + 1] - a) * mix
                } else {
                    a
                }
            };
            (
                pick(temps),
                psi[self.texel0 as usize + texel],
                water.map_or(0.0, pick),
            )
        };
        let (a, b, c, d) = (t(ia, ja), t(ib, ja), t(ia, jb), t(ib, jb));
        let (fu, fv) = (fu as f32, fv as f32);
        let l = |x: f32, y: f32, z: f32, w: f32| {
            let top = x + (y - x) * fu;
            top + (z + (w - z) * fu - top) * fv
        };
        Some((
            l(a.0, b.0, c.0, d.0),
            l(a.1, b.1, c.1, d.1),
            l(a.2, b.2, c.2, d.2),
        ))
    }
}

#[inline]
fn split(x: f64) -> (i64, f64) {
    let f = floor_f64(x);
    (f as i64, x - f)
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

/// The ground-tile index.
#[derive(Clone, Debug)]
pub struct TileIndex {
    /// Corner of tile (0, 0).
    pub x0: f64,
    /// Corner of tile (0, 0).
    pub y0: f64,
    /// Tiles along x.
    pub ntx: usize,
    /// Tiles along y.
    pub nty: usize,
    /// Grid index of each tile (u32::MAX: none).
    pub grid: Vec<u32>,
}

impl TileIndex {
    /// The grid of the tile containing (x, y), if any.
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> Option<u32> {
        let i = floor_f64((x - self.x0) / TILE);
        let j = floor_f64((y - self.y0) / TILE);
        if i < 0.0 || j < 0.0 || i >= self.ntx as f64 || j >= self.nty as f64 {
            return None;
        }
        let g = self.grid[j as usize * self.ntx + i as usize];
        (g != u32::MAX).then_some(g)
    }
}

/// The surfaces' texel grids and the thermal state computed on them.
#[derive(Clone, Debug)]
pub struct Atlas {
    /// All texel grids.
    pub grids: Vec<TexelGrid>,
    /// First grid of each static primitive (boxes: 5 faces −x, +x, −y, +y, top; others: 1).
    pub prim_grid: Vec<u32>,
    /// Ground tiles.
    pub tiles: TileIndex,
    /// The open-ground fallback grid.
    pub open_grid: u32,
    /// Every simulated channel.
    pub channels: Vec<Channel>,
    /// Index over `channels`.
    pub channel_index: ChannelIndex,
    /// Total texels.
    pub n_texels: usize,
    /// Total temperature slots per snapshot.
    pub n_temps: usize,
}

/// The ground families (used by the fallback grid).
pub const GROUND_FAMILIES: [Family; 7] = [
    Family::Asphalt,
    Family::Paint,
    Family::Concrete,
    Family::Pavers,
    Family::Grass,
    Family::Soil,
    Family::Iron,
];

/// Every channel of every family, plus every material fully exposed (cars, people, hood).
pub fn all_channels() -> Vec<Channel> {
    let mut v: Vec<Channel> = MaterialId::all().map(Channel::full).collect();
    for f in Family::ALL {
        let (a, b) = f.channels();
        v.push(a);
        v.push(b);
    }
    v.sort();
    v.dedup();
    v
}

fn nearest_on_polyline(poly: &[[f64; 2]], x: f64, y: f64) -> [f64; 2] {
    let mut best = poly[0];
    let mut bd = f64::INFINITY;
    for w in poly.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((x - a[0]) * dx + (y - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let p = [a[0] + t * dx, a[1] + t * dy];
        let d = (p[0] - x).powi(2) + (p[1] - y).powi(2);
        if d < bd {
            bd = d;
            best = p;
        }
    }
    best
}

impl Atlas {
    /// Lays out the texel grids for `town`.
    pub fn build(town: &Town) -> Self {
        let channels = all_channels();
        let index = ChannelIndex::new(&channels);
        let route = town.route_polyline().to_vec();
        let mut grids: Vec<TexelGrid> = Vec::new();
        let mut prim_grid = Vec::with_capacity(town.primitives.len());
        for p in &town.primitives {
            prim_grid.push(grids.len() as u32);
            let families = p.surface.families(&town.buildings);
            let leafy = matches!(
                p.surface,
                Surface::Hedge | Surface::Canopy(_) | Surface::Foliage
            );
            match p.shape {
                Shape::Box { lo, hi } => {
                    let faces: [BoxFace; 5] = [
                        (
                            [lo[0], lo[1], lo[2]],
                            [0.0, 1.0, 0.0],
                            [0.0, 0.0, 1.0],
                            [-1.0, 0.0, 0.0],
                            hi[1] - lo[1],
                            hi[2] - lo[2],
                        ),
                        (
                            [hi[0], lo[1], lo[2]],
                            [0.0, 1.0, 0.0],
                            [0.0, 0.0, 1.0],
                            [1.0, 0.0, 0.0],
                            hi[1] - lo[1],
                            hi[2] - lo[2],
                        ),
                        (
                            [lo[0], lo[1], lo[2]],
                            [1.0, 0.0, 0.0],
                            [0.0, 0.0, 1.0],
                            [0.0, -1.0, 0.0],
                            hi[0] - lo[0],
                            hi[2] - lo[2],
                        ),
                        (
                            [lo[0], hi[1], lo[2]],
                            [1.0, 0.0, 0.0],
                            [0.0, 0.0, 1.0],
                            [0.0, 1.0, 0.0],
                            hi[0] - lo[0],
                            hi[2] - lo[2],
                        ),
                        (
                            [lo[0], lo[1], hi[2]],
                            [1.0, 0.0, 0.0],
                            [0.0, 1.0, 0.0],
                            [0.0, 0.0, 1.0],
                            hi[0] - lo[0],
                            hi[1] - lo[1],
                        ),
                    ];
                    for (k, (origin, u_axis, v_axis, normal, len_u, len_v)) in
                        faces.into_iter().enumerate()
                    {
                        let cx = origin[0] + 0.5 * (len_u * u_axis[0] + len_v * v_axis[0]);
                        let cy = origin[1] + 0.5 * (len_u * u_axis[1] + len_v * v_axis[1]);
                        let d = polyline_distance(&route, cx, cy);
                        let q = nearest_on_polyline(&route, cx, cy);
                        let facing = (q[0] - cx) * normal[0] + (q[1] - cy) * normal[1] > 0.0;
                        let texel = if k == 4 {
                            if d < 45.0 {
                                0.5
                            } else {
                                3.0
                            }
                        } else if d < 45.0 && facing {
                            0.5
                        } else if d < 110.0 {
                            1.5
                        } else {
                            4.0
                        };
                        let nu = (len_u / texel).ceil() as u32;
                        let nv = (len_v / texel).ceil() as u32;
                        let fams: Vec<Family> = match p.surface {
                            Surface::Building(i) => {
                                let s = &town.buildings[i as usize].style;
                                if k == 4 {
                                    vec![s.roof, s.wall]
                                } else {
                                    families.clone()
                                }
                            }
                            _ => families.clone(),
                        };
                        grids.push(TexelGrid::new(
                            GridShape::Face {
                                origin,
                                u_axis,
                                v_axis,
                                normal,
                                len_u,
                                len_v,
                            },
                            nu,
                            nv,
                            &fams,
                            &index,
                            leafy,
                        ));
                    }
                }
                Shape::Cylinder { c, r, z0, z1 } => {
                    let nv = ((z1 - z0) / 1.0).ceil() as u32;
                    grids.push(TexelGrid::new(
                        GridShape::Cylinder { c, r, z0, z1 },
                        6,
                        nv,
                        &families,
                        &index,
                        leafy,
                    ));
                }
                Shape::Spheroid { c, a, b } => {
                    grids.push(TexelGrid::new(
                        GridShape::Spheroid { c, a, b },
                        12,
                        8,
                        &families,
                        &index,
                        leafy,
                    ));
                }
            }
        }
        // Ground tiles over the route's neighbourhood.
        let (mut bx0, mut by0, mut bx1, mut by1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for p in &route {
            bx0 = bx0.min(p[0]);
            by0 = by0.min(p[1]);
            bx1 = bx1.max(p[0]);
            by1 = by1.max(p[1]);
        }
        let margin = 180.0;
        let tx0 = floor_f64((bx0 - margin) / TILE) * TILE;
        let ty0 = floor_f64((by0 - margin) / TILE) * TILE;
        let ntx = (((bx1 + margin - tx0) / TILE).ceil() as usize).max(1);
        let nty = (((by1 + margin - ty0) / TILE).ceil() as usize).max(1);
        let tile_specs: Vec<(usize, f64, f64, f64)> = (0..ntx * nty)
            .filter_map(|t| {
                let (i, j) = (t % ntx, t / ntx);
                let x0 = tx0 + i as f64 * TILE;
                let y0 = ty0 + j as f64 * TILE;
                let d = polyline_distance(&route, x0 + 0.5 * TILE, y0 + 0.5 * TILE);
                if d < 28.0 {
                    Some((t, x0, y0, 0.5))
                } else if d < 170.0 {
                    Some((t, x0, y0, 2.0))
                } else {
                    None
                }
            })
            .collect();
        // Which families occur in each tile (sampled finely; a family missed here falls back
        // to the open ground at render time).
        let tile_fams: Vec<Vec<Family>> = tile_specs
            .par_iter()
            .map(|&(_, x0, y0, texel)| {
                let step = if texel < 1.0 { 0.25 } else { 1.0 };
                let mut seen = [false; N_FAMILIES];
                let n = ((TILE + 2.0 * texel) / step).ceil() as usize + 1;
                for a in 0..n {
                    for b in 0..n {
                        let x = x0 - texel + a as f64 * step;
                        let y = y0 - texel + b as f64 * step;
                        let s = ground_sample(town, x, y, 0.0, 0.0);
                        seen[s.base as usize] = true;
                        if s.cover > 0.0 {
                            seen[s.over as usize] = true;
                        }
                    }
                }
                Family::ALL
                    .iter()
                    .copied()
                    .filter(|f| seen[*f as usize])
                    .collect()
            })
            .collect();
        let mut tile_grid = vec![u32::MAX; ntx * nty];
        for (&(t, x0, y0, texel), fams) in tile_specs.iter().zip(&tile_fams) {
            tile_grid[t] = grids.len() as u32;
            let n = (TILE / texel).round() as u32 + 2;
            grids.push(TexelGrid::new(
                GridShape::Ground { x0, y0, texel },
                n,
                n,
                fams,
                &index,
                false,
            ));
        }
        let open_grid = grids.len() as u32;
        grids.push(TexelGrid::new(
            GridShape::Open,
            1,
            1,
            &GROUND_FAMILIES,
            &index,
            false,
        ));
        let mut n_texels = 0usize;
        let mut n_temps = 0usize;
        for g in &mut grids {
            g.texel0 = n_texels as u32;
            g.temp0 = n_temps as u32;
            n_texels += g.len();
            n_temps += g.len() * g.n_ch as usize;
        }
        Self {
            grids,
            prim_grid,
            tiles: TileIndex {
                x0: tx0,
                y0: ty0,
                ntx,
                nty,
                grid: tile_grid,
            },
            open_grid,
            channels,
            channel_index: index,
            n_texels,
            n_temps,
        }
    }
}

/// The world's surfaces on one drive: temperatures and water of every texel channel at the
/// drive's time, and the drive's air and sun.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The drive.
    pub drive: super::conditions::Drive,
    /// Sample of the day grid (the drive's clock time).
    pub sample: usize,
    /// Temperatures (K), laid out as the atlas's temperature slots.
    pub temps: Vec<f32>,
    /// Water on the surfaces (kg/m²), laid out as `temps`; `None` if dry everywhere.
    pub water: Option<Vec<f32>>,
    /// The air at the drive's time.
    pub air: AirState,
    /// The sun at the drive's time, with the drive's irradiance.
    pub sun: SunState,
    /// The air's wet-bulb temperature, °C.
    pub wet_bulb_c: f64,
    /// Hours since the sun set (0 by day), for the dew on dynamic objects.
    pub hours_since_sunset: f64,
    /// Each texel's unshadowed fraction towards the sun at the drive's time, in 1/255 (0 at
    /// night).
    pub sun_fraction: Vec<u8>,
    /// Every channel's response at the drive's time (index 0), indexed like
    /// `Atlas::channels`.
    pub responses: Vec<ChannelResponse>,
}

/// The computed thermal field: sky view factors and one snapshot per drive.
#[derive(Clone, Debug)]
pub struct ThermalField {
    /// Sky view factor per texel.
    pub psi: Vec<f32>,
    /// One snapshot per drive.
    pub snapshots: Vec<Snapshot>,
    /// Channel kernels, indexed like `Atlas::channels`.
    pub kernels: Vec<ChannelKernel>,
    /// The sun's path and the climate.
    pub day: DayGrid,
}

/// 16 stratified, cosine-weighted directions about `n`, rotated by `rot` (radians).
fn hemisphere(n: [f64; 3], rot: f64, out: &mut [[f64; 3]; 16]) {
    let t = if n[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let b1 = normalize([
        t[1] * n[2] - t[2] * n[1],
        t[2] * n[0] - t[0] * n[2],
        t[0] * n[1] - t[1] * n[0],
    ]);
    let b2 = [
        n[1] * b1[2] - n[2] * b1[1],
        n[2] * b1[0] - n[0] * b1[2],
        n[0] * b1[1] - n[1] * b1[0],
    ];
    for a in 0..4 {
        for b in 0..4 {
            let u1 = (a as f64 + 0.5) / 4.0;
            let u2 = (b as f64 + 0.5 + 0.5 * (a % 2) as f64) / 4.0;
            let r = u1.sqrt();
            let phi = std::f64::consts::TAU * u2 + rot;
            let (x, y, z) = (r * phi.cos(), r * phi.sin(), (1.0 - u1).sqrt());
            out[a * 4 + b] = [
                x * b1[0] + y * b2[0] + z * n[0],
                x * b1[1] + y * b2[1] + z * n[1],
                x * b1[2] + y * b2[2] + z * n[2],
            ];
        }
    }
}

/// One drive's inputs to the texel loop.
struct DrivePlan {
    sample: usize,
    responses: Vec<ChannelResponse>,
    weather: Vec<StepWeather>,
    /// The step of the coldest air in the window.
    coldest: usize,
    /// Water is possible at all (not the dry counterfactual).
    water: bool,
    /// The first step with rain, if it rains within the window.
    first_rain: Option<usize>,
}

fn plan_drive(grid: &DayGrid, kernels: &[ChannelKernel], history: &History) -> DrivePlan {
    let sample = super::thermal::sample_index(history.drive.time.hour());
    let end = History::last_day(sample);
    let times: Vec<usize> = (0..WINDOW_STEPS)
        .map(|i| end - (WINDOW_STEPS - 1 - i) * STEP_SAMPLES)
        .collect();
    let responses = drive_responses(grid, kernels, history, &times);
    let weather: Vec<StepWeather> = times
        .iter()
        .map(|&w| {
            let air_c = history.air_k[w] - KELVIN;
            StepWeather {
                air_c,
                vapour_hpa: history.vapour_hpa[w],
                rain: history.rain_mm_h[w] / 3600.0,
                rain_c: wet_bulb(air_c, history.vapour_hpa[w]),
                sky_lw: history.sky_lw[w],
                dew_c: dew_point(history.vapour_hpa[w]),
            }
        })
        .collect();
    let coldest = (0..weather.len())
        .min_by(|&a, &b| weather[a].air_c.total_cmp(&weather[b].air_c))
        .unwrap_or(0);
    DrivePlan {
        sample,
        responses,
        first_rain: weather.iter().position(|w| w.rain > 0.0),
        weather,
        coldest,
        water: history.drive.surface != SurfaceState::Dry,
    }
}

/// Computes sky view factors and one snapshot per drive of `histories`.
pub fn compute_field(
    town: &Town,
    atlas: &Atlas,
    accel: &Accel,
    day: &DayGrid,
    histories: &[History],
) -> ThermalField {
    let kernels = channel_kernels(day, &atlas.channels);
    let step_kernels: Vec<StepKernel> = kernels.iter().map(StepKernel::new).collect();
    let capacities: Vec<f64> = atlas
        .channels
        .iter()
        .map(|c| surface_water::capacity(c.material))
        .collect();
    let plans: Vec<DrivePlan> = histories
        .iter()
        .map(|h| plan_drive(day, &kernels, h))
        .collect();
    let last = WINDOW_STEPS - 1;
    let seed = town.texture_seed;
    let samples: Vec<usize> = plans.iter().map(|p| p.sample).collect();
    // Knots where the unshadowed fraction is evaluated.
    let mut knots: Vec<usize> = Vec::new();
    if let Some((k0, k1)) = day.daylight {
        knots.extend((k0..=k1).filter(|k| k % 4 == 0));
        knots.push(k0);
        knots.push(k1);
        knots.extend(samples.iter().copied().filter(|&s| s >= k0 && s <= k1));
    }
    knots.sort_unstable();
    knots.dedup();
    let daylight = day.daylight_range();
    type GridOut = (Vec<f32>, Vec<Vec<f32>>, Vec<Vec<f32>>, Vec<Vec<u8>>);
    // The knot of each drive's time, when the sun is up then.
    let drive_knot: Vec<Option<usize>> = samples
        .iter()
        .map(|s| {
            day.sun[*s]
                .is_up()
                .then(|| knots.iter().position(|k| k == s))
                .flatten()
        })
        .collect();
    let per_grid: Vec<GridOut> = atlas
        .grids
        .par_iter()
        .map(|g| {
            let n_ch = g.n_ch as usize;
            let mut psi_out = Vec::with_capacity(g.len());
            let mut temps_out: Vec<Vec<f32>> = plans
                .iter()
                .map(|_| Vec::with_capacity(g.len() * n_ch))
                .collect();
            let mut water_out: Vec<Vec<f32>> = plans
                .iter()
                .map(|_| Vec::with_capacity(g.len() * n_ch))
                .collect();
            let mut sun_out: Vec<Vec<u8>> =
                plans.iter().map(|_| Vec::with_capacity(g.len())).collect();
            let mut dirs = [[0.0; 3]; 16];
            let mut lit = vec![0.0f32; knots.len()];
            let mut b = vec![0.0f32; daylight.len()];
            for j in 0..g.nv {
                for i in 0..g.nu {
                    let (p, n) = g.texel_geometry(i, j);
                    let open = matches!(g.shape, GridShape::Open);
                    let off = 0.03;
                    let o = [p[0] + off * n[0], p[1] + off * n[1], p[2] + off * n[2]];
                    let h = hash32((g.texel0 + j * g.nu + i).wrapping_mul(0x9e37_79b1) ^ seed);
                    let psi = if open {
                        1.0
                    } else {
                        hemisphere(n, unit32(h) as f64 * std::f64::consts::TAU, &mut dirs);
                        dirs.iter()
                            .map(|d| {
                                accel.transmission(&town.primitives, seed, o, *d, f64::INFINITY)
                            })
                            .sum::<f32>()
                            / 16.0
                    };
                    for (l, &k) in lit.iter_mut().zip(&knots) {
                        let sd = day.sun[k].direction;
                        let cos = n[0] * sd[0] + n[1] * sd[1] + n[2] * sd[2];
                        *l = if open {
                            1.0
                        } else if cos > 0.0 || g.leafy {
                            accel.transmission(&town.primitives, seed, o, sd, f64::INFINITY)
                        } else {
                            0.0
                        };
                    }
                    // The beam geometry on the day grid.
                    let mut kn = 0usize;
                    for (bk, k) in b.iter_mut().zip(daylight.clone()) {
                        while kn + 1 < knots.len() && knots[kn + 1] <= k {
                            kn += 1;
                        }
                        let l = if knots[kn] == k || kn + 1 >= knots.len() {
                            lit[kn]
                        } else {
                            let (ka, kb) = (knots[kn], knots[kn + 1]);
                            let w = (k - ka) as f32 / (kb - ka) as f32;
                            lit[kn] + (lit[kn + 1] - lit[kn]) * w
                        };
                        let sun = &day.sun[k];
                        *bk = if !sun.is_up() {
                            0.0
                        } else if g.leafy {
                            0.5 * l
                        } else {
                            let c = n[0] * sun.direction[0]
                                + n[1] * sun.direction[1]
                                + n[2] * sun.direction[2];
                            c.max(0.0) as f32 * l
                        };
                    }
                    psi_out.push(psi);
                    for (out, knot) in sun_out.iter_mut().zip(&drive_knot) {
                        out.push(
                            knot.map_or(0, |k| (lit[k].clamp(0.0, 1.0) * 255.0).round() as u8),
                        );
                    }
                    let exposure = surface_water::rain_exposure(n[2], psi as f64);
                    for (si, plan) in plans.iter().enumerate() {
                        for &c in &g.channels {
                            let r = &plan.responses[c as usize];
                            let t_end = r.temperature(last, psi, &b);
                            let mut out = (t_end, 0.0f32);
                            if plan.water {
                                let near = |k: usize, t: f32, margin: f64| {
                                    (t as f64 - KELVIN) < plan.weather[k].dew_c + margin
                                };
                                let mut start = plan.first_rain;
                                if start.is_none()
                                    && (near(last, t_end, 1.0)
                                        || near(
                                            plan.coldest,
                                            r.temperature(plan.coldest, psi, &b),
                                            1.0,
                                        ))
                                {
                                    // The first 2-hour step at which the surface comes within
                                    // 1.5 K of the dew point (the solver starts one earlier).
                                    start = (0..=last)
                                        .step_by(4)
                                        .find(|&k| near(k, r.temperature(k, psi, &b), 1.5));
                                    if start.is_none() {
                                        start = Some(last);
                                    }
                                }
                                if let Some(first) = start {
                                    let texel = surface_water::Texel {
                                        psi: psi as f64,
                                        exposure,
                                        capacity: capacities[c as usize],
                                    };
                                    out = surface_water::solve(
                                        &step_kernels[c as usize],
                                        &texel,
                                        first.saturating_sub(4),
                                        &mut |k| {
                                            if k == last {
                                                t_end
                                            } else {
                                                r.temperature(k, psi, &b)
                                            }
                                        },
                                        &plan.weather,
                                        day.t_ref,
                                    );
                                }
                            }
                            temps_out[si].push(out.0);
                            water_out[si].push(out.1);
                        }
                    }
                }
            }
            (psi_out, temps_out, water_out, sun_out)
        })
        .collect();
    let mut psi = Vec::with_capacity(atlas.n_texels);
    let mut snaps: Vec<Vec<f32>> = plans
        .iter()
        .map(|_| Vec::with_capacity(atlas.n_temps))
        .collect();
    let mut waters: Vec<Vec<f32>> = plans
        .iter()
        .map(|_| Vec::with_capacity(atlas.n_temps))
        .collect();
    let mut suns: Vec<Vec<u8>> = plans
        .iter()
        .map(|_| Vec::with_capacity(atlas.n_texels))
        .collect();
    for (p, t, w, f) in per_grid {
        psi.extend(p);
        for (s, v) in suns.iter_mut().zip(f) {
            s.extend(v);
        }
        for (s, v) in snaps.iter_mut().zip(t) {
            s.extend(v);
        }
        for (s, v) in waters.iter_mut().zip(w) {
            s.extend(v);
        }
    }
    let snapshots = plans
        .into_iter()
        .zip(histories)
        .zip(snaps.into_iter().zip(waters).zip(suns))
        .map(|((plan, hist), ((temps, water), sun_fraction))| {
            let w = History::last_day(plan.sample);
            let air = hist.air_state(w);
            let sun = hist.sun_at(w, &day.sun[plan.sample]);
            let hours_since_sunset = match day.daylight {
                Some((_, k1)) if !sun.is_up() => {
                    let h = super::thermal::sample_hour(plan.sample);
                    (h - super::thermal::sample_hour(k1)).rem_euclid(24.0)
                }
                _ => 0.0,
            };
            let water = water.iter().any(|&x| x > 0.0).then_some(water);
            let responses = plan
                .responses
                .into_iter()
                .map(|mut r| {
                    r.base_k = vec![r.base_k[last]];
                    r.per_svf = vec![r.per_svf[last]];
                    r.diffuse0 = vec![r.diffuse0[last]];
                    r.diffuse1 = vec![r.diffuse1[last]];
                    r.beam = vec![std::mem::take(&mut r.beam[last])];
                    r
                })
                .collect();
            Snapshot {
                drive: hist.drive,
                sample: plan.sample,
                temps,
                water,
                air,
                sun,
                wet_bulb_c: wet_bulb(air.air_c(), air.vapour_hpa),
                hours_since_sunset,
                sun_fraction,
                responses,
            }
        })
        .collect();
    ThermalField {
        psi,
        snapshots,
        kernels,
        day: day.clone(),
    }
}
