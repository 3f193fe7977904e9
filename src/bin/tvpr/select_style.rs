//! `tvpr select-style`: picks a MUNIT translator's style code on a validation split (see
//! `thermal_vpr::eval::style_selection`) and stores it beside the model as its default, where
//! `tvpr eval` and `tvpr demo` find it.

use std::path::PathBuf;

use super::common::parse_device;
use thermal_vpr::dataset::Dataset;
use thermal_vpr::eval::{select_style, Study, StyleCriterion, StyleSearch, VocabularySource};
use thermal_vpr::preprocess::ExecutionDevice;
use thermal_vpr::preprocess::{TranslatorMode, TranslatorOptions};
use thermal_vpr::Result;

use super::common::{extractor_choice, mode_parser};
use super::eval::Bars;
use thermal_vpr::pipeline::{ExtractorKind, SelectionMode};

/// What a code is scored by.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum By {
    /// Top-1 recall at the first radius.
    Recall,
    /// APCE of the translated queries against their min-max originals.
    Apce,
}

/// The translator mode the codes are tried in.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Mode {
    /// Queries and database translated.
    Symmetric,
    /// Only the queries translated.
    Asymmetric,
}

/// Arguments of `tvpr select-style`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MUNIT-type translator (ONNX, with a style input).
    #[arg(long)]
    model: PathBuf,
    /// Dataset root holding the validation sequences (not the test split).
    #[arg(long)]
    dataset: PathBuf,
    /// The validation query sequence (e.g. a night traversal).
    #[arg(long)]
    query: String,
    /// The validation database sequences, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    db: Vec<String>,
    /// Number of style codes drawn from N(0, I).
    #[arg(long, default_value_t = 16, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    candidates: usize,
    /// Seed of the first code (code i uses seed + i; `style=SEED` reproduces it).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The score.
    #[arg(long, value_enum, default_value = "recall")]
    by: By,
    /// The translator mode.
    #[arg(long, value_enum, default_value = "symmetric")]
    mode: Mode,
    /// The vocabulary (native format or ORBvoc.txt).
    #[arg(long, default_value = "vocab/thermal-k10L5.tvv")]
    vocab: PathBuf,
    /// Keep one frame per this many metres of travel (a larger spacing makes the search
    /// faster).
    #[arg(long, default_value_t = 2.0, value_parser = super::common::float_in(0.01, 10_000.0))]
    sample_m: f64,
    /// Positive radius, metres.
    #[arg(long, default_value_t = 25.0, value_parser = super::common::float_in(0.01, 100_000.0))]
    radius: f64,
    /// Features per frame.
    #[arg(long, default_value_t = 1000, value_parser = super::common::parse_features)]
    features: usize,
    /// Keypoint selection.
    #[arg(long, default_value = "orbslam", value_parser = mode_parser())]
    orb_mode: SelectionMode,
    /// The styles file to write [default: the one beside the model, else
    /// `<model stem>.styles.json`].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the ranking only; write nothing.
    #[arg(long)]
    dry_run: bool,
    /// The ONNX Runtime library (file or folder).
    #[arg(long)]
    onnxruntime: Option<PathBuf>,
    /// Where translator models run: cpu (default) or cuda[:N] (needs the GPU build of ONNX
    /// Runtime: scripts/fetch-onnxruntime --gpu); default: THERMAL_VPR_DEVICE, else cpu.
    #[arg(long, value_name = "DEVICE", value_parser = parse_device)]
    device: Option<ExecutionDevice>,
    /// Worker threads, 1 to 1024 [default: all cores].
    #[arg(long, value_parser = super::common::parse_threads)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let dataset = Dataset::open(&args.dataset)?;
    let extractor = extractor_choice(ExtractorKind::Native, args.features, args.orb_mode)?;
    let mut study = Study::builder()
        .dataset(&dataset)
        .query(&args.query)
        .database(args.db.iter().cloned())
        .vocabulary(VocabularySource::File(args.vocab.clone()))
        .extractor(extractor)
        .sample_m(args.sample_m)
        .radii([args.radius]);
    if let Some(t) = args.threads {
        study = study.threads(t);
    }
    let search = StyleSearch {
        candidates: args.candidates,
        seed: args.seed,
        criterion: match args.by {
            By::Recall => StyleCriterion::Recall,
            By::Apce => StyleCriterion::Apce,
        },
        mode: match args.mode {
            Mode::Symmetric => TranslatorMode::Symmetric,
            Mode::Asymmetric => TranslatorMode::Asymmetric,
        },
    };
    let options = TranslatorOptions {
        onnxruntime: args.onnxruntime.clone(),
        device: super::common::device(args.device)?,
        ..TranslatorOptions::default()
    };
    let bars = Bars::new(args.quiet);
    let selection = select_style(&args.model, study, &search, &options, &bars);
    bars.finish();
    let selection = selection?;
    print!("{}", selection.render());
    if args.dry_run {
        println!("{:.1} s; nothing written (--dry-run)", selection.seconds);
        return Ok(());
    }
    let path = args
        .out
        .clone()
        .unwrap_or_else(|| selection.default_styles_path());
    selection.write_styles_file(&path)?;
    println!(
        "{:.1} s; seed {} stored as '{}', the default, in {}",
        selection.seconds,
        selection.best().seed,
        thermal_vpr::eval::SELECTED_STYLE,
        path.display()
    );
    Ok(())
}
