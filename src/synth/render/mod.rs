//! Rendering a frame: which surface each pixel sees, and the radiance it sends to the camera.
//!
//! One concern a module: [`visibility`] (column casting: which surface each pixel sees),
//! [`shading`] (the radiance of what is hit), [`dynamic`] (cars and pedestrians: their parts'
//! temperatures and radiance), [`traversal_scene`] (the per-traversal state they share).
//! [`render_radiance`] casts and shades every column of a frame in parallel.

mod dynamic;
mod shading;
mod traversal_scene;
mod visibility;

pub use traversal_scene::TraversalScene;

use dynamic::{car_boxes, CarTemps, DynKind, DynPrim};
use visibility::{column_range, dist_to_rect};

use rayon::prelude::*;

use super::scene::Shape;
use super::traversal::{FramePose, Traversal};
use super::world::{ThermalState, World};

/// The view range, m.
pub const VIEW_RANGE: f64 = 300.0;
/// The view range of the ray caster's big foliage masses (hillsides), m (their footprint's
/// bounding box within this distance).
pub const HILL_RANGE: f64 = 3000.0;

const SKY: u32 = u32::MAX;
const GROUND: u32 = u32::MAX - 1;
const HOOD: u32 = u32::MAX - 2;
const FAR: u32 = u32::MAX - 3;

#[derive(Clone, Copy)]
struct Hit {
    t: f32,
    id: u32,
    face: u8,
}

/// Per-frame view geometry.
struct View {
    cam: [f64; 3],
    fwd: [f64; 2],
    right: [f64; 2],
    fx: f64,
    fy: f64,
    cx: f64,
    cy_eff: f64,
    w: usize,
    h: usize,
    hood: bool,
}

impl View {
    #[inline]
    fn column_dir(&self, u: usize) -> ([f64; 2], f64) {
        let xu = (u as f64 - self.cx) / self.fx;
        let d = [
            self.fwd[0] + xu * self.right[0],
            self.fwd[1] + xu * self.right[1],
        ];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        ([d[0] / l, d[1] / l], 1.0 / l)
    }

    #[inline]
    fn slope(&self, v: usize, inv: f64) -> f64 {
        (self.cy_eff - v as f64) / self.fy * inv
    }

    /// The first hood row of column u (h if no hood).
    fn hood_row(&self, u: usize) -> usize {
        if !self.hood {
            return self.h;
        }
        let x = (u as f64 - 0.5 * self.w as f64) / (0.5 * self.w as f64);
        let top = self.h as f64 * (1.0 - 0.125 * (1.0 - 0.4 * x * x));
        top.round() as usize
    }
}

/// One frame's view, dynamic objects and per-column candidate bins.
struct FrameSetup {
    view: View,
    dyns: Vec<DynPrim>,
    /// Candidate ids of column u: `bins[offs[u]..offs[u + 1]]`.
    bins: Vec<u32>,
    offs: Vec<usize>,
}

/// Renders the scene radiance (W m⁻² sr⁻¹, row-major) of frame `frame` of `trav`.
pub fn render_radiance(
    world: &World,
    thermal: &ThermalState,
    scene: &TraversalScene,
    trav: &Traversal,
    frame: usize,
) -> Vec<f32> {
    let f = setup(world, scene, trav, frame);
    let (w, h) = (f.view.w, f.view.h);
    let snap = &thermal.field.snapshots[scene.snap];
    let ctx = Ctx {
        world,
        scene,
        temps: &snap.temps,
        water: snap.water.as_deref(),
        sun_fraction: &snap.sun_fraction,
        psi: &thermal.field.psi,
        view: &f.view,
        dyns: &f.dyns,
        n_static: world.town.primitives.len(),
    };
    let columns: Vec<Vec<f32>> = (0..w)
        .into_par_iter()
        .map(|u| ctx.column(u, &f.bins[f.offs[u]..f.offs[u + 1]]))
        .collect();
    let mut out = vec![0.0f32; w * h];
    for (u, col) in columns.iter().enumerate() {
        for (v, &l) in col.iter().enumerate() {
            out[v * w + u] = l;
        }
    }
    out
}

