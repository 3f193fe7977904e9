//! kornia-slam 0.1.0's place recognition (its port of ORB-SLAM3's `KeyFrameDatabase` on
//! kornia-bow 0.2.0, with its PnP loop verification and loop-episode consistency) side by side
//! with thermal-vpr's [`Database`] and [`LoopDetector`], on the same keyframes (issue 18,
//! item 5).
//!
//! Run (`--quick` for a check; kornia-slam's dependencies take ~18 min to build the first
//! time, so no default build compiles this bench):
//!
//! ```sh
//! cargo bench --features kornia-slam-bench --bench kornia_slam
//! ```
//!
//! # The workload
//!
//! Two keyframe streams, each replayed keyframe by keyframe (the state is reset, untimed, when
//! the stream starts again), every keyframe 1000 native ORB features (ORB-SLAM's settings,
//! [`OrbParams::orbslam_defaults`]) of a min-max scaled frame; the vocabulary is the shipped
//! `vocab/thermal-k10L5.tvv` (k = 10, L = 5, TF-IDF, L1), loaded by kornia-bow from its
//! `ORBvoc.txt` export (cached under `target/bench-cache/`):
//!
//! - **drive**: the 100 real drive frames (`$THERMAL_VPR_DATA/thermal/fieldscale-drive`, else
//!   `../shared/data`; the bench measures nothing without them), even frames 0, 2, …, 98 as a
//!   first pass, then odd frames 1, 3, …, 99 as a second pass (the revisit of
//!   `examples/slam_loop_closure.rs`). No poses: kornia-slam's verification cannot run.
//! - **synth**: `examples/slam_loop_closure.rs`'s synthetic route, asked for [`ROUTE_M`] m (a
//!   town of seed 3 driven twice on one afternoon, 1 frame/s at 3 m/s, 640 × 512, no hood; the
//!   second pass follows the first; the town comes out with 92 keyframes a pass, 184 in all,
//!   103 of them revisiting), rendered once and cached under
//!   `target/bench-cache/`. The ground-truth poses give kornia-slam what its verification
//!   needs: a `Map` of landmarks, triangulated here (midpoint, known poses) from the ORB
//!   matches of consecutive frames of a pass, and a pinhole camera.
//!
//! Covisibility: no SLAM runs here, so the covisible keyframes of keyframe k are the
//! [`COVIS`] keyframes before it, for kornia-slam's `detect_loop_candidates` (excluded, and
//! their lowest score is the floor) and for thermal-vpr's covisibility strategy (the caller's
//! graph).
//!
//! What is timed, per keyframe, wall time and the thread's CPU time (`common::cpu_time`), on
//! one thread (kornia-bow's rayon runs on the bench thread):
//!
//! - `add`: BoW transform + insertion. kornia-slam: `compute_bow` + `KeyFrameDatabase::add`;
//!   thermal-vpr: `Vocabulary::transform` + `Database::add`.
//! - `query`: the candidates of a keyframe against the keyframes before it (inserted after,
//!   untimed). kornia-slam: `detect_loop_candidates` (ORB-SLAM3's first phase: shared-word
//!   histogram, keep > 0.8 · max shared words, L1 score ≥ the lowest covisible score);
//!   thermal-vpr: the same rule on [`Database::query`] (all entries older than the covisible
//!   ones, then the same two cuts).
//! - `loop_step` (synth only): kornia-slam's whole per-keyframe loop detection as its
//!   `LoopCloser::on_keyframe` does it, rebuilt from its public parts: `compute_bow`,
//!   `detect_loop_candidates`, `add`, `verify_loop_candidate` on the candidates best first
//!   until one passes, `LoopEpisodeTracker` (pose-graph optimisation not included).
//! - `insert_and_detect`: thermal-vpr's [`LoopDetector::insert_and_report`] (transform,
//!   insertion, detection, geometric verification), islands and covisibility strategies.
//!
//! kornia-slam's verification is only as good as the landmarks it is given: the triangulated
//! map here is sparse (about 35 landmarks a keyframe, two-view tracks only), so most true
//! revisits fail its 30-correspondence minimum (the reject reasons are printed); in a running
//! kornia-slam system the map is denser. Its PnP RANSAC is unseeded (`random_seed: None`), so
//! the verified count varies by a loop or so between runs.
//!
//! Printed once, outside the timed loops: candidates per query, the top candidate's
//! precision and recall, and the precision and recall of verified / accepted loops, against
//! `examples/slam_loop_closure.rs`'s ground truth: keyframe q revisits keyframe m when
//! q > m + 20 (stream positions) and they are at most 8 m apart (synth) or their frame
//! numbers differ by at most 3 (drive).

mod common;

