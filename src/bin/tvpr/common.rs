//! Helpers shared by the subcommands: image lists, the pipeline options, progress bars.

use std::path::PathBuf;
use std::sync::Mutex;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use indicatif::{ProgressBar, ProgressStyle};
use thermal_vpr::frame::{is_image_file, DEFAULT_MAX_PIXELS};
use thermal_vpr::pipeline::{ExtractorKind, Pipeline, PipelineSpec, SelectionMode};
use thermal_vpr::preprocess::{
    ExecutionDevice, PreprocessSpec, PreprocessorPair, TranslatorOptions,
};
use thermal_vpr::progress::ProgressEvent;
use thermal_vpr::{Error, Result, ThermalFrame};

/// A vocabulary format named on the command line (`native`, `orbvoc`, `orbslam3-bin`,
/// `dbow2-yaml`, `dbow3`, `fbow`).
pub fn parse_vocab_format(s: &str) -> std::result::Result<thermal_vpr::VocabularyFormat, String> {
    s.parse().map_err(|e: Error| e.to_string())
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
                .filter(|p| p.is_file() && is_image_file(p))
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

/// A progress bar on standard error (hidden when it is not a terminal).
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

/// A [`thermal_vpr::Progress`] drawing one bar, named after each event's stage.
pub struct Bar(Mutex<ProgressBar>);

impl Bar {
    /// A bar (hidden until the first report).
    pub fn new() -> Self {
        Self(Mutex::new(progress(0, "")))
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.0.lock().expect("progress bar lock").finish_and_clear();
    }
}

impl thermal_vpr::Progress for Bar {
    fn report(&self, e: &ProgressEvent<'_>) {
        let bar = self.0.lock().expect("progress bar lock");
        if bar.message() != e.stage.name() {
            bar.set_message(e.stage.name());
        }
        bar.set_length(e.total);
        bar.set_position(e.done);
    }
}

/// `--extractor`: which ORB implementation.
pub fn extractor_parser() -> impl TypedValueParser<Value = ExtractorKind> {
    PossibleValuesParser::new(["native", "opencv"])
        .map(|s| s.parse().expect("one of the possible values"))
}

/// `--mode`: which keypoint selection.
pub fn mode_parser() -> impl TypedValueParser<Value = SelectionMode> {
    PossibleValuesParser::new(["orbslam", "opencv"])
        .map(|s| s.parse().expect("one of the possible values"))
}

/// The options that decide how an image becomes features ([`PipelineSpec`]), shared by
/// `extract`, `build-vocab` and `index` (a database's manifest records them, so that `query`
/// describes queries the same way).
#[derive(clap::Args, Clone, Debug)]
pub struct FeatureArgs {
    /// minmax | percentile:LO,HI | fixed:LO,HI | shin | shin:mean=M,std=S | shin:ref=FILE | clahe[:CLIP[,TXxTY]] | histeq | translator:MODEL[...]
    #[arg(long, short, default_value = "minmax")]
    pub preprocess: String,
    /// Which ORB implementation: native (pure Rust) or opencv (needs a build with the `opencv` feature).
    #[arg(long, default_value = "native", value_parser = extractor_parser())]
    pub extractor: ExtractorKind,
    /// Number of features per image (1 to 100000).
    #[arg(long, default_value_t = 1000, value_parser = parse_features)]
    pub features: usize,
    /// Keypoint selection: orbslam (grid cells with a fallback FAST threshold, quadtree; suits
    /// low-contrast thermal frames) or opencv (one FAST threshold, best by Harris score).
    #[arg(long, default_value = "orbslam", value_parser = mode_parser())]
    pub mode: SelectionMode,
    /// Largest image decoded, in pixels (width x height); larger files are refused before
    /// they are decoded.
    #[arg(long, default_value_t = DEFAULT_MAX_PIXELS, value_parser = parse_max_pixels)]
    pub max_pixels: u64,
}

impl FeatureArgs {
    /// The pipeline spec these options give.
    pub fn spec(&self) -> PipelineSpec {
        PipelineSpec {
            preprocess: self.preprocess.clone(),
            extractor: self.extractor,
            features: self.features,
            selection: self.mode,
        }
    }
}

/// The pipeline (without vocabulary) of `spec`; `shin` without a reference uses the pooled
/// statistics of the frames of `reference` (decoded here in parallel).
/// Frames above `max_pixels` are refused.
pub fn build_pipeline(
    spec: &PipelineSpec,
    reference: &[PathBuf],
    max_pixels: u64,
) -> Result<Pipeline> {
    use rayon::prelude::*;
    spec.validate()?;
    let frames: Vec<ThermalFrame> = if spec.needs_reference_frames()? {
        reference
            .par_iter()
            .map(|p| ThermalFrame::load_limited(p, max_pixels))
            .collect::<Result<_>>()?
    } else {
        Vec::new()
    };
    let refs: Vec<&ThermalFrame> = frames.iter().collect();
    spec.build(&refs, &TranslatorOptions::default())
}

/// The study's extractor for `--extractor`, `--features` and `--mode`, with its description
/// for the report (shared by `eval` and `select-style`).
pub fn extractor_choice(
    extractor: ExtractorKind,
    features: usize,
    selection: SelectionMode,
) -> Result<thermal_vpr::eval::ExtractorChoice> {
    let spec = PipelineSpec {
        extractor,
        features,
        selection,
        ..PipelineSpec::default()
    };
    let name = match extractor {
        ExtractorKind::Native => "native ORB",
        ExtractorKind::Opencv => "OpenCV ORB",
    };
    Ok(thermal_vpr::eval::ExtractorChoice {
        extractor: spec.build_extractor()?,
        description: thermal_vpr::eval::describe_orb(name, &spec.orb_params()),
    })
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

/// Most worker threads a `--threads` option accepts.
pub const MAX_THREADS: usize = 1024;

/// Parses a `--threads` value: 1 to [`MAX_THREADS`].
pub fn parse_threads(s: &str) -> std::result::Result<usize, String> {
    parse_in_range(s, 1, MAX_THREADS as u64).map(|v| v as usize)
}

/// Parses a `--features` value: 1 to 100000.
pub fn parse_features(s: &str) -> std::result::Result<usize, String> {
    parse_in_range(s, 1, 100_000).map(|v| v as usize)
}

/// Parses a `--max-pixels` value: 1 to 2^32 (a 65536 x 65536 image).
pub fn parse_max_pixels(s: &str) -> std::result::Result<u64, String> {
    parse_in_range(s, 1, 1 << 32)
}

/// An integer in `lo..=hi`.
pub fn parse_in_range(s: &str, lo: u64, hi: u64) -> std::result::Result<u64, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    if !(lo..=hi).contains(&v) {
        return Err(format!("{v} is not in {lo}..={hi}"));
    }
    Ok(v)
}

/// A parser of finite numbers in `lo..=hi` (for `value_parser = float_in(…)`).
pub fn float_in(lo: f64, hi: f64) -> impl Fn(&str) -> std::result::Result<f64, String> + Clone {
    move |s: &str| {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("'{s}' is not a number"))?;
        if !(v >= lo && v <= hi) {
            return Err(format!("{v} is not in {lo}..={hi}"));
        }
        Ok(v)
    }
}

/// Checks, before any work starts, that a file can be written at `output` (its folder exists;
/// it is not a folder; see `thermal_vpr::atomic`) and that it is none of `inputs`.
pub fn check_output<'a>(
    output: &std::path::Path,
    inputs: impl IntoIterator<Item = &'a std::path::Path>,
) -> Result<()> {
    thermal_vpr::atomic::check_output(output)?;
    thermal_vpr::atomic::ensure_not_input(output, inputs)
}

/// Checks, before any work starts, that `folder` (the `flag` option) is a folder or can be
/// created: it is not an existing file.
pub fn check_output_folder(folder: &std::path::Path, flag: &'static str) -> Result<()> {
    if folder.exists() && !folder.is_dir() {
        return Err(Error::param(
            flag,
            format!(
                "{} is a file; it must be a folder (or not exist yet)",
                folder.display()
            ),
        ));
    }
    Ok(())
}
