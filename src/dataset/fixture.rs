//! **Test helper:** writes tiny sequences in the STheReO layout or the generic format, with
//! known poses, so that loaders, sampling, ground truth and evaluation can be tested without
//! the real dataset. Public so that integration tests (and other modules' tests) can reuse it;
//! not meant for production use.
//!
//! The sequence drives a straight line at constant speed from [`FixtureSpec::origin`] in the
//! direction [`FixtureSpec::heading_deg`]; yaw starts at [`FixtureSpec::yaw0_deg`] and turns at
//! [`FixtureSpec::yaw_rate_deg_s`] (so a test can make it cross 360° → 0°). Frames are taken
//! every `frame_period_ns` from `start_ns`; pose rows every `pose_period_ns` over
//! `[pose_start_ns, pose_end_ns]`, written with times in decimal seconds (9 decimals, exact)
//! and yaw wrapped to [0°, 360°). Because the motion is linear, the interpolated pose of every
//! frame equals the true pose, which [`Fixture::true_poses`] returns.
//!
//! Image content is a smooth pattern of the world position seen under the frame, like a
//! downward-looking camera (pixel (u, v) shows world point `(x + s·(u − w/2), y + s·(v − h/2))`
//! with `s` = [`FixtureSpec::metres_per_pixel`]), plus [`FixtureSpec::count_offset`], so two
//! sequences over the same place show the same pattern shifted in brightness (a crude day/night
//! change). Counts stay in 14 bits. With [`FixtureTexture::Blocks`] the pattern is instead a
//! world-anchored grid of cells of pseudo-random brightness, whose corners give ORB features to
//! find (for evaluation tests).

use std::path::{Path, PathBuf};

use super::folder::{FRAMES_DIR, POSES_FILE};
use super::pose::{wrap_angle, Pose};
use super::sequence::ThermalCamera;
use super::sthereo_writer::{seconds_text, PoseFileKind, SthereoWriter};
use crate::atomic::write_bytes_atomic;
use crate::error::{Error, Result};
use crate::frame::ThermalFrame;
use crate::rng::mix64;

/// Field separator of the written pose file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Separator {
    /// `a,b,c`
    Comma,
    /// `a b  c` (spaces and tabs)
    Whitespace,
}

/// Which pose file the STheReO fixture writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseFileChoice {
    /// `pose/global_pose.csv`
    Global,
    /// `pose/local_pose.csv` only
    Local,
    /// No pose file at all
    None,
}

/// How a generic-format fixture ties images to poses (see [`crate::dataset::folder`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FolderStyle {
    /// `poses.csv` has a `file` column: one row per frame, images named `frame_NNNN.png`.
    ByFile,
    /// Images named `<ns>.png`; `poses.csv` is a track `timestamp,x,y,z,yaw` at the pose rate.
    ByTimestamp,
}

/// What a fixture's images show (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FixtureTexture {
    /// A smooth sum of sinusoids of the world position (no corners to speak of).
    #[default]
    Smooth,
    /// The ground divided into square cells of `cell_m` metres, each of a pseudo-random
    /// brightness (a hash of the cell's integer coordinates and `seed`), over the smooth
    /// pattern at a fifth of its amplitude: FAST corners at the cell junctions, a different
    /// arrangement at every place.
    Blocks {
        /// Side of a cell, metres.
        cell_m: f64,
        /// Seed of the cell brightnesses (the same seed gives the same world).
        seed: u64,
    },
}

