//! The evaluation: `Study` (the paper's Table 1 protocol over a dataset folder), its
//! `StudyResult`, and the `recall_at_n` and `pr_curve` measures on arrays.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use thermal_vpr::dataset::Dataset;
use thermal_vpr::eval::{
    render_report, render_table, split_row_list, write_outputs, Study, StudyResult, TrainingSet,
    VocabularySource,
};
use thermal_vpr::pipeline::PipelineSpec;
use thermal_vpr::preprocess::TranslatorOptions;
use thermal_vpr::vocabulary::TrainParams;

use crate::arrays::vec_to_array;
use crate::errors::{invalid, OrRaise};
use crate::json::to_python;
use crate::progress::PyProgress;
use crate::vocabulary::PyVocabulary;

/// Registers the evaluation's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyStudy>()?;
    m.add_class::<PyStudyResult>()?;
    m.add_function(wrap_pyfunction!(recall_at_n, m)?)?;
    m.add_function(wrap_pyfunction!(pr_curve, m)?)?;
    Ok(())
}

/// The paper's Table 1 study on a dataset folder (STheReO layout or the generic one): one
/// row per preprocessor, each with top-N recall within each radius, the top-1
/// precision–recall curve and its AUC (and APCE for translator rows).
///
/// `dataset` is the dataset root; `query` the query sequence (e.g. `valley_evening`) and
/// `database` the database sequences, concatenated in order. `preprocess` lists the rows'
/// spec strings (`LABEL=SPEC` names a row). The vocabulary is `vocabulary` (a `Vocabulary`
/// or a file) shared by every row, or one per row trained on `train_sequences` (of
/// `train_dataset`, by default `dataset`) with the row's database-side preprocessor, cached
/// in `cache_dir`. Frames are kept one per `sample_m` metres. Build it, then `run()`.
#[pyclass(name = "Study", module = "thermal_vpr.eval", frozen)]
pub struct PyStudy {
    inner: Study,
}

#[pymethods]
impl PyStudy {
    #[new]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    #[pyo3(signature = (dataset, query, database, preprocess = vec!["minmax".to_string()], *, vocabulary = None, train_sequences = None, train_dataset = None, k = 10, L = 5, seed = 0, train_sample_m = 2.0, train_max_frames = None, cache_dir = None, sample_m = 2.0, radii = vec![25.0, 10.0, 5.0], top_n = vec![1, 5, 10], features = 1000, mode = "orbslam", threads = None, apce = true, onnxruntime = None, translation_cache = None))]
    fn new(
        py: Python<'_>,
        dataset: PathBuf,
        query: String,
        database: Vec<String>,
        preprocess: Vec<String>,
        vocabulary: Option<&Bound<'_, PyAny>>,
        train_sequences: Option<Vec<String>>,
        train_dataset: Option<PathBuf>,
        k: u32,
        L: u32,
        seed: u64,
        train_sample_m: f64,
        train_max_frames: Option<usize>,
        cache_dir: Option<PathBuf>,
        sample_m: f64,
        radii: Vec<f64>,
        top_n: Vec<usize>,
        features: usize,
        mode: &str,
        threads: Option<usize>,
        apce: bool,
        onnxruntime: Option<PathBuf>,
        translation_cache: Option<PathBuf>,
    ) -> PyResult<Self> {
        let mut rows = Vec::new();
        for p in &preprocess {
            rows.extend(split_row_list(p).or_raise()?);
        }
        thermal_vpr::eval::row::check_rows(&rows).or_raise()?;
        let source =
            match (vocabulary, train_sequences) {
                (Some(_), Some(_)) => {
                    return Err(invalid(
                        "vocabulary",
                        "give a vocabulary or train_sequences, not both",
                    ))
                }
                (Some(v), None) => {
                    if let Ok(v) = v.cast::<PyVocabulary>() {
                        VocabularySource::Given(Arc::clone(&v.get().inner))
                    } else {
                        VocabularySource::File(v.extract::<PathBuf>().map_err(|_| {
                            invalid("vocabulary", "expected a Vocabulary or a path")
                        })?)
                    }
                }
                (None, names) => {
                    let train = match &train_dataset {
                        Some(p) => py.detach(|| Dataset::open(p)).or_raise()?,
                        None => py.detach(|| Dataset::open(&dataset)).or_raise()?,
                    };
                    let names: Vec<String> = match names {
                        Some(n) => n,
                        None => thermal_vpr::eval::paper::PAPER_TRAINING_SEQUENCES
                            .iter()
                            .filter(|n| train.resolve(n).is_ok())
                            .map(|n| n.to_string())
                            .collect(),
                    };
                    if names.is_empty() {
                        return Err(invalid(
                            "vocabulary",
                            "the dataset has no kaist_morning/afternoon/evening to train on: give \
                         a vocabulary or train_sequences",
                        ));
                    }
                    let params = TrainParams {
                        k,
                        depth: L,
                        seed,
                        ..TrainParams::default()
                    };
                    let mut set = py
                        .detach(|| TrainingSet::from_dataset(&train, &names))
                        .or_raise()?
                        .with_params(params)
                        .with_sample_m(train_sample_m)
                        .with_max_frames(train_max_frames);
                    if let Some(c) = cache_dir {
                        set = set.with_cache_dir(c);
                    }
                    VocabularySource::Train(set)
                }
            };
        let spec = PipelineSpec {
            features,
            selection: mode.parse().or_raise()?,
            ..PipelineSpec::default()
        };
        let extractor = thermal_vpr::eval::ExtractorChoice {
            extractor: spec.build_extractor().or_raise()?,
            description: thermal_vpr::eval::describe_orb("native ORB", &spec.orb_params()),
        };
        let data = py.detach(|| Dataset::open(&dataset)).or_raise()?;
        let mut builder = Study::builder()
            .dataset(&data)
            .query(query)
            .database(database)
            .rows(rows)
            .vocabulary(source)
            .extractor(extractor)
            .sample_m(sample_m)
            .radii(radii)
            .top_n(top_n)
            .apce(apce)
            .translator_options(TranslatorOptions {
                onnxruntime,
                cache_dir: translation_cache,
                ..TranslatorOptions::default()
            });
        if let Some(t) = threads {
            builder = builder.threads(t);
        }
        Ok(Self {
            inner: py.detach(|| builder.build()).or_raise()?,
        })
    }

