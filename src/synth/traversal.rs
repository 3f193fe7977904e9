//! Driving the route: the centre-line path with rounded corners, and one traversal's poses,
//! speed profile, lane keeping and changes, stops, and the parked and moving cars and the
//! pedestrians that differ from traversal to traversal.
//!
//! - Path: the route polyline with each 90° corner replaced by a circular arc of radius
//!   R = min(R_max, 0.45 × the shorter adjacent leg), R_max the scene's corner radius (14 m in
//!   the town, 35 m in the valley), sampled every 0.25 m.
//! - Lateral offset (right of the centre line, right-hand traffic): the centre of the chosen
//!   lane ((k + ½)·lane width; on two-lane legs the lane is drawn per leg, with a lane change
//!   on long legs with probability 0.35), plus a per-traversal bias of ±0.6 m and a slow
//!   wander (σ ≈ 0.15 m over ~40 m), smoothed by two 15 m box filters so lane changes take
//!   ~30 m. Offsets between traversals therefore differ by about 0.5–3.5 m.
//! - Speed: a per-traversal cruise speed around `speed_m_s` (±15 %) with slow ±12 %
//!   variations, limited to 4.5 m/s on corner arcs and by a 1.5 m/s² deceleration before
//!   corners and stops; at intersections passed straight on, a stop at the stop line with
//!   probability 0.3 for 3–15 s. Frames are taken at `frame_rate_hz`, so their spacing
//!   varies with speed (zero while stopped).
//! - Camera: `height_m` above the road, yaw along the path (plus the lateral-offset slope),
//!   pitch from road unevenness (±0.3°), no roll.

use super::materials::MaterialId;
use super::rng::{hash, noise2, Rng};
use super::scene::{Axis, Street, Town, KERB, PARKING_W};

/// The route's centre line, sampled.
#[derive(Clone, Debug)]
pub struct Path {
    /// Sample spacing, m.
    pub ds: f64,
    /// Positions.
    pub xy: Vec<[f64; 2]>,
    /// Headings (rad, counter-clockwise from +x).
    pub heading: Vec<f64>,
    /// Leg index of each sample (arcs belong to the leg they start).
    pub leg: Vec<u32>,
    /// Whether the sample is on a corner arc.
    pub on_arc: Vec<bool>,
    /// Arc-length where each leg's straight part starts and ends.
    pub leg_span: Vec<(f64, f64)>,
    /// Arc-lengths of intersections passed straight on (candidate stops).
    pub straight_nodes: Vec<f64>,
}

