//! What a [`Study`](super::Study) run produces: per row, recall@N and the precision–recall
//! curve at every radius, APCE for translator rows, each query's ranked retrievals, feature
//! counts and timings; plus the settings and the frames' times and positions. Everything is
//! `serde::Serialize` (written as `results.json`).

use std::path::PathBuf;

use super::apce::Apce;
use super::paper::PaperFigures;
use super::pr::PrCurve;
use super::recall::RecallAtN;
use crate::vocabulary::TrainParams;

/// A frame of the query or database set: where it came from, when and where it was taken.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameInfo {
    /// The sequence's folder name.
    pub sequence: String,
    /// Capture time, ns.
    pub timestamp_ns: u64,
    /// Position x, metres.
    pub x: f64,
    /// Position y, metres.
    pub y: f64,
}

/// One retrieved database frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Retrieval {
    /// Index into [`StudyResult::database`].
    pub database_index: usize,
    /// Its BoW score against the query (higher is better, except under KL scoring).
    pub score: f64,
}

/// The measures of one row at one positive radius.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RadiusResult {
    /// The radius, metres.
    pub radius_m: f64,
    /// Recall at each N of the study.
    pub recall: RecallAtN,
    /// Precision–recall over the top-1 scores, with its area.
    pub pr: PrCurve,
}

impl RadiusResult {
    /// The measures at `radius_m` of ranked `retrievals` (one list per query, best first)
    /// against each query's sorted `positives`: recall@N for each N of `top_n`, and the PR
    /// curve over the top-1 scores (a query without result scores NaN, never a match), with
    /// `higher_is_better` saying which way scores rank.
    pub(crate) fn measure(
        radius_m: f64,
        retrievals: &[Vec<Retrieval>],
        positives: &[Vec<usize>],
        top_n: &[usize],
        higher_is_better: bool,
    ) -> Self {
        let ranked: Vec<Vec<usize>> = retrievals
            .iter()
            .map(|r| r.iter().map(|m| m.database_index).collect())
            .collect();
        let top1: Vec<(f64, bool)> = retrievals
            .iter()
            .zip(positives)
            .map(|(r, pos)| match r.first() {
                Some(m) => (m.score, pos.binary_search(&m.database_index).is_ok()),
                None => (f64::NAN, false),
            })
            .collect();
        let relevant = positives.iter().filter(|p| !p.is_empty()).count();
        Self {
            radius_m,
            recall: super::recall::recall_at_n(&ranked, positives, top_n),
            pr: super::pr::pr_curve(&top1, relevant, higher_is_better),
        }
    }
}

/// Where a row's vocabulary came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum VocabularyOrigin {
    /// A file given to the study (shared by every row).
    File,
    /// An in-memory vocabulary given to the study (shared by every row).
    Given,
    /// Trained for this row in this run.
    Trained,
    /// Trained for this row in an earlier run and read from the cache.
    Cached,
}

/// A row's vocabulary.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct VocabularyInfo {
    /// Where it came from.
    pub origin: VocabularyOrigin,
    /// The file it was read from or cached in, if any.
    pub path: Option<PathBuf>,
    /// Branching factor.
    pub k: u32,
    /// Depth.
    pub depth: u32,
    /// Number of words.
    pub words: usize,
    /// Its fingerprint (see [`Vocabulary::fingerprint`](crate::Vocabulary::fingerprint)).
    pub fingerprint: String,
    /// Training frames (trained or cached vocabularies).
    pub training_frames: Option<usize>,
    /// Training descriptors (vocabularies trained in this run).
    pub training_descriptors: Option<usize>,
}

/// Feature counts of a row.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FeatureCounts {
    /// Mean number of features per query frame.
    pub mean_query: f64,
    /// Mean number of features per database frame.
    pub mean_database: f64,
    /// Query frames with no feature at all.
    pub queries_without_features: usize,
    /// Database frames with no feature at all.
    pub database_without_features: usize,
    /// Queries for which the database returned nothing (no common word with any frame).
    pub queries_without_results: usize,
}

