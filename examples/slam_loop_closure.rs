//! Loop closure as a SLAM system would use it: keyframes (ORB keypoints and descriptors) go
//! into a [`LoopDetector`], verified loops come out; their precision and recall are measured
//! against ground truth.
//!
//! ```sh
//! cargo run --release --example slam_loop_closure [-- --length-m 400] [--no-synth] [--no-real]
//! ```
//!
//! 1. **Synthetic route with revisits** (from [`thermal_vpr::synth`]): a town of
//!    `--length-m` metres of route (default 400, seed 3), driven twice on the same afternoon,
//!    one traversal after the other (traversals 0 and 1: another lane and lateral offset, other
//!    parked and moving cars), both at 1 frame per second and 3 m/s, 640 × 512, without the
//!    ego car's hood in view (a SLAM front end masks its own vehicle). Every frame is
//!    a keyframe; the second traversal's keyframes follow the first's with a 60 s gap, as one
//!    keyframe stream with increasing timestamps.
//! 2. **Real drive frames** (`$THERMAL_VPR_DATA/thermal/fieldscale-drive`, else
//!    `../shared/data`; skipped with a message when absent): (a) the 100 frames as one pass,
//!    1 s apart: the drive never comes back, so every reported loop is false; (b) a revisit
//!    built from the same drive: the even frames (0, 2, …, 98) as a first pass, then the odd
//!    frames (1, 3, …, 99) as a second pass, so that each second-pass keyframe sees the
//!    street of its neighbours in the first pass from a slightly different position.
//!
//! Frames are min-max scaled to 8 bits ([`Rescale::MinMax`]) and described with 1000 native
//! ORB features (ORB-SLAM's settings); the vocabulary is the shipped
//! `vocab/thermal-k10L5.tvv`. Both strategies run at their default parameters
//! ([`LoopDetectorParams::default`]: DLoopDetector's islands at 1 Hz;
//! [`LoopDetectorParams::covisibility`]: ORB-SLAM's, the covisibility graph derived from
//! feature tracks).
//!
//! **Ground truth.** Keyframe q *revisits* when an earlier keyframe lies within
//! [`RADIUS_M`] metres of it and more than [`NOT_ADJACENT`] keyframes before it (DLoopDetector's
//! `dislocal` at 1 Hz: the recent past is not a loop). A reported loop q → m is *correct* when m
//! is such a keyframe of q. Precision = correct / reported; recall = keyframes with a correct
//! loop / revisiting keyframes. ORB-SLAM's strategy waits 10 keyframes after each loop, so its
//! recall is bounded by about one revisit in ten. On the real frames the poses are unknown; the
//! keyframe positions are the frame numbers along the drive (revisit = frame numbers at most
//! [`REAL_FRAMES_APART`] apart).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector, LoopDetectorParams};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::synth::{TimeOfDay, World, WorldParams};
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Extractor, Features, ThermalFrame};

/// A loop is correct when the two keyframes are at most this far apart (m).
const RADIUS_M: f64 = 8.0;
/// Keyframes at most this many positions apart in the stream are temporally adjacent.
const NOT_ADJACENT: usize = 20;
/// Real frames: a loop is correct when the frame numbers differ by at most this.
const REAL_FRAMES_APART: f64 = 3.0;

/// One keyframe of a stream with its ground-truth position.
struct Keyframe {
    input: KeyframeInput,
    /// Position (m, or the frame number on real data).
    position: [f64; 2],
}

/// What one strategy found on one stream.
pub struct Score {
    /// The strategy.
    pub strategy: &'static str,
    /// Loops reported.
    pub reported: usize,
    /// Reported loops that are correct.
    pub correct: usize,
    /// Revisiting keyframes.
    pub revisits: usize,
    /// Revisiting keyframes with a correct loop.
    pub found: usize,
    /// The false loops: (query id, match id, distance).
    pub false_loops: Vec<(u64, u64, f64)>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut length_m = 400.0;
    let (mut synth, mut real) = (true, true);
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--length-m" => {
                i += 1;
                length_m = args.get(i).ok_or("--length-m needs a value")?.parse()?;
            }
            "--no-synth" => synth = false,
            "--no-real" => real = false,
            other => return Err(format!("unknown argument {other}").into()),
        }
        i += 1;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let vocabulary = Arc::new(Vocabulary::load_any(root.join("vocab/thermal-k10L5.tvv"))?);
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults())?;
    if synth {
        synthetic_route(&vocabulary, &orb, length_m)?;
    }
    if real {
        match data_dir(root) {
            Some(dir) => real_frames(&vocabulary, &orb, &dir)?,
            None => println!(
                "\nreal drive frames: not found (set THERMAL_VPR_DATA to the folder holding \
                 thermal/fieldscale-drive); skipped"
            ),
        }
    }
    Ok(())
}

fn features(orb: &OrbExtractor, frame: &ThermalFrame) -> thermal_vpr::Result<Features> {
    orb.extract(&Rescale::MinMax.apply(frame)?)
}