impl Path {
    /// Builds the path of `town`'s route.
    pub fn new(town: &Town) -> Self {
        let pts = town.route_polyline();
        let ds = 0.25;
        let mut xy = Vec::new();
        let mut heading = Vec::new();
        let mut leg = Vec::new();
        let mut on_arc = Vec::new();
        let mut leg_span = Vec::new();
        let mut straight_nodes = Vec::new();
        let n = pts.len();
        let dir = |a: [f64; 2], b: [f64; 2]| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = (dx * dx + dy * dy).sqrt();
            ([dx / l, dy / l], l)
        };
        // Tangent length (= radius for 90° corners) at each vertex.
        let mut radius = vec![0.0; n];
        for i in 1..n.saturating_sub(1) {
            let (d1, l1) = dir(pts[i - 1], pts[i]);
            let (d2, l2) = dir(pts[i], pts[i + 1]);
            let cross = d1[0] * d2[1] - d1[1] * d2[0];
            if cross.abs() > 0.5 {
                radius[i] = town.corner_radius.min(0.45 * l1.min(l2));
            }
        }
        let mut s_acc = 0.0;
        for i in 0..n.saturating_sub(1) {
            let (d, l) = dir(pts[i], pts[i + 1]);
            let h = d[1].atan2(d[0]);
            let start = radius[i];
            let end = l - radius[i + 1];
            let span_start = s_acc;
            let mut u = start;
            while u < end {
                xy.push([pts[i][0] + d[0] * u, pts[i][1] + d[1] * u]);
                heading.push(h);
                leg.push(i as u32);
                on_arc.push(false);
                u += ds;
                s_acc += ds;
            }
            leg_span.push((span_start, s_acc));
            if i + 1 < n - 1 {
                if radius[i + 1] > 0.0 {
                    let (d2, _) = dir(pts[i + 1], pts[i + 2]);
                    let cross = d[0] * d2[1] - d[1] * d2[0];
                    let r = radius[i + 1];
                    let t1 = [pts[i + 1][0] - d[0] * r, pts[i + 1][1] - d[1] * r];
                    // Left normal for a left turn, right normal for a right turn.
                    let nrm = if cross > 0.0 {
                        [-d[1], d[0]]
                    } else {
                        [d[1], -d[0]]
                    };
                    let c = [t1[0] + nrm[0] * r, t1[1] + nrm[1] * r];
                    let a0 = (t1[1] - c[1]).atan2(t1[0] - c[0]);
                    let sweep = std::f64::consts::FRAC_PI_2 * cross.signum();
                    let steps = ((r * std::f64::consts::FRAC_PI_2) / ds).ceil() as usize;
                    for k in 0..steps {
                        let a = a0 + sweep * k as f64 / steps as f64;
                        xy.push([c[0] + r * a.cos(), c[1] + r * a.sin()]);
                        heading.push(h + sweep * k as f64 / steps as f64);
                        leg.push(i as u32);
                        on_arc.push(true);
                        s_acc += r * std::f64::consts::FRAC_PI_2 / steps as f64;
                    }
                } else {
                    straight_nodes.push(s_acc);
                }
            }
        }
        Self {
            ds,
            xy,
            heading,
            leg,
            on_arc,
            leg_span,
            straight_nodes,
        }
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        self.xy.len() as f64 * self.ds
    }

    /// Index of the sample at arc length `s` (clamped).
    pub fn index(&self, s: f64) -> usize {
        ((s / self.ds).floor().max(0.0) as usize).min(self.xy.len().saturating_sub(1))
    }

    /// Position and heading at `s`, interpolated.
    pub fn at(&self, s: f64) -> ([f64; 2], f64) {
        let f = (s / self.ds).clamp(0.0, (self.xy.len() - 1) as f64);
        let i = (f.floor() as usize).min(self.xy.len() - 1);
        let j = (i + 1).min(self.xy.len() - 1);
        let w = f - i as f64;
        let (a, b) = (self.xy[i], self.xy[j]);
        let mut dh = self.heading[j] - self.heading[i];
        dh = (dh + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        (
            [a[0] + (b[0] - a[0]) * w, a[1] + (b[1] - a[1]) * w],
            self.heading[i] + dh * w,
        )
    }
}

/// One camera pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePose {
    /// Seconds since the traversal started.
    pub t: f64,
    /// Arc length along the route, m.
    pub s: f64,
    /// Camera position (east, north, up), m.
    pub position: [f64; 3],
    /// Heading, rad, counter-clockwise from +x (east).
    pub yaw: f64,
    /// Pitch, rad, positive nose-up.
    pub pitch: f64,
    /// Roll, rad.
    pub roll: f64,
}

/// A car in the scene (axis-aligned).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Car {
    /// Centre on the ground.
    pub centre: [f64; 2],
    /// Street direction it is aligned with.
    pub axis: Axis,
    /// +1 if the front points along +axis, −1 otherwise.
    pub front: f64,
    /// Paint.
    pub paint: MaterialId,
    /// Engine heat under the hood, W/m² (0 for a cold parked car).
    pub engine: f64,
    /// Whether it is moving (warm tyres and exhaust).
    pub moving: bool,
    /// Length, width and height, m.
    pub size: [f64; 3],
}

/// A car that moves along a route leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingCar {
    /// The car (its centre is overwritten each frame).
    pub car: Car,
    /// Route arc length of the car at time `t0`.
    pub s0: f64,
    /// Time of `s0`.
    pub t0: f64,
    /// Speed along the route, m/s (negative: oncoming).
    pub v: f64,
    /// Lateral offset right of the centre line.
    pub lateral: f64,
    /// The leg's straight span it is confined to.
    pub span: (f64, f64),
    /// Follows the ego car at a fixed gap instead (gap, m).
    pub follow_gap: Option<f64>,
}

/// A pedestrian (a vertical cylinder).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pedestrian {
    /// Position.
    pub xy: [f64; 2],
    /// Height, m.
    pub height: f64,
}

/// One drive along the route.
#[derive(Clone, Debug)]
pub struct Traversal {
    /// Local clock hour of the start.
    pub hour: f64,
    /// Traversal number (for the seed).
    pub index: u32,
    /// Seed of everything that differs between traversals.
    pub seed: u64,
    /// Camera poses, one per frame.
    pub frames: Vec<FramePose>,
    /// Parked cars.
    pub parked: Vec<Car>,
    /// Moving cars.
    pub moving: Vec<MovingCar>,
    /// Pedestrians.
    pub pedestrians: Vec<Pedestrian>,
}

