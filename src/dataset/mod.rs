//! Datasets: sequences of thermal frames with poses, the paper's distance sampling, and
//! place-recognition ground truth.
//!
//! - [`Dataset::open`] lists the sequences under a root folder; [`Dataset::sequence`] loads one
//!   by name (`valley_evening` and `sthereo_07_valley_evening` both work, see [`catalog`]).
//! - Two layouts are read: **STheReO** ([`sthereo`]: `image/stereo_thermal_14_left/<ns>.png`,
//!   `pose/global_pose.csv`, `calibration/thermal_14bit_left.yaml`), which the synthetic world
//!   writes too, and a **generic format** ([`folder`]: `frames/` + `poses.csv` with header
//!   `timestamp,x,y[,z,yaw]` or `file,x,y,…`).
//! - A [`Sequence`] holds [`FrameRef`]s — timestamp (ns), image path, [`Pose`] — and decodes
//!   nothing until [`FrameRef::load`]. Poses are interpolated at each frame's time
//!   ([`PoseTrack::interpolate`]); frames outside the pose time range are dropped and counted in
//!   the [`LoadReport`], never extrapolated.
//! - [`sample_by_distance`] keeps one frame per N metres of travel (the paper: 2 m).
//! - [`GroundTruth`] gives, for each query, the database frames within R metres (default 25,
//!   10 and 5 m) and the nearest one, with a kiddo k-d tree.
//! - [`SensorStats`] measures a camera's noise on any ordered run of raw frames (temporal σ,
//!   static pattern σ, column σ, frame range; [`sensor_stats`]).
//! - [`sthereo_writer`] writes a sequence in the STheReO layout (the synthetic world and the
//!   fixture use it); `fixture` (Cargo feature `test-support`) writes tiny sequences for tests.
//!
//! Units: positions in metres, angles in radians in memory (degrees in pose files), times in
//! integer nanoseconds. Place distances are x–y (altitude ignored).
//!
//! ```no_run
//! use thermal_vpr::dataset::{Dataset, GroundTruth, SamplingRule, DEFAULT_RADII};
//! # fn main() -> thermal_vpr::Result<()> {
//! let data = Dataset::open("/data/sthereo")?;
//! let query = data.sequence("valley_evening")?.sample_by_distance(2.0, SamplingRule::NearestKept)?;
//! let morning = data.sequence("valley_morning")?.sample_by_distance(2.0, SamplingRule::NearestKept)?;
//! let afternoon = data.sequence("valley_afternoon")?.sample_by_distance(2.0, SamplingRule::NearestKept)?;
//! let gt = GroundTruth::from_sequences(&[&morning, &afternoon], &query, &DEFAULT_RADII)?;
//! println!("{} queries, {} of them have a database frame within 25 m",
//!          gt.num_queries(), gt.queries_with_positives(25.0).unwrap());
//! let first = query.frames[0].load()?; // decoded only now
//! # let _ = first; Ok(()) }
//! ```

pub mod catalog;
#[cfg(feature = "test-support")]
pub mod fixture;
pub mod folder;
pub mod ground_truth;
pub mod intrinsics;
pub mod pose;
pub mod pose_file;
pub mod sampling;
pub mod sensor_stats;
pub mod sequence;
pub mod sthereo;
pub mod sthereo_writer;
mod table;

pub use catalog::{canonical_sequence_name, detect_layout, Dataset, SequenceEntry};
pub use ground_truth::{GroundTruth, Nearest, DEFAULT_RADII};
pub use intrinsics::CameraIntrinsics;
pub use pose::{Pose, PoseTrack, TimedPose};
pub use pose_file::{read_pose_file, PoseFile};
pub use sampling::{sample_by_distance, SamplingRule};
pub use sensor_stats::SensorStats;
pub use sequence::{FrameRef, Layout, LoadOptions, LoadReport, Sequence, ThermalCamera};
