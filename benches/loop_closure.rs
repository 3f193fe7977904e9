//! Loop-closure speed: insert + detect per keyframe with 10,000 keyframes in the detector
//! (issue 7: ≤ 2 ms), for both strategies (covisibility with the graph derived from feature
//! tracks and with the caller's graph), with the parts that make it up, and one geometric
//! verification of a real revisit.
//!
//! Run: `cargo bench --bench loop_closure` (criterion; needs the real drive frames under
//! `$THERMAL_VPR_DATA` or `../shared/data`). Times are the calling thread's CPU time
//! (`common::cpu_time`), so other processes on the machine do not inflate them.
//!
//! # The workload
//!
//! - Vocabulary: the shipped `vocab/thermal-k10L5.tvv` (k = 10, L = 5, TF-IDF, L1; trained on
//!   the native ORB descriptors of the drive frames and other real thermal frames, see
//!   `vocab/README.md`).
//! - Keyframes: 1000 native ORB features per drive frame (their keypoints and descriptors).
//!   Each of the 10,000 stored keyframes (1 s apart) takes a random drive frame's 1000 features,
//!   replaces a random half of them by features of other frames and flips 0–3 bits of every
//!   descriptor: realistic descriptors, word distribution and feature count, and a distinct
//!   bag of words per keyframe (no place repeats in order, as in a long drive without loops).
//! - Timed keyframes are made the same way; each is inserted and detected, then removed
//!   (not in the figure; its mean cost, compactions included, is printed beside it) so the
//!   detector stays at 10,000 keyframes.
//! - Verification: drive frames 40 and 43 (the same street 3 frames apart) inserted into a
//!   fresh detector, then [`LoopDetector::verify`] between them.
//!
//! No other Rust library detects loops on a DBoW2 database, and DLoopDetector / ORB-SLAM are
//! C++ applications, so there is no competitor in this bench.

mod common;

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use common::cpu_time::ThreadCpuTime;
use criterion::{criterion_group, criterion_main, Criterion};
use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector, LoopDetectorParams};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Extractor, Features, ThermalFrame};

/// Keyframes stored before the measured inserts: 10,000 under `cargo bench` (which passes
/// `--bench`), 1,000 in the test suite's smoke run of the bench.
fn stored() -> usize {
    if std::env::args().any(|a| a == "--bench") {
        10_000
    } else {
        1_000
    }
}
const FEATURES: usize = 1000;

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("THERMAL_VPR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::root().join("../shared/data"));
    assert!(
        dir.join("thermal/fieldscale-drive").is_dir(),
        "the loop_closure bench needs the drive frames: set THERMAL_VPR_DATA (tried {})",
        dir.display()
    );
    dir
}

fn drive_features(n_features: usize) -> Vec<Features> {
    let dir = data_dir().join("thermal/fieldscale-drive");
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults().with_n_features(n_features)).unwrap();
    (0..100)
        .map(|i| {
            let frame = ThermalFrame::load(dir.join(format!("{i:04}.png"))).unwrap();
            let image = Rescale::MinMax.apply(&frame).unwrap();
            orb.extract(&image).unwrap()
        })
        .collect()
}

