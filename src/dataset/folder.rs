//! The generic format: a folder of frames plus a CSV of poses.
//!
//! ```text
//! <seq>/
//!   frames/          the images: PNG or TIFF (.png, .tif, .tiff, any case), 8- or 16-bit grey
//!   poses.csv        a header line, then one row per pose
//!   camera.yaml      optional: camera intrinsics, ROS camera_info YAML (see `intrinsics`)
//! ```
//!
//! # `poses.csv`
//!
//! The **first line is a header** naming the columns, in any order, separated by commas or
//! whitespace (like every row). Column names (case-insensitive):
//!
//! | column | unit | required |
//! |---|---|---|
//! | `file` | image path relative to `frames/` | one of `file`, `timestamp` |
//! | `timestamp` | integer nanoseconds | one of `file`, `timestamp` |
//! | `x`, `y` | metres | yes |
//! | `z` | metres | no (default 0) |
//! | `yaw` (or `yaw_deg`) | degrees | no (default 0) |
//! | `yaw_rad` | radians | no (not together with `yaw`) |
//!
//! Any other column name is an error (so a typo is not silently ignored). Distances between
//! places are measured in x–y.
//!
//! Two ways to tie images to poses, chosen by whether the header has `file`:
//!
//! - **With `file`:** every row is one frame, with exactly that pose; the frames keep the CSV's
//!   row order, which must be the order of travel. A listed file that does not exist is an error
//!   naming the CSV line. With a `timestamp` column too, times must strictly increase; without
//!   one, each frame's `timestamp_ns` is its 0-based row index. Images in `frames/` that no row
//!   lists are ignored (counted in a warning).
//!
//!   ```text
//!   file,x,y,yaw
//!   a/0001.png,0.0,0.0,90
//!   a/0002.png,0.0,1.5,90
//!   ```
//!
//! - **Without `file`:** the images are named `<nanoseconds>.<ext>` and the rows form a pose
//!   track with strictly increasing `timestamp`s. Each image gets the pose interpolated at its
//!   time, exactly as for STheReO (linear position, wrapped angles, frames outside the time
//!   range dropped and counted); the rows need not coincide with the images.
//!
//!   ```text
//!   timestamp,x,y,z,yaw
//!   1566535440000000000,352821.0,4025524.0,30.0,359.0
//!   1566535440200000000,352822.0,4025524.0,30.0,1.0
//!   ```
//!
//! Malformed rows (wrong field count, a field that is not a number, non-finite values, times
//! out of order) are [`Error::Format`] errors naming `poses.csv` and the line.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use super::intrinsics::CameraIntrinsics;
use super::pose::{Pose, PoseTrack, TimedPose};
use super::sequence::{attach_poses, FrameRef, Layout, LoadOptions, LoadReport, Sequence};
use super::sthereo::{folder_name, list_image_files, list_timestamped_images};
use super::table::{read_text, rows};
use crate::error::{Error, Result};

/// The frames folder, relative to the sequence root.
pub const FRAMES_DIR: &str = "frames";
/// The pose table, relative to the sequence root.
pub const POSES_FILE: &str = "poses.csv";
/// The optional intrinsics file, relative to the sequence root.
pub const CAMERA_FILE: &str = "camera.yaml";

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Column {
    File,
    Timestamp,
    X,
    Y,
    Z,
    YawDeg,
    YawRad,
}

impl Column {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "file" => Column::File,
            "timestamp" => Column::Timestamp,
            "x" => Column::X,
            "y" => Column::Y,
            "z" => Column::Z,
            "yaw" | "yaw_deg" => Column::YawDeg,
            "yaw_rad" => Column::YawRad,
            _ => return None,
        })
    }
}

/// One parsed row of `poses.csv`.
struct PoseRow<'a> {
    line: usize,
    file: Option<&'a str>,
    timestamp: Option<u64>,
    pose: Pose,
}