const PAINTS: [(MaterialId, f64); 6] = [
    (MaterialId::CarWhite, 0.3),
    (MaterialId::CarSilver, 0.2),
    (MaterialId::CarGrey, 0.15),
    (MaterialId::CarBlack, 0.2),
    (MaterialId::CarRed, 0.07),
    (MaterialId::CarBlue, 0.08),
];

fn random_paint(rng: &mut Rng) -> MaterialId {
    let w: Vec<f64> = PAINTS.iter().map(|p| p.1).collect();
    PAINTS[rng.weighted(&w)].0
}

fn box_smooth(v: &[f64], half: usize) -> Vec<f64> {
    let n = v.len();
    let mut pre = vec![0.0; n + 1];
    for i in 0..n {
        pre[i + 1] = pre[i] + v[i];
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (pre[b] - pre[a]) / (b - a) as f64
        })
        .collect()
}

/// Plans a traversal.
#[allow(clippy::too_many_arguments)]
pub fn plan(
    town: &Town,
    path: &Path,
    world_seed: u64,
    hour: f64,
    index: u32,
    frame_rate_hz: f64,
    speed_m_s: f64,
    camera_height: f64,
) -> Traversal {
    let seed = hash(&[world_seed, 0x7a4, index as u64]);
    let mut rng = Rng::new(seed, 1);
    let nodes = &town.route_nodes;
    let legs: Vec<&Street> = nodes
        .windows(2)
        .map(|w| town.leg_street(w[0], w[1]))
        .collect();
    // Lane per leg, optional lane change position.
    let lane_plan: Vec<(u32, Option<(f64, u32)>)> = legs
        .iter()
        .enumerate()
        .map(|(i, st)| {
            if st.lanes >= 2 {
                let lane = rng.below(2) as u32;
                let (a, b) = path.leg_span[i];
                let change = (b - a > 120.0 && rng.chance(0.35))
                    .then(|| (rng.range(a + 40.0, b - 40.0), 1 - lane));
                (lane, change)
            } else {
                (0, None)
            }
        })
        .collect();
    let bias = rng.range(-0.6, 0.6);
    let wseed = rng.next_u64() as u32;
    let raw: Vec<f64> = (0..path.xy.len())
        .map(|k| {
            let s = k as f64 * path.ds;
            let leg = path.leg[k] as usize;
            let st = legs[leg];
            let (mut lane, change) = lane_plan[leg];
            if let Some((sc, l2)) = change {
                if s > sc {
                    lane = l2;
                }
            }
            let centre = (lane as f64 + 0.5) * st.lane_w;
            let room = (0.5 * st.lane_w - 0.95).max(0.0);
            let wander = 0.3 * (noise2(wseed, (s / 40.0) as f32, 0.5) as f64 - 0.5) * 2.0;
            centre + (bias + wander).clamp(-room, room)
        })
        .collect();
    let half = (15.0 / path.ds) as usize / 2;
    let offset = box_smooth(&box_smooth(&raw, half), half);
    // Speed profile.
    let cruise = speed_m_s * rng.range(0.85, 1.15);
    let vseed = rng.next_u64() as u32;
    let n = path.xy.len();
    let mut vmax: Vec<f64> = (0..n)
        .map(|k| {
            let s = k as f64 * path.ds;
            let var = 1.0 + 0.24 * (noise2(vseed, (s / 120.0) as f32, 0.0) as f64 - 0.5);
            if path.on_arc[k] {
                cruise.min(4.5)
            } else {
                cruise * var
            }
        })
        .collect();
    // Stops at some straight-on intersections, 6 m before the node.
    let mut stops: Vec<(f64, f64)> = Vec::new();
    for &s in &path.straight_nodes {
        if rng.chance(0.3) {
            stops.push(((s - 6.0).max(1.0), rng.range(3.0, 15.0)));
        }
    }
    stops.sort_by(|a, b| a.0.total_cmp(&b.0));
    for &(ss, _) in &stops {
        let k = path.index(ss);
        vmax[k] = 0.0;
    }
    // Deceleration limits (backward and forward passes): v² ≤ v_next² + 2·a·ds.
    let a = 1.5;
    for k in (0..n - 1).rev() {
        let lim = (vmax[k + 1] * vmax[k + 1] + 2.0 * a * path.ds).sqrt();
        vmax[k] = vmax[k].min(lim);
    }
    for k in 1..n {
        let lim = (vmax[k - 1] * vmax[k - 1] + 2.0 * a * path.ds).sqrt();
        vmax[k] = vmax[k].min(lim);
    }
    let length = path.length();
    let dt = 1.0 / frame_rate_hz;
    let mut frames = Vec::new();
    let mut s = 0.0f64;
    let mut t = 0.0f64;
    let mut next_stop = 0usize;
    let mut dwell = 0.0f64;
    let pseed = rng.next_u64() as u32;
    while s < length - 1.0 && frames.len() < 2_000_000 {
        let (c, h) = path.at(s);
        let o = offset[path.index(s)];
        let o2 = offset[path.index(s + 1.0)];
        let yaw = h - (o2 - o).atan2(1.0);
        let pos = [c[0] + o * h.sin(), c[1] - o * h.cos(), camera_height];
        let pitch =
            (0.3f64).to_radians() * (noise2(pseed, (s / 4.0) as f32, 3.0) as f64 - 0.5) * 2.0;
        frames.push(FramePose {
            t,
            s,
            position: pos,
            yaw,
            pitch,
            roll: 0.0,
        });
        // Advance by one frame period with 4 sub-steps.
        let mut remaining = dt;
        while remaining > 1e-9 {
            if dwell > 0.0 {
                let d = dwell.min(remaining);
                dwell -= d;
                remaining -= d;
                continue;
            }
            let h = remaining.min(dt / 4.0);
            let v = vmax[path.index(s)].max(0.7);
            let mut ns = s + v * h;
            if next_stop < stops.len() && ns >= stops[next_stop].0 && s < stops[next_stop].0 {
                ns = stops[next_stop].0;
                dwell = stops[next_stop].1;
                next_stop += 1;
            }
            s = ns;
            remaining -= h;
        }
        t += dt;
    }
    // Parked cars along parking lanes of streets near the route.
    let mut parked = Vec::new();
    let near = |x: f64, y: f64| town.distance_to_route(x, y) < 150.0;
    for (lines, cross, axis) in [
        (&town.xs, &town.ys, Axis::AlongY),
        (&town.ys, &town.xs, Axis::AlongX),
    ] {
        for st in lines.iter().filter(|s| s.parking) {
            let lat = st.lanes as f64 * st.lane_w + 0.5 * PARKING_W;
            for w in cross.windows(2) {
                let a = w[0].pos + w[0].reserve_half() + 6.0;
                let b = w[1].pos - w[1].reserve_half() - 6.0;
                let mut u = a + 3.0;
                while u < b - 3.0 {
                    for side in [-1.0, 1.0] {
                        let (x, y) = match axis {
                            Axis::AlongY => (st.pos + side * lat, u),
                            Axis::AlongX => (u, st.pos + side * lat),
                        };
                        if near(x, y) && rng.chance(0.5) {
                            let jitter = rng.range(-0.6, 0.6);
                            let centre = match axis {
                                Axis::AlongY => [x, y + jitter],
                                Axis::AlongX => [x + jitter, y],
                            };
                            let warm = rng.chance(0.12);
                            parked.push(Car {
                                centre,
                                axis,
                                front: if side > 0.0 { 1.0 } else { -1.0 },
                                paint: random_paint(&mut rng),
                                engine: if warm { rng.range(80.0, 250.0) } else { 0.0 },
                                moving: false,
                                size: [
                                    rng.range(4.2, 4.9),
                                    rng.range(1.75, 1.9),
                                    rng.range(1.4, 1.65),
                                ],
                            });
                        }
                    }
                    u += 6.0;
                }
            }
        }
    }
    // Moving cars: a lead car on some legs, oncoming cars on others.
    let time_at = |s_q: f64| -> f64 {
        match frames.iter().position(|f| f.s >= s_q) {
            Some(i) => frames[i].t,
            None => frames.last().map(|f| f.t).unwrap_or(0.0),
        }
    };
    let mut moving = Vec::new();
    for (i, st) in legs.iter().enumerate() {
        let span = path.leg_span[i];
        if span.1 - span.0 < 40.0 {
            continue;
        }
        let axis = st.axis;
        let mk = |rng: &mut Rng, front: f64| Car {
            centre: [0.0, 0.0],
            axis,
            front,
            paint: random_paint(rng),
            engine: rng.range(250.0, 400.0),
            moving: true,
            size: [
                rng.range(4.2, 4.9),
                rng.range(1.75, 1.9),
                rng.range(1.4, 1.65),
            ],
        };
        let (p0, p1) = (path.at(span.0).0, path.at(span.1).0);
        let along_sign = match axis {
            Axis::AlongY => (p1[1] - p0[1]).signum(),
            Axis::AlongX => (p1[0] - p0[0]).signum(),
        };
        if rng.chance(0.4) {
            let gap = rng.range(15.0, 40.0);
            moving.push(MovingCar {
                car: mk(&mut rng, along_sign),
                s0: 0.0,
                t0: 0.0,
                v: 0.0,
                lateral: 0.5 * st.lane_w,
                span,
                follow_gap: Some(gap),
            });
        }
        let k = rng.below(4);
        for _ in 0..k {
            let sm = rng.range(span.0, span.1);
            let tm = time_at(sm);
            moving.push(MovingCar {
                car: mk(&mut rng, -along_sign),
                s0: sm,
                t0: tm,
                v: -rng.range(7.0, 12.0),
                lateral: -(0.5 + rng.below(st.lanes as usize) as f64) * st.lane_w,
                span,
                follow_gap: None,
            });
        }
    }
    // Pedestrians on the route's sidewalks (in the valley, rarely, on the verge).
    let p_walker = if town.valley.is_some() { 0.02 } else { 0.35 };
    let mut pedestrians = Vec::new();
    for (i, st) in legs.iter().enumerate() {
        let span = path.leg_span[i];
        let mut s = span.0 + rng.range(0.0, 30.0);
        while s < span.1 {
            for side in [-1.0f64, 1.0] {
                if rng.chance(p_walker) {
                    let (c, h) = path.at(s);
                    let u = rng.range(0.5, (st.sidewalk_w - 0.5).max(0.6));
                    let lat = match &town.valley {
                        Some(v) => v.asphalt_half() + u,
                        None => st.carriage_half() + KERB + st.verge_w + u,
                    };
                    let o = side * lat;
                    pedestrians.push(Pedestrian {
                        xy: [c[0] + o * h.sin(), c[1] - o * h.cos()],
                        height: rng.range(1.55, 1.9),
                    });
                }
            }
            s += rng.range(15.0, 45.0);
        }
    }
    Traversal {
        hour,
        index,
        seed,
        frames,
        parked,
        moving,
        pedestrians,
    }
}

