//! `tvpr eval`: the Table 1 study on a dataset (see `thermal_vpr::eval::study`): top-N recall,
//! precision–recall and APCE per preprocessor; writes `report.md`, `results.json`, `pr.png` and
//! `retrievals/<row>.csv` into `--out` and prints the table.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use super::common::parse_device;
use indicatif::{ProgressBar, ProgressStyle};
use thermal_vpr::dataset::Dataset;
use thermal_vpr::eval::{
    render_table, split_row_list, write_outputs, Study, StudyResult, StudyRow, TrainingSet,
    VocabularySource,
};
use thermal_vpr::preprocess::ExecutionDevice;
use thermal_vpr::preprocess::TranslatorOptions;
use thermal_vpr::progress::{Progress, ProgressEvent};
use thermal_vpr::vocabulary::TrainParams;
use thermal_vpr::{Error, Result};

use super::common::{extractor_choice, extractor_parser, mode_parser};
use thermal_vpr::pipeline::{ExtractorKind, SelectionMode};

/// Arguments of `tvpr eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset root holding the sequences (STheReO layout or the generic format).
    #[arg(long)]
    dataset: PathBuf,
    /// The query sequence (e.g. valley_evening).
    #[arg(long)]
    query: String,
    /// Database sequences, comma-separated, concatenated in this order.
    #[arg(long, value_delimiter = ',', required = true)]
    db: Vec<String>,
    /// Preprocessors, comma-separated or repeated: minmax, percentile:1,99, fixed:LO,HI, shin,
    /// clahe[:CLIP[,TXxTY]], histeq, translator:MODEL[:symmetric|:asymmetric][:style=...];
    /// LABEL=SPEC names a row.
    #[arg(long, default_value = "minmax")]
    preprocess: Vec<String>,
    /// A vocabulary file shared by every row (any format `vocab convert` reads, told from the content).
    #[arg(long, conflicts_with = "train_seq")]
    vocab: Option<PathBuf>,
    /// Train one vocabulary per row on these sequences (comma-separated), preprocessed as the
    /// row's database (min–max for an asymmetric translator) [default without --vocab:
    /// kaist_morning, kaist_afternoon and kaist_evening, those the training dataset has].
    #[arg(long, value_delimiter = ',')]
    train_seq: Vec<String>,
    /// Dataset holding the training sequences [default: --dataset].
    #[arg(long)]
    train_dataset: Option<PathBuf>,
    /// Spacing of the training frames, metres.
    #[arg(long, default_value_t = 2.0, value_parser = super::common::float_in(0.01, 10_000.0))]
    train_sample_m: f64,
    /// At most this many training frames (evenly spread).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000_000))]
    train_max_frames: Option<usize>,
    /// Vocabulary branching factor (training).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=thermal_vpr::vocabulary::MAX_K as i64))]
    k: u32,
    /// Vocabulary depth (training).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=thermal_vpr::vocabulary::MAX_DEPTH as i64))]
    depth: u32,
    /// Seed of the vocabulary clustering.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where trained vocabularies are cached [default: OUT/vocab-cache].
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Keep one frame per this many metres of travel in the query and database sequences.
    #[arg(long, default_value_t = 2.0, value_parser = super::common::float_in(0.01, 10_000.0))]
    sample_m: f64,
    /// Positive radii in metres, comma-separated; the first is the main one.
    #[arg(long, value_delimiter = ',', default_value = "25,10,5", value_parser = super::common::float_in(0.01, 100_000.0))]
    radius: Vec<f64>,
    /// The N of top-N recall, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,5,10", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
    top_n: Vec<usize>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// ORB implementation.
    #[arg(long, default_value = "native", value_parser = extractor_parser())]
    extractor: ExtractorKind,
    /// Features per frame.
    #[arg(long, default_value_t = 1000, value_parser = super::common::parse_features)]
    features: usize,
    /// Keypoint selection (orbslam: FAST per cell with fallback, the one thermal frames need).
    #[arg(long, default_value = "orbslam", value_parser = mode_parser())]
    mode: SelectionMode,
    /// Worker threads, 1 to 1024 [default: all cores].
    #[arg(long, value_parser = super::common::parse_threads)]
    threads: Option<usize>,
    /// The ONNX Runtime library (file or folder) for translator rows.
    #[arg(long)]
    onnxruntime: Option<PathBuf>,
    /// Where translator models run: cpu (default) or cuda[:N] (needs the GPU build of ONNX
    /// Runtime: scripts/fetch-onnxruntime --gpu); default: THERMAL_VPR_DEVICE, else cpu.
    #[arg(long, value_name = "DEVICE", value_parser = parse_device)]
    device: Option<ExecutionDevice>,
    /// Where translated frames are cached, keyed by model, style and frame
    /// [default: OUT/translation-cache].
    #[arg(long)]
    translation_cache: Option<PathBuf>,
    /// Do not cache translated frames.
    #[arg(long, conflicts_with = "translation_cache")]
    no_translation_cache: bool,
    /// Skip APCE for translator rows.
    #[arg(long)]
    no_apce: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// The stage a [`Bars`] is showing.
struct Shown {
    key: (Option<String>, &'static str),
    message: String,
    total: u64,
    since: Instant,
}

/// Progress bars on standard error: one bar per (row, stage); when the stage changes the
/// finished one is left as a line above the new bar. Hidden with `--quiet` or when standard
/// error is not a terminal.
pub struct Bars {
    bar: ProgressBar,
    current: Mutex<Option<Shown>>,
}

impl Bars {
    /// A bar (hidden when `quiet`).
    pub fn new(quiet: bool) -> Self {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(0)
        };
        bar.set_style(
            ProgressStyle::with_template("{msg:>36} [{bar:30}] {pos}/{len} ({elapsed})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        Self {
            bar,
            current: Mutex::new(None),
        }
    }

