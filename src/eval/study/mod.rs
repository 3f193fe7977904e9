//! The Table 1 study: DBoW place recognition of a query sequence against database sequences,
//! once per preprocessing method, with recall@N, precision–recall over the top-1 scores and
//! (for translator rows) APCE.
//!
//! The protocol (the paper's §4, `sthereo.md`):
//!
//! 1. every sequence is subsampled to one frame per `sample_m` metres (default 2 m,
//!    [`SamplingRule::NearestKept`]); the database is the database sequences concatenated in
//!    the order given; ground truth: a database frame is a positive of a query within R metres
//!    (x–y), for each radius (default 25, 10, 5 m; the first is the main one);
//! 2. for each row (preprocessor spec): the preprocessors of both roles are built
//!    ([`PreprocessSpec::build`]; `shin` takes its reference statistics from the database
//!    frames); the vocabulary is the study's file, or one trained for this row on the training
//!    sequences' frames preprocessed with the row's **database-side** preprocessor (the paper
//!    trains one model per preprocessing; for the asymmetric translator this is min-max, the
//!    appearance the database keeps), cached by everything it depends on (see
//!    [`vocab_cache`](super::vocab_cache));
//! 3. database frames are preprocessed (database role), their ORB features extracted and
//!    turned into BoW vectors, and added to an inverted-index [`Database`]; query frames
//!    likewise (query role) are queried for their best `max(top_n)` matches by BoW score, with
//!    no temporal or geometric check;
//! 4. recall@N ([`recall_at_n`]: over all queries) and the PR curve over the top-1 scores
//!    ([`pr_curve`]) at every radius; for translator rows, APCE between the min-max 8-bit
//!    original query frames and their translations ([`apce`]).
//!
//! Frames are decoded once and kept in memory while they fit the memory budget (default
//! 4 GiB; otherwise they are decoded again for each row); every per-frame stage runs in
//! parallel with rayon, on [`StudyBuilder::threads`] threads if given.
//!
//! The default extractor is the native ORB with ORB-SLAM2's keypoint selection (FAST 20 with a
//! fallback to 7 per grid cell, quadtree distribution) and 1000 features: OpenCV's single
//! global FAST threshold finds few corners on low-contrast night frames.
//!
//! ```no_run
//! use thermal_vpr::dataset::Dataset;
//! use thermal_vpr::eval::{Study, TrainingSet, VocabularySource};
//! use thermal_vpr::NoProgress;
//! # fn main() -> thermal_vpr::Result<()> {
//! let data = Dataset::open("/data/sthereo")?;
//! let training = TrainingSet::from_dataset(&data, &["kaist_morning", "kaist_evening"])?;
//! let result = Study::builder()
//!     .dataset(&data)
//!     .query("valley_evening")
//!     .database(["valley_morning", "valley_afternoon"])
//!     .preprocessors(["minmax", "clahe"])
//!     .vocabulary(VocabularySource::Train(training))
//!     .build()?
//!     .run(&NoProgress)?;
//! for row in &result.rows {
//!     println!("{}: top-1 {:.2}", row.label, row.radii[0].recall.recall[0]);
//! }
//! # Ok(()) }
//! ```

mod builder;
mod frame_cache;
mod row_stages;
mod run;
mod sources;

pub use builder::StudyBuilder;
pub use sources::{describe_orb, ExtractorChoice, TrainingSet, VocabularySource};

use std::path::PathBuf;

use crate::dataset::{FrameRef, GroundTruth, SamplingRule, Sequence};
use crate::error::{Error, Result};
use crate::preprocess::TranslatorOptions;
use crate::progress::Progress;

use super::result::StudyResult;
use super::row::StudyRow;

/// The default N of recall@N: 1, 5 and 10 (Table 1).
pub const DEFAULT_TOP_N: [usize; 3] = [1, 5, 10];

/// The default frame spacing, metres (the paper: one frame per 2 m).
pub const DEFAULT_SAMPLE_M: f64 = 2.0;

/// The default memory budget for decoded frames, bytes (4 GiB).
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// A study ready to run; see the [module docs](self).
#[derive(Debug)]
pub struct Study {
    dataset_root: PathBuf,
    query: Sequence,
    /// The sequence of each query frame.
    query_sequence_of: Vec<String>,
    database: Vec<Sequence>,
    query_frames_before_sampling: usize,
    database_frames_before_sampling: usize,
    ground_truth: GroundTruth,
    rows: Vec<StudyRow>,
    vocabulary: VocabularySource,
    training_frames: Vec<FrameRef>,
    extractor: ExtractorChoice,
    sample_m: f64,
    sampling_rule: SamplingRule,
    top_n: Vec<usize>,
    threads: Option<usize>,
    translator: TranslatorOptions,
    apce: bool,
    pictures: bool,
    memory_budget: u64,
    sthereo_valley: bool,
}

impl Study {
    /// A new builder.
    pub fn builder() -> StudyBuilder {
        StudyBuilder::default()
    }

    /// Number of query frames (after sampling).
    pub fn num_queries(&self) -> usize {
        self.query.len()
    }

    /// Number of database frames (after sampling).
    pub fn num_database(&self) -> usize {
        self.database.iter().map(Sequence::len).sum()
    }

    /// The ground truth.
    pub fn ground_truth(&self) -> &GroundTruth {
        &self.ground_truth
    }

    /// The rows, in order.
    pub fn rows(&self) -> &[StudyRow] {
        &self.rows
    }

    /// Number of training frames per-row vocabularies are trained on (0 with a shared
    /// vocabulary).
    pub fn num_training_frames(&self) -> usize {
        self.training_frames.len()
    }

    /// Runs every row (see the [module docs](self)), reporting to `progress`.
    ///
    /// Errors: any frame that cannot be decoded, preprocessed or described; a vocabulary file
    /// that cannot be read; a translator that cannot be loaded (ONNX Runtime missing, bad
    /// model); an unwritable cache folder.
    pub fn run(&self, progress: &dyn Progress) -> Result<StudyResult> {
        match self.threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::param("threads", e.to_string()))?
                .install(|| self.run_inner(progress)),
            None => self.run_inner(progress),
        }
    }
}