/// What to write. [`FixtureSpec::default`] is a valid small sequence.
#[derive(Debug, Clone)]
pub struct FixtureSpec {
    /// Folder name of the sequence (created inside the target folder).
    pub folder_name: String,
    /// Number of frames.
    pub frames: usize,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Time of the first frame, ns.
    pub start_ns: u64,
    /// Time between frames, ns.
    pub frame_period_ns: u64,
    /// Time between pose rows, ns.
    pub pose_period_ns: u64,
    /// First pose row time, ns; `None`: one pose period before the first frame.
    pub pose_start_ns: Option<u64>,
    /// Last pose row time (rows are written up to it), ns; `None`: one pose period after the
    /// last frame.
    pub pose_end_ns: Option<u64>,
    /// Position at `start_ns`, metres (UTM-sized by default to exercise precision).
    pub origin: [f64; 2],
    /// Altitude, metres.
    pub altitude: f64,
    /// Direction of travel, degrees counter-clockwise from +x.
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Yaw at `start_ns`, degrees.
    pub yaw0_deg: f64,
    /// Yaw rate, degrees per second.
    pub yaw_rate_deg_s: f64,
    /// Write a header line in the pose file.
    pub pose_header: bool,
    /// Pose file separator.
    pub separator: Separator,
    /// Which pose file to write (STheReO layout only).
    pub pose_file: PoseFileChoice,
    /// Write the image folder (false: a sequence with the image folder missing).
    pub write_images: bool,
    /// Write `calibration/thermal_14bit_left.yaml` (or `camera.yaml` for the generic format).
    pub write_intrinsics: bool,
    /// Write `sensor_data/data_stamp.csv` (STheReO layout only).
    pub write_data_stamp: bool,
    /// Scale of the image pattern, metres per pixel.
    pub metres_per_pixel: f64,
    /// Added to every count (clamped to 0..=16383).
    pub count_offset: i32,
    /// What the images show (default [`FixtureTexture::Smooth`]).
    pub texture: FixtureTexture,
}

impl Default for FixtureSpec {
    fn default() -> Self {
        Self {
            folder_name: "sthereo_07_valley_evening".into(),
            frames: 8,
            width: 64,
            height: 48,
            start_ns: 1_566_535_440_000_000_000,
            frame_period_ns: 100_000_000,
            pose_period_ns: 200_000_000,
            pose_start_ns: None,
            pose_end_ns: None,
            origin: [352_821.0, 4_025_524.0],
            altitude: 30.0,
            heading_deg: 30.0,
            speed_mps: 5.0,
            yaw0_deg: 30.0,
            yaw_rate_deg_s: 0.0,
            pose_header: false,
            separator: Separator::Comma,
            pose_file: PoseFileChoice::Global,
            write_images: true,
            write_intrinsics: true,
            write_data_stamp: true,
            metres_per_pixel: 0.25,
            count_offset: 0,
            texture: FixtureTexture::Smooth,
        }
    }
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// The sequence folder.
    pub dir: PathBuf,
    /// Frame times, ns, in order.
    pub frame_times: Vec<u64>,
    /// The frames' true poses (angles in radians, yaw wrapped to (−π, π]).
    pub true_poses: Vec<Pose>,
    /// Pose row times written, ns.
    pub pose_times: Vec<u64>,
    /// The pose file written, if any.
    pub pose_path: Option<PathBuf>,
}

impl FixtureSpec {
    /// The true pose at time `t_ns` (angles in radians, yaw wrapped to (−π, π]).
    pub fn pose_at(&self, t_ns: u64) -> Pose {
        let dt = (t_ns as i128 - self.start_ns as i128) as f64 * 1e-9;
        let h = self.heading_deg.to_radians();
        Pose {
            x: self.origin[0] + self.speed_mps * dt * h.cos(),
            y: self.origin[1] + self.speed_mps * dt * h.sin(),
            z: self.altitude,
            roll: 0.0,
            pitch: 0.0,
            yaw: wrap_angle((self.yaw0_deg + self.yaw_rate_deg_s * dt).to_radians()),
        }
    }

    fn frame_times(&self) -> Vec<u64> {
        (0..self.frames as u64)
            .map(|i| self.start_ns + i * self.frame_period_ns)
            .collect()
    }

    fn pose_times(&self, frames: &[u64]) -> Result<Vec<u64>> {
        if self.pose_period_ns == 0 {
            return Err(Error::param("pose_period_ns", "must be > 0"));
        }
        let first = frames.first().copied().unwrap_or(self.start_ns);
        let last = frames.last().copied().unwrap_or(self.start_ns);
        let a = self
            .pose_start_ns
            .unwrap_or(first.saturating_sub(self.pose_period_ns));
        let b = self.pose_end_ns.unwrap_or(last + self.pose_period_ns);
        let mut out = Vec::new();
        let mut t = a;
        while t <= b {
            out.push(t);
            t += self.pose_period_ns;
        }
        Ok(out)
    }