/// Wall-clock times of a row, seconds. `preprocess` and `extract` are summed over the frames
/// (thread time, so on several threads they exceed the wall time of the stage they are part
/// of); the others are wall times.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RowTimings {
    /// Building the preprocessors (loading a translator model, reference statistics).
    pub setup_s: f64,
    /// Obtaining the vocabulary: training-frame features plus clustering, or loading it.
    pub vocabulary_s: f64,
    /// Preprocessing, summed over database and query frames.
    pub preprocess_thread_s: f64,
    /// Feature extraction, summed over database and query frames.
    pub extract_thread_s: f64,
    /// Database and query frames: preprocessing, extraction and BoW transform (wall).
    pub features_s: f64,
    /// Adding the database frames to the index.
    pub index_s: f64,
    /// Querying every query and scoring (recall, PR).
    pub query_s: f64,
    /// APCE (translator rows).
    pub apce_s: f64,
    /// The whole row.
    pub total_s: f64,
}

/// The results of one row (preprocessing method).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RowResult {
    /// The row's label.
    pub label: String,
    /// Its preprocessor spec as written.
    pub spec: String,
    /// The query-side preprocessor's name.
    pub query_preprocessor: String,
    /// The database-side preprocessor's name.
    pub database_preprocessor: String,
    /// Measures at each radius, in the study's radius order (the first is the main one).
    pub radii: Vec<RadiusResult>,
    /// APCE between the min-max 8-bit original queries and their translations (translator
    /// rows only).
    pub apce: Option<Apce>,
    /// The paper's figures for this method, when the split is the paper's Valley split.
    pub paper: Option<PaperFigures>,
    /// The vocabulary used.
    pub vocabulary: VocabularyInfo,
    /// Feature counts.
    pub features: FeatureCounts,
    /// Timings.
    pub timings: RowTimings,
    /// Whether a higher BoW score is a better match (false under KL-type scoring).
    pub higher_is_better: bool,
    /// Per query, its best database frames (at most the largest N), best first.
    pub retrievals: Vec<Vec<Retrieval>>,
    /// The images of the row's report sheets, when the study kept them (never serialised).
    #[serde(skip)]
    pub pictures: Option<super::pictures::RowPictures>,
}

impl RowResult {
    /// The measures at `radius` metres, if it is one of the study's radii.
    pub fn at_radius(&self, radius: f64) -> Option<&RadiusResult> {
        self.radii.iter().find(|r| r.radius_m == radius)
    }
}

/// The training set of per-row vocabularies, as run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrainingSummary {
    /// The training sequences' folder names.
    pub sequences: Vec<String>,
    /// The training frames' spacing, metres.
    pub sample_m: f64,
    /// The cap on training frames, if any.
    pub max_frames: Option<usize>,
    /// Training frames used.
    pub frames: usize,
    /// The clustering parameters.
    pub params: TrainParams,
    /// Where trained vocabularies are cached.
    pub cache_dir: Option<PathBuf>,
}

/// The settings a study ran with.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StudySettings {
    /// The dataset root.
    pub dataset: PathBuf,
    /// The query sequence's folder name.
    pub query: String,
    /// The database sequences' folder names, in database order.
    pub database: Vec<String>,
    /// True when this is the paper's STheReO Valley split (the report shows the paper's
    /// figures).
    pub sthereo_valley: bool,
    /// Spacing of the query and database frames, metres (one frame per `sample_m` of
    /// travel).
    pub sample_m: f64,
    /// The sampling rule.
    pub sampling_rule: String,
    /// Positive radii, metres; the first is the main one.
    pub radii_m: Vec<f64>,
    /// The N of recall@N.
    pub top_n: Vec<usize>,
    /// The feature extractor.
    pub extractor: String,
    /// A description of the vocabulary source.
    pub vocabulary: String,
    /// The training set, when vocabularies are trained per row.
    pub training: Option<TrainingSummary>,
    /// Rayon threads used.
    pub threads: usize,
}

/// Counts shared by every row.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StudyCounts {
    /// Query frames.
    pub queries: usize,
    /// Database frames.
    pub database: usize,
    /// Queries with no database frame within each radius (in radius order).
    pub queries_without_positives: Vec<usize>,
    /// Frames of the query sequence before sampling.
    pub query_frames_before_sampling: usize,
    /// Frames of the database sequences before sampling.
    pub database_frames_before_sampling: usize,
}

