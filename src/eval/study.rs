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
//! use thermal_vpr::eval::{NoStudyProgress, Study, TrainingSet, VocabularySource};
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
//!     .run(&NoStudyProgress)?;
//! for row in &result.rows {
//!     println!("{}: top-1 {:.2}", row.label, row.radii[0].recall.recall[0]);
//! }
//! # Ok(()) }
//! ```

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::apce::{apce, Apce};
use super::paper::{is_sthereo_valley_split, paper_figures_for};
use super::pictures::{
    spread_indices, RetrievalExample, RowPictures, TranslationExample, RETRIEVAL_EXAMPLES,
    TRANSLATION_EXAMPLES,
};
use super::pr::pr_curve;
use super::progress::{StageCounter, StudyProgress, StudyStage};
use super::recall::recall_at_n;
use super::result::*;
use super::row::{check_rows, StudyRow};
use super::vocab_cache;
use crate::bow::BowVector;
use crate::database::{Database, DirectIndex};
use crate::dataset::{Dataset, FrameRef, GroundTruth, SamplingRule, Sequence, DEFAULT_RADII};
use crate::error::{Error, Result};
use crate::features::orb::{KeypointSelection, OrbExtractor, OrbParams};
use crate::features::{Descriptor, Extractor};
use crate::frame::{GrayImage, ThermalFrame};
use crate::preprocess::{
    PreprocessSpec, Preprocessor, PreprocessorPair, Rescale, TranslatorOptions,
};
use crate::vocabulary::{TrainParams, TrainProgress, TrainStage, Vocabulary};

/// The default N of recall@N: 1, 5 and 10 (Table 1).
pub const DEFAULT_TOP_N: [usize; 3] = [1, 5, 10];

/// The default frame spacing, metres (the paper: one frame per 2 m).
pub const DEFAULT_SAMPLE_M: f64 = 2.0;

/// The default memory budget for decoded frames, bytes (4 GiB).
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// The frames per-row vocabularies are trained on, and how.
#[derive(Clone, Debug)]
pub struct TrainingSet {
    /// The training sequences (not yet sampled).
    pub sequences: Vec<Sequence>,
    /// Clustering parameters (default k = 10, L = 5, TF-IDF, L1, seed 0).
    pub params: TrainParams,
    /// Spacing of the training frames, metres (default 2 m, [`SamplingRule::NearestKept`]).
    pub sample_m: f64,
    /// At most this many training frames, evenly spread over the sampled ones (default: no
    /// cap).
    pub max_frames: Option<usize>,
    /// Where trained vocabularies are cached (default: not cached).
    pub cache_dir: Option<PathBuf>,
}

impl TrainingSet {
    /// Training on `sequences` with the default parameters.
    pub fn new(sequences: Vec<Sequence>) -> Self {
        Self {
            sequences,
            params: TrainParams::default(),
            sample_m: DEFAULT_SAMPLE_M,
            max_frames: None,
            cache_dir: None,
        }
    }

    /// Training on the sequences `names` of `dataset` (resolved as
    /// [`Dataset::sequence`] does).
    pub fn from_dataset<S: AsRef<str>>(dataset: &Dataset, names: &[S]) -> Result<Self> {
        let sequences = names
            .iter()
            .map(|n| dataset.sequence(n.as_ref()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self::new(sequences))
    }

    /// Sets the clustering parameters.
    pub fn with_params(mut self, params: TrainParams) -> Self {
        self.params = params;
        self
    }

    /// Sets the training-frame spacing, metres.
    pub fn with_sample_m(mut self, sample_m: f64) -> Self {
        self.sample_m = sample_m;
        self
    }

    /// Caps the number of training frames.
    pub fn with_max_frames(mut self, max_frames: Option<usize>) -> Self {
        self.max_frames = max_frames;
        self
    }

    /// Caches trained vocabularies in `dir`.
    pub fn with_cache_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.cache_dir = Some(dir.into());
        self
    }
}

/// Where each row's vocabulary comes from.
#[derive(Clone, Debug)]
pub enum VocabularySource {
    /// One vocabulary file for every row (native format, or `ORBvoc.txt` by its `.txt`
    /// extension; see [`Vocabulary::load_any`]).
    File(PathBuf),
    /// One in-memory vocabulary for every row.
    Given(Arc<Vocabulary>),
    /// One vocabulary per row, trained on these frames with the row's database-side
    /// preprocessor.
    Train(TrainingSet),
}

/// A feature extractor and the description the report gives of it (which also keys the
/// vocabulary cache, so two different extractors must not share a description).
#[derive(Clone)]
pub struct ExtractorChoice {
    /// The extractor.
    pub extractor: Arc<dyn Extractor>,
    /// Its description.
    pub description: String,
}

impl std::fmt::Debug for ExtractorChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExtractorChoice")
            .field("description", &self.description)
            .finish_non_exhaustive()
    }
}

