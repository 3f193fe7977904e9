//! thermal-vpr's [`LoopDetector`] as the loop-closure back end of a kornia-slam 0.1 system:
//! the keyframes live in kornia-slam's [`Map`] (features from kornia-imgproc's ORB, as
//! kornia-slam's front end extracts them); an adapter converts each new keyframe into a
//! [`KeyframeInput`] (keypoints, angles, octaves, descriptors, and the map's covisibility
//! graph when it has one) and reports the verified loops in kornia-slam's keyframe indices.
//!
//! ```sh
//! cargo run --release --features kornia-slam-bench --example kornia_slam_backend
//! ```
//!
//! Input: the 100 real drive frames (`$THERMAL_VPR_DATA/thermal/fieldscale-drive`, else
//! `../shared/data`) as the even frames 0, 2, …, 98 then the odd frames 1, 3, …, 99 (a
//! revisit: `examples/slam_loop_closure.rs`), 1 s apart; without them a 150 m synthetic route
//! (seed 3) driven twice. Frames are min-max scaled to 8 bits, then described by
//! `kornia_imgproc::features::OrbDetector` (1000 keypoints). The vocabulary is the shipped
//! `vocab/thermal-k10L5.tvv`.
//!
//! No tracking runs here, so the keyframes carry identity poses and the map has no landmarks:
//! the adapter then passes no covisibility (`covisible: None`) and the detector derives it
//! from feature tracks. In a running kornia-slam system `Map::covisible_keyframes` is passed
//! on instead (see [`ThermalVprLoopBackend::on_keyframe`]).
//!
//! What kornia-slam 0.1's public API lacks for this (each worked around here):
//! - `Frame` has no timestamp; the caller passes it beside the keyframe index.
//! - `OrbFeatures` has no keypoint size or response; the size is ORB's 31-pixel patch scaled by
//!   the octave (1.2ⁿ) and the response 0 (thermal-vpr uses neither to verify a loop).
//! - The loop closer (`LoopCloser`) and its hook are `pub(crate)`, and `SlamSystem` has no
//!   place to plug another place-recognition back end: the adapter must be called by the
//!   application after each keyframe insertion, and an accepted loop can only reach
//!   kornia-slam's pose-graph optimisation (`optimize_pose_graph`, which takes
//!   `VerifiedLoopEdge`s with a metric `candidate_to_query` pose) after the caller computes
//!   that pose itself (e.g. PnP of the inlier matches against the old keyframe's landmarks).
//! - kornia-slam re-exports `OrbFeatures` but not `kornia-3d` or `kornia-image`, whose types
//!   (`Pose3d`, `PinholeCamera`, `ImageSize`) are in its public structs, nor the ORB detector:
//!   a user depends on them at the same versions (0.2.0).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use kornia_3d::camera::PinholeCamera;
use kornia_3d::pose::Pose3d;
use kornia_image::{Image, ImageSize};
use kornia_imgproc::features::OrbDetector;
use kornia_slam::mapping::{Keyframe, Map};
use kornia_slam::Frame;
use thermal_vpr::loop_closure::{
    GeometricModel, KeyframeInput, LoopCandidate, LoopDetector, LoopDetectorParams,
};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::synth::{TimeOfDay, World, WorldParams};
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Descriptor, KeyPoint, ThermalFrame};

/// kornia-slam keeps covisibility edges of at least this many shared landmarks
/// (`MIN_COVIS_WEIGHT` of its loop closer).
const MIN_COVIS_WEIGHT: usize = 15;

/// thermal-vpr's loop detector behind a kornia-slam map.
pub struct ThermalVprLoopBackend {
    detector: LoopDetector,
}

impl ThermalVprLoopBackend {
    /// A back end on `vocabulary` with the given strategy.
    pub fn new(
        vocabulary: Arc<Vocabulary>,
        params: LoopDetectorParams,
    ) -> thermal_vpr::Result<Self> {
        Ok(Self {
            detector: LoopDetector::new(vocabulary, params)?,
        })
    }