    /// The synthetic image of a frame at `pose`.
    pub fn image_at(&self, pose: &Pose) -> Result<ThermalFrame> {
        let (w, h) = (self.width, self.height);
        let s = self.metres_per_pixel;
        let mut data = Vec::with_capacity(w as usize * h as usize);
        for v in 0..h {
            for u in 0..w {
                let wx = pose.x + s * (f64::from(u) - f64::from(w) / 2.0);
                let wy = pose.y + s * (f64::from(v) - f64::from(h) / 2.0);
                let field = (wx * 0.9).sin() * (wy * 0.7).cos()
                    + 0.5 * (wx * 0.23 + wy * 0.31).sin()
                    + 0.3 * ((wx - wy) * 1.7).cos();
                let value = match self.texture {
                    FixtureTexture::Smooth => 700.0 * field,
                    FixtureTexture::Blocks { cell_m, seed } => {
                        let (cx, cy) = ((wx / cell_m).floor(), (wy / cell_m).floor());
                        1400.0 * (cell_hash(cx as i64, cy as i64, seed) - 0.5) + 140.0 * field
                    }
                };
                let c = 3500.0 + value + f64::from(self.count_offset);
                data.push(c.round().clamp(0.0, 16383.0) as u16);
            }
        }
        ThermalFrame::new(w, h, 16, data)
    }
}

/// A pseudo-random value in [0, 1) for a cell: the top 53 bits of the SplitMix64 finaliser
/// ([`crate::rng::mix64`]) of `x·0x9E3779B97F4A7C15 + y·0xC2B2AE3D27D4EB4F +
/// seed·0x165667B19E3779F9` (wrapping), over 2⁵³.
fn cell_hash(x: i64, y: i64, seed: u64) -> f64 {
    let z = mix64(
        (x as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
            .wrapping_add(seed.wrapping_mul(0x1656_67B1_9E37_79F9)),
    );
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn join(fields: &[String], sep: Separator) -> String {
    match sep {
        Separator::Comma => fields.join(","),
        Separator::Whitespace => fields.join(" \t"),
    }
}

fn yaw_deg_text(p: &Pose) -> String {
    format!("{:.9}", p.yaw.to_degrees().rem_euclid(360.0))
}

fn mkdir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))
}

/// OpenCV-FileStorage camera_info YAML for a `width × height` camera (fx = fy = 0.67·width,
/// principal point at the centre, plumb_bob distortion).
pub fn intrinsics_yaml(width: u32, height: u32) -> String {
    let f = 0.67 * f64::from(width);
    let (cx, cy) = (f64::from(width) / 2.0 - 0.5, f64::from(height) / 2.0 - 0.5);
    format!(
        "%YAML:1.0\n---\nimage_width: {width}\nimage_height: {height}\n\
         camera_name: /fixture/thermal\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n\
         \x20  data: [ {f:e}, 0., {cx:e}, 0.,\n       {f:e}, {cy:e}, 0., 0., 1. ]\n\
         distortion_model: plumb_bob\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n\
         \x20  data: [ -3.5e-01, 9.9e-02, 0., 0., 0. ]\n"
    )
}

/// Writes a STheReO-layout sequence `spec.folder_name` inside `dir` (see the
/// [module docs](self)).
pub fn write_fixture(dir: &Path, spec: &FixtureSpec) -> Result<Fixture> {
    let writer = SthereoWriter::create(dir.join(&spec.folder_name), ThermalCamera::Left)?;
    let root = writer.root().to_path_buf();
    let frame_times = spec.frame_times();
    let true_poses: Vec<Pose> = frame_times.iter().map(|&t| spec.pose_at(t)).collect();
    if spec.write_images {
        writer.create_image_dir()?;
        for (&t, pose) in frame_times.iter().zip(&true_poses) {
            writer.write_image(t.into(), &spec.image_at(pose)?)?;
        }
    } else {
        mkdir(&root.join("image"))?;
    }

    let pose_times = spec.pose_times(&frame_times)?;
    let pose_kind = match spec.pose_file {
        PoseFileChoice::Global => Some(PoseFileKind::Global),
        PoseFileChoice::Local => Some(PoseFileKind::Local),
        PoseFileChoice::None => None,
    };
    let pose_path = match pose_kind {
        Some(kind) => {
            let mut text = String::new();
            if spec.pose_header {
                let h: Vec<String> = [
                    "t_sec",
                    "E_utm",
                    "N_utm",
                    "alt",
                    "roll_deg",
                    "pitch_deg",
                    "yaw_deg",
                ]
                .iter()
                .map(|s| s.to_string())
                .collect();
                text.push_str(&join(&h, spec.separator));
                text.push('\n');
            }
            for &t in &pose_times {
                let p = spec.pose_at(t);
                let fields = vec![
                    seconds_text(t.into()),
                    format!("{:.6}", p.x),
                    format!("{:.6}", p.y),
                    format!("{:.6}", p.z),
                    "0.0".to_string(),
                    "0.0".to_string(),
                    yaw_deg_text(&p),
                ];
                text.push_str(&join(&fields, spec.separator));
                text.push('\n');
            }
            Some(writer.write_poses(kind, &text)?)
        }
        None => None,
    };

    if spec.write_intrinsics {
        writer.write_calibration(&intrinsics_yaml(spec.width, spec.height))?;
    }
    if spec.write_data_stamp {
        let mut rows = writer.frame_stamps(frame_times.iter().map(|&t| t.into()));
        rows.extend(pose_times.iter().map(|&t| (t.into(), "inspva")));
        rows.sort();
        writer.write_data_stamp(&rows)?;
    }
    Ok(Fixture {
        dir: root,
        frame_times,
        true_poses,
        pose_times,
        pose_path,
    })
}