impl ExtractorChoice {
    /// The native ORB with `params`, described by [`describe_orb`].
    pub fn native(params: OrbParams) -> Result<Self> {
        Ok(Self {
            extractor: Arc::new(OrbExtractor::new(params)?),
            description: describe_orb("native ORB", &params),
        })
    }

    /// The evaluation's default: the native ORB with ORB-SLAM2's selection and 1000
    /// features ([`OrbParams::orbslam_defaults`]).
    pub fn default_orb() -> Self {
        Self::native(OrbParams::orbslam_defaults().with_n_features(1000))
            .expect("the ORB-SLAM defaults are valid")
    }
}

/// A one-line description of an ORB configuration, e.g. "native ORB, 1000 features, scale
/// 1.2, 8 levels, edge 19, ORB-SLAM2 selection (FAST 20, fallback 7, 30 px cells, quadtree)".
pub fn describe_orb(name: &str, p: &OrbParams) -> String {
    let selection = match p.selection {
        KeypointSelection::OpenCv {
            fast_threshold,
            score,
        } => format!("OpenCV selection (FAST {fast_threshold}, {score:?} score)"),
        KeypointSelection::OrbSlam {
            ini_threshold,
            min_threshold,
            cell_size,
        } => format!(
            "ORB-SLAM2 selection (FAST {ini_threshold}, fallback {min_threshold}, \
             {cell_size} px cells, quadtree)"
        ),
    };
    format!(
        "{name}, {} features, scale {}, {} levels, edge {}, {selection}",
        p.n_features, p.scale_factor, p.n_levels, p.edge_threshold
    )
}

/// Builds a [`Study`]; see the [module docs](self).
#[derive(Debug, Default)]
pub struct StudyBuilder {
    dataset: Option<Dataset>,
    query: Option<String>,
    extra_queries: Vec<String>,
    database: Vec<String>,
    row_texts: Vec<String>,
    rows: Vec<StudyRow>,
    vocabulary: Option<VocabularySource>,
    extractor: Option<ExtractorChoice>,
    sample_m: Option<f64>,
    sampling_rule: SamplingRule,
    radii: Option<Vec<f64>>,
    top_n: Option<Vec<usize>>,
    threads: Option<usize>,
    translator: TranslatorOptions,
    apce: Option<bool>,
    pictures: Option<bool>,
    memory_budget: Option<u64>,
}

impl StudyBuilder {
    /// The dataset holding the query and database sequences (required).
    pub fn dataset(mut self, dataset: &Dataset) -> Self {
        self.dataset = Some(dataset.clone());
        self
    }

    /// The query sequence's name (required).
    pub fn query(mut self, name: impl Into<String>) -> Self {
        self.query = Some(name.into());
        self
    }

    /// Several query sequences instead of one (replacing [`query`](Self::query)): each is
    /// sampled on its own and their frames are queried as one set, in the order given, so
    /// that the database is indexed once; [`StudyResult::queries`] names each frame's
    /// sequence, from which [`StudyResult::for_query_sequence`] splits the measures.
    pub fn queries<I, S>(mut self, names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut names: Vec<String> = names.into_iter().map(Into::into).collect();
        if !names.is_empty() {
            self.query = Some(names.remove(0));
        }
        self.extra_queries = names;
        self
    }

    /// The database sequences' names, concatenated in this order (required).
    pub fn database<I, S>(mut self, names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.database = names.into_iter().map(Into::into).collect();
        self
    }

    /// Adds rows from spec strings (`SPEC` or `LABEL=SPEC`, see [`StudyRow`]); parsed by
    /// [`build`](Self::build).
    pub fn preprocessors<I, S>(mut self, specs: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.row_texts.extend(specs.into_iter().map(Into::into));
        self
    }

    /// Adds parsed rows.
    pub fn rows(mut self, rows: impl IntoIterator<Item = StudyRow>) -> Self {
        self.rows.extend(rows);
        self
    }

    /// Where the vocabularies come from (required).
    pub fn vocabulary(mut self, source: VocabularySource) -> Self {
        self.vocabulary = Some(source);
        self
    }

    /// The feature extractor (default [`ExtractorChoice::default_orb`]).
    pub fn extractor(mut self, extractor: ExtractorChoice) -> Self {
        self.extractor = Some(extractor);
        self
    }

    /// Spacing of query and database frames, metres (default 2; 0 keeps every frame).
    pub fn sample_m(mut self, sample_m: f64) -> Self {
        self.sample_m = Some(sample_m);
        self
    }

    /// The sampling rule (default [`SamplingRule::NearestKept`]).
    pub fn sampling_rule(mut self, rule: SamplingRule) -> Self {
        self.sampling_rule = rule;
        self
    }

    /// Positive radii, metres, the main one first (default 25, 10, 5).
    pub fn radii(mut self, radii: impl IntoIterator<Item = f64>) -> Self {
        self.radii = Some(radii.into_iter().collect());
        self
    }

    /// The N of recall@N (default 1, 5, 10).
    pub fn top_n(mut self, n: impl IntoIterator<Item = usize>) -> Self {
        self.top_n = Some(n.into_iter().collect());
        self
    }

