//! `tvpr sensor-stats DIR [--json] [--frames N]`: a camera's noise measured on a folder of
//! raw frames (temporal σ, static-pattern σ, column and row σ, frame range; see
//! `thermal_vpr::dataset::sensor_stats` for how each is measured).

use std::path::PathBuf;

use thermal_vpr::dataset::sensor_stats::{frame_files, SensorStats};
use thermal_vpr::{Error, Result};

/// Arguments of `tvpr sensor-stats`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of raw frames (16-bit PNG or TIFF), taken in file-name order; an STheReO
    /// sequence folder reads its `image/stereo_thermal_14_left`. Where some names are frame
    /// numbers, other names (a stray still) are left out.
    dir: PathBuf,
    /// Measure only the first N frames.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000_000))]
    frames: Option<usize>,
    /// Print a JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    if let Some(n @ 0..=1) = args.frames {
        return Err(Error::param(
            "frames",
            format!("{n}: the temporal noise needs at least 2 frames"),
        ));
    }
    let mut files = frame_files(&args.dir)?;
    if let Some(n) = args.frames {
        files.truncate(n);
    }
    let s = SensorStats::of_files(&files)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&s).expect("serialisable")
        );
        return Ok(());
    }
    println!(
        "{}: {} frames {}x{}, sky region {} pixels ({:.1} %)",
        args.dir.display(),
        s.frames,
        s.width,
        s.height,
        s.sky_pixels,
        100.0 * s.sky_pixels as f64 / (s.width as f64 * s.height as f64)
    );
    println!("  {:<22} {:>9}", "statistic", "counts");
    println!("  {:<22} {:>9.2}", "temporal σ", s.temporal_sigma);
    println!(
        "  {:<22} {:>9.2}   ({} frames)",
        "static pattern σ", s.static_sigma, s.static_frames
    );
    println!(
        "  {:<22} {:>9.2}   ({} columns)",
        "column σ", s.column_sigma, s.columns
    );
    println!("  {:<22} {:>9.2}   ({} rows)", "row σ", s.row_sigma, s.rows);
    println!("  {:<22} {:>9.1}", "frame min (median)", s.range_min);
    println!("  {:<22} {:>9.1}", "frame max (median)", s.range_max);
    Ok(())
}