    fn print_done(&self, shown: &Shown) {
        self.bar.println(format!(
            "{:>36} {} in {:.1} s",
            shown.message,
            shown.total,
            shown.since.elapsed().as_secs_f64()
        ));
    }

    /// Leaves the last stage as a line and clears the bar.
    pub fn finish(&self) {
        if let Some(shown) = self
            .current
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
        {
            self.print_done(&shown);
        }
        self.bar.finish_and_clear();
    }
}

impl Bars {
    /// Shows `message` with a bar of `total` at `done`; a change of `key` leaves the previous
    /// stage as a line above.
    pub fn show(
        &self,
        key: (Option<String>, &'static str),
        message: String,
        total: u64,
        done: u64,
    ) {
        let mut current = self.current.lock().unwrap_or_else(|p| p.into_inner());
        if current.as_ref().map(|s| &s.key) != Some(&key) {
            if let Some(previous) = current.take() {
                self.print_done(&previous);
            }
            self.bar.reset();
            self.bar.set_message(message.clone());
            self.bar.set_length(total);
            *current = Some(Shown {
                key,
                message,
                total,
                since: Instant::now(),
            });
        }
        self.bar.set_position(done);
    }
}

impl Progress for Bars {
    fn report(&self, e: &ProgressEvent<'_>) {
        let key = (e.task.map(str::to_string), e.stage.name());
        let message = match e.task {
            Some(r) => format!("{r}: {}", e.stage.name()),
            None => e.stage.name().to_string(),
        };
        self.show(key, message, e.total, e.done);
    }
}

/// The rows of `--preprocess` values (each a comma-separated list).
pub fn parse_rows(values: &[String]) -> Result<Vec<StudyRow>> {
    let mut rows = Vec::new();
    for v in values {
        rows.extend(split_row_list(v)?);
    }
    thermal_vpr::eval::row::check_rows(&rows)?;
    Ok(rows)
}

/// Prints the table and where the files went.
pub fn print_result(result: &StudyResult, out: &std::path::Path, seconds: f64) {
    println!(
        "{} queries against {} database frames; recall within {} m:\n",
        result.counts.queries,
        result.counts.database,
        result.settings.radii_m.first().copied().unwrap_or(0.0)
    );
    print!("{}", render_table(result));
    println!(
        "\n{:.1} s; report in {}",
        seconds,
        out.join("report.md").display()
    );
}

pub fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let rows = parse_rows(&args.preprocess)?;
    super::common::check_output_folder(&args.out, "out")?;
    let dataset = Dataset::open(&args.dataset)?;
    let train_data = match &args.train_dataset {
        Some(p) => Dataset::open(p)?,
        None => dataset.clone(),
    };
    // Without --vocab or --train-seq: the paper's training set, KAIST at every time of day,
    // when the training dataset has it.
    let train_seq: Vec<String> = if args.train_seq.is_empty() && args.vocab.is_none() {
        thermal_vpr::eval::paper::PAPER_TRAINING_SEQUENCES
            .iter()
            .filter(|n| train_data.resolve(n).is_ok())
            .map(|n| n.to_string())
            .collect()
    } else {
        args.train_seq.clone()
    };
    let vocabulary = match (&args.vocab, train_seq.is_empty()) {
        (Some(v), _) => VocabularySource::File(v.clone()),
        (None, false) => {
            let params = TrainParams {
                k: args.k,
                depth: args.depth,
                seed: args.seed,
                ..TrainParams::default()
            };
            VocabularySource::Train(
                TrainingSet::from_dataset(&train_data, &train_seq)?
                    .with_params(params)
                    .with_sample_m(args.train_sample_m)
                    .with_max_frames(args.train_max_frames)
                    .with_cache_dir(
                        args.cache
                            .clone()
                            .unwrap_or_else(|| args.out.join("vocab-cache")),
                    ),
            )
        }
        (None, true) => {
            return Err(Error::param(
                "vocab",
                "the dataset has no kaist_morning/afternoon/evening to train on: give a \
                 vocabulary (--vocab FILE) or training sequences (--train-seq A,B,...)",
            ))
        }
    };
    let extractor = extractor_choice(args.extractor, args.features, args.mode)?;
    let mut builder = Study::builder()
        .dataset(&dataset)
        .query(&args.query)
        .database(args.db.iter().cloned())
        .rows(rows)
        .vocabulary(vocabulary)
        .extractor(extractor)
        .sample_m(args.sample_m)
        .radii(args.radius.iter().copied())
        .top_n(args.top_n.iter().copied())
        .apce(!args.no_apce)
        .translator_options(TranslatorOptions {
            onnxruntime: args.onnxruntime.clone(),
            device: super::common::device(args.device)?,
            cache_dir: if args.no_translation_cache {
                None
            } else {
                Some(
                    args.translation_cache
                        .clone()
                        .unwrap_or_else(|| args.out.join("translation-cache")),
                )
            },
            ..TranslatorOptions::default()
        });
    if let Some(t) = args.threads {
        builder = builder.threads(t);
    }
    let study = builder.build()?;
    let bars = Bars::new(args.quiet);
    let result = study.run(&bars);
    bars.finish();
    let result = result?;
    write_outputs(&result, &args.out)?;
    print_result(&result, &args.out, start.elapsed().as_secs_f64());
    Ok(())
}
