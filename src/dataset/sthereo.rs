//! The STheReO layout ("STheReO: Stereo Thermal Dataset for Research in Odometry and Mapping",
//! ICRA 2022, from the SNU RPM lab), as read by the dataset's official ROS file player.
//!
//! ```text
//! <seq>/
//!   image/stereo_thermal_14_left/<ns>.png   16-bit PNG, 14-bit counts, file name = time in ns
//!   image/stereo_thermal_14_right/<ns>.png
//!   pose/global_pose.csv                    t_sec,E_utm,N_utm,alt,roll_deg,pitch_deg,yaw_deg
//!   pose/local_pose.csv                     same columns, local frame (used if global is absent)
//!   calibration/thermal_14bit_left.yaml     ROS camera_info (optional here)
//!   sensor_data/data_stamp.csv              "<ns>,<sensor>" (optional here, cross-checked)
//! ```
//!
//! What the loader does, in order:
//!
//! 1. Lists the image folder (`image/stereo_thermal_14_left`, or `_right` with
//!    [`ThermalCamera::Right`]). Files ending in `.png`, `.tif` or `.tiff` (any case) whose
//!    stem is an unsigned integer become frames with that timestamp in ns; other image files are
//!    skipped with a warning; other files are ignored. Frames are sorted by time. A missing or
//!    empty folder is an [`Error::Dataset`] naming it. No image is decoded.
//! 2. Reads `pose/global_pose.csv`, falling back to `pose/local_pose.csv` (with a warning);
//!    neither present is an [`Error::Dataset`] naming both. Parsing: see
//!    [`crate::dataset::pose_file`] (header or not, comma or whitespace, exact ns times;
//!    malformed lines are [`Error::Format`] errors naming the file and line).
//! 3. Gives each frame the pose interpolated at its time ([`PoseTrack::interpolate`]:
//!    linear position, wrapped angles). Frames outside the pose time range are dropped
//!    (or clamped within [`LoadOptions::time_tolerance_ns`]) and counted in the
//!    [`LoadReport`]; a sequence left with no frame is an error.
//! 4. Reads `calibration/thermal_14bit_left.yaml` (or `_right`) if present — malformed is an
//!    error naming the file and line; absent is a warning.
//! 5. If `sensor_data/data_stamp.csv` exists, compares its `stereo_thermal_14_left` (or
//!    `_right`) stamps with the image files and warns about any mismatch; a malformed stamp
//!    file only produces a warning naming its line, since the loader does not need it.
//!
//! [`PoseTrack::interpolate`]: crate::dataset::PoseTrack::interpolate

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::intrinsics::CameraIntrinsics;
use super::pose_file::read_pose_file;
use super::sequence::{attach_poses, Layout, LoadOptions, LoadReport, Sequence, ThermalCamera};
use super::table::{read_text, rows};
use crate::error::{Error, Result};

/// The image folder of a camera, relative to the sequence root.
pub fn image_dir(camera: ThermalCamera) -> &'static str {
    match camera {
        ThermalCamera::Left => "image/stereo_thermal_14_left",
        ThermalCamera::Right => "image/stereo_thermal_14_right",
    }
}

/// The calibration file of a camera, relative to the sequence root.
pub fn calibration_file(camera: ThermalCamera) -> &'static str {
    match camera {
        ThermalCamera::Left => "calibration/thermal_14bit_left.yaml",
        ThermalCamera::Right => "calibration/thermal_14bit_right.yaml",
    }
}

/// The sensor name of a camera in `sensor_data/data_stamp.csv`.
pub fn stamp_name(camera: ThermalCamera) -> &'static str {
    match camera {
        ThermalCamera::Left => "stereo_thermal_14_left",
        ThermalCamera::Right => "stereo_thermal_14_right",
    }
}

/// The pose file, relative to the sequence root (the global one is preferred).
pub const GLOBAL_POSE_FILE: &str = "pose/global_pose.csv";
/// The fallback pose file, relative to the sequence root.
pub const LOCAL_POSE_FILE: &str = "pose/local_pose.csv";
/// The optional sensor time-stamp list, relative to the sequence root.
pub const DATA_STAMP_FILE: &str = "sensor_data/data_stamp.csv";