    /// Call after kornia-slam inserted keyframe `kf_idx` into `map` (indices must increase,
    /// as kornia-slam's do). `timestamp` in seconds: kornia-slam's `Frame` has none.
    /// `camera` undistorts the keypoints when the frame has no cached undistorted ones.
    /// Returns the verified loop, with `query_id` and `match_id` kornia-slam keyframe indices
    /// and the matches' feature indices those of the keyframes' `OrbFeatures`.
    pub fn on_keyframe(
        &mut self,
        map: &Map,
        kf_idx: usize,
        timestamp: f64,
        camera: Option<&PinholeCamera>,
    ) -> thermal_vpr::Result<Option<LoopCandidate>> {
        let keyframe = map
            .get_keyframe(kf_idx)
            .ok_or_else(|| thermal_vpr::Error::param("kf_idx", "not in the map"))?;
        let mut input = keyframe_input(&keyframe.frame, timestamp, camera);
        // The map's covisibility graph, best first, restricted to keyframes the detector has.
        let covisible: Vec<u64> = map
            .covisible_keyframes(kf_idx)
            .into_iter()
            .filter(|&(idx, weight)| {
                weight >= MIN_COVIS_WEIGHT && self.detector.contains(idx as u64)
            })
            .map(|(idx, _)| idx as u64)
            .collect();
        if !covisible.is_empty() {
            input = input.with_covisible(covisible);
        }
        self.detector.insert_and_detect(input)
    }

    /// The detector (to save its state, remove culled keyframes, …).
    pub fn detector_mut(&mut self) -> &mut LoopDetector {
        &mut self.detector
    }
}

/// A kornia-slam frame as a thermal-vpr keyframe: keypoints undistorted (the frame's cache,
/// else `camera`, else as detected), angles from radians to degrees in [0, 360), octaves
/// kept, size from the octave, descriptors as they are (both are OpenCV's 32-byte layout).
pub fn keyframe_input(
    frame: &Frame,
    timestamp: f64,
    camera: Option<&PinholeCamera>,
) -> KeyframeInput {
    let f = &frame.features;
    let keypoints = (0..f.keypoints_xy.len())
        .map(|i| {
            let [x, y] = match (frame.keypoints_undist.get(i), camera) {
                (Some(&xy), _) => xy,
                (None, Some(camera)) => frame.undistorted_xy(i, camera).unwrap(),
                (None, None) => f.keypoints_xy[i],
            };
            let octave = f.octaves[i];
            KeyPoint {
                x,
                y,
                size: 31.0 * 1.2f32.powi(octave as i32),
                angle: f.orientations[i].to_degrees().rem_euclid(360.0),
                response: 0.0,
                octave,
            }
        })
        .collect();
    KeyframeInput {
        id: frame.idx as u64,
        timestamp,
        keypoints,
        descriptors: f.descriptors.iter().map(|&d| Descriptor(d)).collect(),
        covisible: None,
    }
}

/// A frame described by kornia-imgproc's ORB as a kornia-slam `Frame` (identity pose: no
/// tracking runs in this example).
fn kornia_frame(
    idx: usize,
    frame: &ThermalFrame,
    orb: &OrbDetector,
) -> Result<Frame, Box<dyn std::error::Error>> {
    let gray = Rescale::MinMax.apply(frame)?;
    let size = ImageSize {
        width: gray.width() as usize,
        height: gray.height() as usize,
    };
    let image = Image::<u8, 1>::new(size, gray.as_raw().clone())?;
    let features = orb.detect_and_extract_u8(&image)?;
    let n = features.descriptors.len();
    Ok(Frame {
        idx,
        features,
        pose_world_to_cam: Pose3d::IDENTITY,
        image_size: size,
        keypoint_colors: vec![[0; 3]; n],
        u_right: Vec::new(),
        depth: Vec::new(),
        keypoints_undist: Vec::new(),
    })
}

/// The frames in stream order, with a ground-truth position (m, or the drive's frame number)
/// and the distance within which a loop is correct.
type Stream = (Vec<ThermalFrame>, Vec<[f64; 2]>, f64);

fn drive_frames(dir: &Path) -> Result<Stream, Box<dyn std::error::Error>> {
    let order: Vec<usize> = (0..100).step_by(2).chain((1..100).step_by(2)).collect();
    let frames = order
        .iter()
        .map(|i| ThermalFrame::load(dir.join(format!("{i:04}.png"))))
        .collect::<thermal_vpr::Result<_>>()?;
    Ok((
        frames,
        order.iter().map(|&i| [i as f64, 0.0]).collect(),
        3.0,
    ))
}

