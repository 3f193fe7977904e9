//! Writes traversals of a world in the STheReO layout, so that the dataset loader and the
//! evaluation read synthetic and real data the same way:
//!
//! ```text
//! DIR/world.json                                   parameters, seed, every sequence's conditions
//! DIR/<prefix>_<time>/image/stereo_thermal_14_left/<ns>.png   16-bit PNG, 14-bit counts
//! DIR/<prefix>_<time>/pose/global_pose.csv         t_sec,x,y,z,roll_deg,pitch_deg,yaw_deg
//! DIR/<prefix>_<time>/pose/local_pose.csv          the same (the world frame is local)
//! DIR/<prefix>_<time>/sensor_data/data_stamp.csv   <ns>,stereo_thermal_14_left
//! DIR/<prefix>_<time>/calibration/thermal_14bit_left.yaml     ROS camera_info (OpenCV YAML)
//! ```
//!
//! The sequence folders are written by [`crate::dataset::sthereo_writer::SthereoWriter`]
//! (the layout shared with the test fixture); this module adds `world.json`, the time stamps
//! and the row formats.
//!
//! Pose files have no header, like the real ones, one row per frame; x, y, z are metres east,
//! north and up in the world frame, yaw is counter-clockwise from east (degrees), and the
//! pose is the camera's. Time stamps are UNIX nanoseconds of the site's local clock time on
//! the drive's day (the climate's day 0 plus the drive's day), so `<ns>` and `t_sec` agree
//! exactly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::atomic::write_bytes_atomic;
use crate::dataset::sthereo_writer::{seconds_text, PoseFileKind, SthereoWriter};
use crate::dataset::ThermalCamera;
use crate::error::{Error, Result};
use crate::progress::{Progress, Stage, StageCounter};

use super::conditions::Drive;
use super::sun::Site;
use super::world::World;

/// What [`write_sthereo`] wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SequenceSummary {
    /// Sequence folder name.
    pub name: String,
    /// The drive.
    pub drive: Drive,
    /// Local clock hour.
    pub hour: f64,
    /// Frames written.
    pub frames: usize,
    /// Seconds spent rendering and writing them.
    pub seconds: f64,
}

/// Summary of a write.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WriteSummary {
    /// Seconds spent on the thermal precomputation.
    pub thermal_seconds: f64,
    /// The sequences.
    pub sequences: Vec<SequenceSummary>,
}

/// Days from 1970-01-01 to the civil date (proleptic Gregorian; H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// UNIX nanoseconds of local clock `hour` on day `day_of_year` of the site's year (values
/// past the year's end run into the next year).
pub fn start_ns(site: &Site, day_of_year: i64, hour: f64) -> i64 {
    let days = days_from_civil(site.year as i64, 1, 1) + day_of_year - 1;
    let local_midnight = days * 86_400 - (site.utc_offset_h * 3600.0).round() as i64;
    local_midnight * 1_000_000_000 + (hour * 3.6e12).round() as i64
}

/// The calibration file in the format of STheReO's `thermal_14bit_left.yaml`.
pub fn calibration_yaml(world: &World) -> String {
    let c = &world.params.camera.intrinsics;
    let mut s = String::new();
    let _ = writeln!(s, "%YAML:1.0\n---");
    let _ = writeln!(s, "image_width: {}\nimage_height: {}", c.width, c.height);
    let _ = writeln!(s, "camera_name: /stereo_thermal_14bit/left");
    let _ = writeln!(
        s,
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {:.12e}, 0., {:.12e}, 0., {:.12e}, {:.12e}, 0., 0., 1. ]",
        c.fx, c.cx, c.fy, c.cy
    );
    let _ = writeln!(s, "distortion_model: plumb_bob");
    let _ = writeln!(s, "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]");
    let _ = writeln!(s, "rectification_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]");
    let _ = writeln!(
        s,
        "projection_matrix: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n   data: [ {:.12e}, 0., {:.12e}, 0., 0., {:.12e}, {:.12e}, 0., 0., 0., 1., 0. ]",
        c.fx, c.cx, c.fy, c.cy
    );
    s
}

