//! Visibility: which surface each pixel of a column sees.
//!
//! The camera has no roll and a level optical axis; its pitch is applied as a vertical shift
//! of the principal point (cy + fy·tan θ, exact to first order for the small pitch of road
//! unevenness). Every pixel column then looks along one vertical plane, so visibility is
//! solved per column ("column casting", as in 2.5-D renderers): the column's horizontal ray
//! is intersected once with the footprint of every object binned into that column, giving
//! [t_in, t_out], and each row's ray z = z_cam + s·t (s the row's slope) is tested against
//! the object's front face at t_in, its top at z = z_top, its bottom, or — for canopies — the
//! exact spheroid, keeping the nearest hit. Rows that hit nothing see the ground plane at
//! t = z_cam/(−s) or the sky. Objects are binned by the columns their footprint spans, from a
//! 300 m view range (big foliage masses, the valley's hillsides, from 3 km), nearest first.
//! Foliage masses (hillsides, the forest's interior, dense shrubs) are opaque spheroids hit
//! exactly, with a ragged fringe.

use super::{Ctx, Hit, View, FAR, GROUND, HOOD, SKY, VIEW_RANGE};
use crate::synth::rng::noise3;
use crate::synth::scene::{Shape, Surface};

/// 2-D interval of the column ray with a footprint: (t_in, t_out, entry face for boxes).
#[inline]
pub(super) fn footprint_interval(
    shape: &Shape,
    o: [f64; 2],
    d: [f64; 2],
) -> Option<(f64, f64, u8)> {
    match *shape {
        Shape::Box { lo, hi } => {
            let mut t0 = f64::NEG_INFINITY;
            let mut t1 = f64::INFINITY;
            let mut face = 0u8;
            for k in 0..2 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                } else {
                    let inv = 1.0 / d[k];
                    let (a, b) = ((lo[k] - o[k]) * inv, (hi[k] - o[k]) * inv);
                    let (a, b, f) = if a < b {
                        (a, b, 2 * k as u8)
                    } else {
                        (b, a, 2 * k as u8 + 1)
                    };
                    if a > t0 {
                        t0 = a;
                        face = f;
                    }
                    t1 = t1.min(b);
                }
            }
            (t0 <= t1).then_some((t0, t1, face))
        }
        Shape::Cylinder { r, .. } => circle_interval(shape, o, d, r),
        Shape::Spheroid { a, .. } => circle_interval(shape, o, d, a),
    }
}

#[inline]
pub(super) fn circle_interval(
    shape: &Shape,
    o: [f64; 2],
    d: [f64; 2],
    r: f64,
) -> Option<(f64, f64, u8)> {
    let c = match *shape {
        Shape::Cylinder { c, .. } => c,
        Shape::Spheroid { c, .. } => [c[0], c[1]],
        Shape::Box { .. } => return None,
    };
    let (px, py) = (o[0] - c[0], o[1] - c[1]);
    let b = px * d[0] + py * d[1];
    let cc = px * px + py * py - r * r;
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((-b - s, -b + s, 0))
}