fn synthetic_route() -> Result<Stream, Box<dyn std::error::Error>> {
    let mut params = WorldParams {
        length_m: 150.0,
        frame_rate_hz: 1.0,
        speed_m_s: 3.0,
        ..WorldParams::with_seed(3)
    };
    params.camera.hood = false;
    let world = World::generate(&params)?;
    let time = TimeOfDay::Afternoon;
    let thermal = world.thermal(&[time])?;
    let (mut frames, mut positions) = (Vec::new(), Vec::new());
    for index in 0..2 {
        let traversal = world.traversal(time, index);
        let scene = world.scene(&thermal, time, &traversal)?;
        let sensor = world.sensor(&scene, &traversal);
        for (i, pose) in traversal.frames.iter().enumerate() {
            frames.push(world.render_frame(&thermal, &scene, &sensor, &traversal, i)?);
            positions.push([pose.position[0], pose.position[1]]);
        }
    }
    Ok((frames, positions, 8.0))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = std::env::var_os("THERMAL_VPR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared/data"))
        .join("thermal/fieldscale-drive");
    let (frames, positions, radius) = if data.join("0099.png").is_file() {
        println!(
            "input: real drive frames {} (even, then odd)",
            data.display()
        );
        drive_frames(&data)?
    } else {
        println!("input: no drive frames (set THERMAL_VPR_DATA); a 150 m synthetic route");
        synthetic_route()?
    };
    let vocabulary = Arc::new(Vocabulary::load_any(root.join("vocab/thermal-k10L5.tvv"))?);
    let orb = OrbDetector {
        n_keypoints: 1000,
        ..OrbDetector::default()
    };

    // kornia-slam's side: keyframes in its map. thermal-vpr's: one back end per strategy.
    let mut map = Map::new();
    let mut backends = [
        (
            "islands",
            ThermalVprLoopBackend::new(vocabulary.clone(), LoopDetectorParams::default())?,
        ),
        (
            "covisibility",
            ThermalVprLoopBackend::new(vocabulary, LoopDetectorParams::covisibility())?,
        ),
    ];
    let mut loops: Vec<Vec<LoopCandidate>> = vec![Vec::new(); backends.len()];
    for (k, frame) in frames.iter().enumerate() {
        let kf_idx = map.insert_keyframe(Keyframe::from_frame(kornia_frame(k, frame, &orb)?))?;
        for ((_, backend), found) in backends.iter_mut().zip(&mut loops) {
            if let Some(lc) = backend.on_keyframe(&map, kf_idx, k as f64, None)? {
                found.push(lc);
            }
        }
    }
    let mean = map
        .keyframes()
        .iter()
        .map(|kf| kf.frame.features.descriptors.len())
        .sum::<usize>() as f64
        / map.keyframes().len() as f64;
    println!(
        "{} kornia-slam keyframes, {mean:.0} kornia-imgproc ORB features each",
        map.keyframes().len()
    );
    // examples/slam_loop_closure.rs's ground truth.
    let near = |q: usize, m: usize| {
        let (a, b) = (positions[q], positions[m]);
        q > m + 20 && (a[0] - b[0]).hypot(a[1] - b[1]) <= radius
    };
    let revisits = (0..frames.len())
        .filter(|&q| (0..q).any(|m| near(q, m)))
        .count();
    for ((name, backend), found) in backends.iter_mut().zip(&loops) {
        let correct = found
            .iter()
            .filter(|lc| near(lc.query_id as usize, lc.match_id as usize))
            .count();
        println!(
            "{name}: {} loops, {correct} correct, {revisits} revisiting keyframes ({} in the detector)",
            found.len(),
            backend.detector_mut().len()
        );
        for lc in found.iter().take(5) {
            println!(
                "  keyframe {} -> {}: score {:.3}, {} inliers of {} matches, {}",
                lc.query_id,
                lc.match_id,
                lc.score,
                lc.inlier_count,
                lc.matches.len(),
                match lc.model {
                    GeometricModel::Fundamental(_) => "fundamental matrix",
                    GeometricModel::Homography(_) => "homography",
                }
            );
        }
    }
    Ok(())
}