/// Loads a STheReO-layout sequence folder (see the [module docs](self)).
pub fn load_sequence(dir: &Path, options: &LoadOptions) -> Result<Sequence> {
    let mut report = LoadReport::default();
    let image_dir = dir.join(image_dir(options.camera));
    let images = list_timestamped_images(&image_dir, &mut report.warnings)?;
    report.images_found = images.len();
    if images.is_empty() {
        return Err(Error::Dataset {
            path: image_dir,
            reason: "no <nanoseconds>.png image in the folder".into(),
        });
    }
    let stamps_check: Vec<u64> = images.iter().map(|(t, _)| *t).collect();

    let global = dir.join(GLOBAL_POSE_FILE);
    let local = dir.join(LOCAL_POSE_FILE);
    let pose_path = if global.is_file() {
        global
    } else if local.is_file() {
        report.warnings.push(format!(
            "{} is absent; using {}",
            global.display(),
            local.display()
        ));
        local
    } else {
        return Err(Error::Dataset {
            path: global,
            reason: format!(
                "pose file missing (neither it nor {} exists)",
                local.display()
            ),
        });
    };
    let poses = read_pose_file(&pose_path)?;
    report.pose_file = pose_path.clone();
    report.pose_rows = poses.track.len();
    report.pose_header = poses.had_header;
    report.duplicate_pose_rows = poses.duplicate_rows;

    let frames = attach_poses(images, &poses.track, options, &mut report);
    if frames.is_empty() {
        let (a, b) = poses
            .track
            .time_range()
            .expect("a parsed track is not empty");
        return Err(Error::Dataset {
            path: pose_path,
            reason: format!(
                "no image time falls inside the pose time range {a}..{b} ns \
                 ({} images from {} to {} ns)",
                stamps_check.len(),
                stamps_check[0],
                stamps_check[stamps_check.len() - 1]
            ),
        });
    }

    let calib = dir.join(calibration_file(options.camera));
    let intrinsics = if calib.is_file() {
        Some(CameraIntrinsics::load(&calib)?)
    } else {
        report.warnings.push(format!(
            "{} is absent: no camera intrinsics",
            calib.display()
        ));
        None
    };

    let stamp_file = dir.join(DATA_STAMP_FILE);
    if stamp_file.is_file() {
        check_data_stamps(
            &stamp_file,
            stamp_name(options.camera),
            &stamps_check,
            &mut report.warnings,
        );
    }

    Ok(Sequence {
        name: folder_name(dir),
        root: dir.to_path_buf(),
        layout: Layout::Sthereo,
        frames,
        intrinsics,
        report,
    })
}

/// The last component of `dir` as text ("." and ".." resolved through the file system).
pub(crate) fn folder_name(dir: &Path) -> String {
    let named = dir.file_name().map(|n| n.to_string_lossy().into_owned());
    named
        .or_else(|| {
            std::fs::canonicalize(dir)
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        })
        .unwrap_or_else(|| dir.display().to_string())
}

/// Lists a folder's images named `<integer>.<ext>`, sorted by that integer. Other image files
/// are reported in `warnings`; a timestamp repeated under two extensions keeps the first (in
/// name order) with a warning.
pub(crate) fn list_timestamped_images(
    dir: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<(u64, PathBuf)>> {
    let paths = list_image_files(dir)?;
    let mut out: Vec<(u64, PathBuf)> = Vec::with_capacity(paths.len());
    let mut skipped = Vec::new();
    for path in paths {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        match stem.parse::<u64>() {
            Ok(t) if stem.bytes().all(|b| b.is_ascii_digit()) => out.push((t, path)),
            _ => skipped.push(path),
        }
    }
    if !skipped.is_empty() {
        warnings.push(format!(
            "{}: skipped {} image file(s) whose name is not an integer timestamp (first: {})",
            dir.display(),
            skipped.len(),
            skipped[0].display()
        ));
    }
    out.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let before = out.len();
    out.dedup_by_key(|(t, _)| *t);
    if out.len() != before {
        warnings.push(format!(
            "{}: {} image file(s) repeat another file's timestamp and were skipped",
            dir.display(),
            before - out.len()
        ));
    }
    Ok(out)
}

/// The image files (by extension) directly inside `dir`, in name order.
pub(crate) fn list_image_files(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        return Err(Error::Dataset {
            path: dir.to_path_buf(),
            reason: "image folder missing".into(),
        });
    }
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        if path.is_file() && crate::frame::is_image_file(&path) {
            paths.push(path);
        }
    }
    paths.sort();
    Ok(paths)
}

/// Compares the camera's stamps in `data_stamp.csv` with the image times; findings go to
/// `warnings` (this file is informative only).
fn check_data_stamps(path: &Path, sensor: &str, image_times: &[u64], warnings: &mut Vec<String>) {
    let text = match read_text(path) {
        Ok(t) => t,
        Err(e) => {
            warnings.push(format!("ignored: {e}"));
            return;
        }
    };
    let mut stamps = BTreeSet::new();
    for row in rows(&text) {
        if row.fields.len() < 2 {
            if row.line == 1 {
                continue;
            }
            warnings.push(format!(
                "ignored {} (line {}): expected \"<ns>,<sensor>\"",
                path.display(),
                row.line
            ));
            return;
        }
        if row.fields[1] != sensor {
            continue;
        }
        match row.fields[0].parse::<u64>() {
            Ok(t) => {
                stamps.insert(t);
            }
            Err(_) => {
                warnings.push(format!(
                    "ignored {} (line {}): {:?} is not an integer ns time",
                    path.display(),
                    row.line,
                    row.fields[0]
                ));
                return;
            }
        }
    }
    if stamps.is_empty() {
        warnings.push(format!("{} lists no {sensor} stamps", path.display()));
        return;
    }
    let images: BTreeSet<u64> = image_times.iter().copied().collect();
    let no_image = stamps.difference(&images).count();
    let no_stamp = images.difference(&stamps).count();
    if no_image > 0 || no_stamp > 0 {
        warnings.push(format!(
            "{}: {no_image} {sensor} stamp(s) have no image, {no_stamp} image(s) have no stamp",
            path.display()
        ));
    }
}
