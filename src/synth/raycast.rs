//! Ray casting against the static world for shadows and sky view factors.
//!
//! Primitives are binned into a uniform 2-D grid of square cells (8 m); a ray walks the cells
//! it crosses in order with the 2-D DDA of J. Amanatides & A. Woo ("A fast voxel traversal
//! algorithm for ray tracing", Eurographics 1987), bounded by the ground plane (z = 0, opaque)
//! and by the top of the tallest binned object; big opaque spheroids (the valley's hillsides,
//! wider than 8 cells) are not binned but tested by every ray that the walk lets through. Opaque primitives end the ray; canopies attenuate it
//! by Beer–Lambert extinction exp(−k·L) over the chord L, with k = 0.5 m⁻¹ (a leaf area
//! density of 1 m²/m³ and the spherical-leaf projection G = 0.5; J. Ross, *The Radiation
//! Regime and Architecture of Plant Stands*, 1981) modulated by 3-D noise (0.4–1.6×) for gaps.

use super::rng::noise3;
use super::scene::{Primitive, Shape};

/// Canopy extinction coefficient, m⁻¹.
pub const CANOPY_EXTINCTION: f64 = 0.5;

/// Uniform-grid acceleration structure over the static primitives.
#[derive(Clone, Debug)]
pub struct Accel {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per cell, an upper bound of the height of what it holds (see [`Accel::new`]).
    cell_top: Vec<f64>,
    /// Primitives tested by every ray instead of being binned.
    big: Vec<u32>,
    /// The highest point of any binned primitive.
    pub max_z: f64,
}

/// Ray parameters [t0, t1] where the ray o + t·d is inside `shape` (t may be negative).
#[inline]
pub fn intersect(shape: &Shape, o: [f64; 3], d: [f64; 3]) -> Option<(f64, f64)> {
    match *shape {
        Shape::Box { lo, hi } => {
            let mut t0 = f64::NEG_INFINITY;
            let mut t1 = f64::INFINITY;
            for k in 0..3 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                } else {
                    let inv = 1.0 / d[k];
                    let (a, b) = ((lo[k] - o[k]) * inv, (hi[k] - o[k]) * inv);
                    let (a, b) = if a < b { (a, b) } else { (b, a) };
                    t0 = t0.max(a);
                    t1 = t1.min(b);
                    if t0 > t1 {
                        return None;
                    }
                }
            }
            Some((t0, t1))
        }
        Shape::Cylinder { c, r, z0, z1 } => {
            let (px, py) = (o[0] - c[0], o[1] - c[1]);
            let a = d[0] * d[0] + d[1] * d[1];
            let (mut t0, mut t1);
            if a < 1e-14 {
                if px * px + py * py > r * r {
                    return None;
                }
                t0 = f64::NEG_INFINITY;
                t1 = f64::INFINITY;
            } else {
                let b = px * d[0] + py * d[1];
                let cc = px * px + py * py - r * r;
                let disc = b * b - a * cc;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                t0 = (-b - s) / a;
                t1 = (-b + s) / a;
            }
            if d[2].abs() < 1e-12 {
                if o[2] < z0 || o[2] > z1 {
                    return None;
                }
            } else {
                let (a, b) = ((z0 - o[2]) / d[2], (z1 - o[2]) / d[2]);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
            (t0 <= t1).then_some((t0, t1))
        }
        Shape::Spheroid { c, a, b } => {
            let s = a / b;
            let q = [o[0] - c[0], o[1] - c[1], (o[2] - c[2]) * s];
            let e = [d[0], d[1], d[2] * s];
            let aa = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
            let bb = q[0] * e[0] + q[1] * e[1] + q[2] * e[2];
            let cc = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - a * a;
            let disc = bb * bb - aa * cc;
            if disc < 0.0 {
                return None;
            }
            let r = disc.sqrt();
            Some(((-bb - r) / aa, (-bb + r) / aa))
        }
    }
}

/// Whether a primitive is tested directly by every ray instead of being binned: an opaque
/// spheroid (a hillside) wider than 8 cells.
fn is_big(p: &Primitive, cell: f64) -> bool {
    matches!(p.shape, Shape::Spheroid { a, .. } if p.opaque() && a > 4.0 * cell)
}

