//! `Database`: the keyframe database (an inverted index, optionally a direct index), as
//! DBoW2's `TemplatedDatabase`, bit-identical scores.

use std::path::PathBuf;
use std::sync::{Arc, RwLock, RwLockReadGuard, RwLockWriteGuard};

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use thermal_vpr::bow::{BowVector, FeatureVector};
use thermal_vpr::database::{Database, DirectIndex};
use thermal_vpr::vocabulary::Vocabulary;

use crate::arrays::{descriptors_from_array, ranked, Ranked, RankedBatch};
use crate::bow::{PyBowVector, PyFeatureVector};
use crate::errors::{invalid, OrRaise};
use crate::parse;
use crate::vocabulary::PyVocabulary;

/// A keyframe database over one vocabulary.
///
/// Entries get consecutive ids from 0 (`add` returns it); `query` returns the `top_n` best
/// entries as two arrays, ids (`uint32`) and scores (`float64`), best first. With
/// `direct_index_levels`, each entry also keeps its feature vector at that many levels above
/// the words (for guided matching). Queries from several Python threads run at once (the
/// GIL is released); `add` and `remove` wait for running queries.
#[pyclass(name = "Database", module = "thermal_vpr", frozen)]
pub struct PyDatabase {
    pub(crate) vocabulary: Arc<Vocabulary>,
    pub(crate) inner: RwLock<Database>,
}

/// A BoW vector argument: a `BowVector`, or an image's `(N, 32) uint8` descriptors (then
/// transformed with the vocabulary, with its feature vector when `levels` is given).
pub fn bow_argument(
    py: Python<'_>,
    vocabulary: &Vocabulary,
    value: &Bound<'_, PyAny>,
    levels: Option<u32>,
) -> PyResult<(BowVector, Option<FeatureVector>)> {
    if let Ok(b) = value.cast::<PyBowVector>() {
        return Ok((b.get().inner.clone(), None));
    }
    let d = descriptors_from_array(value).map_err(|_| {
        invalid(
            "bow",
            "expected a BowVector or an (N, 32) uint8 descriptor array",
        )
    })?;
    Ok(py.detach(|| match levels {
        Some(l) => {
            let (b, f) = vocabulary.transform_with_direct_index(&d, l);
            (b, Some(f))
        }
        None => (vocabulary.transform(&d), None),
    }))
}

impl PyDatabase {
    pub(crate) fn new_from(vocabulary: Arc<Vocabulary>, db: Database) -> Self {
        Self {
            vocabulary,
            inner: RwLock::new(db),
        }
    }

    /// The database, shared (waits for a running `add` or `remove`).
    pub(crate) fn read(&self) -> PyResult<RwLockReadGuard<'_, Database>> {
        self.inner
            .read()
            .map_err(|_| PyRuntimeError::new_err("the database lock is poisoned"))
    }

    fn write(&self) -> PyResult<RwLockWriteGuard<'_, Database>> {
        self.inner
            .write()
            .map_err(|_| PyRuntimeError::new_err("the database lock is poisoned"))
    }
}

#[pymethods]
impl PyDatabase {
    #[new]
    #[pyo3(signature = (vocabulary, direct_index_levels = None))]
    fn new(vocabulary: &PyVocabulary, direct_index_levels: Option<u32>) -> PyResult<Self> {
        let direct = match direct_index_levels {
            Some(l) => DirectIndex::Levels(l),
            None => DirectIndex::None,
        };
        let db = Database::for_vocabulary(&vocabulary.inner, direct).or_raise()?;
        Ok(Self::new_from(vocabulary.inner.clone(), db))
    }

    /// Adds an entry and returns its id. `bow` is a `BowVector` (with its `features`, a
    /// `FeatureVector`, when the database keeps a direct index), or an image's descriptors,
    /// transformed here. `label` (for example the image's path) is stored with it.
    #[pyo3(signature = (bow, features = None, label = None))]
    fn add(
        &self,
        py: Python<'_>,
        bow: &Bound<'_, PyAny>,
        features: Option<PyRef<'_, PyFeatureVector>>,
        label: Option<String>,
    ) -> PyResult<u32> {
        let levels = match self.read()?.direct_index() {
            DirectIndex::Levels(l) => Some(l),
            DirectIndex::None => None,
        };
        let (bow, derived) = bow_argument(py, &self.vocabulary, bow, levels)?;
        let features = features.map(|f| f.inner.clone()).or(derived);
        py.detach(|| -> PyResult<u32> {
            let mut db = self.write()?;
            let id = db.add(bow, features).or_raise()?;
            if let Some(l) = label {
                db.set_label(id, l).or_raise()?;
            }
            Ok(id)
        })
    }

    /// Removes an entry (its id is never reused).
    fn remove(&self, py: Python<'_>, id: u32) -> PyResult<()> {
        py.detach(|| self.write()?.remove(id).or_raise())
    }

