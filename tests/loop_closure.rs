//! Loop-closure scenarios on a synthetic street world: keyframes observe 3-D points with
//! descriptors, a route drives street A, then street B, then street A again (revisits), or
//! three different streets (no revisit). The detector must report loops only at the revisits
//! (precision 100 %), find most of them, and none on the route without revisits; removal and
//! save/load must behave.
//!
//! The world: points on two building facades (lateral 4–12 m, height −1…5 m above the
//! camera's 1.5 m), 15 per metre of street; each point's descriptor is one of 500 prototypes
//! with 40 of its 256 bits flipped (ORB descriptors cluster), its orientation random. A
//! keyframe every 2 m (1 Hz at 2 m/s) looks down the street (f = 400 px, 640 × 512) and sees
//! the points 2–25 m ahead: keypoints with 0.5 px noise, angles with 2° noise, descriptors with
//! 0–3 bits flipped, plus 10 % clutter. The vocabulary (k = 10, L = 3) is trained on another
//! street of the same kind. A detected loop is correct when both keyframes are on the same
//! street within 10 m of each other.

use std::sync::Arc;

use thermal_vpr::loop_closure::{
    Detection, DetectionStatus, GeometricModel, KeyframeInput, LoopDetector, LoopDetectorParams,
};
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Descriptor, KeyPoint};

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    fn gauss(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * self.uniform()).cos()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn flip(d: &Descriptor, bits: usize, rng: &mut Rng) -> Descriptor {
    let mut out = *d;
    for _ in 0..bits {
        let b = rng.below(256);
        out.0[b / 8] ^= 1 << (b % 8);
    }
    out
}

fn prototypes() -> Vec<Descriptor> {
    let mut rng = Rng(42);
    (0..500)
        .map(|_| {
            let mut d = [0u8; 32];
            for c in d.chunks_exact_mut(8) {
                c.copy_from_slice(&rng.next_u64().to_le_bytes());
            }
            Descriptor(d)
        })
        .collect()
}

struct Point {
    x: [f64; 3],
    descriptor: Descriptor,
    angle: f64,
}

struct Street {
    points: Vec<Point>,
}

impl Street {
    fn new(seed: u64, length: f64, prototypes: &[Descriptor]) -> Self {
        let mut rng = Rng(seed);
        let n = (length * 15.0) as usize;
        let points = (0..n)
            .map(|_| {
                let side = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                Point {
                    x: [
                        rng.range(0.0, length),
                        side * rng.range(4.0, 12.0),
                        rng.range(-1.0, 5.0),
                    ],
                    descriptor: flip(&prototypes[rng.below(prototypes.len())], 40, &mut rng),
                    angle: rng.range(0.0, 360.0),
                }
            })
            .collect();
        Self { points }
    }

    /// The features seen from (x, lateral), looking along +x.
    fn observe(
        &self,
        x: f64,
        lateral: f64,
        rng: &mut Rng,
        prototypes: &[Descriptor],
    ) -> (Vec<KeyPoint>, Vec<Descriptor>) {
        let (mut keypoints, mut descriptors) = (Vec::new(), Vec::new());
        for p in &self.points {
            let depth = p.x[0] - x;
            if !(2.0..=25.0).contains(&depth) {
                continue;
            }
            let u = 400.0 * -(p.x[1] - lateral) / depth + 320.0;
            let v = 400.0 * -(p.x[2] - 1.5) / depth + 256.0;
            if !(0.0..640.0).contains(&u) || !(0.0..512.0).contains(&v) {
                continue;
            }
            keypoints.push(KeyPoint {
                x: (u + 0.5 * rng.gauss()) as f32,
                y: (v + 0.5 * rng.gauss()) as f32,
                angle: (p.angle + 2.0 * rng.gauss()).rem_euclid(360.0) as f32,
                size: 31.0,
                ..KeyPoint::default()
            });
            let bits = rng.below(4);
            descriptors.push(flip(&p.descriptor, bits, rng));
        }
        for _ in 0..keypoints.len() / 10 {
            keypoints.push(KeyPoint {
                x: rng.range(0.0, 640.0) as f32,
                y: rng.range(0.0, 512.0) as f32,
                angle: rng.range(0.0, 360.0) as f32,
                size: 31.0,
                ..KeyPoint::default()
            });
            descriptors.push(flip(&prototypes[rng.below(prototypes.len())], 40, rng));
        }
        (keypoints, descriptors)
    }
}

/// A keyframe of the route with its ground truth (street, position along it).
struct RouteKeyframe {
    input: KeyframeInput,
    street: usize,
    x: f64,
}