impl Accel {
    /// Bins `prims` into cells of `cell` metres (all but the big ones, see [`Accel::big`]).
    pub fn new(prims: &[Primitive], cell: f64) -> Self {
        let mut bb = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let big: Vec<u32> = (0..prims.len() as u32)
            .filter(|&i| is_big(&prims[i as usize], cell))
            .collect();
        for p in prims.iter().filter(|p| !is_big(p, cell)) {
            let b = p.shape.bounds2();
            bb[0] = bb[0].min(b[0]);
            bb[1] = bb[1].min(b[1]);
            bb[2] = bb[2].max(b[2]);
            bb[3] = bb[3].max(b[3]);
        }
        if prims.len() == big.len() {
            bb = [0.0, 0.0, 1.0, 1.0];
        }
        let x0 = bb[0] - 1.0;
        let y0 = bb[1] - 1.0;
        let nx = (((bb[2] + 1.0 - x0) / cell).ceil() as usize).max(1);
        let ny = (((bb[3] + 1.0 - y0) / cell).ceil() as usize).max(1);
        let mut counts = vec![0u32; nx * ny + 1];
        let range = |b: [f64; 4]| {
            let i0 = (((b[0] - x0) / cell).floor().max(0.0) as usize).min(nx - 1);
            let i1 = (((b[2] - x0) / cell).floor().max(0.0) as usize).min(nx - 1);
            let j0 = (((b[1] - y0) / cell).floor().max(0.0) as usize).min(ny - 1);
            let j1 = (((b[3] - y0) / cell).floor().max(0.0) as usize).min(ny - 1);
            (i0, i1, j0, j1)
        };
        for p in prims.iter().filter(|p| !is_big(p, cell)) {
            let (i0, i1, j0, j1) = range(p.shape.bounds2());
            for j in j0..=j1 {
                for i in i0..=i1 {
                    counts[j * nx + i + 1] += 1;
                }
            }
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let starts = counts.clone();
        let mut fill = counts;
        let mut items = vec![0u32; *starts.last().unwrap() as usize];
        for (id, p) in prims.iter().enumerate() {
            if is_big(p, cell) {
                continue;
            }
            let (i0, i1, j0, j1) = range(p.shape.bounds2());
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = j * nx + i;
                    items[fill[c] as usize] = id as u32;
                    fill[c] += 1;
                }
            }
        }
        // Height bounds: the top of each item, except that an opaque spheroid (a hillside)
        // counts only as high as it rises over the cell (its height at the point of the cell
        // nearest to its axis, nothing where its equator misses the cell).
        let mut cell_top = vec![f64::NEG_INFINITY; nx * ny];
        for p in prims.iter().filter(|p| !is_big(p, cell)) {
            let (i0, i1, j0, j1) = range(p.shape.bounds2());
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let top = match p.shape {
                        Shape::Spheroid { c, a, b } if p.opaque() => {
                            let (cx0, cy0) = (x0 + i as f64 * cell, y0 + j as f64 * cell);
                            let dx = (cx0 - c[0]).max(0.0).max(c[0] - (cx0 + cell));
                            let dy = (cy0 - c[1]).max(0.0).max(c[1] - (cy0 + cell));
                            let q = 1.0 - (dx * dx + dy * dy) / (a * a);
                            if q > 0.0 {
                                c[2] + b * q.sqrt()
                            } else {
                                f64::NEG_INFINITY
                            }
                        }
                        _ => p.shape.top(),
                    };
                    let t = &mut cell_top[j * nx + i];
                    *t = t.max(top);
                }
            }
        }
        let max_z = prims
            .iter()
            .filter(|p| !is_big(p, cell))
            .map(|p| p.shape.top())
            .fold(0.0, f64::max);
        Self {
            x0,
            y0,
            cell,
            nx,
            ny,
            starts,
            items,
            cell_top,
            big,
            max_z,
        }
    }

    /// The primitives that are not binned but tested by every ray (big opaque spheroids: the
    /// valley's hillsides); a renderer must gather them itself.
    pub fn big(&self) -> &[u32] {
        &self.big
    }

    #[inline]
    fn cell_items(&self, i: usize, j: usize) -> &[u32] {
        let c = j * self.nx + i;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Calls `f` with every primitive id binned in a cell that overlaps `rect` [x0, y0, x1, y1]
    /// (ids may repeat).
    pub fn for_each_in_rect(&self, rect: [f64; 4], mut f: impl FnMut(u32)) {
        let i0 = ((rect[0] - self.x0) / self.cell).floor();
        let i1 = ((rect[2] - self.x0) / self.cell).floor();
        let j0 = ((rect[1] - self.y0) / self.cell).floor();
        let j1 = ((rect[3] - self.y0) / self.cell).floor();
        if i1 < 0.0 || j1 < 0.0 || i0 >= self.nx as f64 || j0 >= self.ny as f64 {
            return;
        }
        let i0 = i0.max(0.0) as usize;
        let j0 = j0.max(0.0) as usize;
        let i1 = (i1 as usize).min(self.nx - 1);
        let j1 = (j1 as usize).min(self.ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                for &id in self.cell_items(i, j) {
                    f(id);
                }
            }
        }
    }

    /// The fraction of light that reaches `o` along the unit direction `d` from `max_t`
    /// away (from the sky if `max_t` is infinite): 0 if an opaque primitive or the ground is
    /// in the way, the product of canopy transmissions otherwise.
    pub fn transmission(
        &self,
        prims: &[Primitive],
        seed: u32,
        o: [f64; 3],
        d: [f64; 3],
        max_t: f64,
    ) -> f32 {
        let mut tmax = max_t;
        let mut ground = false;
        if d[2] < -1e-9 {
            let tg = -o[2] / d[2];
            if tg < tmax {
                tmax = tg;
                ground = true;
            }
        } else if d[2] > 1e-9 {
            let te = (self.max_z - o[2]) / d[2];
            if te < tmax {
                tmax = te.max(0.0);
            }
        }
        let mut trans = 1.0f64;
        let mut seen = [u32::MAX; 8];
        let mut nseen = 0usize;
        let mut blocked = false;
        let mut visit = |id: u32| -> bool {
            let p = &prims[id as usize];
            if let Some((t0, t1)) = intersect(&p.shape, o, d) {
                if t1 > 1e-6 && t0 < tmax {
                    if p.opaque() {
                        blocked = true;
                        return true;
                    }
                    if seen[..nseen].contains(&id) {
                        return false;
                    }
                    if nseen < seen.len() {
                        seen[nseen] = id;
                        nseen += 1;
                    }
                    trans *= canopy_segment_transmission(seed, o, d, t0.max(0.0), t1.min(tmax));
                    if trans < 0.01 {
                        blocked = true;
                        return true;
                    }
                }
            }
            false
        };
        self.walk(o, d, tmax, &mut visit);
        if blocked || ground {
            return 0.0;
        }
        // The big opaque primitives block wherever along [0, max_t) they meet the ray (an
        // opaque blocker gives 0 whatever the order of the tests).
        for &id in &self.big {
            if let Some((t0, t1)) = intersect(&prims[id as usize].shape, o, d) {
                if t1 > 1e-6 && t0 < max_t {
                    return 0.0;
                }
            }
        }
        trans as f32
    }

    /// Walks the cells crossed by the ray up to `tmax`, calling `visit` for each item until it
    /// returns true. A rising ray skips the items of a cell it enters more than 1 mm above the
    /// cell's height bound: none of them can meet it there or farther on, so the items it
    /// does meet are visited in the same order as without the skip (canopies are bounded by
    /// their tops, so a canopy skipped in the first cell of its own along the ray is never
    /// met; an opaque spheroid skipped in some cells is visited in the cell where the ray
    /// meets it, and blocks the same), and the transmission is the same, bit for bit.
    fn walk(&self, o: [f64; 3], d: [f64; 3], tmax: f64, visit: &mut impl FnMut(u32) -> bool) {
        let gx1 = self.x0 + self.nx as f64 * self.cell;
        let gy1 = self.y0 + self.ny as f64 * self.cell;
        // Clip to the grid rectangle.
        let mut t_enter = 0.0f64;
        let mut t_exit = tmax;
        for (oo, dd, lo, hi) in [(o[0], d[0], self.x0, gx1), (o[1], d[1], self.y0, gy1)] {
            if dd.abs() < 1e-12 {
                if oo < lo || oo >= hi {
                    return;
                }
            } else {
                let (a, b) = ((lo - oo) / dd, (hi - oo) / dd);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t_enter = t_enter.max(a);
                t_exit = t_exit.min(b);
            }
        }
        if t_enter > t_exit {
            return;
        }
        let px = o[0] + d[0] * t_enter;
        let py = o[1] + d[1] * t_enter;
        let mut i = (((px - self.x0) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let mut j = (((py - self.y0) / self.cell).floor().max(0.0) as usize).min(self.ny - 1);
        let (step_i, tdx, mut tnx) = if d[0] > 1e-12 {
            let nb = self.x0 + (i + 1) as f64 * self.cell;
            (1i64, self.cell / d[0], (nb - o[0]) / d[0])
        } else if d[0] < -1e-12 {
            let nb = self.x0 + i as f64 * self.cell;
            (-1i64, -self.cell / d[0], (nb - o[0]) / d[0])
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        };
        let (step_j, tdy, mut tny) = if d[1] > 1e-12 {
            let nb = self.y0 + (j + 1) as f64 * self.cell;
            (1i64, self.cell / d[1], (nb - o[1]) / d[1])
        } else if d[1] < -1e-12 {
            let nb = self.y0 + j as f64 * self.cell;
            (-1i64, -self.cell / d[1], (nb - o[1]) / d[1])
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        };
        let rising = d[2] > 1e-9;
        let mut t_cell = t_enter;
        loop {
            if !(rising && o[2] + d[2] * t_cell > self.cell_top[j * self.nx + i] + 1e-3) {
                for &id in self.cell_items(i, j) {
                    if visit(id) {
                        return;
                    }
                }
            }
            if tnx < tny {
                if tnx > t_exit {
                    return;
                }
                let ni = i as i64 + step_i;
                if ni < 0 || ni >= self.nx as i64 {
                    return;
                }
                i = ni as usize;
                t_cell = tnx;
                tnx += tdx;
            } else {
                if tny > t_exit || tny.is_infinite() {
                    return;
                }
                let nj = j as i64 + step_j;
                if nj < 0 || nj >= self.ny as i64 {
                    return;
                }
                j = nj as usize;
                t_cell = tny;
                tny += tdy;
            }
        }
    }
}

/// Transmission of a canopy along the ray `o + t·d` for `t` in `[a, b]`: Beer–Lambert with
/// [`CANOPY_EXTINCTION`] scaled by `0.4 + 1.2·n`, `n` the 3-D value noise (0.9 m cells) at
/// the segment's midpoint, so that crowns are patchy.
#[inline]
fn canopy_segment_transmission(seed: u32, o: [f64; 3], d: [f64; 3], a: f64, b: f64) -> f64 {
    let mid = (a + b) * 0.5;
    let m = [o[0] + d[0] * mid, o[1] + d[1] * mid, o[2] + d[2] * mid];
    let n = noise3(
        seed ^ 0xcafe,
        (m[0] / 0.9) as f32,
        (m[1] / 0.9) as f32,
        (m[2] / 0.9) as f32,
    ) as f64;
    (-CANOPY_EXTINCTION * (b - a) * (0.4 + 1.2 * n)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::Surface;

    fn wall() -> Vec<Primitive> {
        vec![
            Primitive {
                shape: Shape::Box {
                    lo: [10.0, -50.0, 0.0],
                    hi: [12.0, 50.0, 10.0],
                },
                surface: Surface::Kerb,
            },
            Primitive {
                shape: Shape::Spheroid {
                    c: [-10.0, 0.0, 5.0],
                    a: 3.0,
                    b: 3.0,
                },
                surface: Surface::Canopy(0),
            },
        ]
    }

    #[test]
    fn walls_block_canopies_attenuate_ground_blocks() {
        let prims = wall();
        let acc = Accel::new(&prims, 8.0);
        let n = |v: [f64; 3]| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let o = [0.0, 0.0, 0.1];
        // Towards the wall, low: blocked. Steeply up over it: free.
        assert_eq!(
            acc.transmission(&prims, 1, o, n([1.0, 0.0, 0.3]), f64::INFINITY),
            0.0
        );
        assert_eq!(
            acc.transmission(&prims, 1, o, n([1.0, 0.0, 2.0]), f64::INFINITY),
            1.0
        );
        // Through the canopy: partial.
        let t = acc.transmission(&prims, 1, o, n([-10.0, 0.0, 4.9]), f64::INFINITY);
        assert!(t > 0.0 && t < 0.6, "{t}");
        // Downwards: the ground.
        assert_eq!(
            acc.transmission(&prims, 1, o, n([0.0, 1.0, -0.1]), f64::INFINITY),
            0.0
        );
        // Far from everything, up: free; along y past the wall's end at height: free.
        assert_eq!(
            acc.transmission(
                &prims,
                1,
                [0.0, 80.0, 1.0],
                n([1.0, 0.0, 0.05]),
                f64::INFINITY
            ),
            1.0
        );
    }

    /// Transmission by testing every primitive (no grid, no skipping): canopies multiply in
    /// any order, any opaque primitive or the ground blocks.
    fn brute_force(prims: &[Primitive], seed: u32, o: [f64; 3], d: [f64; 3], max_z: f64) -> f32 {
        if d[2] < -1e-9 {
            return 0.0; // these rays all start above the ground and meet it
        }
        let tmax = if d[2] > 1e-9 {
            ((max_z - o[2]) / d[2]).max(0.0)
        } else {
            f64::INFINITY
        };
        let mut trans = 1.0f64;
        for p in prims {
            let Some((t0, t1)) = intersect(&p.shape, o, d) else {
                continue;
            };
            let big = matches!(p.shape, Shape::Spheroid { a, .. } if a > 32.0);
            if t1 <= 1e-6 || t0 >= if big { f64::INFINITY } else { tmax } {
                continue;
            }
            if p.opaque() {
                return 0.0;
            }
            trans *= canopy_segment_transmission(seed, o, d, t0.max(0.0), t1.min(tmax));
        }
        if trans < 0.01 {
            0.0
        } else {
            trans as f32
        }
    }

    #[test]
    fn skipping_cells_and_testing_big_hills_apart_change_no_transmission() {
        let mut rng = crate::synth::rng::Rng::new(3, 7);
        let mut prims = Vec::new();
        for k in 0..40 {
            let (x, y) = (rng.range(-60.0, 60.0), rng.range(-60.0, 60.0));
            if k % 3 == 0 {
                let h = rng.range(1.0, 12.0);
                prims.push(Primitive {
                    shape: Shape::Box {
                        lo: [x, y, 0.0],
                        hi: [x + rng.range(0.5, 6.0), y + rng.range(0.5, 6.0), h],
                    },
                    surface: Surface::Kerb,
                });
            } else {
                let a = rng.range(1.0, 3.0);
                prims.push(Primitive {
                    shape: Shape::Spheroid {
                        c: [x, y, rng.range(3.0, 9.0)],
                        a,
                        b: a * rng.range(0.8, 1.5),
                    },
                    surface: Surface::Canopy(k),
                });
            }
        }
        // A big hill (tested apart) and a small opaque dome (binned, with its height bound).
        prims.push(Primitive {
            shape: Shape::Spheroid {
                c: [150.0, 20.0, -15.0],
                a: 80.0,
                b: 50.0,
            },
            surface: Surface::Foliage,
        });
        prims.push(Primitive {
            shape: Shape::Spheroid {
                c: [-20.0, -30.0, 0.0],
                a: 9.0,
                b: 12.0,
            },
            surface: Surface::Foliage,
        });
        let acc = Accel::new(&prims, 8.0);
        assert_eq!(acc.big(), &[40]);
        assert!(acc.max_z < 25.0, "{}", acc.max_z);
        let (mut blocked, mut partial, mut free) = (0, 0, 0);
        for _ in 0..4000 {
            let o = [
                rng.range(-70.0, 70.0),
                rng.range(-70.0, 70.0),
                rng.range(0.1, 10.0),
            ];
            let (az, el) = (rng.range(0.0, std::f64::consts::TAU), rng.range(0.0, 1.5));
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let t = acc.transmission(&prims, 5, o, d, f64::INFINITY);
            let r = brute_force(&prims, 5, o, d, acc.max_z);
            assert!(
                (t - r).abs() <= 1e-5 * r.max(1e-3),
                "o {o:?} d {d:?}: {t} vs {r}"
            );
            match t {
                0.0 => blocked += 1,
                1.0 => free += 1,
                _ => partial += 1,
            }
        }
        assert!(
            blocked > 100 && partial > 100 && free > 100,
            "{blocked} {partial} {free}"
        );
        // The hill blocks low rays towards it from far outside the grid's other cells.
        let towards = [1.0, 0.0, 0.05];
        let l = (1.0f64 + 0.05 * 0.05).sqrt();
        let towards = [towards[0] / l, towards[1] / l, towards[2] / l];
        assert_eq!(
            acc.transmission(&prims, 5, [65.0, 20.0, 1.0], towards, f64::INFINITY),
            0.0
        );
    }

    #[test]
    fn shapes_intersect_where_expected() {
        let b = Shape::Box {
            lo: [0.0; 3],
            hi: [1.0; 3],
        };
        assert_eq!(
            intersect(&b, [-1.0, 0.5, 0.5], [1.0, 0.0, 0.0]),
            Some((1.0, 2.0))
        );
        let c = Shape::Cylinder {
            c: [0.0, 0.0],
            r: 1.0,
            z0: 0.0,
            z1: 2.0,
        };
        let (t0, t1) = intersect(&c, [-3.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap();
        assert!((t0 - 2.0).abs() < 1e-9 && (t1 - 4.0).abs() < 1e-9);
        assert!(intersect(&c, [-3.0, 0.0, 3.0], [1.0, 0.0, 0.0]).is_none());
        let s = Shape::Spheroid {
            c: [0.0, 0.0, 0.0],
            a: 2.0,
            b: 1.0,
        };
        let (t0, t1) = intersect(&s, [0.0, 0.0, -5.0], [0.0, 0.0, 1.0]).unwrap();
        assert!((t0 - 4.0).abs() < 1e-9 && (t1 - 6.0).abs() < 1e-9);
    }
}