/// Loads a generic-format sequence folder (see the [module docs](self)).
pub fn load_sequence(dir: &Path, options: &LoadOptions) -> Result<Sequence> {
    let frames_dir = dir.join(FRAMES_DIR);
    let csv = dir.join(POSES_FILE);
    if !frames_dir.is_dir() {
        return Err(Error::Dataset {
            path: frames_dir,
            reason: "frames folder missing".into(),
        });
    }
    if !csv.is_file() {
        return Err(Error::Dataset {
            path: csv,
            reason: "pose file missing".into(),
        });
    }
    let text = read_text(&csv)?;
    let source = csv.display().to_string();
    let (has_file, parsed) = parse_rows(&text, &source)?;
    let err =
        |line: usize, reason: String| Error::format_at(&source, format!("line {line}"), reason);

    let mut report = LoadReport {
        pose_file: csv.clone(),
        pose_rows: parsed.len(),
        pose_header: true,
        ..LoadReport::default()
    };
    let frames = if has_file {
        let mut frames = Vec::with_capacity(parsed.len());
        let mut listed = BTreeSet::new();
        let mut previous: Option<u64> = None;
        for (index, row) in parsed.iter().enumerate() {
            let rel = row.file.expect("file column present");
            let path = frames_dir.join(rel);
            if !path.is_file() {
                return Err(err(
                    row.line,
                    format!("image {} does not exist", path.display()),
                ));
            }
            let t = match row.timestamp {
                Some(t) => {
                    if previous.is_some_and(|p| t <= p) {
                        return Err(err(row.line, format!("timestamp {t} does not increase")));
                    }
                    previous = Some(t);
                    t
                }
                None => index as u64,
            };
            listed.insert(path.clone());
            frames.push(FrameRef {
                timestamp_ns: t,
                path,
                pose: row.pose,
            });
        }
        let unlisted = list_image_files(&frames_dir)?
            .into_iter()
            .filter(|p| !listed.contains(p))
            .count();
        if unlisted > 0 {
            report.warnings.push(format!(
                "{}: {unlisted} image file(s) are not listed in {POSES_FILE} and were ignored",
                frames_dir.display()
            ));
        }
        report.images_found = frames.len();
        report.frames_kept = frames.len();
        frames
    } else {
        let mut poses: Vec<TimedPose> = Vec::with_capacity(parsed.len());
        for row in &parsed {
            let t = row.timestamp.expect("timestamp column present");
            if let Some(last) = poses.last() {
                if t <= last.timestamp_ns {
                    return Err(err(row.line, format!("timestamp {t} does not increase")));
                }
            }
            poses.push(TimedPose {
                timestamp_ns: t,
                pose: row.pose,
            });
        }
        let track = PoseTrack::new(poses).expect("times checked strictly increasing");
        let images = list_timestamped_images(&frames_dir, &mut report.warnings)?;
        report.images_found = images.len();
        if images.is_empty() {
            return Err(Error::Dataset {
                path: frames_dir,
                reason:
                    "no <nanoseconds>.png image in the folder (or list files in a `file` column)"
                        .into(),
            });
        }
        attach_poses(images, &track, options, &mut report)
    };
    if frames.is_empty() {
        return Err(Error::Dataset {
            path: csv,
            reason: "no frame has a pose (all image times are outside the pose time range)".into(),
        });
    }

    let camera = dir.join(CAMERA_FILE);
    let intrinsics = if camera.is_file() {
        Some(CameraIntrinsics::load(&camera)?)
    } else {
        None
    };
    Ok(Sequence {
        name: folder_name(dir),
        root: dir.to_path_buf(),
        layout: Layout::Folder,
        frames,
        intrinsics,
        report,
    })
}