use std::collections::HashSet;
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use criterion::measurement::{Measurement, WallTime};
use criterion::{criterion_group, criterion_main, Criterion};
use kornia_3d::camera::PinholeCamera;
use kornia_3d::pose::Pose3d;
use kornia_algebra::{Mat3F64, Vec3F64};
use kornia_image::ImageSize;
use kornia_imgproc::features::{match_orb_descriptors, OrbFeatures, OrbMatchConfig};
use kornia_slam::loop_closure::place_recognition::{
    compute_bow, BagOfWords, KeyFrameDatabase, Vocabulary as KorniaVocabulary,
};
use kornia_slam::loop_closure::{
    verify_loop_candidate, LoopEpisodeConfig, LoopEpisodeDecision, LoopEpisodeTracker,
    LoopVerificationConfig, LoopVerificationReject,
};
use kornia_slam::mapping::map::{LandmarkSeed, ObservationKey};
use kornia_slam::mapping::{Keyframe as KorniaKeyframe, Map};
use kornia_slam::Frame;
use thermal_vpr::bow::BowVector;
use thermal_vpr::database::{Database, DirectIndex};
use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector, LoopDetectorParams};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::synth::{TimeOfDay, World, WorldParams};
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Descriptor, Extractor, Features, KeyPoint, ThermalFrame};

/// Length of the synthetic route, m.
const ROUTE_M: f64 = 200.0;
/// Covisible keyframes: the ones this many positions before (module docs).
const COVIS: usize = 3;
/// Keyframes at most this many positions apart are temporally adjacent (never a loop).
const NOT_ADJACENT: usize = 20;
/// Synthetic route: a loop is correct when the keyframes are at most this far apart (m).
const RADIUS_M: f64 = 8.0;
/// Drive frames: a loop is correct when the frame numbers differ by at most this.
const REAL_FRAMES_APART: f64 = 3.0;

/// One keyframe: its features and ground truth.
#[derive(Clone)]
struct Kf {
    features: Features,
    /// Position along the ground truth (m; the frame number on the drive frames).
    position: [f64; 2],
    /// Ground-truth world-to-camera pose (synth only).
    pose: Option<Pose3d>,
    /// Which pass of the route it belongs to.
    pass: u8,
}

/// A keyframe stream and what is known about it.
struct Workload {
    name: &'static str,
    kfs: Vec<Kf>,
    radius: f64,
    camera: Option<PinholeCamera>,
}

impl Workload {
    /// Ground truth: q revisits m (module docs).
    fn near(&self, q: usize, m: usize) -> bool {
        let (a, b) = (self.kfs[q].position, self.kfs[m].position);
        q > m + NOT_ADJACENT && (a[0] - b[0]).hypot(a[1] - b[1]) <= self.radius
    }
    fn revisiting(&self) -> Vec<bool> {
        (0..self.kfs.len())
            .map(|q| (0..q).any(|m| self.near(q, m)))
            .collect()
    }
}

/// The covisible keyframes of stream position k (module docs).
fn covisible(k: usize) -> std::ops::Range<usize> {
    k.saturating_sub(COVIS)..k
}

// ---------------------------------------------------------------------------------------------
// Inputs, cached under target/bench-cache.

fn write_features(out: &mut Vec<u8>, f: &Features) {
    out.extend_from_slice(&(f.len() as u32).to_le_bytes());
    for (k, d) in f.keypoints.iter().zip(&f.descriptors) {
        for v in [k.x, k.y, k.size, k.angle, k.response] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(k.octave);
        out.extend_from_slice(&d.0);
    }
}

struct Reader<'a>(&'a [u8]);
impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (a, b) = self.0.split_at(N);
        self.0 = b;
        a.try_into().unwrap()
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn features(&mut self) -> Features {
        let n = self.u32() as usize;
        let mut f = Features::default();
        for _ in 0..n {
            let [x, y, size, angle, response] = std::array::from_fn(|_| self.f32());
            let [octave] = self.take::<1>();
            f.keypoints.push(KeyPoint {
                x,
                y,
                size,
                angle,
                response,
                octave,
            });
            f.descriptors.push(Descriptor(self.take()));
        }
        f
    }
}

fn cached(name: &str, make: impl FnOnce() -> Vec<u8>) -> Vec<u8> {
    let path = common::cache_dir().join(name);
    if let Ok(bytes) = std::fs::read(&path) {
        return bytes;
    }
    let bytes = make();
    let staged = path.with_extension("tmp");
    std::fs::write(&staged, &bytes).unwrap();
    std::fs::rename(&staged, &path).unwrap();
    bytes
}

fn extract(orb: &OrbExtractor, frame: &ThermalFrame) -> Features {
    orb.extract(&Rescale::MinMax.apply(frame).unwrap()).unwrap()
}