    /// Runs on a rayon pool of `threads` threads (default: the global pool).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = Some(threads);
        self
    }

    /// Options for translator rows (ONNX Runtime library, threads per run).
    pub fn translator_options(mut self, options: TranslatorOptions) -> Self {
        self.translator = options;
        self
    }

    /// Whether translator rows get APCE (default true).
    pub fn apce(mut self, on: bool) -> Self {
        self.apce = Some(on);
        self
    }

    /// Whether each row keeps the images of its report sheets (default true; see
    /// [`pictures`](super::pictures)): a few dozen frames preprocessed once more per row.
    pub fn pictures(mut self, on: bool) -> Self {
        self.pictures = Some(on);
        self
    }

    /// Decoded frames are kept in memory up to this many bytes (default 4 GiB); beyond it
    /// they are decoded again for each row.
    pub fn memory_budget(mut self, bytes: u64) -> Self {
        self.memory_budget = Some(bytes);
        self
    }

    /// Checks the settings, loads and samples the sequences and computes the ground truth
    /// (no image is decoded yet).
    ///
    /// Errors: [`Error::InvalidParameter`] for a missing dataset, query, database, vocabulary
    /// or row, a bad spec, duplicate row labels, a query sequence that is also a database
    /// sequence, bad radii, N or spacing; dataset errors for unknown sequences; an
    /// [`Error::Empty`] when sampling leaves no query or no database frame.
    pub fn build(self) -> Result<Study> {
        let dataset = self
            .dataset
            .ok_or_else(|| Error::param("dataset", "no dataset given"))?;
        let query_name = self
            .query
            .ok_or_else(|| Error::param("query", "no query sequence given"))?;
        if self.database.is_empty() {
            return Err(Error::param("database", "no database sequence given"));
        }
        let vocabulary = self.vocabulary.ok_or_else(|| {
            Error::param("vocabulary", "give a vocabulary file or a training set")
        })?;
        let mut rows = self.rows;
        for t in &self.row_texts {
            rows.push(t.parse()?);
        }
        check_rows(&rows)?;
        let sample_m = self.sample_m.unwrap_or(DEFAULT_SAMPLE_M);
        let radii = self.radii.unwrap_or_else(|| DEFAULT_RADII.to_vec());
        let mut top_n = self.top_n.unwrap_or_else(|| DEFAULT_TOP_N.to_vec());
        top_n.sort_unstable();
        top_n.dedup();
        if top_n.is_empty() || top_n[0] == 0 {
            return Err(Error::param("top_n", "give at least one N, each ≥ 1"));
        }
        if self.threads == Some(0) {
            return Err(Error::param("threads", "must be ≥ 1"));
        }
        if let VocabularySource::Train(t) = &vocabulary {
            if t.sequences.is_empty() {
                return Err(Error::param("train-seq", "no training sequence given"));
            }
            if t.max_frames == Some(0) {
                return Err(Error::param("max_frames", "must be ≥ 1"));
            }
        }

        let query_fulls = std::iter::once(&query_name)
            .chain(&self.extra_queries)
            .map(|n| dataset.sequence(n))
            .collect::<Result<Vec<_>>>()?;
        let db_full = self
            .database
            .iter()
            .map(|n| dataset.sequence(n))
            .collect::<Result<Vec<_>>>()?;
        for q in &query_fulls {
            if let Some(d) = db_full.iter().find(|d| d.root == q.root) {
                return Err(Error::param(
                    "database",
                    format!("{} is both a query and a database sequence", d.name),
                ));
            }
        }
        for (i, q) in query_fulls.iter().enumerate() {
            if query_fulls[..i].iter().any(|p| p.root == q.root) {
                return Err(Error::param(
                    "query",
                    format!("{} is given twice as a query sequence", q.name),
                ));
            }
        }
        let sampled = query_fulls
            .iter()
            .map(|q| q.sample_by_distance(sample_m, self.sampling_rule))
            .collect::<Result<Vec<_>>>()?;
        let query_sequence_of: Vec<String> = sampled
            .iter()
            .flat_map(|q| std::iter::repeat_n(q.name.clone(), q.len()))
            .collect();
        let query_frames_before_sampling = query_fulls.iter().map(Sequence::len).sum();
        let mut query = sampled[0].clone();
        if sampled.len() > 1 {
            query.name = sampled
                .iter()
                .map(|q| q.name.as_str())
                .collect::<Vec<_>>()
                .join("+");
            query.frames = sampled
                .iter()
                .flat_map(|q| q.frames.iter().cloned())
                .collect();
        }
        let database = db_full
            .iter()
            .map(|s| s.sample_by_distance(sample_m, self.sampling_rule))
            .collect::<Result<Vec<_>>>()?;
        if query.is_empty() {
            return Err(Error::Empty(format!(
                "query sequence {} has no frame",
                query.name
            )));
        }
        if database.iter().all(Sequence::is_empty) {
            return Err(Error::Empty("the database sequences have no frame".into()));
        }
        let db_refs: Vec<&Sequence> = database.iter().collect();
        let ground_truth = GroundTruth::from_sequences(&db_refs, &query, &radii)?;

        let training_frames = match &vocabulary {
            VocabularySource::Train(t) => {
                let mut frames = Vec::new();
                for s in &t.sequences {
                    frames.extend(
                        s.sample_by_distance(t.sample_m, SamplingRule::NearestKept)?
                            .frames,
                    );
                }
                if let Some(cap) = t.max_frames {
                    frames = spread(frames, cap);
                }
                if frames.is_empty() {
                    return Err(Error::Empty("the training sequences have no frame".into()));
                }
                frames
            }
            _ => Vec::new(),
        };

        Ok(Study {
            sthereo_valley: is_sthereo_valley_split(
                &query.name,
                &database.iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
            ),
            dataset_root: dataset.root().to_path_buf(),
            query_frames_before_sampling,
            query_sequence_of,
            database_frames_before_sampling: db_full.iter().map(Sequence::len).sum(),
            query,
            database,
            ground_truth,
            rows,
            vocabulary,
            training_frames,
            extractor: self.extractor.unwrap_or_else(ExtractorChoice::default_orb),
            sample_m,
            sampling_rule: self.sampling_rule,
            top_n,
            threads: self.threads,
            translator: self.translator,
            apce: self.apce.unwrap_or(true),
            pictures: self.pictures.unwrap_or(true),
            memory_budget: self.memory_budget.unwrap_or(DEFAULT_MEMORY_BUDGET),
        })
    }
}

