//! Shading: the radiance a visible surface sends to the camera.
//!
//! The hit surface's texel grid gives temperature and sky view factor (bilinear), its pattern
//! gives the family and texture value over the pixel footprint, and the radiance follows
//! [`Sky::surface`](crate::synth::radiance::Sky::surface); overlays (paint, glass) blend by
//! coverage; the atmosphere attenuates with distance. Canopies are porous: gaps open where
//! 3-D noise is low, more often near the silhouette, and then the ray goes on. The ego car's
//! hood fills the bottom of the frame when enabled.

use super::{Ctx, Hit};
use crate::synth::atlas::GridShape;
use crate::synth::facade::facade_sample;
use crate::synth::foliage::{fleck_excess, LeafLight};
use crate::synth::ground::ground_sample;
use crate::synth::materials::{Family, MaterialId};
use crate::synth::pattern::Sample;
use crate::synth::rng::{fbm2, noise3, unit32};
use crate::synth::scene::{Shape, Surface};
use crate::synth::surface_water::wet_emissivity;

/// Water (kg/m²) above which the ground's film overflows into puddles.
pub(super) const PUDDLE_FILM: f32 = 0.5;

/// Whether the ground at `xy` holding `water` kg/m² is under a puddle: the relief's
/// depressions are where a smooth value-noise field (features of about 1.5 m) exceeds 0.6,
/// about an eighth of the surface; they fill from the deepest up as the water beyond the film
/// (0.5 mm) grows towards the surface's capacity (1.5 mm).
#[inline]
pub(super) fn puddle(seed: u32, xy: [f64; 2], water: f32) -> bool {
    let fill = ((water - PUDDLE_FILM) / (1.5 - PUDDLE_FILM)).clamp(0.0, 1.0);
    let depth = (fbm2(seed ^ 0x9dd1, (xy[0] / 1.5) as f32, (xy[1] / 1.5) as f32) - 0.6) / 0.4;
    depth > 1.0 - fill
}