/// The drive workload (module docs): even frames, then odd frames.
fn drive() -> Workload {
    let bytes = cached("kornia-slam-drive-orbslam1000.bin", || {
        let dir = common::native_drive::drive_dir();
        let orb = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
        let mut out = Vec::new();
        for i in 0..100 {
            let frame = ThermalFrame::load(dir.join(format!("{i:04}.png"))).unwrap();
            write_features(&mut out, &extract(&orb, &frame));
        }
        out
    });
    let mut r = Reader(&bytes);
    let frames: Vec<Features> = (0..100).map(|_| r.features()).collect();
    let kfs = (0..100)
        .step_by(2)
        .chain((1..100).step_by(2))
        .map(|i| Kf {
            features: frames[i].clone(),
            position: [i as f64, 0.0],
            pose: None,
            pass: (i % 2) as u8,
        })
        .collect();
    Workload {
        name: "drive",
        kfs,
        radius: REAL_FRAMES_APART,
        camera: None,
    }
}

/// The synthetic route (module docs). Cached per keyframe: pass, position (3), yaw, pitch,
/// features; and the camera (fx, fy, cx, cy) in front.
fn synth() -> Workload {
    let bytes = cached(
        &format!("kornia-slam-synth-route-{ROUTE_M:.0}m.bin"),
        || {
            let mut params = WorldParams {
                length_m: ROUTE_M,
                frame_rate_hz: 1.0,
                speed_m_s: 3.0,
                ..WorldParams::with_seed(3)
            };
            params.camera.hood = false;
            eprintln!("rendering the {ROUTE_M} m synthetic route once (cached afterwards)");
            let world = World::generate(&params).unwrap();
            let time = TimeOfDay::Afternoon;
            let thermal = world.thermal(&[time]).unwrap();
            let orb = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
            let c = &world.params.camera.intrinsics;
            let mut out = Vec::new();
            for v in [c.fx, c.fy, c.cx, c.cy] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            let mut records = Vec::new();
            for pass in 0..2u8 {
                let traversal = world.traversal(time, pass as u32);
                let scene = world.scene(&thermal, time, &traversal).unwrap();
                let sensor = world.sensor(&scene, &traversal);
                for (i, pose) in traversal.frames.iter().enumerate() {
                    let frame = world
                        .render_frame(&thermal, &scene, &sensor, &traversal, i)
                        .unwrap();
                    records.push((pass, *pose, extract(&orb, &frame)));
                }
            }
            out.extend_from_slice(&(records.len() as u32).to_le_bytes());
            for (pass, pose, f) in &records {
                out.push(*pass);
                for v in pose.position.into_iter().chain([pose.yaw, pose.pitch]) {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                write_features(&mut out, f);
            }
            out
        },
    );
    let mut r = Reader(&bytes);
    let [fx, fy, cx, cy] = [r.f64(), r.f64(), r.f64(), r.f64()];
    let n = r.u32() as usize;
    let kfs = (0..n)
        .map(|_| {
            let [pass] = r.take::<1>();
            let position = [r.f64(), r.f64(), r.f64()];
            let (yaw, pitch) = (r.f64(), r.f64());
            let mut features = r.features();
            // The renderer's camera is a pinhole looking along the heading with its principal
            // point moved by fy·tan(pitch); move the keypoints instead so that one camera
            // serves every frame.
            let shift = (fy * pitch.tan()) as f32;
            for k in &mut features.keypoints {
                k.y -= shift;
            }
            Kf {
                features,
                position: [position[0], position[1]],
                pose: Some(world_to_cam(position, yaw)),
                pass,
            }
        })
        .collect();
    Workload {
        name: "synth",
        kfs,
        radius: RADIUS_M,
        camera: Some(PinholeCamera {
            fx,
            fy,
            cx,
            cy,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
        }),
    }
}

/// The renderer's camera as a world-to-camera pose (x right, y down, z along the heading).
fn world_to_cam(c: [f64; 3], yaw: f64) -> Pose3d {
    let (s, co) = yaw.sin_cos();
    // Rows of R: right, down, forward.
    let rows = [[s, -co, 0.0], [0.0, 0.0, -1.0], [co, s, 0.0]];
    let r = Mat3F64::from_cols_array(&[
        rows[0][0], rows[1][0], rows[2][0], rows[0][1], rows[1][1], rows[2][1], rows[0][2],
        rows[1][2], rows[2][2],
    ]);
    let t = -(r * Vec3F64::new(c[0], c[1], c[2]));
    Pose3d::new(r, t)
}

// ---------------------------------------------------------------------------------------------
// kornia-slam's side.

/// thermal-vpr's features as kornia-imgproc's (angles in radians).
fn to_kornia_features(f: &Features) -> OrbFeatures {
    OrbFeatures {
        keypoints_xy: f.keypoints.iter().map(|k| [k.x, k.y]).collect(),
        orientations: f.keypoints.iter().map(|k| k.angle.to_radians()).collect(),
        descriptors: f.descriptors.iter().map(|d| d.0).collect(),
        octaves: f.keypoints.iter().map(|k| k.octave).collect(),
    }
}

fn kornia_frame(idx: usize, kf: &Kf) -> Frame {
    let features = to_kornia_features(&kf.features);
    let n = features.descriptors.len();
    Frame {
        idx,
        features,
        pose_world_to_cam: kf.pose.unwrap_or(Pose3d::IDENTITY),
        image_size: ImageSize {
            width: 640,
            height: 512,
        },
        keypoint_colors: vec![[0; 3]; n],
        u_right: Vec::new(),
        depth: Vec::new(),
        keypoints_undist: Vec::new(),
    }
}

/// The camera centre and the world direction of pixel (u, v).
fn ray(camera: &PinholeCamera, pose: &Pose3d, uv: [f32; 2]) -> (Vec3F64, Vec3F64) {
    let inv = pose.inverse();
    let d = Vec3F64::new(
        (uv[0] as f64 - camera.cx) / camera.fx,
        (uv[1] as f64 - camera.cy) / camera.fy,
        1.0,
    );
    (inv.translation, inv.rotation * d)
}

fn reprojection_px(camera: &PinholeCamera, pose: &Pose3d, p: Vec3F64, uv: [f32; 2]) -> f64 {
    let c = pose.rotation * p + pose.translation;
    if c.z <= 0.5 {
        return f64::INFINITY;
    }
    let u = camera.fx * c.x / c.z + camera.cx;
    let v = camera.fy * c.y / c.z + camera.cy;
    (u - uv[0] as f64).hypot(v - uv[1] as f64)
}

/// Midpoint triangulation of one match with known poses; `None` unless both views see the
/// point in front within 1.5 px with at least 1° of parallax.
fn triangulate(
    camera: &PinholeCamera,
    (pa, ua): (&Pose3d, [f32; 2]),
    (pb, ub): (&Pose3d, [f32; 2]),
) -> Option<Vec3F64> {
    let (ca, da) = ray(camera, pa, ua);
    let (cb, db) = ray(camera, pb, ub);
    let (da, db) = (da.normalize(), db.normalize());
    let cos = da.dot(db);
    if cos > 1f64.to_radians().cos() {
        return None;
    }
    let w = ca - cb;
    let (b, d, e) = (cos, da.dot(w), db.dot(w));
    let den = 1.0 - b * b;
    let s = (b * e - d) / den;
    let t = (e - b * d) / den;
    let p = (ca + da * s + cb + db * t) * 0.5;
    (reprojection_px(camera, pa, p, ua) < 1.5 && reprojection_px(camera, pb, p, ub) < 1.5)
        .then_some(p)
}

/// A kornia-slam `Map` of the stream: every keyframe, and landmarks triangulated from the
/// ORB matches of consecutive keyframes of a pass (tracks extended across keyframes).
fn kornia_map(w: &Workload, camera: &PinholeCamera) -> Map {
    let mut map = Map::new();
    for (k, kf) in w.kfs.iter().enumerate() {
        map.insert_keyframe(KorniaKeyframe::from_frame(kornia_frame(k, kf)))
            .unwrap();
    }
    for k in 0..w.kfs.len().saturating_sub(1) {
        if w.kfs[k].pass != w.kfs[k + 1].pass {
            continue;
        }
        let (a, b) = (
            &map.get_keyframe(k).unwrap().frame,
            &map.get_keyframe(k + 1).unwrap().frame,
        );
        let matches = match_orb_descriptors(
            &a.features.orientations,
            &a.features.descriptors,
            &b.features.orientations,
            &b.features.descriptors,
            OrbMatchConfig::default(),
        );
        // Extend the track of a feature of k that has a landmark; else triangulate one.
        let links: Vec<(usize, usize, Result<usize, Vec3F64>)> = matches
            .into_iter()
            .filter_map(|(i, j)| match map.get_keyframe(k).unwrap().map_point(i) {
                Some(mp) => Some((i, j, Ok(mp))),
                None => triangulate(
                    camera,
                    (&a.pose_world_to_cam, a.features.keypoints_xy[i]),
                    (&b.pose_world_to_cam, b.features.keypoints_xy[j]),
                )
                .map(|p| (i, j, Err(p))),
            })
            .collect();
        for (i, j, target) in links {
            let mp = match target {
                Ok(mp) => mp,
                Err(position) => {
                    let seed = LandmarkSeed {
                        position,
                        color: [0; 3],
                        reference: ObservationKey {
                            keyframe_idx: k,
                            feature_idx: i,
                        },
                    };
                    match map.insert_landmark(seed) {
                        Ok(mp) => mp,
                        Err(_) => continue,
                    }
                }
            };
            // A conflict (the feature of k + 1 already holds a landmark) leaves it out.
            let _ = map.link_observation(k + 1, j, mp);
        }
    }
    map
}

/// kornia-slam's state for one pass over a stream.
struct KorniaState {
    db: KeyFrameDatabase,
    episode: LoopEpisodeTracker,
    accepted_pairs: HashSet<(usize, usize)>,
}

impl KorniaState {
    fn new() -> Self {
        Self {
            db: KeyFrameDatabase::new(),
            episode: LoopEpisodeTracker::new(LoopEpisodeConfig::default()),
            accepted_pairs: HashSet::new(),
        }
    }
}

/// What kornia-slam's loop step gave for one keyframe.
#[derive(Default)]
struct KorniaStep {
    candidates: Vec<usize>,
    verified: Option<usize>,
    accepted: Option<(usize, usize)>,
    /// Why each candidate tried before the verified one (or all of them) was rejected.
    rejects: Vec<&'static str>,
}

fn reject_name(r: &LoopVerificationReject) -> &'static str {
    match r {
        LoopVerificationReject::MissingQueryKeyframe => "missing query keyframe",
        LoopVerificationReject::MissingCandidateKeyframe => "missing candidate keyframe",
        LoopVerificationReject::TooFewCorrespondences { .. } => "too few 2D-3D correspondences",
        LoopVerificationReject::PnpFailed(_) => "PnP failed",
        LoopVerificationReject::TooFewInliers { .. } => "too few inliers",
        LoopVerificationReject::LowInlierRatio { .. } => "low inlier ratio",
        LoopVerificationReject::HighReprojectionError { .. } => "high reprojection error",
        LoopVerificationReject::PoorCoverage { .. } => "poor coverage",
    }
}