/// At most `cap` of `items`, evenly spread (first kept; index `⌊i·n/cap⌋`).
fn spread<T: Clone>(items: Vec<T>, cap: usize) -> Vec<T> {
    let n = items.len();
    if n <= cap {
        return items;
    }
    (0..cap).map(|i| items[i * n / cap].clone()).collect()
}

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

/// Decoded frames, or their references when they do not fit the memory budget.
enum Frames<'a> {
    InMemory(Vec<ThermalFrame>),
    OnDisk(&'a [FrameRef]),
}

impl Frames<'_> {
    fn len(&self) -> usize {
        match self {
            Frames::InMemory(v) => v.len(),
            Frames::OnDisk(v) => v.len(),
        }
    }

    /// Frame `i` (decoded now when the frames are on disk).
    fn get(&self, i: usize) -> Result<std::borrow::Cow<'_, ThermalFrame>> {
        match self {
            Frames::InMemory(v) => Ok(std::borrow::Cow::Borrowed(&v[i])),
            Frames::OnDisk(v) => Ok(std::borrow::Cow::Owned(v[i].load()?)),
        }
    }

    /// `f` on every frame in parallel, results in frame order.
    fn par_map<T: Send>(
        &self,
        f: impl Fn(usize, &ThermalFrame) -> Result<T> + Sync + Send,
    ) -> Result<Vec<T>> {
        match self {
            Frames::InMemory(v) => v.par_iter().enumerate().map(|(i, fr)| f(i, fr)).collect(),
            Frames::OnDisk(v) => v
                .par_iter()
                .enumerate()
                .map(|(i, r)| f(i, &r.load()?))
                .collect(),
        }
    }
}

/// Decodes `refs` if their estimated size (the first frame's size × count) fits `budget`
/// (which it then reduces), else leaves them on disk.
fn load_frames<'a>(
    refs: &'a [FrameRef],
    budget: &mut u64,
    counter: &StageCounter<'_>,
) -> Result<Frames<'a>> {
    let Some(first) = refs.first() else {
        return Ok(Frames::InMemory(Vec::new()));
    };
    let f0 = first.load()?;
    let estimate = (f0.counts().len() as u64 * 2 + 64) * refs.len() as u64;
    if estimate > *budget {
        counter.add(refs.len() as u64);
        return Ok(Frames::OnDisk(refs));
    }
    *budget -= estimate;
    counter.add(1);
    let mut frames = vec![f0];
    frames.extend(
        refs[1..]
            .par_iter()
            .map(|r| {
                let f = r.load();
                counter.add(1);
                f
            })
            .collect::<Result<Vec<_>>>()?,
    );
    Ok(Frames::InMemory(frames))
}

/// APCE of the translator rows run so far, by model and style.
type ApceMemo = std::collections::HashMap<String, Apce>;

