//! [`StudyBuilder`]: checks a study's settings, loads and samples its sequences and computes
//! the ground truth.

use super::sources::{ExtractorChoice, VocabularySource};
use super::{Study, DEFAULT_MEMORY_BUDGET, DEFAULT_SAMPLE_M, DEFAULT_TOP_N};
use crate::dataset::{Dataset, GroundTruth, SamplingRule, Sequence, DEFAULT_RADII};
use crate::error::{Error, Result};
use crate::eval::paper::is_sthereo_valley_split;
use crate::eval::row::{check_rows, StudyRow};
use crate::preprocess::TranslatorOptions;

/// Builds a [`Study`]; see the [module docs](super).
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_keeps_first_and_caps() {
        let v: Vec<usize> = (0..10).collect();
        assert_eq!(spread(v.clone(), 4), vec![0, 2, 5, 7]);
        assert_eq!(spread(v.clone(), 20), v);
    }
}