fn mkdir(p: &Path) -> Result<()> {
    std::fs::create_dir_all(p).map_err(|e| Error::io(p, e))
}

/// Renders and writes one traversal per entry of `drives` (traversal index = position) into
/// `out`, sequences named `<prefix>_<drive name>` ([`Drive::name`]). `progress` gets
/// [`Stage::WorldPrecomputation`] (task: the prefix), then [`Stage::WorldFrames`] per sequence
/// (task: its name), from worker threads.
pub fn write_sthereo<D: Into<Drive> + Copy>(
    world: &World,
    out: &Path,
    drives: &[D],
    prefix: &str,
    progress: &dyn Progress,
) -> Result<WriteSummary> {
    let drives: Vec<Drive> = drives.iter().map(|&d| d.into()).collect();
    if drives.is_empty() {
        return Err(Error::param("times", "no time of day given"));
    }
    for d in &drives {
        d.validate()?;
    }
    if prefix.is_empty() || prefix.contains(['/', '\\']) {
        return Err(Error::param(
            "prefix",
            format!("{prefix:?} is not a plain folder-name prefix"),
        ));
    }
    let mut names: Vec<String> = drives
        .iter()
        .map(|d| format!("{prefix}_{}", d.name()))
        .collect();
    names.sort();
    if names.windows(2).any(|w| w[0] == w[1]) {
        return Err(Error::param(
            "times",
            "two traversals would share a sequence name",
        ));
    }
    mkdir(out)?;
    let precomputation = StageCounter::start(progress, Some(prefix), Stage::WorldPrecomputation, 1);
    let t0 = Instant::now();
    let thermal = world.thermal(&drives)?;
    precomputation.add(1);
    let thermal_seconds = t0.elapsed().as_secs_f64();
    let mut sequences = Vec::new();
    for (k, &drive) in drives.iter().enumerate() {
        let name = format!("{prefix}_{}", drive.name());
        let writer = SthereoWriter::create(out.join(&name), ThermalCamera::Left)?;
        writer.create_image_dir()?;
        let trav = world.traversal(drive, k as u32);
        let scene = world.scene(&thermal, drive, &trav)?;
        let sensor = world.sensor(&scene, &trav);
        let doy = world.params.climate.day0_of_year as i64 + drive.day as i64;
        let t_start = start_ns(&world.params.site, doy, drive.time.hour());
        let stamps: Vec<i64> = trav
            .frames
            .iter()
            .map(|f| t_start + (f.t * 1e9).round() as i64)
            .collect();
        let counter = StageCounter::start(
            progress,
            Some(&name),
            Stage::WorldFrames,
            trav.frames.len() as u64,
        );
        let t1 = Instant::now();
        (0..trav.frames.len())
            .into_par_iter()
            .try_for_each(|i| -> Result<()> {
                let frame = world.render_frame(&thermal, &scene, &sensor, &trav, i)?;
                writer.write_image(stamps[i].into(), &frame)?;
                counter.add(1);
                Ok(())
            })?;
        let mut pose = String::new();
        for (f, &ns) in trav.frames.iter().zip(&stamps) {
            let _ = writeln!(
                pose,
                "{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                seconds_text(ns.into()),
                f.position[0],
                f.position[1],
                f.position[2],
                f.roll.to_degrees(),
                f.pitch.to_degrees(),
                f.yaw.to_degrees()
            );
        }
        writer.write_poses(PoseFileKind::Global, &pose)?;
        writer.write_poses(PoseFileKind::Local, &pose)?;
        writer.write_data_stamp(&writer.frame_stamps(stamps.iter().map(|&ns| ns.into())))?;
        writer.write_calibration(&calibration_yaml(world))?;
        sequences.push(SequenceSummary {
            name,
            drive,
            hour: drive.time.hour(),
            frames: trav.frames.len(),
            seconds: t1.elapsed().as_secs_f64(),
        });
    }
    let summary = WriteSummary {
        thermal_seconds,
        sequences,
    };
    write_world_json(world, out, &thermal, &summary)?;
    Ok(summary)
}