/// `LoopCloser::on_keyframe` from kornia-slam's public parts (module docs).
fn kornia_loop_step(
    state: &mut KorniaState,
    voc: &KorniaVocabulary,
    map: &Map,
    camera: &PinholeCamera,
    k: usize,
    descriptors: &[[u8; 32]],
) -> KorniaStep {
    let bow = compute_bow(voc, descriptors);
    let candidates = state.db.detect_loop_candidates(k, &bow, covisible(k));
    state.db.add(k, bow);
    let mut step = KorniaStep {
        candidates: candidates.iter().map(|c| c.kf_idx).collect(),
        ..KorniaStep::default()
    };
    let config = LoopVerificationConfig::default();
    for c in &candidates {
        if state.accepted_pairs.contains(&(c.kf_idx, k)) {
            continue;
        }
        match verify_loop_candidate(map, camera, k, c.kf_idx, &config) {
            Err(r) => step.rejects.push(reject_name(&r)),
            Ok(edge) => {
                step.verified = Some(c.kf_idx);
                // Keyframes are in the map in stream order: the order is the index.
                if let LoopEpisodeDecision::Ready { representative, .. } =
                    state.episode.observe(k, c.kf_idx, edge)
                {
                    let pair = (representative.candidate_kf_idx, representative.query_kf_idx);
                    state.accepted_pairs.insert(pair);
                    step.accepted = Some((representative.query_kf_idx, pair.0));
                }
                break;
            }
        }
    }
    step
}