/// Where the ray o + t·d (t = horizontal distance) first meets foliage in a canopy spheroid:
/// leaf density 0.6·n(p/0.9 m) + 0.4·n(p/0.28 m) (3-D value noise) must exceed a threshold
/// that rises towards the spheroid's surface (0.2 + 0.6·r⁶, r the normalised radius), so the
/// outline is ragged and gaps open mostly near the edge. Foliage moves in the wind between
/// drives: the leaf-scale octave is drawn per traversal (`leaves`) and the branch-scale
/// octave is displaced by the traversal's sway `sway` (≈ 0.1–0.2 m). Marches 7 steps over
/// the front 80 % of the chord; returns (t, depth step).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn canopy_hit(
    c: [f64; 3],
    a: f64,
    b: f64,
    o: [f64; 3],
    d: [f64; 3],
    seed: u32,
    leaves: u32,
    sway: [f64; 3],
) -> Option<(f64, u8)> {
    let shape = Shape::Spheroid { c, a, b };
    let (a0, a1) = crate::synth::raycast::intersect(&shape, o, d)?;
    if a1 <= 0.05 {
        return None;
    }
    let t0 = a0.max(0.05);
    pub(super) const STEPS: usize = 7;
    for k in 0..STEPS {
        let t = t0 + (a1 - t0) * 0.8 * k as f64 / STEPS as f64;
        let p = [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
        let q = [(p[0] - c[0]) / a, (p[1] - c[1]) / a, (p[2] - c[2]) / b];
        let r2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        let thr = 0.2 + 0.6 * (r2 * r2 * r2).min(1.0);
        let branch = 0.6
            * noise3(
                seed ^ 0x1eaf,
                ((p[0] + sway[0]) / 0.9) as f32,
                ((p[1] + sway[1]) / 0.9) as f32,
                ((p[2] + sway[2]) / 0.9) as f32,
            );
        // The leaf octave decides only when the branch octave alone does not: the density
        // branch + 0.4·n lies in [branch, branch + 0.4·(1 + 2⁻¹⁶)] (n ≤ 1 up to rounding of the
        // interpolation, and f32 rounding is monotone), so either bound may settle the test
        // with the same outcome as the full sum, and the output is unchanged.
        if branch as f64 > thr {
            return Some((t, k as u8));
        }
        if (branch + 0.4 * (1.0 + 1.0 / 65_536.0)) as f64 <= thr {
            continue;
        }
        let dens = branch
            + 0.4
                * noise3(
                    leaves ^ 0x2eaf,
                    (p[0] / 0.28) as f32,
                    (p[1] / 0.28) as f32,
                    (p[2] / 0.28) as f32,
                );
        if dens as f64 > thr {
            return Some((t, k as u8));
        }
    }
    None
}

/// Whether the ray o + t·d (t horizontal distance), which crosses a foliage spheroid
/// (semi-axes `a`, `b`) over [t0, t1], passes through a gap of its fringe: the
/// crowns along a forested outline. With u the depth of the ray's closest approach below the
/// surface (a − δ, δ the ray's distance from the centre with heights scaled by a/b) and
/// F = clamp(a/4, 0.3 m, 8 m) the fringe's depth, a ray with u < F passes where
/// 0.65·n(p/F) + 0.35·n(p/0.4F) > 0.35 + 0.65·u/F (n 3-D value noise at the chord's midpoint
/// p). The ray caster treats the spheroid as solid.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn foliage_fringe_gap(
    a: f64,
    b: f64,
    o: [f64; 2],
    zc: f64,
    d: [f64; 3],
    t0: f64,
    t1: f64,
    seed: u32,
) -> bool {
    let k = a / b;
    let e = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] * k * k).sqrt();
    let half = 0.5 * (t1 - t0) * e;
    let u = a - (a * a - half * half).max(0.0).sqrt();
    let f = (0.25 * a).clamp(0.3, 8.0);
    if u >= f {
        return false;
    }
    let tm = 0.5 * (t0 + t1);
    let p = [o[0] + d[0] * tm, o[1] + d[1] * tm, zc + d[2] * tm];
    let n =
        0.65 * noise3(
            seed ^ 0xf41,
            (p[0] / f) as f32,
            (p[1] / f) as f32,
            (p[2] / f) as f32,
        ) + 0.35
            * noise3(
                seed ^ 0xf42,
                (p[0] / (0.4 * f)) as f32,
                (p[1] / (0.4 * f)) as f32,
                (p[2] / (0.4 * f)) as f32,
            );
    (n as f64) > 0.35 + 0.65 * u / f
}

/// Column range [u0, u1] covered by a 2-D bounding box, if in front of the camera.
pub(super) fn column_range(view: &View, b: [f64; 4]) -> Option<(usize, usize)> {
    let corners = [[b[0], b[1]], [b[2], b[1]], [b[0], b[3]], [b[2], b[3]]];
    let mut umin = f64::INFINITY;
    let mut umax = f64::NEG_INFINITY;
    let mut any_front = false;
    for c in corners {
        let (rx, ry) = (c[0] - view.cam[0], c[1] - view.cam[1]);
        let f = rx * view.fwd[0] + ry * view.fwd[1];
        let l = rx * view.right[0] + ry * view.right[1];
        if f > 0.05 {
            any_front = true;
            let u = view.cx + view.fx * l / f;
            umin = umin.min(u);
            umax = umax.max(u);
        } else if l >= 0.0 {
            umax = f64::INFINITY;
        } else {
            umin = f64::NEG_INFINITY;
        }
    }
    if !any_front {
        return None;
    }
    // A box around the camera: all columns.
    let inside =
        view.cam[0] >= b[0] && view.cam[0] <= b[2] && view.cam[1] >= b[1] && view.cam[1] <= b[3];
    if inside {
        return Some((0, view.w - 1));
    }
    if umax < 0.0 || umin > (view.w - 1) as f64 {
        return None;
    }
    let u0 = umin.floor().max(0.0) as usize;
    let u1 = (umax.ceil().min((view.w - 1) as f64)) as usize;
    Some((u0, u1))
}

pub(super) fn dist_to_rect(p: [f64; 3], b: [f64; 4]) -> f64 {
    let dx = (b[0] - p[0]).max(0.0).max(p[0] - b[2]);
    let dy = (b[1] - p[1]).max(0.0).max(p[1] - b[3]);
    (dx * dx + dy * dy).sqrt()
}