/// Both strategies on the synthetic route with revisits (module docs), `length_m` metres of
/// route; also used by `tests/loop_closure_synth_route.rs`.
pub fn synthetic_route(
    vocabulary: &Arc<Vocabulary>,
    orb: &OrbExtractor,
    length_m: f64,
) -> Result<Vec<Score>, Box<dyn std::error::Error>> {
    let start = Instant::now();
    let mut params = WorldParams {
        length_m,
        frame_rate_hz: 1.0,
        speed_m_s: 3.0,
        ..WorldParams::with_seed(3)
    };
    // A SLAM front end masks its own vehicle: without the hood in view (`tvpr synth
    // --no-hood`), no feature stays at the same pixel in every frame.
    params.camera.hood = false;
    let world = World::generate(&params)?;
    let time = TimeOfDay::Afternoon;
    let thermal = world.thermal(&[time])?;
    println!(
        "synthetic route: {:.0} m of route, generated in {:.1} s",
        world.route_length(),
        start.elapsed().as_secs_f64()
    );
    let mut stream: Vec<Keyframe> = Vec::new();
    let mut clock = 0.0;
    for index in 0..2 {
        let traversal = world.traversal(time, index);
        let scene = world.scene(&thermal, time, &traversal)?;
        let sensor = world.sensor(&scene, &traversal);
        let t0 = traversal.frames.first().map_or(0.0, |f| f.t);
        let rendered: Vec<Features> = (0..traversal.frames.len())
            .into_par_iter()
            .map(|i| {
                let frame = world.render_frame(&thermal, &scene, &sensor, &traversal, i)?;
                features(orb, &frame)
            })
            .collect::<thermal_vpr::Result<_>>()?;
        let mut last = clock;
        for (pose, f) in traversal.frames.iter().zip(rendered) {
            last = clock + (pose.t - t0);
            stream.push(Keyframe {
                input: KeyframeInput::new(stream.len() as u64, last, f),
                position: [pose.position[0], pose.position[1]],
            });
        }
        clock = last + 60.0;
        println!(
            "  traversal {index}: {} keyframes (rendered and described in {:.1} s so far)",
            traversal.frames.len(),
            start.elapsed().as_secs_f64()
        );
    }
    evaluate(vocabulary, &stream, RADIUS_M, "m")
}

fn data_dir(root: &Path) -> Option<PathBuf> {
    let dir = std::env::var_os("THERMAL_VPR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared/data"));
    dir.join("thermal/fieldscale-drive/0099.png")
        .is_file()
        .then(|| dir.join("thermal/fieldscale-drive"))
}

fn real_frames(
    vocabulary: &Arc<Vocabulary>,
    orb: &OrbExtractor,
    dir: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let frames: Vec<Features> = (0..100)
        .into_par_iter()
        .map(|i| features(orb, &ThermalFrame::load(dir.join(format!("{i:04}.png")))?))
        .collect::<thermal_vpr::Result<_>>()?;
    let stream = |order: &mut dyn Iterator<Item = usize>| -> Vec<Keyframe> {
        order
            .enumerate()
            .map(|(k, i)| Keyframe {
                input: KeyframeInput::new(k as u64, k as f64, frames[i].clone()),
                position: [i as f64, 0.0],
            })
            .collect()
    };
    println!(
        "\nreal drive frames ({}): one pass, 0 … 99, no revisit",
        dir.display()
    );
    evaluate(
        vocabulary,
        &stream(&mut (0..100)),
        REAL_FRAMES_APART,
        "frames",
    )?;
    println!("\nreal drive frames: even frames 0, 2, …, 98, then odd frames 1, 3, …, 99");
    evaluate(
        vocabulary,
        &stream(&mut (0..100).step_by(2).chain((1..100).step_by(2))),
        REAL_FRAMES_APART,
        "frames",
    )?;
    Ok(())
}

/// Runs both strategies over `stream`, prints their precision and recall and returns them.
fn evaluate(
    vocabulary: &Arc<Vocabulary>,
    stream: &[Keyframe],
    radius: f64,
    unit: &str,
) -> Result<Vec<Score>, Box<dyn std::error::Error>> {
    let near = |q: usize, m: usize| {
        let (a, b) = (stream[q].position, stream[m].position);
        q > m + NOT_ADJACENT && (a[0] - b[0]).hypot(a[1] - b[1]) <= radius
    };
    let revisiting: Vec<bool> = (0..stream.len())
        .map(|q| (0..q).any(|m| near(q, m)))
        .collect();
    let mut scores = Vec::new();
    for (name, params) in [
        ("islands (DLoopDetector)", LoopDetectorParams::default()),
        (
            "covisibility (ORB-SLAM)",
            LoopDetectorParams::covisibility(),
        ),
    ] {
        let mut detector = LoopDetector::new(vocabulary.clone(), params)?;
        let mut s = Score {
            strategy: name,
            reported: 0,
            correct: 0,
            revisits: revisiting.iter().filter(|&&r| r).count(),
            found: 0,
            false_loops: Vec::new(),
        };
        let start = Instant::now();
        for (q, k) in stream.iter().enumerate() {
            if let Some(c) = detector.insert_and_detect(k.input.clone())? {
                let m = c.match_id as usize;
                s.reported += 1;
                if near(q, m) {
                    s.correct += 1;
                    s.found += 1;
                } else {
                    let (a, b) = (k.position, stream[m].position);
                    s.false_loops
                        .push((c.query_id, c.match_id, (a[0] - b[0]).hypot(a[1] - b[1])));
                }
            }
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / stream.len().max(1) as f64;
        let ratio = |a: usize, b: usize| {
            if b == 0 {
                "n/a".to_string()
            } else {
                format!("{:.1} %", 100.0 * a as f64 / b as f64)
            }
        };
        println!(
            "  {name:<24} {} keyframes, {} revisiting; {} loops reported, {} correct: \
             precision {}, recall {} ({} of {}); {ms:.2} ms per keyframe",
            stream.len(),
            s.revisits,
            s.reported,
            s.correct,
            ratio(s.correct, s.reported),
            ratio(s.found, s.revisits),
            s.found,
            s.revisits,
        );
        for (q, m, d) in s.false_loops.iter().take(5) {
            println!("    false loop {q} -> {m}: {d:.1} {unit} apart");
        }
        scores.push(s);
    }
    Ok(scores)
}