// ---------------------------------------------------------------------------------------------
// thermal-vpr's side.

/// ORB-SLAM3's first phase (kornia-slam's `detect_loop_candidates`) on our [`Database`]:
/// entries older than the covisible ones, more than 0.8 · the most shared words, score at
/// least the lowest covisible score; best first.
fn database_candidates(db: &Database, voc: &Vocabulary, k: usize, bow: &BowVector) -> Vec<u32> {
    let scoring = voc.scoring();
    let mut min_score = 1.0f64;
    for nb in covisible(k) {
        if let Some(b) = db.entry_bow(nb as u32) {
            min_score = min_score.min(scoring.score(bow, b));
        }
    }
    let results = db.query(bow, 0, Some(covisible(k).start as u32)).unwrap();
    let max_shared = results.iter().map(|r| r.common_words).max().unwrap_or(0);
    let min_shared = (0.8 * max_shared as f32) as u32;
    results
        .iter()
        .filter(|r| r.common_words > min_shared && r.score >= min_score)
        .map(|r| r.entry)
        .collect()
}

fn keyframe_input(k: usize, kf: &Kf, caller_graph: bool) -> KeyframeInput {
    let input = KeyframeInput::new(k as u64, k as f64, kf.features.clone());
    if caller_graph {
        input.with_covisible(covisible(k).rev().map(|c| c as u64).collect())
    } else {
        input
    }
}