impl Ctx<'_> {
    pub(super) fn hood(&self, r: usize, view3: [f32; 3]) -> f32 {
        let sky = &self.scene.sky;
        let b = self.world.band.radiance(self.scene.hood);
        // A glossy hood curving down towards the bottom of the frame: its normal tilts
        // forward with the row, so the mirror direction climbs from the horizon to the sky.
        let frac = ((r as f64 - 0.87 * self.view.h as f64) / (0.13 * self.view.h as f64))
            .clamp(0.0, 1.0) as f32;
        let tilt = 0.15 + 0.5 * frac;
        let n = [view3[0] * tilt, view3[1] * tilt, 1.0];
        let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = [n[0] / nl, n[1] / nl, n[2] / nl];
        let m = MaterialId::HoodPaint.get();
        sky.surface(b, m.emissivity as f32, m.specular as f32, 0.9, view3, n)
    }

    /// Radiance of a sample on a grid, given fractional texel coordinates. On the ground
    /// (`ground` = the point's x, y), water beyond the film fills the relief's depressions
    /// into puddles, which mirror the sky by Fresnel reflection.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn radiance_of(
        &self,
        grid: u32,
        fi: f64,
        fj: f64,
        s: &Sample,
        view3: [f32; 3],
        n: [f32; 3],
        fallback_open: bool,
        ground: Option<[f64; 2]>,
        fleck: f32,
    ) -> f32 {
        let sky = &self.scene.sky;
        let atlas = &self.world.atlas;
        let g = &atlas.grids[grid as usize];
        let one = |fam: Family, mix: f32| -> Option<f32> {
            let (mut t, psi, w) =
                match g.lookup_wet(self.temps, self.psi, self.water, fi, fj, fam, mix) {
                    Some(v) => v,
                    None if fallback_open => atlas.grids[atlas.open_grid as usize]
                        .lookup_wet(self.temps, self.psi, self.water, 0.0, 0.0, fam, mix)?,
                    None => return None,
                };
            if s.tag != 0 {
                let k = match fam {
                    Family::GlassSingle => self.scene.glass_sens[0],
                    Family::GlassDouble => self.scene.glass_sens[1],
                    _ => 0.0,
                };
                t += k * (unit32(s.tag) - 0.4) * 5.0;
            }
            if fleck != 0.0 {
                let (ga, gb) = self.scene.fleck_gain[fam as usize];
                t += fleck * (ga + (gb - ga) * mix);
            }
            let b = self.world.band.radiance(t);
            if w > PUDDLE_FILM {
                if let Some(xy) = ground {
                    if fam.impervious() && puddle(self.world.town.texture_seed, xy, w) {
                        let r = self.scene.water_mirror.reflectance(-view3[2]);
                        return Some(sky.water(b, r, psi, view3, n));
                    }
                }
            }
            let eps = wet_emissivity(fam.emissivity(mix), w);
            Some(sky.surface(b, eps, fam.specular(mix), psi, view3, n))
        };
        let base = one(s.base, s.base_mix).unwrap_or(sky.air);
        if s.cover > 0.0 {
            if let Some(o) = one(s.over, s.over_mix) {
                return base + (o - base) * s.cover;
            }
        }
        base
    }

    pub(super) fn ground(
        &self,
        p: [f64; 3],
        t: f64,
        inv: f64,
        d: [f64; 2],
        view3: [f32; 3],
    ) -> f32 {
        let v = self.view;
        let fp_r = (t * t * inv / (v.cam[2] * v.fy)).min(30.0);
        let fp_l = t * inv / v.fx;
        let fpx = d[0].abs() * fp_r + d[1].abs() * fp_l;
        let fpy = d[1].abs() * fp_r + d[0].abs() * fp_l;
        let s = ground_sample(&self.world.town, p[0], p[1], fpx, fpy);
        let atlas = &self.world.atlas;
        let (grid, fi, fj) = match atlas.tiles.at(p[0], p[1]) {
            Some(gi) => match atlas.grids[gi as usize].shape {
                GridShape::Ground { x0, y0, texel } => {
                    (gi, (p[0] - x0) / texel + 0.5, (p[1] - y0) / texel + 0.5)
                }
                _ => (atlas.open_grid, 0.0, 0.0),
            },
            None => (atlas.open_grid, 0.0, 0.0),
        };
        let sc = self.scene;
        let fleck = if sc.beam_on_ground > 0.0 && grid != atlas.open_grid {
            let texel = atlas.grids[grid as usize].nearest_texel(fi, fj);
            let frac = self.sun_fraction[texel] as f32 / 255.0;
            fleck_excess(
                &sc.quantiles,
                self.world.town.texture_seed ^ sc.leaves,
                [p[0], p[1]],
                frac,
                sc.beam_on_ground,
                fpx.max(fpy),
            )
        } else {
            0.0
        };
        self.radiance_of(
            grid,
            fi,
            fj,
            &s,
            view3,
            [0.0, 0.0, 1.0],
            true,
            Some([p[0], p[1]]),
            fleck,
        )
    }

    /// Radiance of the leaf a pixel sees in a crown or hedge texel (see [`crate::synth::foliage`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn leaves(
        &self,
        grid: u32,
        fi: f64,
        fj: f64,
        p: [f64; 3],
        depth: u8,
        footprint: f64,
        exposure: f32,
        view3: [f32; 3],
        n: [f32; 3],
    ) -> f32 {
        let sky = &self.scene.sky;
        let g = &self.world.atlas.grids[grid as usize];
        let fam = Family::Canopy;
        let lookup = |mix: f32| g.lookup_wet(self.temps, self.psi, self.water, fi, fj, fam, mix);
        let (Some((shaded, psi, w)), Some((mean, _, _))) = (lookup(0.0), lookup(1.0)) else {
            return sky.air;
        };
        let sc = self.scene;
        let light = LeafLight {
            shaded,
            mean,
            beam: sc.leaf_beam,
        };
        let t = light.leaf(
            &sc.quantiles,
            sc.leaves,
            p,
            depth,
            sc.sun_dir,
            footprint,
            exposure,
        );
        let eps = wet_emissivity(fam.emissivity(1.0), w);
        sky.surface(self.world.band.radiance(t), eps, 0.0, psi, view3, n)
    }

    pub(super) fn object(
        &self,
        hit: &Hit,
        p: [f64; 3],
        t: f64,
        inv: f64,
        d: [f64; 2],
        view3: [f32; 3],
    ) -> f32 {
        let i = hit.id as usize;
        if i >= self.n_static {
            return self.dynamic(&self.dyns[i - self.n_static], hit, p, t, inv, d, view3);
        }
        let world = self.world;
        let prim = &world.town.primitives[i];
        let g0 = world.atlas.prim_grid[i];
        let seed = world.town.texture_seed;
        let v = self.view;
        if let (Surface::Foliage, Shape::Spheroid { c, a, b }) = (prim.surface, prim.shape) {
            return self.foliage(g0, c, a, b, p, t * inv / v.fx, view3);
        }
        match prim.shape {
            Shape::Box { .. } => {
                let face = hit.face.min(4);
                let gi = g0 + face as u32;
                let g = &world.atlas.grids[gi as usize];
                let GridShape::Face {
                    origin,
                    u_axis,
                    v_axis,
                    normal,
                    len_u,
                    len_v,
                } = g.shape
                else {
                    return self.scene.sky.air;
                };
                let rel = [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]];
                let uu = rel[0] * u_axis[0] + rel[1] * u_axis[1] + rel[2] * u_axis[2];
                let vv = rel[0] * v_axis[0] + rel[1] * v_axis[1] + rel[2] * v_axis[2];
                let fi = uu / (len_u / g.nu as f64) - 0.5;
                let fj = vv / (len_v / g.nv as f64) - 0.5;
                let mut n = [normal[0] as f32, normal[1] as f32, normal[2] as f32];
                if hit.face == 5 {
                    n[2] = -1.0;
                }
                let (fu, fz) = if face == 4 {
                    let fp_r = (t * t * inv / ((v.cam[2] - p[2]).abs().max(0.1) * v.fy)).min(30.0);
                    (fp_r, fp_r)
                } else {
                    let c = (d[0] * normal[0] + d[1] * normal[1]).abs().max(0.05);
                    (t * inv / (v.fx * c), t * inv / v.fy)
                };
                let s = match prim.surface {
                    Surface::Building(b) => {
                        let bld = &world.town.buildings[b as usize];
                        if face == 4 {
                            let nn = crate::synth::rng::fbm2(
                                seed ^ 0x700f,
                                (p[0] / 3.0) as f32,
                                (p[1] / 3.0) as f32,
                            );
                            Sample::plain(bld.style.roof, 0.5 + nn - 0.5)
                        } else {
                            facade_sample(seed, bld, face, len_u, uu, vv, fu, fz)
                        }
                    }
                    Surface::Kerb => {
                        let j = crate::synth::pattern::stripes(uu, 1.0, 0.02, 0.0, fu);
                        Sample::plain(Family::Concrete, 0.3 + 0.5 * j)
                    }
                    Surface::LowWall => Sample::plain(Family::Concrete, 0.5),
                    Surface::Hedge => {
                        let nn = noise3(
                            seed ^ 0x4ed,
                            (p[0] / 0.5) as f32,
                            (p[1] / 0.5) as f32,
                            (p[2] / 0.5) as f32,
                        );
                        Sample::plain(Family::Canopy, nn * 1.4 - 0.2)
                    }
                    Surface::Lamp => Sample::plain(Family::Lamp, 0.0),
                    Surface::Signal => Sample::plain(Family::Signal, 0.0),
                    Surface::Sign => Sample::plain(Family::Sign, 0.0),
                    Surface::Unit => Sample::plain(Family::SteelPainted, 0.0),
                    Surface::Pole(f) => Sample::plain(f, 0.0),
                    Surface::Trunk => Sample::plain(Family::Bark, 0.5),
                    Surface::Canopy(_) | Surface::Foliage => Sample::plain(Family::Canopy, 0.5),
                };
                if matches!(prim.surface, Surface::Hedge) {
                    return self.leaves(gi, fi, fj, p, 0, fu.max(fz), 1.0, view3, n);
                }
                self.radiance_of(gi, fi, fj, &s, view3, n, false, None, 0.0)
            }
            Shape::Cylinder { c, z0, z1, .. } => {
                let g = &world.atlas.grids[g0 as usize];
                let ang = (p[1] - c[1])
                    .atan2(p[0] - c[0])
                    .rem_euclid(std::f64::consts::TAU);
                let fi = ang / std::f64::consts::TAU * g.nu as f64 - 0.5;
                let fj = (p[2] - z0) / ((z1 - z0) / g.nv as f64) - 0.5;
                let n = [ang.cos() as f32, ang.sin() as f32, 0.0];
                let s = match prim.surface {
                    Surface::Pole(f) => Sample::plain(f, 0.0),
                    _ => {
                        let nn = noise3(
                            seed ^ 0xba,
                            (p[0] / 0.2) as f32,
                            (p[1] / 0.2) as f32,
                            (p[2] / 0.4) as f32,
                        );
                        Sample::plain(Family::Bark, nn)
                    }
                };
                self.radiance_of(g0, fi, fj, &s, view3, n, false, None, 0.0)
            }
            Shape::Spheroid { c, a, b } => {
                let g = &world.atlas.grids[g0 as usize];
                let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
                let az = q[1].atan2(q[0]).rem_euclid(std::f64::consts::TAU);
                let ql = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt().max(1e-6);
                let el = (q[2] / ql).clamp(-1.0, 1.0).asin();
                let fi = az / std::f64::consts::TAU * g.nu as f64 - 0.5;
                let fj =
                    (el + std::f64::consts::FRAC_PI_2) / std::f64::consts::PI * g.nv as f64 - 0.5;
                let nn = [q[0] / ql, q[1] / ql, q[2] / ql];
                let footprint = t * inv / v.fx.min(v.fy);
                self.leaves(
                    g0,
                    fi,
                    fj,
                    p,
                    hit.face,
                    footprint,
                    1.0,
                    view3,
                    [nn[0] as f32, nn[1] as f32, nn[2] as f32],
                )
            }
        }
    }

    /// A foliage mass: a hillside, the forest's interior, a shrub (an opaque spheroid, `fp` the
    /// pixel footprint in m): temperature and sky view factor from the spheroid's azimuth ×
    /// elevation texels as for canopies, its leaves as [`crate::synth::foliage`] has them, with the
    /// crowns of the mass (value noise on a 6 m scale) facing the sun more or less than the
    /// texel's mean; the normal is the spheroid's.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn foliage(
        &self,
        g0: u32,
        c: [f64; 3],
        a: f64,
        b: f64,
        p: [f64; 3],
        fp: f64,
        view3: [f32; 3],
    ) -> f32 {
        let g = &self.world.atlas.grids[g0 as usize];
        let seed = self.world.town.texture_seed;
        let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
        let mut az = q[1].atan2(q[0]);
        if az < 0.0 {
            az += std::f64::consts::TAU;
        }
        let ql = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt().max(1e-6);
        let el = (q[2] / ql).clamp(-1.0, 1.0).asin();
        let fi = az / std::f64::consts::TAU * g.nu as f64 - 0.5;
        let fj = (el + std::f64::consts::FRAC_PI_2) / std::f64::consts::PI * g.nv as f64 - 0.5;
        let nrm = [q[0] / a, q[1] / a, q[2] / b];
        let nl = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2])
            .sqrt()
            .max(1e-12);
        let n = [
            (nrm[0] / nl) as f32,
            (nrm[1] / nl) as f32,
            (nrm[2] / nl) as f32,
        ];
        let crowns = noise3(
            seed ^ 0x4111,
            (p[0] / 6.0) as f32,
            (p[1] / 6.0) as f32,
            (p[2] / 6.0) as f32,
        );
        self.leaves(g0, fi, fj, p, 0, fp, 0.3 + 1.4 * crowns, view3, n)
    }
}