    /// The `top_n` entries most similar to `bow` (a `BowVector`, or an image's descriptors),
    /// best first, as `(ids, scores)`: a `uint32` and a `float64` array. With `max_id`, only
    /// entries with id ≤ `max_id` are considered.
    #[pyo3(signature = (bow, top_n = 5, max_id = None))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        bow: &Bound<'py, PyAny>,
        top_n: usize,
        max_id: Option<u32>,
    ) -> PyResult<Ranked<'py>> {
        let results = if let Ok(b) = bow.cast::<PyBowVector>() {
            let b = b.get();
            py.detach(|| self.read()?.query(&b.inner, top_n, max_id).or_raise())?
        } else {
            let (b, _) = bow_argument(py, &self.vocabulary, bow, None)?;
            py.detach(|| self.read()?.query(&b, top_n, max_id).or_raise())?
        };
        Ok(ranked(py, &results))
    }

    /// Queries many vectors at once, in parallel: `(ids, scores)`, two `(len(bows), top_n)`
    /// arrays (`int64` and `float64`), row i for `bows[i]`, padded with -1 and NaN where a
    /// query has fewer than `top_n` results.
    #[pyo3(signature = (bows, top_n = 5, max_id = None))]
    fn query_batch<'py>(
        &self,
        py: Python<'py>,
        bows: Vec<Bound<'py, PyAny>>,
        top_n: usize,
        max_id: Option<u32>,
    ) -> PyResult<RankedBatch<'py>> {
        let queries: Vec<BowVector> = bows
            .iter()
            .map(|b| bow_argument(py, &self.vocabulary, b, None).map(|x| x.0))
            .collect::<PyResult<_>>()?;
        let results = py.detach(|| self.read()?.query_batch(&queries, top_n, max_id).or_raise())?;
        let mut ids = Array2::<i64>::from_elem((queries.len(), top_n), -1);
        let mut scores = Array2::<f64>::from_elem((queries.len(), top_n), f64::NAN);
        for (i, row) in results.iter().enumerate() {
            for (j, r) in row.iter().enumerate() {
                ids[[i, j]] = i64::from(r.entry);
                scores[[i, j]] = r.score;
            }
        }
        Ok((ids.into_pyarray(py), scores.into_pyarray(py)))
    }

    /// Saves atomically, recording the vocabulary's fingerprint (and the labels and the
    /// pipeline, in the file's manifest).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let fp = self.vocabulary.fingerprint();
        py.detach(|| self.read()?.save(&path, fp).or_raise())
    }

    /// Loads a database saved with the same vocabulary (another one is refused with
    /// `VocabularyMismatchError`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf, vocabulary: &PyVocabulary) -> PyResult<Self> {
        let v = vocabulary.inner.clone();
        let db = py
            .detach(|| Database::load(&path, Some(v.fingerprint())))
            .or_raise()?;
        Ok(Self::new_from(v, db))
    }

    /// The label stored with entry `id` (`None` when it has none).
    fn label(&self, id: u32) -> PyResult<Option<String>> {
        Ok(self.read()?.label(id).map(str::to_string))
    }

    /// Stores `label` with entry `id`.
    fn set_label(&self, id: u32, label: String) -> PyResult<()> {
        self.write()?.set_label(id, label).or_raise()
    }

    /// The BoW vector of entry `id` (`None` when there is no such entry).
    fn entry_bow(&self, id: u32) -> PyResult<Option<PyBowVector>> {
        Ok(self
            .read()?
            .entry_bow(id)
            .map(|b| PyBowVector { inner: b.clone() }))
    }

    /// The feature vector of entry `id` (`None` without a direct index or such an entry).
    fn feature_vector(&self, id: u32) -> PyResult<Option<PyFeatureVector>> {
        Ok(self
            .read()?
            .feature_vector(id)
            .map(|f| PyFeatureVector { inner: f.clone() }))
    }

    /// The pipeline recorded in the file's manifest (what `tvpr index` or
    /// `Pipeline.index` used), as a dict, or `None`.
    #[getter]
    fn pipeline<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match self.read()?.pipeline() {
            None => Ok(None),
            Some(spec) => Ok(Some(crate::json::to_python(py, spec)?)),
        }
    }

    /// The id the next `add` will return.
    #[getter]
    fn next_id(&self) -> PyResult<u32> {
        Ok(self.read()?.next_id())
    }

    /// The scoring of the queries (the vocabulary's).
    #[getter]
    fn scoring(&self) -> PyResult<&'static str> {
        Ok(parse::scoring_name(self.read()?.scoring()))
    }

    fn __contains__(&self, id: u32) -> PyResult<bool> {
        Ok(self.read()?.contains(id))
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(self.read()?.len())
    }

    fn __repr__(&self) -> PyResult<String> {
        let db = self.read()?;
        Ok(format!(
            "Database({} entries, {} words, scoring={:?})",
            db.len(),
            db.word_count(),
            parse::scoring_name(db.scoring())
        ))
    }
}