/// What the feature pass gives for one frame.
struct FrameOutput {
    bow: BowVector,
    features: usize,
    preprocess: Duration,
    extract: Duration,
    /// (min-max original, translation) for APCE.
    apce_pair: Option<(GrayImage, GrayImage)>,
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
    pub fn run(&self, progress: &dyn StudyProgress) -> Result<StudyResult> {
        match self.threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::param("threads", e.to_string()))?
                .install(|| self.run_inner(progress)),
            None => self.run_inner(progress),
        }
    }

    fn run_inner(&self, progress: &dyn StudyProgress) -> Result<StudyResult> {
        let start = Instant::now();
        let db_refs: Vec<FrameRef> = self
            .database
            .iter()
            .flat_map(|s| s.frames.iter().cloned())
            .collect();
        let db_sequence_of: Vec<&str> = self
            .database
            .iter()
            .flat_map(|s| std::iter::repeat_n(s.name.as_str(), s.len()))
            .collect();

        let mut budget = self.memory_budget;
        let t = Instant::now();
        let counter = StageCounter::start(
            progress,
            None,
            StudyStage::LoadFrames,
            (db_refs.len() + self.query.len()) as u64,
        );
        let db_frames = load_frames(&db_refs, &mut budget, &counter)?;
        let query_frames = load_frames(&self.query.frames, &mut budget, &counter)?;
        let load_frames_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let shared_vocabulary = match &self.vocabulary {
            VocabularySource::File(p) => Some((
                Arc::new(Vocabulary::load_any(p)?),
                VocabularyOrigin::File,
                Some(p.clone()),
            )),
            VocabularySource::Given(v) => Some((v.clone(), VocabularyOrigin::Given, None)),
            VocabularySource::Train(_) => None,
        };
        let vocabulary_s = t.elapsed().as_secs_f64();

        // Shin's database statistics need the database frames themselves.
        let needs_db_frames = self.rows.iter().any(|r| {
            matches!(
                r.spec,
                PreprocessSpec::Shin(crate::preprocess::ShinReference::Database)
            )
        });
        let db_for_reference: Vec<ThermalFrame> = match (&db_frames, needs_db_frames) {
            (Frames::OnDisk(refs), true) => {
                refs.iter().map(FrameRef::load).collect::<Result<_>>()?
            }
            _ => Vec::new(),
        };
        let reference: Vec<&ThermalFrame> = match &db_frames {
            Frames::InMemory(v) => v.iter().collect(),
            Frames::OnDisk(_) => db_for_reference.iter().collect(),
        };

        let mut training_pool: Option<Frames<'_>> = None;
        let mut apce_memo = ApceMemo::new();
        let mut rows = Vec::with_capacity(self.rows.len());
        for row in &self.rows {
            rows.push(self.run_row(
                row,
                &db_frames,
                &query_frames,
                &db_refs,
                &reference,
                shared_vocabulary.as_ref(),
                &mut training_pool,
                &mut budget,
                &mut apce_memo,
                progress,
            )?);
        }

        let info = |f: &FrameRef, seq: &str| FrameInfo {
            sequence: seq.to_string(),
            timestamp_ns: f.timestamp_ns,
            x: f.pose.x,
            y: f.pose.y,
        };
        let radii = self.ground_truth.radii().to_vec();
        Ok(StudyResult {
            settings: StudySettings {
                dataset: self.dataset_root.clone(),
                query: self.query.name.clone(),
                database: self.database.iter().map(|d| d.name.clone()).collect(),
                sthereo_valley: self.sthereo_valley,
                sample_m: self.sample_m,
                sampling_rule: format!("{:?}", self.sampling_rule),
                radii_m: radii.clone(),
                top_n: self.top_n.clone(),
                extractor: self.extractor.description.clone(),
                vocabulary: self.describe_vocabulary(),
                training: match &self.vocabulary {
                    VocabularySource::Train(t) => Some(TrainingSummary {
                        sequences: t.sequences.iter().map(|s| s.name.clone()).collect(),
                        sample_m: t.sample_m,
                        max_frames: t.max_frames,
                        frames: self.training_frames.len(),
                        params: t.params.clone(),
                        cache_dir: t.cache_dir.clone(),
                    }),
                    _ => None,
                },
                threads: rayon::current_num_threads(),
            },
            counts: StudyCounts {
                queries: self.query.len(),
                database: db_refs.len(),
                queries_without_positives: radii
                    .iter()
                    .map(|&r| {
                        self.query.len()
                            - self
                                .ground_truth
                                .queries_with_positives(r)
                                .expect("radius of the ground truth")
                    })
                    .collect(),
                query_frames_before_sampling: self.query_frames_before_sampling,
                database_frames_before_sampling: self.database_frames_before_sampling,
            },
            timings: StudyTimings {
                load_frames_s,
                vocabulary_s,
                total_s: start.elapsed().as_secs_f64(),
            },
            rows,
            queries: self
                .query
                .frames
                .iter()
                .zip(&self.query_sequence_of)
                .map(|(f, s)| info(f, s))
                .collect(),
            database: db_refs
                .iter()
                .zip(&db_sequence_of)
                .map(|(f, s)| info(f, s))
                .collect(),
        })
    }

    fn describe_vocabulary(&self) -> String {
        match &self.vocabulary {
            VocabularySource::File(p) => format!("file {}", p.display()),
            VocabularySource::Given(v) => format!(
                "given (k = {}, L = {}, {} words)",
                v.k(),
                v.depth(),
                v.word_count()
            ),
            VocabularySource::Train(t) => format!(
                "trained per row on {} frames of {} (one per {} m{}) preprocessed with the row's \
                 database-side preprocessor; k = {}, L = {}, {:?} weighting, {:?} scoring, seed {}",
                self.training_frames.len(),
                t.sequences
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" + "),
                t.sample_m,
                t.max_frames
                    .map(|m| format!(", at most {m}"))
                    .unwrap_or_default(),
                t.params.k,
                t.params.depth,
                t.params.weighting,
                t.params.scoring,
                t.params.seed
            ),
        }
    }

    /// The vocabulary of a row: the shared one, a cached one or one trained now.
    #[allow(clippy::too_many_arguments)]
    fn row_vocabulary<'a>(
        &'a self,
        row: &'a StudyRow,
        pair: &PreprocessorPair,
        db_refs: &[FrameRef],
        shared: Option<&(Arc<Vocabulary>, VocabularyOrigin, Option<PathBuf>)>,
        training_pool: &mut Option<Frames<'a>>,
        budget: &mut u64,
        progress: &dyn StudyProgress,
    ) -> Result<(Arc<Vocabulary>, VocabularyInfo)> {
        let info = |v: &Vocabulary, origin, path, frames, descriptors| VocabularyInfo {
            origin,
            path,
            k: v.k(),
            depth: v.depth(),
            words: v.word_count(),
            fingerprint: format!("{:016x}", v.fingerprint()),
            training_frames: frames,
            training_descriptors: descriptors,
        };
        if let Some((v, origin, path)) = shared {
            return Ok((v.clone(), info(v, *origin, path.clone(), None, None)));
        }
        let VocabularySource::Train(t) = &self.vocabulary else {
            unreachable!("a study without a shared vocabulary trains one");
        };
        let n_train = self.training_frames.len();
        let key = match &t.cache_dir {
            Some(_) => Some(vocab_cache::cache_key(
                &row.spec,
                db_refs,
                &self.extractor.description,
                &t.params,
                &self.training_frames,
            )?),
            None => None,
        };
        if let (Some(dir), Some(key)) = (&t.cache_dir, &key) {
            if let Some((v, path)) = vocab_cache::lookup(dir, &row.file_stem(), key) {
                let i = info(
                    &v,
                    VocabularyOrigin::Cached,
                    Some(path),
                    Some(n_train),
                    None,
                );
                return Ok((Arc::new(v), i));
            }
        }
        if training_pool.is_none() {
            let counter = StageCounter::start(
                progress,
                Some(&row.label),
                StudyStage::LoadFrames,
                n_train as u64,
            );
            *training_pool = Some(load_frames(&self.training_frames, budget, &counter)?);
        }
        let pool = training_pool.as_ref().expect("just loaded");
        let counter = StageCounter::start(
            progress,
            Some(&row.label),
            StudyStage::TrainingFeatures,
            n_train as u64,
        );
        let pre = pair.database.clone();
        let descriptors: Vec<Vec<Descriptor>> = pool.par_map(|_, frame| {
            let image = pre.apply(frame)?;
            let f = self.extractor.extractor.extract(&image)?;
            counter.add(1);
            Ok(f.descriptors)
        })?;
        let n_desc: usize = descriptors.iter().map(Vec::len).sum();
        let label = row.label.as_str();
        let sink = |p: TrainProgress| {
            progress.report(&super::progress::StudyEvent {
                row: Some(label),
                stage: match p.stage {
                    TrainStage::Clustering => StudyStage::TrainVocabulary,
                    TrainStage::Weighting => StudyStage::WeightVocabulary,
                },
                done: p.done,
                total: p.total,
            })
        };
        let v = Vocabulary::train(&descriptors, &t.params, &sink)?;
        let path = match (&t.cache_dir, &key) {
            (Some(dir), Some(key)) => Some(vocab_cache::store(dir, &row.file_stem(), key, &v)?),
            _ => None,
        };
        let i = info(
            &v,
            VocabularyOrigin::Trained,
            path,
            Some(n_train),
            Some(n_desc),
        );
        Ok((Arc::new(v), i))
    }

    /// The images of a row's sheets (see [`pictures`](super::pictures)).
    fn row_pictures(
        &self,
        pair: &PreprocessorPair,
        is_translator: bool,
        db_frames: &Frames<'_>,
        query_frames: &Frames<'_>,
        db_refs: &[FrameRef],
        results: &[Vec<Retrieval>],
    ) -> Result<RowPictures> {
        let radius_m = self.ground_truth.radii()[0];
        let distance = |q: usize, d: usize| {
            let (a, b) = (&self.query.frames[q].pose, &db_refs[d].pose);
            (a.x - b.x).hypot(a.y - b.y)
        };
        let nearest = |q: usize| {
            (0..db_refs.len())
                .min_by(|&a, &b| distance(q, a).total_cmp(&distance(q, b)))
                .expect("a study has database frames")
        };
        let db_image = |d: usize| -> Result<GrayImage> { pair.database.apply(&*db_frames.get(d)?) };
        let retrievals = spread_indices(results.len(), RETRIEVAL_EXAMPLES)
            .into_par_iter()
            .map(|q| {
                let query_image = pair.query.apply(&*query_frames.get(q)?)?;
                let top1 = match results[q].first() {
                    Some(m) => Some((
                        m.database_index,
                        distance(q, m.database_index),
                        db_image(m.database_index)?,
                    )),
                    None => None,
                };
                let n = nearest(q);
                let correct = results[q].first().is_some_and(|m| {
                    self.ground_truth
                        .positives_at(0, q)
                        .is_some_and(|p| p.binary_search(&m.database_index).is_ok())
                });
                Ok(RetrievalExample {
                    query: q,
                    query_image,
                    top1,
                    nearest: (n, distance(q, n), db_image(n)?),
                    correct,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let translations = if is_translator {
            spread_indices(results.len(), TRANSLATION_EXAMPLES)
                .into_par_iter()
                .map(|q| {
                    let frame = query_frames.get(q)?;
                    let translated = pair.query.apply(&frame)?;
                    let rows = translated.height();
                    let n = nearest(q);
                    let day = db_frames.get(n)?;
                    Ok(TranslationExample {
                        query: q,
                        night: Rescale::MinMax.apply(&frame.top_rows(rows))?,
                        translated,
                        day: Rescale::MinMax.apply(&day.top_rows(rows))?,
                        day_distance_m: distance(q, n),
                    })
                })
                .collect::<Result<Vec<_>>>()?
        } else {
            Vec::new()
        };
        Ok(RowPictures {
            radius_m,
            retrievals,
            translations,
        })
    }

    /// Preprocesses, describes and transforms every frame of `frames` with `pre`.
    fn feature_pass(
        &self,
        frames: &Frames<'_>,
        pre: &Arc<dyn Preprocessor>,
        vocabulary: &Vocabulary,
        keep_apce: bool,
        counter: &StageCounter<'_>,
    ) -> Result<Vec<FrameOutput>> {
        frames.par_map(|_, frame| {
            let t = Instant::now();
            let image = pre.apply(frame)?;
            let preprocess = t.elapsed();
            let t = Instant::now();
            let f = self.extractor.extractor.extract(&image)?;
            let extract = t.elapsed();
            let bow = vocabulary.transform(&f.descriptors);
            let apce_pair = if keep_apce {
                // A model with a top crop translates the top rows only: the original is the
                // same rows, min-max normalised on their own as the model saw them.
                let original = if image.height() < frame.height() {
                    Rescale::MinMax.apply(&frame.top_rows(image.height()))?
                } else {
                    Rescale::MinMax.apply(frame)?
                };
                Some((original, image))
            } else {
                None
            };
            counter.add(1);
            Ok(FrameOutput {
                bow,
                features: f.len(),
                preprocess,
                extract,
                apce_pair,
            })
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn run_row<'a>(
        &'a self,
        row: &'a StudyRow,
        db_frames: &Frames<'_>,
        query_frames: &Frames<'_>,
        db_refs: &[FrameRef],
        reference: &[&ThermalFrame],
        shared: Option<&(Arc<Vocabulary>, VocabularyOrigin, Option<PathBuf>)>,
        training_pool: &mut Option<Frames<'a>>,
        budget: &mut u64,
        apce_memo: &mut ApceMemo,
        progress: &dyn StudyProgress,
    ) -> Result<RowResult> {
        let row_start = Instant::now();
        let mut timings = RowTimings::default();
        let label = Some(row.label.as_str());

        let t = Instant::now();
        let pair = row.spec.build(reference, &self.translator)?;
        timings.setup_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let (vocabulary, vocabulary_info) =
            self.row_vocabulary(row, &pair, db_refs, shared, training_pool, budget, progress)?;
        timings.vocabulary_s = t.elapsed().as_secs_f64();

        let is_translator = matches!(row.spec, PreprocessSpec::Translator { .. });
        let t = Instant::now();
        let counter = StageCounter::start(
            progress,
            label,
            StudyStage::DatabaseFeatures,
            db_frames.len() as u64,
        );
        let db_out = self.feature_pass(db_frames, &pair.database, &vocabulary, false, &counter)?;
        let counter = StageCounter::start(
            progress,
            label,
            StudyStage::QueryFeatures,
            query_frames.len() as u64,
        );
        // The query side of a translator row depends on its model and style only (both modes
        // translate the queries alike), so rows sharing them share their APCE.
        let apce_key = match &row.spec {
            PreprocessSpec::Translator { model, style, .. } if self.apce => {
                Some(format!("{model:?} {style:?}"))
            }
            _ => None,
        };
        let memo_apce = apce_key.as_ref().and_then(|k| apce_memo.get(k).cloned());
        let keep_apce = apce_key.is_some() && memo_apce.is_none();
        let mut q_out =
            self.feature_pass(query_frames, &pair.query, &vocabulary, keep_apce, &counter)?;
        timings.features_s = t.elapsed().as_secs_f64();
        for o in db_out.iter().chain(&q_out) {
            timings.preprocess_thread_s += o.preprocess.as_secs_f64();
            timings.extract_thread_s += o.extract.as_secs_f64();
        }

        let t = Instant::now();
        let mut db = Database::new(
            vocabulary.scoring(),
            vocabulary.word_count() as u32,
            DirectIndex::None,
        )?;
        let db_features: Vec<usize> = db_out.iter().map(|o| o.features).collect();
        for o in db_out {
            db.add(o.bow, None)?;
        }
        timings.index_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let max_n = *self.top_n.last().expect("top_n is not empty");
        let counter = StageCounter::start(progress, label, StudyStage::Query, q_out.len() as u64);
        let results: Vec<Vec<Retrieval>> = q_out
            .par_iter()
            .map(|o| {
                let r = db.query(&o.bow, max_n, None)?;
                counter.add(1);
                Ok(r.iter()
                    .map(|m| Retrieval {
                        database_index: m.entry as usize,
                        score: m.score,
                    })
                    .collect())
            })
            .collect::<Result<_>>()?;
        let higher = vocabulary.scoring().higher_is_better();
        let ranked: Vec<Vec<usize>> = results
            .iter()
            .map(|r| r.iter().map(|m| m.database_index).collect())
            .collect();
        let radii = self
            .ground_truth
            .radii()
            .iter()
            .enumerate()
            .map(|(ri, &radius)| {
                let positives: Vec<Vec<usize>> = (0..q_out.len())
                    .map(|q| {
                        self.ground_truth
                            .positives_at(ri, q)
                            .expect("query and radius in range")
                            .to_vec()
                    })
                    .collect();
                let recall = recall_at_n(&ranked, &positives, &self.top_n);
                let top1: Vec<(f64, bool)> = results
                    .iter()
                    .zip(&positives)
                    .map(|(r, pos)| match r.first() {
                        Some(m) => (m.score, pos.binary_search(&m.database_index).is_ok()),
                        None => (f64::NAN, false),
                    })
                    .collect();
                let relevant = positives.iter().filter(|p| !p.is_empty()).count();
                RadiusResult {
                    radius_m: radius,
                    recall,
                    pr: pr_curve(&top1, relevant, higher),
                }
            })
            .collect();
        timings.query_s = t.elapsed().as_secs_f64();

        let apce_result = if keep_apce {
            let t = Instant::now();
            let pairs: Vec<(GrayImage, GrayImage)> = q_out
                .iter_mut()
                .filter_map(|o| o.apce_pair.take())
                .collect();
            let counter =
                StageCounter::start(progress, label, StudyStage::Apce, pairs.len() as u64);
            let a = apce(&pairs)?;
            counter.add(pairs.len() as u64);
            timings.apce_s = t.elapsed().as_secs_f64();
            if let Some(k) = apce_key {
                apce_memo.insert(k, a.clone());
            }
            Some(a)
        } else {
            memo_apce
        };

        let pictures = if self.pictures {
            Some(self.row_pictures(
                &pair,
                is_translator,
                db_frames,
                query_frames,
                db_refs,
                &results,
            )?)
        } else {
            None
        };

        let mean = |v: &mut dyn Iterator<Item = usize>, n: usize| {
            if n == 0 {
                0.0
            } else {
                v.sum::<usize>() as f64 / n as f64
            }
        };
        let features = FeatureCounts {
            mean_query: mean(&mut q_out.iter().map(|o| o.features), q_out.len()),
            mean_database: mean(&mut db_features.iter().copied(), db_features.len()),
            queries_without_features: q_out.iter().filter(|o| o.features == 0).count(),
            database_without_features: db_features.iter().filter(|&&n| n == 0).count(),
            queries_without_results: results.iter().filter(|r| r.is_empty()).count(),
        };
        timings.total_s = row_start.elapsed().as_secs_f64();
        Ok(RowResult {
            label: row.label.clone(),
            spec: row.spec_text.clone(),
            query_preprocessor: pair.query.name(),
            database_preprocessor: pair.database.name(),
            radii,
            apce: apce_result,
            paper: if self.sthereo_valley {
                paper_figures_for(row)
            } else {
                None
            },
            vocabulary: vocabulary_info,
            features,
            timings,
            higher_is_better: higher,
            retrievals: results,
            pictures,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_keeps_first_and_caps() {
        let v: Vec<usize> = (0..10).collect();
        assert_eq!(spread(v.clone(), 4), vec![0, 2, 5, 7]);
        assert_eq!(spread(v.clone(), 20), v);
    }

    #[test]
    fn orb_description_names_the_selection() {
        let d = describe_orb("native ORB", &OrbParams::orbslam_defaults());
        assert!(
            d.contains("1000 features") && d.contains("ORB-SLAM2"),
            "{d}"
        );
    }
}