fn write_world_json(
    world: &World,
    out: &Path,
    thermal: &super::world::ThermalState,
    summary: &WriteSummary,
) -> Result<()> {
    let p = &world.params;
    let seqs: Vec<serde_json::Value> = summary
        .sequences
        .iter()
        .map(|s| {
            let d = s.drive;
            let snap = thermal.snapshot(&d);
            let doy = p.climate.day0_of_year as i64 + d.day as i64;
            let day = p.climate.day(p.seed, d.day);
            let (wet_share, water_mean) = snap
                .and_then(|sn| sn.water.as_ref())
                .map(|w| {
                    let wet = w.iter().filter(|&&x| x > 0.01).count();
                    (
                        wet as f64 / w.len().max(1) as f64,
                        w.iter().map(|&x| x as f64).sum::<f64>() / w.len().max(1) as f64,
                    )
                })
                .unwrap_or((0.0, 0.0));
            serde_json::json!({
                "name": s.name,
                "time": d.time.name(),
                "hour": d.time.hour(),
                "day": d.day,
                "day_of_year": doy,
                "sky": d.sky,
                "surface": d.surface,
                "frames": s.frames,
                "start_ns": start_ns(&p.site, doy, d.time.hour()),
                "day_weather": {
                    "air_mean_c": day.air_mean_c,
                    "air_half_range_k": day.air_amplitude_k,
                    "vapour_hpa": day.vapour_hpa,
                    "dew_point_c": day.dew_point_c(),
                },
                "at_drive_time": snap.map(|sn| serde_json::json!({
                    "air_temperature_c": sn.air.air_c(),
                    "vapour_hpa": sn.air.vapour_hpa,
                    "dew_point_c": super::moisture::dew_point(sn.air.vapour_hpa),
                    "wet_bulb_c": sn.wet_bulb_c,
                    "cloud": sn.air.cloud,
                    "fog": sn.air.fog,
                    "downwelling_longwave_w_m2": sn.air.downwelling_longwave(),
                    "sun_elevation_deg": sn.sun.elevation_deg,
                    "sun_azimuth_deg": sn.sun.azimuth_deg,
                    "dni_w_m2": sn.sun.dni,
                    "dhi_w_m2": sn.sun.dhi,
                    "wet_texel_channel_share": wet_share,
                    "mean_water_kg_m2": water_mean,
                })),
            })
        })
        .collect();
    let json = serde_json::json!({
        "generator": "thermal-vpr synth",
        "version": env!("CARGO_PKG_VERSION"),
        "seed": p.seed,
        "scene": p.scene,
        "params": p,
        "route_length_m": world.route_length(),
        "buildings": world.town.buildings.len(),
        "trees": world.town.trees.len(),
        "primitives": world.town.primitives.len(),
        "thermal_texels": world.atlas.n_texels,
        "radiometry": { "gain_counts_per_w_m2_sr": world.radiometry.gain, "offset_counts": world.radiometry.offset },
        "sequences": seqs,
    });
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::format("world.json", e.to_string()))?;
    write_bytes_atomic(&out.join("world.json"), text.as_bytes())
}

/// The folder of sequence `drive` under `out`.
pub fn sequence_dir(out: &Path, prefix: &str, drive: impl Into<Drive>) -> PathBuf {
    out.join(format!("{prefix}_{}", drive.into().name()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_days_and_stamps() {
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        // 2021-10-15 00:00 KST = 2021-10-14 15:00 UTC = 1634223600 s.
        let site = Site::default();
        assert_eq!(start_ns(&site, 288, 0.0), 1_634_223_600_000_000_000);
        // STheReO's Valley evening: 27 August 2021 (day 239), 23:15 KST.
        assert_eq!(start_ns(&site, 239, 23.25), 1_630_073_700_000_000_000);
    }
}