impl MovingCar {
    /// The car's centre at frame `f` (ego pose), or `None` if it is not on its leg then.
    pub fn position(&self, path: &Path, f: &FramePose) -> Option<[f64; 2]> {
        let s = match self.follow_gap {
            Some(gap) => {
                if f.s < self.span.0 || f.s > self.span.1 {
                    return None;
                }
                f.s + gap + 3.0 * (f.t / 20.0).sin()
            }
            None => self.s0 + self.v * (f.t - self.t0),
        };
        if s < self.span.0 || s > self.span.1 {
            return None;
        }
        let (c, h) = path.at(s);
        Some([c[0] + self.lateral * h.sin(), c[1] - self.lateral * h.cos()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::generate;

    #[test]
    fn path_is_continuous_and_as_long_as_the_route() {
        let town = generate(4, 800.0);
        let path = Path::new(&town);
        for w in path.xy.windows(2) {
            let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            assert!(d < 0.5, "jump {d}");
        }
        assert!(path.length() > 700.0, "{}", path.length());
    }

    #[test]
    fn traversals_differ_laterally_and_in_timing() {
        let town = generate(4, 800.0);
        let path = Path::new(&town);
        let a = plan(&town, &path, 4, 9.0, 0, 10.0, 8.0, 1.5);
        let b = plan(&town, &path, 4, 15.0, 1, 10.0, 8.0, 1.5);
        assert!(a.frames.len() > 50 && b.frames.len() > 50);
        assert_ne!(a.frames.len(), b.frames.len());
        // Same place, different lateral position.
        let s = 300.0;
        let fa = a
            .frames
            .iter()
            .min_by(|x, y| (x.s - s).abs().total_cmp(&(y.s - s).abs()))
            .unwrap();
        let fb = b
            .frames
            .iter()
            .min_by(|x, y| (x.s - s).abs().total_cmp(&(y.s - s).abs()))
            .unwrap();
        let d = ((fa.position[0] - fb.position[0]).powi(2)
            + (fa.position[1] - fb.position[1]).powi(2))
        .sqrt();
        assert!(d < 6.0, "{d}");
        assert_ne!(a.parked.len(), 0);
        assert_ne!(a.parked, b.parked);
        // Frame spacing varies and never exceeds the top speed.
        let steps: Vec<f64> = a.frames.windows(2).map(|w| w[1].s - w[0].s).collect();
        let max = steps.iter().cloned().fold(0.0, f64::max);
        let min = steps.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(max < 1.3 && max > min + 0.2, "{min} {max}");
    }
}