/// The fraction of the pixels of frame `frame` of `trav` that see the sky (rows above the
/// horizon that meet no object; the hood and ground beyond the view range are not sky), by the
/// same visibility pass as [`render_radiance`].
pub fn sky_fraction(world: &World, scene: &TraversalScene, trav: &Traversal, frame: usize) -> f64 {
    let f = setup(world, scene, trav, frame);
    let ctx = Ctx {
        world,
        scene,
        temps: &[],
        water: None,
        sun_fraction: &[],
        psi: &[],
        view: &f.view,
        dyns: &f.dyns,
        n_static: world.town.primitives.len(),
    };
    let sky: usize = (0..f.view.w)
        .into_par_iter()
        .map(|u| {
            let (hits, _) = ctx.visibility(u, &f.bins[f.offs[u]..f.offs[u + 1]]);
            hits.iter().filter(|h| h.id == SKY).count()
        })
        .sum();
    sky as f64 / (f.view.w * f.view.h) as f64
}

fn setup(world: &World, scene: &TraversalScene, trav: &Traversal, frame: usize) -> FrameSetup {
    let pose: &FramePose = &trav.frames[frame];
    let cam = &world.params.camera.intrinsics;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let view = View {
        cam: pose.position,
        fwd: [pose.yaw.cos(), pose.yaw.sin()],
        right: [pose.yaw.sin(), -pose.yaw.cos()],
        fx: cam.fx,
        fy: cam.fy,
        cx: cam.cx,
        cy_eff: cam.cy + cam.fy * pose.pitch.tan(),
        w,
        h,
        hood: world.params.camera.hood,
    };
    // Dynamic objects of this frame.
    let mut dyns: Vec<DynPrim> = Vec::new();
    for (c, t) in trav.parked.iter().zip(&scene.parked) {
        let (b, cab) = car_boxes(c);
        dyns.push(DynPrim {
            shape: b,
            kind: DynKind::Body { temps: *t, car: *c },
        });
        dyns.push(DynPrim {
            shape: cab,
            kind: DynKind::Cabin { temps: *t, car: *c },
        });
    }
    for (m, t) in trav.moving.iter().zip(&scene.moving) {
        if let Some(p) = m.position(&world.path, pose) {
            let mut car = m.car;
            car.centre = p;
            let (b, cab) = car_boxes(&car);
            dyns.push(DynPrim {
                shape: b,
                kind: DynKind::Body { temps: *t, car },
            });
            dyns.push(DynPrim {
                shape: cab,
                kind: DynKind::Cabin { temps: *t, car },
            });
        }
    }
    for p in &trav.pedestrians {
        dyns.push(DynPrim {
            shape: Shape::Cylinder {
                c: p.xy,
                r: 0.22,
                z0: 0.0,
                z1: p.height,
            },
            kind: DynKind::Person { top: p.height },
        });
    }
    // Candidates and column bins.
    let prims = &world.town.primitives;
    let n_static = prims.len();
    let half_fov = ((w as f64 - cam.cx).max(cam.cx) / cam.fx).atan() + 0.05;
    let reach = VIEW_RANGE / half_fov.cos().max(0.2);
    let pts = [
        [view.cam[0], view.cam[1]],
        [
            view.cam[0] + reach * (half_fov.cos() * view.fwd[0] + half_fov.sin() * view.right[0]),
            view.cam[1] + reach * (half_fov.cos() * view.fwd[1] + half_fov.sin() * view.right[1]),
        ],
        [
            view.cam[0] + reach * (half_fov.cos() * view.fwd[0] - half_fov.sin() * view.right[0]),
            view.cam[1] + reach * (half_fov.cos() * view.fwd[1] - half_fov.sin() * view.right[1]),
        ],
    ];
    let rect = [
        pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - 5.0,
        pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) - 5.0,
        pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + 5.0,
        pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max) + 5.0,
    ];
    let mut seen = vec![false; n_static];
    let mut cands: Vec<(u32, usize, usize, f64)> = Vec::new();
    world.accel.for_each_in_rect(rect, |id| {
        let i = id as usize;
        if seen[i] {
            return;
        }
        seen[i] = true;
        let b = prims[i].shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > VIEW_RANGE {
            return;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push((id, u0, u1, dist));
        }
    });
    // The ray caster's big foliage masses (hillsides) are not binned; they are drawn out to
    // HILL_RANGE.
    for &id in world.accel.big() {
        let b = prims[id as usize].shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > HILL_RANGE {
            continue;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push((id, u0, u1, dist));
        }
    }
    for (k, d) in dyns.iter().enumerate() {
        let b = d.shape.bounds2();
        let dist = dist_to_rect(view.cam, b);
        if dist > VIEW_RANGE {
            continue;
        }
        if let Some((u0, u1)) = column_range(&view, b) {
            cands.push(((n_static + k) as u32, u0, u1, dist));
        }
    }
    // Near objects first (a stable sort by the distance to their footprint's bounding box):
    // the nearest hit wins whatever the order, but canopies and foliage behind an earlier
    // hit are skipped, so front-to-back order saves most of their work.
    cands.sort_by(|a, b| a.3.total_cmp(&b.3));
    // Difference array (signed: a column may end more ranges than it starts) → per-column
    // counts → prefix sums.
    let mut start = vec![0i64; w + 1];
    for &(_, u0, u1, _) in &cands {
        start[u0] += 1;
        start[u1 + 1] -= 1;
    }
    let mut counts = vec![0u32; w];
    let mut run = 0i64;
    for u in 0..w {
        run += start[u];
        counts[u] = run as u32;
    }
    let mut offs = vec![0usize; w + 1];
    for u in 0..w {
        offs[u + 1] = offs[u] + counts[u] as usize;
    }
    let mut fill = offs.clone();
    let mut bins = vec![0u32; offs[w]];
    for &(id, u0, u1, _) in &cands {
        for u in u0..=u1 {
            bins[fill[u]] = id;
            fill[u] += 1;
        }
    }
    FrameSetup {
        view,
        dyns,
        bins,
        offs,
    }
}

