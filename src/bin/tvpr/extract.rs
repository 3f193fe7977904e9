//! `tvpr extract <image>... [--preprocess SPEC] [--extractor native|opencv] [--features N]
//! [--mode opencv|orbslam] [--json]`: per image, the number of ORB features and the time taken.

use std::path::PathBuf;

use thermal_vpr::preprocess::Role;
use thermal_vpr::{Result, ThermalFrame};

use super::common::{build_pipeline, FeatureArgs};

/// Arguments of `tvpr extract`.
#[derive(clap::Args)]
pub struct Args {
    /// Raw thermal frames (PNG or TIFF), folders of them, or glob patterns.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    #[command(flatten)]
    pipeline: FeatureArgs,
    /// Print one JSON object per image (with keypoints) instead of a line of text.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    path: &'a std::path::Path,
    width: u32,
    height: u32,
    features: usize,
    preprocess_ms: f64,
    extract_ms: f64,
    keypoints: &'a [thermal_vpr::KeyPoint],
    descriptors: Vec<String>,
}

pub fn run(args: &Args) -> Result<()> {
    let files = super::common::expand_images(&args.images)?;
    // `shin` without an explicit reference matches every frame to the pooled statistics of
    // all the frames given.
    let max_pixels = args.pipeline.max_pixels;
    let pipeline = build_pipeline(&args.pipeline.spec(), &files, max_pixels)?;
    let pre = pipeline.preprocessors().for_role(Role::Query);
    let extractor = pipeline.extractor();
    for path in &files {
        let frame = ThermalFrame::load_limited(path, max_pixels)?;
        let d = pipeline.describe(&frame, Role::Query, false)?;
        let features = d.features;
        let (pre_ms, ext_ms) = (
            d.times.preprocess.as_secs_f64() * 1e3,
            d.times.extract.as_secs_f64() * 1e3,
        );
        if args.json {
            let report = Report {
                path,
                width: frame.width(),
                height: frame.height(),
                features: features.len(),
                preprocess_ms: pre_ms,
                extract_ms: ext_ms,
                keypoints: &features.keypoints,
                descriptors: features
                    .descriptors
                    .iter()
                    .map(|d| d.0.iter().map(|b| format!("{b:02x}")).collect())
                    .collect(),
            };
            println!("{}", serde_json::to_string(&report).expect("serialisable"));
        } else {
            println!(
                "{}: {} features ({}x{}, {} {:.2} ms, {} {:.2} ms)",
                path.display(),
                features.len(),
                frame.width(),
                frame.height(),
                pre.name(),
                pre_ms,
                extractor.name(),
                ext_ms
            );
        }
    }
    Ok(())
}