/// Drives `legs` (street index, number of keyframes, start x, lateral offset), one keyframe
/// every 2 m and every second.
fn route(
    streets: &[Street],
    legs: &[(usize, usize, f64, f64)],
    prototypes: &[Descriptor],
) -> Vec<RouteKeyframe> {
    let mut rng = Rng(7);
    let mut out = Vec::new();
    for &(street, n, x0, lateral) in legs {
        for i in 0..n {
            let x = x0 + 2.0 * i as f64;
            let (keypoints, descriptors) =
                streets[street].observe(x, lateral, &mut rng, prototypes);
            let id = 1000 + out.len() as u64;
            out.push(RouteKeyframe {
                input: KeyframeInput {
                    id,
                    timestamp: out.len() as f64,
                    keypoints,
                    descriptors,
                    covisible: None,
                },
                street,
                x,
            });
        }
    }
    out
}

fn vocabulary(prototypes: &[Descriptor]) -> Arc<Vocabulary> {
    let other = Street::new(99, 300.0, prototypes);
    let mut rng = Rng(3);
    let images: Vec<Vec<Descriptor>> = (0..60)
        .map(|i| {
            other
                .observe(5.0 * i as f64 % 270.0, 0.0, &mut rng, prototypes)
                .1
        })
        .collect();
    let params = TrainParams {
        k: 10,
        depth: 3,
        ..TrainParams::default()
    };
    Arc::new(Vocabulary::train(&images, &params, &NoProgress).unwrap())
}

struct World {
    prototypes: Vec<Descriptor>,
    streets: Vec<Street>,
    vocabulary: Arc<Vocabulary>,
}

fn world() -> World {
    let prototypes = prototypes();
    let streets = (0..3)
        .map(|s| Street::new(10 + s, 240.0, &prototypes))
        .collect();
    let vocabulary = vocabulary(&prototypes);
    World {
        prototypes,
        streets,
        vocabulary,
    }
}

/// Street A (100 keyframes), street B (60), street A again 1 m further and 0.5 m aside (100).
fn revisit_route(w: &World) -> Vec<RouteKeyframe> {
    route(
        &w.streets,
        &[(0, 100, 0.0, 0.0), (1, 60, 0.0, 0.0), (0, 100, 1.0, 0.5)],
        &w.prototypes,
    )
}

/// Streets A, B and C, 100 keyframes each: no place is seen twice.
fn no_revisit_route(w: &World) -> Vec<RouteKeyframe> {
    route(
        &w.streets,
        &[(0, 100, 0.0, 0.0), (1, 100, 0.0, 0.0), (2, 100, 0.0, 0.0)],
        &w.prototypes,
    )
}

struct Outcome {
    detections: Vec<Detection>,
    correct: usize,
    wrong: Vec<String>,
    revisits: usize,
}

fn run(params: LoopDetectorParams, w: &World, route: &[RouteKeyframe]) -> Outcome {
    let mut d = LoopDetector::new(w.vocabulary.clone(), params).unwrap();
    let by_id = |id: u64| &route[(id - 1000) as usize];
    let mut out = Outcome {
        detections: Vec::new(),
        correct: 0,
        wrong: Vec::new(),
        revisits: 0,
    };
    for (i, k) in route.iter().enumerate() {
        let detection = d.insert_and_report(k.input.clone()).unwrap();
        // A revisit: the same place (10 m) seen more than 25 keyframes earlier.
        let revisit = route[..i]
            .iter()
            .enumerate()
            .any(|(j, o)| o.street == k.street && (o.x - k.x).abs() <= 10.0 && i - j > 25);
        out.revisits += revisit as usize;
        if let Some(c) = &detection.candidate {
            let (q, m) = (by_id(c.query_id), by_id(c.match_id));
            assert!(c.inlier_count >= 20 && c.matches.len() >= c.inlier_count);
            if q.street == m.street && (q.x - m.x).abs() <= 10.0 {
                out.correct += 1;
            } else {
                out.wrong.push(format!(
                    "{} (street {}, x {}) -> {} (street {}, x {}): {:?}",
                    c.query_id, q.street, q.x, c.match_id, m.street, m.x, c.model
                ));
            }
        }
        out.detections.push(detection);
    }
    out
}

#[test]
fn islands_find_revisits_with_full_precision() {
    let w = world();
    let route = revisit_route(&w);
    let o = run(LoopDetectorParams::default(), &w, &route);
    let recall = o.correct as f64 / o.revisits as f64;
    eprintln!(
        "islands: {} correct of {} revisits (recall {recall:.2}), {} wrong",
        o.correct,
        o.revisits,
        o.wrong.len()
    );
    assert!(o.wrong.is_empty(), "false loops: {:#?}", o.wrong);
    assert_eq!(o.revisits, 100);
    assert!(recall >= 0.6, "recall {recall}");
    // Every verified loop is a fundamental matrix (the street is not planar).
    assert!(o
        .detections
        .iter()
        .flat_map(|d| &d.candidate)
        .all(|c| matches!(c.model, GeometricModel::Fundamental(_))));
}