/// Parses the header and rows; returns whether a `file` column exists.
fn parse_rows<'a>(text: &'a str, source: &str) -> Result<(bool, Vec<PoseRow<'a>>)> {
    let err =
        |line: usize, reason: String| Error::format_at(source, format!("line {line}"), reason);
    let mut it = rows(text);
    let header = it
        .next()
        .ok_or_else(|| Error::format(source, "empty: expected a header such as timestamp,x,y"))?;
    let mut columns: Vec<Column> = Vec::with_capacity(header.fields.len());
    let mut seen: HashMap<Column, usize> = HashMap::new();
    for (k, name) in header.fields.iter().enumerate() {
        let c = Column::from_name(name).ok_or_else(|| {
            err(
                header.line,
                format!(
                    "unknown column {name:?} (a header line is required; columns: file, timestamp, x, y, z, yaw, yaw_deg, yaw_rad)"
                ),
            )
        })?;
        if seen.insert(c, k).is_some() {
            return Err(err(header.line, format!("column {name:?} appears twice")));
        }
        columns.push(c);
    }
    let has = |c: Column| seen.contains_key(&c);
    if !(has(Column::X) && has(Column::Y)) {
        return Err(err(header.line, "header must name columns x and y".into()));
    }
    if !(has(Column::File) || has(Column::Timestamp)) {
        return Err(err(
            header.line,
            "header must name a file or a timestamp column".into(),
        ));
    }
    if has(Column::YawDeg) && has(Column::YawRad) {
        return Err(err(
            header.line,
            "give yaw in degrees or in radians, not both".into(),
        ));
    }

    let mut out = Vec::new();
    for row in it {
        if row.fields.len() != columns.len() {
            return Err(err(
                row.line,
                format!(
                    "{} fields, the header has {}",
                    row.fields.len(),
                    columns.len()
                ),
            ));
        }
        let mut parsed = PoseRow {
            line: row.line,
            file: None,
            timestamp: None,
            pose: Pose::default(),
        };
        for (c, field) in columns.iter().zip(&row.fields) {
            let number = || -> Result<f64> {
                field
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        err(
                            row.line,
                            format!("{c:?} value {field:?} is not a finite number"),
                        )
                    })
            };
            match c {
                Column::File => {
                    if field.is_empty() {
                        return Err(err(row.line, "empty file name".into()));
                    }
                    parsed.file = Some(field);
                }
                Column::Timestamp => {
                    let t = field
                        .parse::<u64>()
                        .ok()
                        .filter(|_| field.bytes().all(|b| b.is_ascii_digit()))
                        .ok_or_else(|| {
                            err(
                                row.line,
                                format!(
                                    "timestamp {field:?} is not an integer number of nanoseconds"
                                ),
                            )
                        })?;
                    parsed.timestamp = Some(t);
                }
                Column::X => parsed.pose.x = number()?,
                Column::Y => parsed.pose.y = number()?,
                Column::Z => parsed.pose.z = number()?,
                Column::YawDeg => parsed.pose.yaw = super::pose::wrap_angle(number()?.to_radians()),
                Column::YawRad => parsed.pose.yaw = super::pose::wrap_angle(number()?),
            }
        }
        out.push(parsed);
    }
    if out.is_empty() {
        return Err(Error::format(source, "no pose rows after the header"));
    }
    Ok((has(Column::File), out))
}

/// Writes a generic-format `poses.csv` for frames that already sit in `frames/` (a `file`
/// column with paths relative to `frames/`, then `timestamp,x,y,z,yaw` with yaw in degrees),
/// atomically. Useful to convert another dataset into this format.
///
/// Fails with [`Error::InvalidParameter`], writing nothing, for what the reader would refuse
/// or misread: a name that is empty, has surrounding spaces, a comma or a line break, or
/// starts with `#` (a comment line); timestamps that do not strictly increase; a position
/// or yaw that is not finite.
pub fn write_poses_csv(dir: &Path, frames: &[(PathBuf, u64, Pose)]) -> Result<()> {
    let mut text = String::from("file,timestamp,x,y,z,yaw\n");
    let mut previous: Option<u64> = None;
    for (file, t, p) in frames {
        let name = file.to_str().ok_or_else(|| {
            Error::param("frames", format!("{} is not valid UTF-8", file.display()))
        })?;
        if name.contains([',', '\n', '\r'])
            || name.trim() != name
            || name.is_empty()
            || name.starts_with('#')
        {
            return Err(Error::param(
                "frames",
                format!("file name {name:?} cannot be written to a CSV field"),
            ));
        }
        if previous.is_some_and(|q| *t <= q) {
            return Err(Error::param(
                "frames",
                format!("{name}: timestamp {t} does not follow the previous one"),
            ));
        }
        previous = Some(*t);
        if ![p.x, p.y, p.z, p.yaw].iter().all(|v| v.is_finite()) {
            return Err(Error::param(
                "frames",
                format!("{name}: the pose is not finite"),
            ));
        }
        text.push_str(&format!(
            "{name},{t},{:.6},{:.6},{:.6},{:.6}\n",
            p.x,
            p.y,
            p.z,
            p.yaw.to_degrees()
        ));
    }
    crate::atomic::write_bytes_atomic(&dir.join(POSES_FILE), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_csv_refuses_what_its_reader_would_refuse_or_skip() {
        let dir = tempfile::tempdir().unwrap();
        let p = Pose::default();
        let ok = |name: &str, t: u64| (PathBuf::from(name), t, p);
        write_poses_csv(dir.path(), &[ok("a.png", 1), ok("b.png", 2)]).unwrap();
        let nan = Pose {
            x: f64::NAN,
            ..Pose::default()
        };
        for frames in [
            vec![ok("#a.png", 1)],
            vec![ok("a.png", 2), ok("b.png", 2)],
            vec![ok("a.png", 3), ok("b.png", 1)],
            vec![(PathBuf::from("a.png"), 1, nan)],
        ] {
            assert!(matches!(
                write_poses_csv(dir.path(), &frames),
                Err(Error::InvalidParameter { .. })
            ));
        }
    }
}
