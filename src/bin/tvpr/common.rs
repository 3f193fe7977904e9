//! Helpers shared by the subcommands: image lists, preprocessor specs, progress bars.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use thermal_vpr::preprocess::{
    ExecutionDevice, PreprocessSpec, PreprocessorPair, TranslatorOptions,
};
use thermal_vpr::{Error, Result, ThermalFrame};

/// True for file names thermal-vpr reads as images.
pub fn is_image(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("png" | "tif" | "tiff")
    )
}

/// Expands `--images` arguments: a folder gives its image files (sorted, not recursive), a
/// pattern with `*`, `?` or `[` is a glob, anything else is taken as one file.
pub fn expand_images(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for arg in args {
        let text = arg.to_string_lossy();
        if arg.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(arg)
                .map_err(|e| Error::io(arg, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_image(p))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::Empty(format!(
                    "{} holds no PNG or TIFF images",
                    arg.display()
                )));
            }
            out.extend(files);
        } else if text.contains(['*', '?', '[']) {
            let paths = glob::glob(&text)
                .map_err(|e| Error::param("images", format!("bad pattern '{text}': {e}")))?;
            let mut files: Vec<PathBuf> = paths
                .filter_map(|p| p.ok())
                .filter(|p| p.is_file())
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::Empty(format!("no file matches '{text}'")));
            }
            out.extend(files);
        } else {
            out.push(arg.clone());
        }
    }
    Ok(out)
}

/// Builds the preprocessors of both roles from a textual spec (`shin` takes its reference
/// from `reference` frames; `translator:...` loads the model with `translator` options).
pub fn build_preprocessor(
    spec: &str,
    reference: &[&ThermalFrame],
    translator: &TranslatorOptions,
) -> Result<PreprocessorPair> {
    let spec: PreprocessSpec = spec.parse()?;
    spec.build(reference, translator)
}

/// True when the spec takes its reference from a set of frames (`shin` without arguments).
pub fn needs_reference_frames(spec: &str) -> Result<bool> {
    use thermal_vpr::preprocess::ShinReference;
    Ok(matches!(
        spec.parse::<PreprocessSpec>()?,
        PreprocessSpec::Shin(ShinReference::Database)
    ))
}

/// A progress bar on standard error (hidden when it is not a terminal).
// Not used by any subcommand yet; kept for the dataset-wide subcommands.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Which ORB implementation `--extractor` selects.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
pub enum ExtractorKind {
    /// thermal-vpr's pure-Rust ORB.
    Native,
    /// OpenCV's cv::ORB (needs a build with the `opencv` feature).
    Opencv,
}

/// Which keypoint selection `--mode` selects.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
pub enum SelectionMode {
    /// OpenCV's: one FAST threshold (20), the best corners by Harris score.
    Opencv,
    /// ORB-SLAM2's: FAST per grid cell with a fallback threshold (20, then 7), quadtree.
    Orbslam,
}

/// The ORB parameters for `--features` and `--mode` (the chosen mode's defaults otherwise).
pub fn orb_params(features: usize, mode: SelectionMode) -> thermal_vpr::features::orb::OrbParams {
    use thermal_vpr::features::orb::OrbParams;
    let base = match mode {
        SelectionMode::Opencv => OrbParams::opencv_defaults(),
        SelectionMode::Orbslam => OrbParams::orbslam_defaults(),
    };
    base.with_n_features(features)
}

/// Builds the extractor `--extractor`, `--features` and `--mode` describe.
pub fn build_extractor(
    kind: ExtractorKind,
    features: usize,
    mode: SelectionMode,
) -> Result<Box<dyn thermal_vpr::Extractor>> {
    let params = orb_params(features, mode);
    match kind {
        ExtractorKind::Native => Ok(Box::new(thermal_vpr::features::orb::OrbExtractor::new(
            params,
        )?)),
        #[cfg(feature = "opencv")]
        ExtractorKind::Opencv => Ok(Box::new(thermal_vpr::features::opencv::OpenCvOrb::new(
            params,
        )?)),
        #[cfg(not(feature = "opencv"))]
        ExtractorKind::Opencv => Err(Error::param(
            "extractor",
            "this tvpr was built without the `opencv` feature (cargo build --features opencv)",
        )),
    }
}