/// The shipped thermal vocabulary (`vocab/README.md`: k = 10, L = 5, TF-IDF, L1, trained on
/// the native ORB descriptors of the drive frames and other real thermal frames).
fn vocabulary() -> Arc<Vocabulary> {
    Arc::new(Vocabulary::load(common::root().join("vocab/thermal-k10L5.tvv")).unwrap())
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A synthetic keyframe from the drive frames' features (module docs).
fn synthetic(frames: &[Features], id: u64, rng: &mut Rng) -> KeyframeInput {
    let base = &frames[rng.below(frames.len())];
    let mut keypoints = Vec::with_capacity(FEATURES);
    let mut descriptors = Vec::with_capacity(FEATURES);
    for i in 0..base.len().min(FEATURES) {
        let (k, mut d) = if rng.below(2) == 0 {
            (base.keypoints[i], base.descriptors[i])
        } else {
            let f = &frames[rng.below(frames.len())];
            let j = rng.below(f.len());
            (f.keypoints[j], f.descriptors[j])
        };
        for _ in 0..rng.below(4) {
            let b = rng.below(256);
            d.0[b / 8] ^= 1 << (b % 8);
        }
        keypoints.push(k);
        descriptors.push(d);
    }
    KeyframeInput {
        id,
        timestamp: id as f64,
        keypoints,
        descriptors,
        covisible: None,
    }
}

/// [`synthetic`], with the caller's covisibility graph when `graph` (a SLAM system's graph:
/// the three keyframes before `id` that are present, i.e. ids below [`stored`], which stay in
/// the detector).
fn keyframe(frames: &[Features], id: u64, rng: &mut Rng, graph: bool) -> KeyframeInput {
    let mut keyframe = synthetic(frames, id, rng);
    if graph {
        let last = id.min(stored() as u64);
        keyframe.covisible = Some((last.saturating_sub(3)..last).collect());
    }
    keyframe
}

fn filled(
    voc: &Arc<Vocabulary>,
    params: LoopDetectorParams,
    frames: &[Features],
    graph: bool,
) -> LoopDetector {
    let mut d = LoopDetector::new(voc.clone(), params).unwrap();
    let mut rng = Rng(1);
    for id in 0..stored() as u64 {
        d.insert(keyframe(frames, id, &mut rng, graph)).unwrap();
    }
    d
}

fn bench(c: &mut Criterion<ThreadCpuTime>) {
    if !common::have_data() {
        return;
    }
    let voc = vocabulary();
    let frames = drive_features(FEATURES);
    let mean_features = frames.iter().map(|f| f.len()).sum::<usize>() as f64 / frames.len() as f64;
    eprintln!(
        "vocabulary: k = {}, L = {}, {} words; drive frames: {mean_features:.0} features on average",
        voc.k(),
        voc.depth(),
        voc.word_count()
    );

    let mut g = c.benchmark_group("loop_closure");
    g.sample_size(30).measurement_time(Duration::from_secs(10));
    // The covisibility strategy twice: with the graph derived from feature tracks (no
    // `covisible` given: each keyframe is matched against its 10 predecessors), and with the
    // caller's graph (a SLAM system's covisibility, here the 3 previous keyframes).
    for (name, params, graph) in [
        ("islands", LoopDetectorParams::default(), false),
        ("covisibility", LoopDetectorParams::covisibility(), false),
        (
            "covisibility_caller_graph",
            LoopDetectorParams::covisibility(),
            true,
        ),
    ] {
        let mut detector = filled(&voc, params, &frames, graph);
        let words = detector.database().postings() as f64 / detector.len() as f64;
        eprintln!(
            "{name}: {} keyframes, {words:.0} words each",
            detector.len()
        );
        let mut rng = Rng(2);
        let mut next_id = stored() as u64;
        // Removal is not part of the figure, but its cost (compactions included) is reported
        // beside it, amortised over every removal of the run.
        let (mut removal_ns, mut removals) = (0u64, 0u64);
        g.bench_function(format!("insert_and_detect/{name}/{}", stored()), |b| {
            b.iter_custom(|iters| {
                let mut total = 0u64;
                for _ in 0..iters {
                    let keyframe = keyframe(&frames, next_id, &mut rng, graph);
                    let start = common::cpu_time::now_ns();
                    let detection = detector.insert_and_report(keyframe).unwrap();
                    total += common::cpu_time::now_ns() - start;
                    black_box(detection);
                    let start = common::cpu_time::now_ns();
                    detector.remove_keyframe(next_id).unwrap();
                    removal_ns += common::cpu_time::now_ns() - start;
                    removals += 1;
                    next_id += 1;
                }
                total
            })
        });
        eprintln!(
            "{name}: remove_keyframe {:.3} ms CPU on average over {removals} removals \
             (compactions included)",
            removal_ns as f64 / removals.max(1) as f64 / 1e6
        );
        if name == "islands" {
            let mut rng = Rng(3);
            let keyframe = synthetic(&frames, u64::MAX, &mut rng);
            g.bench_function("part/transform_with_direct_index", |b| {
                b.iter(|| {
                    voc.transform_with_direct_index(
                        black_box(&keyframe.descriptors),
                        detector.levels_up(),
                    )
                })
            });
            let (bow, _) =
                voc.transform_with_direct_index(&keyframe.descriptors, detector.levels_up());
            g.bench_function(format!("part/query_top50/{}", stored()), |b| {
                b.iter(|| {
                    detector
                        .database()
                        .query(black_box(&bow), 50, None)
                        .unwrap()
                })
            });
        }
    }

    // One verification of a real revisit-like pair (drive frames 40 and 43).
    let mut d = LoopDetector::new(voc.clone(), LoopDetectorParams::default()).unwrap();
    for (id, i) in [(0u64, 40usize), (1, 43)] {
        d.insert(KeyframeInput::new(id, id as f64, frames[i].clone()))
            .unwrap();
    }
    let verified = d.verify(1, 0).unwrap();
    match &verified {
        Some(v) => eprintln!(
            "verification 43 -> 40: {} matches, {} inliers, {:?}",
            v.matches.len(),
            v.inlier_count,
            std::mem::discriminant(&v.model)
        ),
        None => eprintln!("verification 43 -> 40: not verified"),
    }
    g.bench_function("part/verify_drive_43_40", |b| {
        b.iter(|| d.verify(black_box(1), 0).unwrap())
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(ThreadCpuTime);
    targets = bench
}
criterion_main!(benches);
