//! Writes one sequence folder in the STheReO layout (see [`super::sthereo`], the reader): the
//! synthetic world's traversals (`synth::write_sthereo`) and the test fixture
//! ([`super::fixture`]) both go through [`SthereoWriter`], so the layout is spelt once.
//!
//! ```text
//! <seq>/image/stereo_thermal_14_left/<ns>.png   16-bit PNG (ThermalFrame::save_png16)
//! <seq>/pose/global_pose.csv                    pose rows, one a line (format: the caller's)
//! <seq>/pose/local_pose.csv                     the same
//! <seq>/sensor_data/data_stamp.csv              "<ns>,<sensor>" rows, sorted
//! <seq>/calibration/thermal_14bit_left.yaml     ROS camera_info YAML (text: the caller's)
//! ```
//!
//! Each file is written atomically ([`write_bytes_atomic`]) after its folder is created; a
//! file that is never written leaves no folder behind, so a writer can also make incomplete
//! sequences (for loader tests). Times are integer nanoseconds; [`seconds_text`] writes them
//! as exact decimal seconds.

use std::path::{Path, PathBuf};

use super::sequence::ThermalCamera;
use super::sthereo::{
    calibration_file, image_dir, stamp_name, DATA_STAMP_FILE, GLOBAL_POSE_FILE, LOCAL_POSE_FILE,
};
use crate::atomic::write_bytes_atomic;
use crate::error::{Error, Result};
use crate::frame::ThermalFrame;

/// Which pose file of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseFileKind {
    /// `pose/global_pose.csv` (the one the reader prefers).
    Global,
    /// `pose/local_pose.csv` (the reader's fallback).
    Local,
}

impl PoseFileKind {
    /// The file, relative to the sequence root.
    pub fn relative_path(self) -> &'static str {
        match self {
            Self::Global => GLOBAL_POSE_FILE,
            Self::Local => LOCAL_POSE_FILE,
        }
    }
}

/// A STheReO-layout sequence folder being written for one camera.
#[derive(Debug, Clone)]
pub struct SthereoWriter {
    root: PathBuf,
    camera: ThermalCamera,
}

/// `t_ns` as decimal seconds with exactly nine decimals (`1634223600.123456789`; negative
/// times floor, so the fraction is always the nanoseconds after the whole second).
pub fn seconds_text(t_ns: i128) -> String {
    format!(
        "{}.{:09}",
        t_ns.div_euclid(1_000_000_000),
        t_ns.rem_euclid(1_000_000_000)
    )
}

fn mkdir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))
}

impl SthereoWriter {
    /// Creates the sequence folder `root` (and its parents) for `camera`'s files.
    pub fn create(root: impl Into<PathBuf>, camera: ThermalCamera) -> Result<Self> {
        let root = root.into();
        mkdir(&root)?;
        Ok(Self { root, camera })
    }

    /// The sequence folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Creates the camera's image folder (`image/stereo_thermal_14_left`) and returns it.
    pub fn create_image_dir(&self) -> Result<PathBuf> {
        let dir = self.root.join(image_dir(self.camera));
        mkdir(&dir)?;
        Ok(dir)
    }

    /// The image file of the frame taken at `t_ns`: `<image dir>/<t_ns>.png`.
    pub fn image_path(&self, t_ns: i128) -> PathBuf {
        self.root
            .join(image_dir(self.camera))
            .join(format!("{t_ns}.png"))
    }

    /// Writes the frame taken at `t_ns` as a 16-bit PNG ([`ThermalFrame::save_png16`]); the
    /// image folder must exist ([`Self::create_image_dir`]). Safe to call from several
    /// threads for different frames.
    pub fn write_image(&self, t_ns: i128, frame: &ThermalFrame) -> Result<()> {
        frame.save_png16(self.image_path(t_ns))
    }

    /// Writes pose file `kind` with `text` (the rows, each ending in a newline) and returns
    /// its path.
    pub fn write_poses(&self, kind: PoseFileKind, text: &str) -> Result<PathBuf> {
        let path = self.root.join(kind.relative_path());
        self.write_file(&path, text)?;
        Ok(path)
    }

    /// Writes `sensor_data/data_stamp.csv`: one line `<ns>,<sensor>` per row, in the order
    /// given. [`Self::frame_stamps`] gives the camera's rows.
    pub fn write_data_stamp(&self, rows: &[(i128, &str)]) -> Result<()> {
        let text: String = rows.iter().map(|(t, n)| format!("{t},{n}\n")).collect();
        self.write_file(&self.root.join(DATA_STAMP_FILE), &text)
    }

    /// The data-stamp rows of this camera's frames at `times_ns`.
    pub fn frame_stamps(&self, times_ns: impl IntoIterator<Item = i128>) -> Vec<(i128, &str)> {
        let name = stamp_name(self.camera);
        times_ns.into_iter().map(|t| (t, name)).collect()
    }

    /// Writes the camera's calibration file (`calibration/thermal_14bit_left.yaml`) with
    /// `yaml`.
    pub fn write_calibration(&self, yaml: &str) -> Result<()> {
        self.write_file(&self.root.join(calibration_file(self.camera)), yaml)
    }

    fn write_file(&self, path: &Path, text: &str) -> Result<()> {
        if let Some(parent) = path.parent() {
            mkdir(parent)?;
        }
        write_bytes_atomic(path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_exact() {
        assert_eq!(
            seconds_text(1_634_223_600_123_456_789),
            "1634223600.123456789"
        );
        assert_eq!(seconds_text(5), "0.000000005");
        assert_eq!(seconds_text(-1), "-1.999999999");
    }

    #[test]
    fn writes_the_layout() {
        let dir = tempfile::tempdir().unwrap();
        let w = SthereoWriter::create(dir.path().join("seq"), ThermalCamera::Left).unwrap();
        w.create_image_dir().unwrap();
        let frame = ThermalFrame::new(2, 2, 14, vec![0, 1, 2, 3]).unwrap();
        w.write_image(7, &frame).unwrap();
        let pose = w.write_poses(PoseFileKind::Local, "a\n").unwrap();
        w.write_data_stamp(&w.frame_stamps([7])).unwrap();
        w.write_calibration("x\n").unwrap();
        let root = dir.path().join("seq");
        assert!(root.join("image/stereo_thermal_14_left/7.png").is_file());
        assert_eq!(pose, root.join("pose/local_pose.csv"));
        let read = |p: &str| std::fs::read_to_string(root.join(p)).unwrap();
        assert_eq!(read("pose/local_pose.csv"), "a\n");
        assert_eq!(
            read("sensor_data/data_stamp.csv"),
            "7,stereo_thermal_14_left\n"
        );
        assert_eq!(read("calibration/thermal_14bit_left.yaml"), "x\n");
    }
}