    /// Runs the study (every row, in parallel where it can) and returns its `StudyResult`.
    #[pyo3(signature = (*, progress = None))]
    fn run(&self, py: Python<'_>, progress: Option<&Bound<'_, PyAny>>) -> PyResult<PyStudyResult> {
        let reporter = PyProgress::new(py, progress)?;
        let result = py.detach(|| self.inner.run(&reporter));
        reporter.finish(py)?;
        Ok(PyStudyResult {
            inner: result.or_raise()?,
        })
    }
}

/// What a study produced: per row, recall@N within each radius, the PR curve and its AUC,
/// APCE, the vocabulary and feature counts, timings and every query's retrievals.
#[pyclass(name = "StudyResult", module = "thermal_vpr.eval", frozen)]
pub struct PyStudyResult {
    inner: StudyResult,
}

#[pymethods]
impl PyStudyResult {
    /// Everything, as the dict `results.json` holds.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner)
    }

    /// One row per preprocessor, as a `thermal_vpr.eval.Table` (columns `label`, `spec`,
    /// `recall@N` at the first radius, `auc`, `apce`).
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = self.to_dict(py)?;
        py.import("thermal_vpr.eval")?
            .getattr("Table")?
            .call_method1("from_study", (d,))
    }

    /// The table as `tvpr eval` prints it (Markdown).
    fn markdown(&self) -> String {
        render_table(&self.inner)
    }

    /// The whole report (`report.md`'s Markdown).
    fn report(&self) -> String {
        render_report(&self.inner)
    }

    /// Writes `report.md`, `results.json`, `pr.png` and `retrievals/<row>.csv` into `out`;
    /// returns the paths written, as a dict.
    fn write<'py>(&self, py: Python<'py>, out: PathBuf) -> PyResult<Bound<'py, PyDict>> {
        let files = py.detach(|| write_outputs(&self.inner, &out)).or_raise()?;
        let d = PyDict::new(py);
        d.set_item("report", files.report)?;
        d.set_item("results", files.results)?;
        d.set_item("plot", files.plot)?;
        d.set_item("retrievals", files.retrievals)?;
        d.set_item("sheets", files.sheets)?;
        Ok(d)
    }

    /// Number of queries.
    #[getter]
    fn queries(&self) -> usize {
        self.inner.counts.queries
    }

    /// Number of database frames.
    #[getter]
    fn database(&self) -> usize {
        self.inner.counts.database
    }

    fn __repr__(&self) -> String {
        format!(
            "StudyResult({} rows, {} queries, {} database frames)",
            self.inner.rows.len(),
            self.inner.counts.queries,
            self.inner.counts.database
        )
    }
}