// ---------------------------------------------------------------------------------------------
// Quality, printed once.

fn ratio(a: usize, b: usize) -> String {
    if b == 0 {
        "n/a".into()
    } else {
        format!("{:.1} % ({a}/{b})", 100.0 * a as f64 / b as f64)
    }
}

/// Precision and recall of one loop per query (`loops[q]`: the matched keyframe).
fn loop_quality(w: &Workload, loops: &[Option<usize>]) -> String {
    let revisiting = w.revisiting();
    let reported = loops.iter().filter(|l| l.is_some()).count();
    let correct = loops
        .iter()
        .enumerate()
        .filter(|(q, l)| l.is_some_and(|m| w.near(*q, m)))
        .count();
    format!(
        "{reported} reported, precision {}, recall {}",
        ratio(correct, reported),
        ratio(correct, revisiting.iter().filter(|&&r| r).count())
    )
}

fn candidate_stats(w: &Workload, name: &str, candidates: &[Vec<usize>]) {
    let counts: Vec<usize> = candidates.iter().map(Vec::len).collect();
    let mut sorted = counts.clone();
    sorted.sort_unstable();
    let mean = counts.iter().sum::<usize>() as f64 / counts.len().max(1) as f64;
    let any_correct = candidates
        .iter()
        .enumerate()
        .filter(|(q, c)| c.iter().any(|&m| w.near(*q, m)))
        .count();
    println!(
        "  {name:<34} candidates per query: mean {mean:.1}, median {}, max {}; some candidate \
         correct for {any_correct} queries",
        sorted[sorted.len() / 2],
        sorted.last().unwrap()
    );
    let top: Vec<Option<usize>> = candidates.iter().map(|c| c.first().copied()).collect();
    println!(
        "  {name:<34} top candidate as the loop: {}",
        loop_quality(w, &top)
    );
}

fn report(
    w: &Workload,
    voc: &Arc<Vocabulary>,
    kvoc: &KorniaVocabulary,
    map: Option<&Map>,
) -> Vec<Vec<[u8; 32]>> {
    let kdesc: Vec<Vec<[u8; 32]>> = w
        .kfs
        .iter()
        .map(|kf| kf.features.descriptors.iter().map(|d| d.0).collect())
        .collect();
    let revisits = w.revisiting().iter().filter(|&&r| r).count();
    println!(
        "\n{}: {} keyframes ({} revisiting), {:.0} features each on average",
        w.name,
        w.kfs.len(),
        revisits,
        w.kfs.iter().map(|k| k.features.len()).sum::<usize>() as f64 / w.kfs.len() as f64
    );
    // kornia-slam: candidates, and with a map its verified and accepted loops.
    let mut state = KorniaState::new();
    let mut kc = Vec::new();
    let (mut verified, mut accepted) = (Vec::new(), vec![None; w.kfs.len()]);
    let mut rejects: std::collections::BTreeMap<&str, usize> = Default::default();
    for (k, d) in kdesc.iter().enumerate() {
        match (map, &w.camera) {
            (Some(map), Some(camera)) => {
                let step = kornia_loop_step(&mut state, kvoc, map, camera, k, d);
                kc.push(step.candidates);
                verified.push(step.verified);
                for r in step.rejects {
                    *rejects.entry(r).or_default() += 1;
                }
                if let Some((q, m)) = step.accepted {
                    accepted[q] = Some(m);
                }
            }
            _ => {
                let bow = compute_bow(kvoc, d);
                let c = state.db.detect_loop_candidates(k, &bow, covisible(k));
                state.db.add(k, bow);
                kc.push(c.iter().map(|c| c.kf_idx).collect());
            }
        }
    }
    // thermal-vpr Database, the same rule.
    let mut db = Database::for_vocabulary(voc, DirectIndex::None).unwrap();
    let mut tc = Vec::new();
    for (k, kf) in w.kfs.iter().enumerate() {
        let bow = voc.transform(&kf.features.descriptors);
        tc.push(
            database_candidates(&db, voc, k, &bow)
                .into_iter()
                .map(|e| e as usize)
                .collect::<Vec<_>>(),
        );
        db.add(bow, None).unwrap();
    }
    let same = kc
        .iter()
        .zip(&tc)
        .filter(|(a, b)| {
            let (a, b): (HashSet<_>, HashSet<_>) = (a.iter().collect(), b.iter().collect());
            a == b
        })
        .count();
    candidate_stats(w, "kornia-slam KeyFrameDatabase", &kc);
    candidate_stats(w, "thermal-vpr Database (same rule)", &tc);
    println!(
        "  the two candidate sets are equal for {same} of {} queries",
        kc.len()
    );
    if let Some(map) = map {
        println!(
            "  {:<34} verified (PnP) loops: {}",
            "kornia-slam verify_loop_candidate",
            loop_quality(w, &verified)
        );
        println!(
            "  {:<34} accepted loops: {}",
            "kornia-slam + LoopEpisodeTracker",
            loop_quality(w, &accepted)
        );
        let landmarks = map.num_active_map_points();
        println!(
            "  (kornia-slam map: {landmarks} triangulated landmarks; candidates rejected: \
             {rejects:?})"
        );
    } else {
        println!("  kornia-slam verification: not run (no poses, hence no landmarks)");
    }
    for (name, params, graph) in [
        (
            "thermal-vpr LoopDetector islands",
            LoopDetectorParams::default(),
            false,
        ),
        (
            "thermal-vpr LoopDetector covis.",
            LoopDetectorParams::covisibility(),
            true,
        ),
    ] {
        let mut d = LoopDetector::new(voc.clone(), params).unwrap();
        let loops: Vec<Option<usize>> = w
            .kfs
            .iter()
            .enumerate()
            .map(|(k, kf)| {
                d.insert_and_detect(keyframe_input(k, kf, graph))
                    .unwrap()
                    .map(|c| c.match_id as usize)
            })
            .collect();
        println!("  {name:<34} verified loops: {}", loop_quality(w, &loops));
    }
    kdesc
}

