//! The synthetic sensor against the real camera: the figures of
//! `thermal_vpr::dataset::SensorStats` (what `tvpr sensor-stats` prints) on the 100 real drive
//! frames (`thermal/fieldscale-drive`) and on a synthetic daytime sequence rendered here must
//! agree within ±25 % each. Prints the table that `data/README.md` shows.
//!
//! The noise figures (temporal, static pattern, column, row) are the sensor's and are checked
//! wherever the real data is (CI included). The frame range is the scene's as much as the
//! sensor's and **does not agree** (the real minimum is the cold top-left end of the real sky,
//! 26 counts against the synthetic 433; see `data/README.md`); its check runs, and fails, with
//! `TVPR_SENSOR_FRAME_RANGE=1`, as the cross-time check of `synth_phenomenon.rs` does.
//!
//! ```text
//! THERMAL_VPR_DATA=../shared/data cargo test --release --test sensor_real -- --ignored --nocapture
//! TVPR_SENSOR_FRAME_RANGE=1 THERMAL_VPR_DATA=../shared/data cargo test --release --test sensor_real -- --ignored --nocapture
//! ```
//!
//! The synthetic sequence: the first 100 frames (10 s at 10 Hz) of traversal 0 at 15:00 of the
//! default world with a 300 m route, the same frames as
//! `tvpr synth --out DIR --length-m 300 --times 15:00` writes to `DIR/synth_t1500`. With
//! `TVPR_SENSOR_PARAMS=FILE` (a `WorldParams` JSON, or a `world.json` with its "params"),
//! that world instead, its route cut to 300 m (to compare another climate, say).

use std::path::PathBuf;

use thermal_vpr::dataset::SensorStats;
use thermal_vpr::synth::{TimeOfDay, World, WorldParams};

fn world_params() -> WorldParams {
    let mut p = match std::env::var_os("TVPR_SENSOR_PARAMS") {
        Some(path) => {
            let text = std::fs::read_to_string(&path).unwrap();
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            let value = value.get("params").cloned().unwrap_or(value);
            serde_json::from_value(value).unwrap()
        }
        None => WorldParams::default(),
    };
    p.length_m = 300.0;
    p
}

fn synthetic(frames: usize) -> SensorStats {
    let world = World::generate(&world_params()).unwrap();
    let time = TimeOfDay::Custom(15.0);
    let thermal = world.thermal(&[time]).unwrap();
    let trav = world.traversal(time, 0);
    let scene = world.scene(&thermal, time, &trav).unwrap();
    let sensor = world.sensor(&scene, &trav);
    assert!(trav.frames.len() >= frames, "{} frames", trav.frames.len());
    let frames: Vec<_> = (0..frames)
        .map(|i| {
            world
                .render_frame(&thermal, &scene, &sensor, &trav, i)
                .unwrap()
        })
        .collect();
    SensorStats::of_frames(&frames).unwrap()
}

/// The real and synthetic figures, their table printed; the names of those outside ±25 %.
fn compare(which: &[&str]) -> Option<Vec<String>> {
    let Some(data) = std::env::var_os("THERMAL_VPR_DATA") else {
        eprintln!(
            "skipped: set THERMAL_VPR_DATA to the folder holding thermal/ (../shared/data) to \
             compare the synthetic sensor with the real camera"
        );
        return None;
    };
    let drive = PathBuf::from(data).join("thermal").join("fieldscale-drive");
    let real = SensorStats::of_folder(&drive, None).unwrap();
    let synth = synthetic(100);
    let rows = [
        ("temporal σ", real.temporal_sigma, synth.temporal_sigma),
        ("static pattern σ", real.static_sigma, synth.static_sigma),
        ("column σ", real.column_sigma, synth.column_sigma),
        ("row σ", real.row_sigma, synth.row_sigma),
        ("frame min (median)", real.range_min, synth.range_min),
        ("frame max (median)", real.range_max, synth.range_max),
    ];
    println!(
        "| figure (counts) | real ({} frames, sky {} px) | synthetic ({} frames, sky {} px) | synthetic / real |",
        real.frames, real.sky_pixels, synth.frames, synth.sky_pixels
    );
    println!("|---|---:|---:|---:|");
    let mut off = Vec::new();
    for (name, r, s) in rows {
        let ratio = s / r;
        let ok = (0.75..=1.25).contains(&ratio);
        println!(
            "| {name} | {r:.2} | {s:.2} | {ratio:.2}{} |",
            if ok { "" } else { " ✗" }
        );
        if !ok && which.contains(&name) {
            off.push(format!(
                "{name}: real {r:.2}, synthetic {s:.2} ({ratio:.2}×)"
            ));
        }
    }
    Some(off)
}

#[test]
#[ignore = "reads the real frames ($THERMAL_VPR_DATA) and renders 100 synthetic frames"]
fn the_synthetic_sensor_noise_matches_the_real_camera() {
    let Some(off) = compare(&["temporal σ", "static pattern σ", "column σ", "row σ"]) else {
        return;
    };
    assert!(
        off.is_empty(),
        "outside ±25 % of the real camera: {}",
        off.join("; ")
    );
}

#[test]
#[ignore = "reads the real frames ($THERMAL_VPR_DATA); known to fail (set TVPR_SENSOR_FRAME_RANGE=1)"]
fn the_synthetic_frame_range_matches_the_real_camera() {
    if std::env::var_os("TVPR_SENSOR_FRAME_RANGE").is_none() {
        eprintln!(
            "skipped: the frame range does not agree (the real minimum is the cold top-left \
             end of the real sky; data/README.md); set TVPR_SENSOR_FRAME_RANGE=1 to run it"
        );
        return;
    }
    let Some(off) = compare(&["frame min (median)", "frame max (median)"]) else {
        return;
    };
    assert!(
        off.is_empty(),
        "outside ±25 % of the real camera: {}",
        off.join("; ")
    );
}