/// Recall@N (the NetVLAD convention of the paper's Table 1): the fraction of **all** queries
/// with a positive among their N best-ranked database frames (a query without any positive
/// counts as a failure).
///
/// `ranked` is, per query, its database indices best first (a 2-D integer array, negative
/// entries ignored as padding, or a list of sequences); `positives` is, per query, its
/// ground-truth positives. Returns `{N: recall}` for each N of `n`.
#[pyfunction]
#[pyo3(signature = (ranked, positives, n = vec![1, 5, 10]))]
fn recall_at_n<'py>(
    py: Python<'py>,
    ranked: &Bound<'py, PyAny>,
    positives: &Bound<'py, PyAny>,
    n: Vec<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let ranked = index_lists(py, ranked, "ranked")?;
    let positives = index_lists(py, positives, "positives")?;
    if ranked.len() != positives.len() {
        return Err(invalid(
            "positives",
            format!(
                "{} ranked lists for {} positive lists",
                ranked.len(),
                positives.len()
            ),
        ));
    }
    let r = thermal_vpr::eval::recall_at_n(&ranked, &positives, &n);
    let d = PyDict::new(py);
    for (n, v) in r.n.iter().zip(&r.recall) {
        d.set_item(n, v)?;
    }
    Ok(d)
}

/// The top-1 precision–recall curve: per query its top-1 `scores` and whether that top-1 is
/// correct (`correct`, booleans). `relevant` is the number of queries that have a positive
/// (default: all of them); `higher_is_better` is false for KL-type scores. Returns a dict
/// with `threshold`, `precision` and `recall` arrays (strictest threshold first) and `auc`
/// (trapezoidal). NaN scores (no result) are never accepted.
#[pyfunction]
#[pyo3(signature = (scores, correct, relevant = None, higher_is_better = true))]
fn pr_curve<'py>(
    py: Python<'py>,
    scores: Vec<f64>,
    correct: Vec<bool>,
    relevant: Option<usize>,
    higher_is_better: bool,
) -> PyResult<Bound<'py, PyDict>> {
    if scores.len() != correct.len() {
        return Err(invalid(
            "correct",
            format!(
                "{} scores but {} correctness flags",
                scores.len(),
                correct.len()
            ),
        ));
    }
    let top1: Vec<(f64, bool)> = scores
        .iter()
        .copied()
        .zip(correct.iter().copied())
        .collect();
    let c = thermal_vpr::eval::pr_curve(&top1, relevant.unwrap_or(scores.len()), higher_is_better);
    let d = PyDict::new(py);
    d.set_item(
        "threshold",
        vec_to_array(py, c.points.iter().map(|p| p.threshold).collect()),
    )?;
    d.set_item(
        "precision",
        vec_to_array(py, c.points.iter().map(|p| p.precision).collect()),
    )?;
    d.set_item(
        "recall",
        vec_to_array(py, c.points.iter().map(|p| p.recall).collect()),
    )?;
    d.set_item("auc", c.auc)?;
    Ok(d)
}

/// Lists of non-negative indices from a 2-D integer array (negatives dropped as padding) or
/// a sequence of sequences.
fn index_lists(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &'static str,
) -> PyResult<Vec<Vec<usize>>> {
    let rows: Vec<Bound<'_, PyAny>> = value
        .try_iter()
        .map_err(|_| invalid(name, "expected a sequence of index sequences"))?
        .collect::<PyResult<_>>()?;
    let np = py.import("numpy")?;
    rows.iter()
        .map(|r| {
            let ints: Vec<i64> = np
                .call_method1("asarray", (r, "int64"))
                .and_then(|a| a.call_method1("reshape", (-1,)))
                .and_then(|a| a.call_method0("tolist"))
                .and_then(|l| l.extract())
                .map_err(|_| invalid(name, "expected integer indices"))?;
            Ok(ints
                .into_iter()
                .filter(|&i| i >= 0)
                .map(|i| i as usize)
                .collect())
        })
        .collect()
}
