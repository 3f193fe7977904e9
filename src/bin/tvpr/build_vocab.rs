//! `tvpr build-vocab --images <dir|glob>... [--preprocess ...] [-k 10] [-L 5]
//! [--weighting tf-idf|tf|idf|binary] [--scoring l1|l2|chi2|kl|bhattacharyya|dot] [--seed S]
//! --out V`: trains a vocabulary on the ORB descriptors of a set of images.

use std::path::PathBuf;
use std::time::Instant;

use thermal_vpr::pipeline::ImageFiles;
use thermal_vpr::preprocess::Role;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary, WeightingType};
use thermal_vpr::VocabularyFormat;
use thermal_vpr::{Error, Result};

use super::common::{build_pipeline, check_output, expand_images, Bar, FeatureArgs};

/// `--weighting` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum WeightingArg {
    /// Term frequency × inverse document frequency (DBoW2's default).
    TfIdf,
    /// Term frequency.
    Tf,
    /// Inverse document frequency.
    Idf,
    /// Presence only.
    Binary,
}

impl From<WeightingArg> for WeightingType {
    fn from(w: WeightingArg) -> Self {
        match w {
            WeightingArg::TfIdf => WeightingType::TfIdf,
            WeightingArg::Tf => WeightingType::Tf,
            WeightingArg::Idf => WeightingType::Idf,
            WeightingArg::Binary => WeightingType::Binary,
        }
    }
}

/// `--scoring` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScoringArg {
    /// 1 − ½‖v − w‖₁ (DBoW2's default).
    L1,
    /// 1 − √(1 − v·w) over L2-normalised vectors.
    L2,
    /// χ².
    Chi2,
    /// Kullback–Leibler (lower is better).
    Kl,
    /// Bhattacharyya.
    Bhattacharyya,
    /// Dot product.
    Dot,
}

impl From<ScoringArg> for ScoringType {
    fn from(s: ScoringArg) -> Self {
        match s {
            ScoringArg::L1 => ScoringType::L1,
            ScoringArg::L2 => ScoringType::L2,
            ScoringArg::Chi2 => ScoringType::ChiSquare,
            ScoringArg::Kl => ScoringType::Kl,
            ScoringArg::Bhattacharyya => ScoringType::Bhattacharyya,
            ScoringArg::Dot => ScoringType::Dot,
        }
    }
}

/// Arguments of `tvpr build-vocab`.
#[derive(clap::Args)]
pub struct Args {
    /// Training images: folders, glob patterns or files.
    #[arg(long, required = true, num_args = 1..)]
    images: Vec<PathBuf>,
    #[command(flatten)]
    features: FeatureArgs,
    /// Branching factor.
    #[arg(short, long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=thermal_vpr::vocabulary::MAX_K as i64))]
    k: u32,
    /// Depth of the tree.
    #[arg(short = 'L', long = "depth", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=thermal_vpr::vocabulary::MAX_DEPTH as i64))]
    depth: u32,
    /// Word weighting.
    #[arg(long, value_enum, default_value_t = WeightingArg::TfIdf)]
    weighting: WeightingArg,
    /// Scoring the vectors are normalised for.
    #[arg(long, value_enum, default_value_t = ScoringArg::L1)]
    scoring: ScoringArg,
    /// Seed of the clustering (same seed and images give the same file).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The vocabulary to write: `.tvv` native, `.txt` ORBvoc.txt text, `.bin` ORB-SLAM3 binary.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    // Every argument is checked before the first image is read.
    let params = TrainParams {
        k: args.k,
        depth: args.depth,
        weighting: args.weighting.into(),
        scoring: args.scoring.into(),
        seed: args.seed,
        ..TrainParams::default()
    };
    params.validate()?;
    let spec = args.features.spec();
    spec.validate()?;
    let files = expand_images(&args.images)?;
    check_output(&args.out, files.iter().map(PathBuf::as_path))?;
    let Some(format) = VocabularyFormat::from_extension(&args.out) else {
        return Err(Error::param(
            "out",
            format!(
                "{}: the extension names no vocabulary format; use .tvv (native), .txt \
                 (ORBvoc.txt) or .bin (ORB-SLAM3 binary)",
                args.out.display()
            ),
        ));
    };
    let t0 = Instant::now();
    let max_pixels = args.features.max_pixels;
    let pipeline = build_pipeline(&spec, &files, max_pixels)?;
    let bar = Bar::new();
    let source = ImageFiles {
        paths: &files,
        max_pixels,
    };
    let features = pipeline.features_all(&source, Role::Database, &bar);
    bar.finish();
    let features = features?;
    let descriptors: Vec<_> = features.into_iter().map(|f| f.descriptors).collect();
    let total: usize = descriptors.iter().map(Vec::len).sum();
    if total == 0 {
        return Err(Error::Empty(format!(
            "no features in the {} training images",
            files.len()
        )));
    }
    let t1 = Instant::now();
    let bar = Bar::new();
    let vocabulary = Vocabulary::train(&descriptors, &params, &bar);
    bar.finish();
    let vocabulary = vocabulary?;
    let t2 = Instant::now();
    vocabulary.save_as(&args.out, format)?;
    println!(
        "{}: k={} L={} {} words, {} nodes from {} descriptors of {} images \
         (extraction {:.1} s, training {:.1} s)",
        args.out.display(),
        vocabulary.k(),
        vocabulary.depth(),
        vocabulary.word_count(),
        vocabulary.node_count(),
        total,
        files.len(),
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64()
    );
    Ok(())
}