// ---------------------------------------------------------------------------------------------
// Timing.

/// Runs `op(state, k)` for the next keyframe k of a stream of `n` (`next` counts on across
/// calls), timing only `op`; `reset` runs (untimed) whenever the stream starts again and
/// `after(state, k)` after each keyframe (untimed).
#[allow(clippy::too_many_arguments)]
fn replay<M: Measurement, S>(
    clock: &M,
    n: usize,
    next: &mut usize,
    iters: u64,
    state: &mut S,
    reset: impl Fn(&mut S),
    mut op: impl FnMut(&mut S, usize),
    mut after: impl FnMut(&mut S, usize),
) -> M::Value {
    let mut total = clock.zero();
    for _ in 0..iters {
        let k = *next % n;
        if k == 0 {
            reset(state);
        }
        let start = clock.start();
        op(state, k);
        let v = clock.end(start);
        total = clock.add(&total, &v);
        after(state, k);
        *next += 1;
    }
    total
}

type KorniaDescriptors = Vec<Vec<[u8; 32]>>;

struct Inputs {
    voc: Arc<Vocabulary>,
    kvoc: KorniaVocabulary,
    /// Each stream, its kornia-slam map (synth) and its descriptors in kornia's layout.
    workloads: Vec<(Workload, Option<Map>, KorniaDescriptors)>,
}

fn inputs() -> Option<&'static Inputs> {
    static INPUTS: std::sync::OnceLock<Option<Inputs>> = std::sync::OnceLock::new();
    INPUTS
        .get_or_init(|| {
            if !common::have_data() {
                return None;
            }
            let _ = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .use_current_thread()
                .build_global();
            let root = common::root();
            let voc = Arc::new(Vocabulary::load_any(root.join("vocab/thermal-k10L5.tvv")).unwrap());
            let txt = common::cache_dir().join("thermal-k10L5.txt");
            if !txt.exists() {
                voc.export_orbvoc(&txt).unwrap();
            }
            let kvoc = kornia_slam::loop_closure::place_recognition::load_orb_slam3_vocabulary(
                Path::new(&txt),
            )
            .unwrap();
            println!(
                "vocabulary: k = {}, L = {}, {} words (kornia-bow loads its ORBvoc.txt export)",
                voc.k(),
                voc.depth(),
                voc.word_count()
            );
            let mut workloads = Vec::new();
            for make in [drive as fn() -> Workload, synth] {
                let w = make();
                let map = w.camera.as_ref().map(|c| kornia_map(&w, c));
                let kdesc = report(&w, &voc, &kvoc, map.as_ref());
                workloads.push((w, map, kdesc));
            }
            Some(Inputs {
                voc,
                kvoc,
                workloads,
            })
        })
        .as_ref()
}