/// The study's extractor for `--extractor`, `--features` and `--mode`, with its description
/// for the report (shared by `eval` and `select-style`).
pub fn extractor_choice(
    kind: ExtractorKind,
    features: usize,
    mode: SelectionMode,
) -> Result<thermal_vpr::eval::ExtractorChoice> {
    let name = match kind {
        ExtractorKind::Native => "native ORB",
        ExtractorKind::Opencv => "OpenCV ORB",
    };
    Ok(thermal_vpr::eval::ExtractorChoice {
        extractor: std::sync::Arc::from(build_extractor(kind, features, mode)?),
        description: thermal_vpr::eval::describe_orb(name, &orb_params(features, mode)),
    })
}

/// The options that decide how an image becomes features, shared by `build-vocab`, `index` and
/// `query` (and recorded beside a database so that queries use the same ones).
#[derive(clap::Args, Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct FeatureArgs {
    /// minmax | percentile:LO,HI | fixed:LO,HI | shin | shin:mean=M,std=S | shin:ref=FILE | clahe[:CLIP[,TXxTY]] | histeq | translator:MODEL[...]
    #[arg(long, short, default_value = "minmax")]
    pub preprocess: String,
    /// Which ORB implementation.
    #[arg(long, value_enum, default_value_t = ExtractorKind::Native)]
    pub extractor: ExtractorKind,
    /// Number of features per image.
    #[arg(long, default_value_t = 1000)]
    pub features: usize,
    /// Keypoint selection (ORB-SLAM's suits low-contrast thermal frames).
    #[arg(long, value_enum, default_value_t = SelectionMode::Orbslam)]
    pub mode: SelectionMode,
}

/// Loads, preprocesses and extracts every image in parallel, in order, with a progress bar.
/// `shin` without a reference uses the pooled statistics of `reference` frames (or of the
/// images themselves when `reference` is empty). `role` says which side of the preprocessor
/// the images are on: an asymmetric translator translates queries only, so the database
/// (`tvpr index`) and its vocabulary (`tvpr build-vocab`) get min–max AGC.
pub fn extract_all(
    files: &[PathBuf],
    args: &FeatureArgs,
    reference: &[PathBuf],
    role: thermal_vpr::preprocess::Role,
) -> Result<Vec<thermal_vpr::Features>> {
    use rayon::prelude::*;
    use thermal_vpr::preprocess::TranslatorOptions;
    let reference_frames: Vec<ThermalFrame> = if needs_reference_frames(&args.preprocess)? {
        let from = if reference.is_empty() {
            files
        } else {
            reference
        };
        from.par_iter()
            .map(ThermalFrame::load)
            .collect::<Result<_>>()?
    } else {
        Vec::new()
    };
    let refs: Vec<&ThermalFrame> = reference_frames.iter().collect();
    let pre =
        build_preprocessor(&args.preprocess, &refs, &TranslatorOptions::default())?.for_role(role);
    let extractor = build_extractor(args.extractor, args.features, args.mode)?;
    let bar = progress(files.len() as u64, "extracting");
    let out = files
        .par_iter()
        .map(|path| {
            let frame = ThermalFrame::load(path)?;
            let features = extractor.extract(&pre.apply(&frame)?)?;
            bar.inc(1);
            Ok(features)
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    out
}

/// Parses a `--device` value (see [`ExecutionDevice`]).
pub fn parse_device(s: &str) -> std::result::Result<ExecutionDevice, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// The device translator models run on: `--device` if given, else `THERMAL_VPR_DEVICE`, else
/// the CPU.
pub fn device(arg: Option<ExecutionDevice>) -> Result<ExecutionDevice> {
    match arg {
        Some(d) => Ok(d),
        None => Ok(ExecutionDevice::from_env()?.unwrap_or_default()),
    }
}