/// Writes a generic-format sequence `spec.folder_name` inside `dir` (`frames/` + `poses.csv`,
/// `camera.yaml` if `spec.write_intrinsics`). `spec.pose_header`, `pose_file` and
/// `write_data_stamp` are ignored (the generic format always has a header).
pub fn write_folder_fixture(dir: &Path, spec: &FixtureSpec, style: FolderStyle) -> Result<Fixture> {
    let root = dir.join(&spec.folder_name);
    let frames_dir = root.join(FRAMES_DIR);
    mkdir(&frames_dir)?;
    let frame_times = spec.frame_times();
    let true_poses: Vec<Pose> = frame_times.iter().map(|&t| spec.pose_at(t)).collect();
    let names: Vec<String> = match style {
        FolderStyle::ByFile => (0..frame_times.len())
            .map(|i| format!("frame_{i:04}.png"))
            .collect(),
        FolderStyle::ByTimestamp => frame_times.iter().map(|t| format!("{t}.png")).collect(),
    };
    if spec.write_images {
        for (name, pose) in names.iter().zip(&true_poses) {
            spec.image_at(pose)?.save_png16(frames_dir.join(name))?;
        }
    }
    let sep = spec.separator;
    let mut text = String::new();
    let pose_times = match style {
        FolderStyle::ByFile => {
            text.push_str(&join(
                &["file", "timestamp", "x", "y", "z", "yaw"].map(String::from),
                sep,
            ));
            text.push('\n');
            for ((name, &t), p) in names.iter().zip(&frame_times).zip(&true_poses) {
                let f = vec![
                    name.clone(),
                    t.to_string(),
                    format!("{:.6}", p.x),
                    format!("{:.6}", p.y),
                    format!("{:.6}", p.z),
                    yaw_deg_text(p),
                ];
                text.push_str(&join(&f, sep));
                text.push('\n');
            }
            frame_times.clone()
        }
        FolderStyle::ByTimestamp => {
            text.push_str(&join(
                &["timestamp", "x", "y", "z", "yaw"].map(String::from),
                sep,
            ));
            text.push('\n');
            let times = spec.pose_times(&frame_times)?;
            for &t in &times {
                let p = spec.pose_at(t);
                let f = vec![
                    t.to_string(),
                    format!("{:.6}", p.x),
                    format!("{:.6}", p.y),
                    format!("{:.6}", p.z),
                    yaw_deg_text(&p),
                ];
                text.push_str(&join(&f, sep));
                text.push('\n');
            }
            times
        }
    };
    let pose_path = root.join(POSES_FILE);
    write_bytes_atomic(&pose_path, text.as_bytes())?;
    if spec.write_intrinsics {
        write_bytes_atomic(
            &root.join(super::folder::CAMERA_FILE),
            intrinsics_yaml(spec.width, spec.height).as_bytes(),
        )?;
    }
    Ok(Fixture {
        dir: root,
        frame_times,
        true_poses,
        pose_times,
        pose_path: Some(pose_path),
    })
}