impl Ctx<'_> {
    /// The nearest hit of every row of column u (and the rows' slopes).
    pub(super) fn visibility(&self, u: usize, bin: &[u32]) -> (Vec<Hit>, Vec<f64>) {
        let v = self.view;
        let (d, inv) = v.column_dir(u);
        let o = [v.cam[0], v.cam[1]];
        let zc = v.cam[2];
        let hood_row = v.hood_row(u).min(v.h);
        let slopes: Vec<f64> = (0..v.h).map(|r| v.slope(r, inv)).collect();
        let mut hits: Vec<Hit> = slopes
            .iter()
            .enumerate()
            .map(|(r, &s)| {
                if r >= hood_row {
                    Hit {
                        t: 0.0,
                        id: HOOD,
                        face: 0,
                    }
                } else if s < -1e-6 {
                    let t = zc / -s;
                    if t < VIEW_RANGE {
                        Hit {
                            t: t as f32,
                            id: GROUND,
                            face: 0,
                        }
                    } else {
                        Hit {
                            t: f32::INFINITY,
                            id: FAR,
                            face: 0,
                        }
                    }
                } else {
                    Hit {
                        t: f32::INFINITY,
                        id: SKY,
                        face: 0,
                    }
                }
            })
            .collect();
        let row_of = |s: f64| v.cy_eff - s * v.fy / inv;
        let seed = self.world.town.texture_seed;
        for &id in bin {
            let shape = *self.shape(id);
            let Some((t_in, t_out, face)) = footprint_interval(&shape, o, d) else {
                continue;
            };
            let foliage = (id as usize) < self.n_static
                && self.world.town.primitives[id as usize].surface == Surface::Foliage;
            if t_out < 0.05 || (t_in > VIEW_RANGE && !foliage) {
                continue;
            }
            let ti = t_in.max(0.05);
            let (z0, z1) = match shape {
                Shape::Box { lo, hi } => (lo[2], hi[2]),
                Shape::Cylinder { z0, z1, .. } => (z0, z1),
                // Foliage below the ground is never nearer than the ground.
                Shape::Spheroid { c, b, .. } if foliage => ((c[2] - b).max(0.0), c[2] + b),
                Shape::Spheroid { c, b, .. } => (c[2] - b, c[2] + b),
            };
            let s_lo = ((z0 - zc) / ti).min((z0 - zc) / t_out);
            let s_hi = ((z1 - zc) / ti).max((z1 - zc) / t_out);
            let r0 = row_of(s_hi).floor().max(0.0) as usize;
            let r1 = (row_of(s_lo).ceil().max(-1.0) as i64).min(hood_row as i64 - 1);
            if r1 < 0 || r0 as i64 > r1 {
                continue;
            }
            for r in r0..=r1 as usize {
                let s = slopes[r];
                let hit = match shape {
                    Shape::Spheroid { a, b, .. } if foliage => {
                        // Foliage: the spheroid's entry point (beyond the footprint's entry
                        // `ti`), with a ragged fringe.
                        if hits[r].t <= (ti - 1e-3) as f32 {
                            continue;
                        }
                        let dd = [d[0], d[1], s];
                        crate::synth::raycast::intersect(&shape, [o[0], o[1], zc], dd).and_then(
                            |(t0, t1)| {
                                (t0 >= 0.05 && !foliage_fringe_gap(a, b, o, zc, dd, t0, t1, seed))
                                    .then_some((t0, 0u8))
                            },
                        )
                    }
                    Shape::Spheroid { c, a, b } => {
                        // The march can only return a t beyond the spheroid's entry, which is
                        // beyond its footprint's entry `ti` (up to rounding, far below 1 mm):
                        // when the ray already stops nearer (the ground, or an object of the
                        // bin before this one), the canopy cannot win and is not marched.
                        if hits[r].t <= (ti - 1e-3) as f32 {
                            continue;
                        }
                        let sc = self.scene;
                        canopy_hit(
                            c,
                            a,
                            b,
                            [o[0], o[1], zc],
                            [d[0], d[1], s],
                            seed,
                            sc.leaves,
                            sc.sway,
                        )
                    }
                    _ => {
                        let zi = zc + s * ti;
                        if t_in >= 0.05 && zi >= z0 && zi <= z1 {
                            Some((ti, face))
                        } else if zi > z1 && s < 0.0 {
                            let t = (z1 - zc) / s;
                            (t <= t_out).then_some((t, 4u8))
                        } else if zi < z0 && s > 0.0 {
                            let t = (z0 - zc) / s;
                            (t <= t_out).then_some((t, 5u8))
                        } else {
                            None
                        }
                    }
                };
                if let Some((t, f)) = hit {
                    let t = t as f32;
                    if t < hits[r].t {
                        hits[r] = Hit { t, id, face: f };
                    }
                }
            }
        }
        (hits, slopes)
    }
}