fn bench<M: Measurement>(c: &mut Criterion<M>, clock: &M, label: &str) {
    let Some(inputs) = inputs() else {
        return;
    };
    assert_eq!(
        rayon::current_thread_index(),
        Some(0),
        "bench thread is not the rayon worker"
    );
    let (voc, kvoc) = (&inputs.voc, &inputs.kvoc);
    for (w, map, kdesc) in &inputs.workloads {
        let n = w.kfs.len();
        let bows: Vec<BowVector> = w
            .kfs
            .iter()
            .map(|kf| voc.transform(&kf.features.descriptors))
            .collect();
        let kbows: Vec<BagOfWords> = kdesc.iter().map(|d| compute_bow(kvoc, d)).collect();
        let mut g = c.benchmark_group(format!("kornia_slam_{}_{label}", w.name));
        g.sample_size(20)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));

        let new_db = || Database::for_vocabulary(voc, DirectIndex::None).unwrap();
        let (mut kdb, mut db) = (KeyFrameDatabase::new(), new_db());
        let mut next = 0;
        g.bench_function("add/kornia-slam", |b| {
            b.iter_custom(|iters| {
                replay(
                    clock,
                    n,
                    &mut next,
                    iters,
                    &mut kdb,
                    |kdb| *kdb = KeyFrameDatabase::new(),
                    |kdb, k| kdb.add(k, compute_bow(kvoc, black_box(&kdesc[k]))),
                    |_, _| {},
                )
            })
        });
        let mut next = 0;
        g.bench_function("add/thermal-vpr_database", |b| {
            b.iter_custom(|iters| {
                replay(
                    clock,
                    n,
                    &mut next,
                    iters,
                    &mut db,
                    |db| *db = new_db(),
                    |db, k| {
                        let bow = voc.transform(black_box(&w.kfs[k].features.descriptors));
                        db.add(bow, None).unwrap();
                    },
                    |_, _| {},
                )
            })
        });
        let mut next = 0;
        g.bench_function("query/kornia-slam", |b| {
            b.iter_custom(|iters| {
                replay(
                    clock,
                    n,
                    &mut next,
                    iters,
                    &mut kdb,
                    |kdb| *kdb = KeyFrameDatabase::new(),
                    |kdb, k| {
                        black_box(kdb.detect_loop_candidates(
                            k,
                            black_box(&kbows[k]),
                            covisible(k),
                        ));
                    },
                    |kdb, k| kdb.add(k, kbows[k].clone()),
                )
            })
        });
        let mut next = 0;
        g.bench_function("query/thermal-vpr_database", |b| {
            b.iter_custom(|iters| {
                replay(
                    clock,
                    n,
                    &mut next,
                    iters,
                    &mut db,
                    |db| *db = new_db(),
                    |db, k| {
                        black_box(database_candidates(db, voc, k, black_box(&bows[k])));
                    },
                    |db, k| {
                        db.add(bows[k].clone(), None).unwrap();
                    },
                )
            })
        });

        if let (Some(map), Some(camera)) = (map, &w.camera) {
            let mut next = 0;
            let mut state = KorniaState::new();
            g.bench_function("loop_step/kornia-slam", |b| {
                b.iter_custom(|iters| {
                    replay(
                        clock,
                        n,
                        &mut next,
                        iters,
                        &mut state,
                        |state| *state = KorniaState::new(),
                        |state, k| {
                            black_box(kornia_loop_step(
                                state,
                                kvoc,
                                map,
                                camera,
                                k,
                                black_box(&kdesc[k]),
                            ));
                        },
                        |_, _| {},
                    )
                })
            });
        }

        for (name, params, graph) in [
            ("islands", LoopDetectorParams::default(), false),
            ("covisibility", LoopDetectorParams::covisibility(), true),
        ] {
            let inputs: Vec<KeyframeInput> = w
                .kfs
                .iter()
                .enumerate()
                .map(|(k, kf)| keyframe_input(k, kf, graph))
                .collect();
            let new = || LoopDetector::new(voc.clone(), params).unwrap();
            // The detector and the next keyframe's input (cloned untimed).
            let mut state = (new(), inputs[0].clone());
            let mut next = 0;
            g.bench_function(format!("insert_and_detect/thermal-vpr_{name}"), |b| {
                b.iter_custom(|iters| {
                    replay(
                        clock,
                        n,
                        &mut next,
                        iters,
                        &mut state,
                        |s| *s = (new(), inputs[0].clone()),
                        |(d, input), _| {
                            black_box(d.insert_and_report(std::mem::take(input)).unwrap());
                        },
                        |(_, input), k| *input = inputs[(k + 1) % n].clone(),
                    )
                })
            });
        }
        g.finish();
    }
}

fn wall(c: &mut Criterion) {
    bench(c, &WallTime, "wall");
}

fn cpu(c: &mut Criterion<common::cpu_time::ThreadCpuTime>) {
    bench(c, &common::cpu_time::ThreadCpuTime, "cpu");
}

criterion_group!(benches, wall);
criterion_group! {
    name = benches_cpu;
    config = Criterion::default().with_measurement(common::cpu_time::ThreadCpuTime);
    targets = cpu
}
criterion_main!(benches, benches_cpu);