/// Wall-clock times shared by every row, seconds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct StudyTimings {
    /// Decoding the query and database frames.
    pub load_frames_s: f64,
    /// Loading a shared vocabulary file.
    pub vocabulary_s: f64,
    /// The whole run (excluding what [`StudyBuilder::build`](super::StudyBuilder::build)
    /// did: listing sequences, sampling, ground truth).
    pub total_s: f64,
}

/// Everything a study produced.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StudyResult {
    /// The settings.
    pub settings: StudySettings,
    /// Shared counts.
    pub counts: StudyCounts,
    /// Shared timings.
    pub timings: StudyTimings,
    /// One result per row, in the order given.
    pub rows: Vec<RowResult>,
    /// The query frames, in query order.
    pub queries: Vec<FrameInfo>,
    /// The database frames, in database order.
    pub database: Vec<FrameInfo>,
}

impl StudyResult {
    /// The names of the query sequences, in query order (one for a single-query study).
    pub fn query_sequences(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for q in &self.queries {
            if names.last() != Some(&q.sequence) {
                names.push(q.sequence.clone());
            }
        }
        names
    }

    /// The result restricted to the queries of sequence `name` (of a study over several
    /// query sequences, [`StudyBuilder::queries`](super::StudyBuilder::queries)): each row's
    /// recall@N and precision–recall recomputed over those queries with the ground truth of
    /// the same radii, from the frames' positions; retrievals and query frames restricted
    /// likewise. Feature counts, APCE and timings stay those of the whole run. `None` if no
    /// query belongs to `name`.
    pub fn for_query_sequence(&self, name: &str) -> Option<StudyResult> {
        let keep: Vec<usize> = (0..self.queries.len())
            .filter(|&i| self.queries[i].sequence == name)
            .collect();
        if keep.is_empty() {
            return None;
        }
        let db: Vec<[f64; 2]> = self.database.iter().map(|f| [f.x, f.y]).collect();
        let qs: Vec<[f64; 2]> = keep
            .iter()
            .map(|&i| [self.queries[i].x, self.queries[i].y])
            .collect();
        let gt = crate::dataset::GroundTruth::new(&db, &qs, &self.settings.radii_m).ok()?;
        let mut out = self.clone();
        out.settings.query = name.to_string();
        out.queries = keep.iter().map(|&i| self.queries[i].clone()).collect();
        out.counts.queries = keep.len();
        out.counts.queries_without_positives = self
            .settings
            .radii_m
            .iter()
            .map(|&r| keep.len() - gt.queries_with_positives(r).unwrap_or(0))
            .collect();
        for row in &mut out.rows {
            let retrievals: Vec<Vec<Retrieval>> =
                keep.iter().map(|&i| row.retrievals[i].clone()).collect();
            row.radii = (0..self.settings.radii_m.len())
                .map(|ri| {
                    let positives: Vec<Vec<usize>> = (0..keep.len())
                        .map(|q| gt.positives_at(ri, q).unwrap_or(&[]).to_vec())
                        .collect();
                    RadiusResult::measure(
                        self.settings.radii_m[ri],
                        &retrievals,
                        &positives,
                        &self.settings.top_n,
                        row.higher_is_better,
                    )
                })
                .collect();
            row.retrievals = retrievals;
            // The examples of this sequence's queries, renumbered; the main radius's verdict
            // is the same as both ground truths hold every database frame.
            if let Some(p) = &mut row.pictures {
                let new_index = |q: usize| keep.binary_search(&q).ok();
                p.retrievals.retain_mut(|e| match new_index(e.query) {
                    Some(i) => {
                        e.query = i;
                        true
                    }
                    None => false,
                });
                p.translations.retain_mut(|e| match new_index(e.query) {
                    Some(i) => {
                        e.query = i;
                        true
                    }
                    None => false,
                });
            }
        }
        Some(out)
    }

    /// The row labelled `label`.
    pub fn row(&self, label: &str) -> Option<&RowResult> {
        self.rows.iter().find(|r| r.label == label)
    }
}
