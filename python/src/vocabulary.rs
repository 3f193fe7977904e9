//! `Vocabulary`: the hierarchical k-means vocabulary tree (DBoW2's `TemplatedVocabulary`).

use std::path::PathBuf;
use std::sync::Arc;

use numpy::PyArray1;
use pyo3::prelude::*;
use thermal_vpr::features::Descriptor;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::VocabularyFormat;

use crate::arrays::{descriptors_from_array, vec_to_array};
use crate::bow::{PyBowVector, PyFeatureVector};
use crate::errors::{invalid, OrRaise};
use crate::parse;
use crate::progress::PyProgress;

/// A vocabulary tree of k branches and L levels, with a weight per word, scored with one of
/// DBoW2's scorings. Train one from your descriptors, or load one in any of the field's
/// formats (native `.tvv`, `ORBvoc.txt`, ORB-SLAM3 `.bin`, DBoW2 YAML, DBoW3, fbow).
#[pyclass(name = "Vocabulary", module = "thermal_vpr", frozen)]
pub struct PyVocabulary {
    pub(crate) inner: Arc<Vocabulary>,
}

/// A vocabulary format by name ([`VocabularyFormat`]'s names in any case, and the aliases
/// its `FromStr` takes: `txt`, `bin`, `yaml`, ...), or `None`.
fn parse_format(format: Option<&str>) -> PyResult<Option<VocabularyFormat>> {
    format.map(str::parse).transpose().or_raise()
}

#[pymethods]
impl PyVocabulary {
    /// Trains a vocabulary by hierarchical k-medians on binary descriptors (DBoW2's
    /// `create`, k-means++ seeding), weighting words by `weighting` (`tf-idf`, `tf`, `idf`
    /// or `binary`) with IDF over the training images, scored by `scoring`.
    ///
    /// `descriptors` is one `(N_i, 32) uint8` array per training image (the IDF counts
    /// images). The result depends only on the descriptors, the parameters and `seed`.
    #[staticmethod]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    #[pyo3(signature = (descriptors, k = 10, L = 5, weighting = "tf-idf", scoring = "l1", seed = 0, *, progress = None))]
    fn train(
        py: Python<'_>,
        descriptors: &Bound<'_, PyAny>,
        k: u32,
        L: u32,
        weighting: &str,
        scoring: &str,
        seed: u64,
        progress: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if descriptors.hasattr("ndim")? {
            return Err(invalid(
                "descriptors",
                "give a list with one (N, 32) uint8 array per training image, not one array \
                 (the IDF weights count the images a word occurs in)",
            ));
        }
        let images: Vec<Vec<Descriptor>> = descriptors
            .try_iter()?
            .map(|d| descriptors_from_array(&d?))
            .collect::<PyResult<_>>()?;
        let params = TrainParams {
            k,
            depth: L,
            weighting: parse::weighting(weighting)?,
            scoring: parse::scoring(scoring)?,
            seed,
            ..TrainParams::default()
        };
        let reporter = PyProgress::new(py, progress)?;
        let result = py.detach(|| Vocabulary::train(&images, &params, &reporter));
        reporter.finish(py)?;
        Ok(Self {
            inner: Arc::new(result.or_raise()?),
        })
    }

    /// Loads a vocabulary in any format of the field, told by its content, never by the
    /// file name: the native format (`.tvv`), ORB-SLAM's `ORBvoc.txt`, ORB-SLAM3's binary
    /// `.bin`, DBoW2's YAML, DBoW3's binary (uncompressed) and fbow's binary, each also
    /// inside gzip (`.gz`), tar or `.tar.gz`. `format` (`"native"`, `"orbvoc"`,
    /// `"orbslam3-bin"`, `"dbow2-yaml"`, `"dbow3"`, `"fbow"`) reads it as that format instead,
    /// for content that does not show its format.
    #[staticmethod]
    #[pyo3(signature = (path, format = None))]
    fn load(py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<Self> {
        let format = parse_format(format)?;
        let v = py
            .detach(|| Vocabulary::load_as(&path, format))
            .or_raise()?;
        Ok(Self { inner: Arc::new(v) })
    }

    /// Saves atomically (a temporary file, then a rename) in `format`: `"native"`,
    /// `"orbvoc"` (ORBvoc.txt text) or `"orbslam3-bin"` (ORB-SLAM3's binary). Left out, the
    /// extension decides where it names one of them (`.tvv`, `.txt`, `.bin`), and any other
    /// name gets the native format.
    #[pyo3(signature = (path, format = None))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<()> {
        let format = parse_format(format)?
            .or_else(|| VocabularyFormat::from_extension(&path))
            .unwrap_or(VocabularyFormat::Native);
        py.detach(|| self.inner.save_as(&path, format)).or_raise()
    }