struct Ctx<'a> {
    world: &'a World,
    scene: &'a TraversalScene,
    temps: &'a [f32],
    water: Option<&'a [f32]>,
    sun_fraction: &'a [u8],
    psi: &'a [f32],
    view: &'a View,
    dyns: &'a [DynPrim],
    n_static: usize,
}

impl Ctx<'_> {
    fn shape(&self, id: u32) -> &Shape {
        let i = id as usize;
        if i < self.n_static {
            &self.world.town.primitives[i].shape
        } else {
            &self.dyns[i - self.n_static].shape
        }
    }

    fn column(&self, u: usize, bin: &[u32]) -> Vec<f32> {
        let (hits, slopes) = self.visibility(u, bin);
        let v = self.view;
        let (d, inv) = v.column_dir(u);
        let o = [v.cam[0], v.cam[1]];
        let zc = v.cam[2];
        let sky = &self.scene.sky;
        hits.iter()
            .enumerate()
            .map(|(r, hit)| {
                let s = slopes[r];
                let vl = (1.0 + s * s).sqrt();
                let view3 = [(d[0] / vl) as f32, (d[1] / vl) as f32, (s / vl) as f32];
                match hit.id {
                    SKY => sky.radiance(view3[2]),
                    FAR => sky.air,
                    HOOD => self.hood(r, view3),
                    _ => {
                        let t = hit.t as f64;
                        let p = [o[0] + d[0] * t, o[1] + d[1] * t, zc + s * t];
                        let l = if hit.id == GROUND {
                            self.ground(p, t, inv, d, view3)
                        } else {
                            self.object(hit, p, t, inv, d, view3)
                        };
                        let tau = sky.transmittance((t * vl) as f32);
                        tau * l + (1.0 - tau) * sky.air
                    }
                }
            })
            .collect()
    }
}