#[test]
fn covisibility_finds_revisits_with_full_precision() {
    let w = world();
    let route = revisit_route(&w);
    let o = run(LoopDetectorParams::covisibility(), &w, &route);
    let recall = o.correct as f64 / o.revisits as f64;
    eprintln!(
        "covisibility: {} correct of {} revisits (recall {recall:.2}), {} wrong",
        o.correct,
        o.revisits,
        o.wrong.len()
    );
    assert!(o.wrong.is_empty(), "false loops: {:#?}", o.wrong);
    // ORB-SLAM waits 10 keyframes after each loop, so at most one revisit in 10 is reported.
    assert!(o.correct >= 5, "{} loops", o.correct);
    for pair in o
        .detections
        .iter()
        .enumerate()
        .filter(|(_, d)| d.status == DetectionStatus::LoopDetected)
        .collect::<Vec<_>>()
        .windows(2)
    {
        assert!(
            pair[1].0 - pair[0].0 >= 10,
            "loops at keyframes {} and {}",
            pair[0].0,
            pair[1].0
        );
    }
}

#[test]
fn no_loop_on_a_route_without_revisits() {
    let w = world();
    let route = no_revisit_route(&w);
    for (name, params) in [
        ("islands", LoopDetectorParams::default()),
        ("covisibility", LoopDetectorParams::covisibility()),
    ] {
        let o = run(params, &w, &route);
        assert_eq!(o.revisits, 0);
        let loops: Vec<_> = o.detections.iter().flat_map(|d| &d.candidate).collect();
        assert!(
            loops.is_empty(),
            "{name}: {} loops, first {:?}",
            loops.len(),
            loops.first().map(|c| (c.query_id, c.match_id))
        );
    }
}

#[test]
fn removed_keyframes_are_never_candidates() {
    let w = world();
    let route = revisit_route(&w);
    let mut d = LoopDetector::new(w.vocabulary.clone(), LoopDetectorParams::default()).unwrap();
    let mut removed = Vec::new();
    let mut loops = 0;
    for (i, k) in route.iter().enumerate() {
        if i == 160 {
            // Cull the first pass's keyframes at x in [60, 140).
            for o in &route[..100] {
                if (60.0..140.0).contains(&o.x) {
                    d.remove_keyframe(o.input.id).unwrap();
                    removed.push(o.input.id);
                }
            }
        }
        if let Some(c) = d.insert_and_detect(k.input.clone()).unwrap() {
            assert!(
                !removed.contains(&c.match_id),
                "loop to removed keyframe {}",
                c.match_id
            );
            loops += 1;
        }
    }
    assert_eq!(removed.len(), 40);
    assert_eq!(d.len(), route.len() - 40);
    assert!(loops > 10, "{loops} loops left");
}

#[test]
fn save_and_load_continue_identically() {
    let w = world();
    let route = revisit_route(&w);
    let dir = tempfile::tempdir().unwrap();
    for (name, params) in [
        ("islands", LoopDetectorParams::default()),
        ("covisibility", LoopDetectorParams::covisibility()),
    ] {
        let mut a = LoopDetector::new(w.vocabulary.clone(), params).unwrap();
        for k in &route[..185] {
            a.insert_and_report(k.input.clone()).unwrap();
        }
        a.remove_keyframe(route[7].input.id).unwrap();
        let path = dir.path().join(format!("{name}.tvlc"));
        a.save(&path).unwrap();
        let mut b = LoopDetector::load(&path, w.vocabulary.clone()).unwrap();
        assert_eq!(
            b.to_bytes(),
            a.to_bytes(),
            "{name}: the loaded state re-encodes differently"
        );
        assert_eq!(std::fs::read(&path).unwrap(), a.to_bytes());
        let mut found = 0;
        for k in &route[185..] {
            let da = a.insert_and_report(k.input.clone()).unwrap();
            let db = b.insert_and_report(k.input.clone()).unwrap();
            assert_eq!(da, db, "{name}: keyframe {}", k.input.id);
            found += da.candidate.is_some() as usize;
        }
        assert!(found > 0, "{name}: no loop after loading");

        // Another vocabulary is refused.
        let mut other = (*w.vocabulary).clone();
        other.stop_words(f64::INFINITY);
        let err = LoopDetector::load(&path, Arc::new(other)).unwrap_err();
        assert!(err.to_string().contains("fingerprint"), "{err}");
    }
}