    /// The BoW vector of an image's descriptors (`(N, 32) uint8`) and its feature vector at
    /// `levels_up` levels above the words (DBoW2's `transform(features, v, fv, levelsup)`;
    /// ORB-SLAM uses 4): `(BowVector, FeatureVector)`.
    #[pyo3(signature = (descriptors, levels_up = 4))]
    fn transform(
        &self,
        py: Python<'_>,
        descriptors: &Bound<'_, PyAny>,
        levels_up: u32,
    ) -> PyResult<(PyBowVector, PyFeatureVector)> {
        let d = descriptors_from_array(descriptors)?;
        let (bow, fv) = py.detach(|| self.inner.transform_with_direct_index(&d, levels_up));
        Ok((PyBowVector { inner: bow }, PyFeatureVector { inner: fv }))
    }

    /// The BoW vector alone of an image's descriptors (`(N, 32) uint8`; DBoW2's
    /// `transform(features, v)`).
    fn bow(&self, py: Python<'_>, descriptors: &Bound<'_, PyAny>) -> PyResult<PyBowVector> {
        let d = descriptors_from_array(descriptors)?;
        let bow = py.detach(|| self.inner.transform(&d));
        Ok(PyBowVector { inner: bow })
    }

    /// The word id of each descriptor (`(N, 32) uint8` in, `(N,) uint32` out).
    fn quantise<'py>(
        &self,
        py: Python<'py>,
        descriptors: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let d = descriptors_from_array(descriptors)?;
        let words: Vec<u32> = py.detach(|| d.iter().map(|x| self.inner.quantise(x)).collect());
        Ok(vec_to_array(py, words))
    }

    /// Every word's weight (`float64`, indexed by word id; 0 for a stopped word).
    #[getter]
    fn word_weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_array(py, self.inner.word_weights().to_vec())
    }

    /// The branching factor k.
    #[getter]
    fn k(&self) -> u32 {
        self.inner.k()
    }

    /// The depth L.
    #[getter]
    #[allow(non_snake_case)]
    fn L(&self) -> u32 {
        self.inner.depth()
    }

    /// The number of words (leaves).
    #[getter]
    fn word_count(&self) -> usize {
        self.inner.word_count()
    }

    /// The weighting (`tf-idf`, `tf`, `idf` or `binary`).
    #[getter]
    fn weighting(&self) -> &'static str {
        parse::weighting_name(self.inner.weighting())
    }

    /// The scoring (`l1`, `l2`, `chi2`, `kl`, `bhattacharyya` or `dot`).
    #[getter]
    fn scoring(&self) -> &'static str {
        parse::scoring_name(self.inner.scoring())
    }

    /// A stable 64-bit hash of the vocabulary's content (databases record it to refuse
    /// another vocabulary).
    #[getter]
    fn fingerprint(&self) -> u64 {
        self.inner.fingerprint()
    }

    fn __len__(&self) -> usize {
        self.inner.word_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Vocabulary(k={}, L={}, words={}, weighting={:?}, scoring={:?})",
            self.inner.k(),
            self.inner.depth(),
            self.inner.word_count(),
            parse::weighting_name(self.inner.weighting()),
            parse::scoring_name(self.inner.scoring())
        )
    }
}
