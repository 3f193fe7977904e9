//! `LoopDetector`: the loop-closure backend (descriptors in, verified loops out), with
//! DLoopDetector's islands or ORB-SLAM's covisibility strategy.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use thermal_vpr::loop_closure::{
    Detection, DetectionStatus, GeometricModel, KeyframeInput, LoopCandidate, LoopDetector,
    LoopDetectorParams,
};

use crate::arrays::{descriptors_from_array, keypoints_from_array, vec_to_array};
use crate::errors::{invalid, OrRaise};
use crate::vocabulary::PyVocabulary;

/// A verified loop: keyframe `query_id` closes on the older keyframe `match_id`.
///
/// `score` is the BoW score of the pair, `normalised_score` the islands strategy's
/// normalised one (else `None`), `group_score` the island's or the covisibility group's
/// score. `matches` is an `(M, 2) uint32` array of guided feature matches (query index,
/// match index), `inliers` a boolean array per match, `model` `"fundamental"` or
/// `"homography"` and `matrix` its `(3, 3)` matrix (x₁ in the query, x₂ in the match).
#[pyclass(name = "LoopCandidate", module = "thermal_vpr", frozen, get_all)]
pub struct PyLoopCandidate {
    query_id: u64,
    match_id: u64,
    score: f64,
    normalised_score: Option<f64>,
    group_score: f64,
    inlier_count: usize,
    model: &'static str,
    matches: Py<PyArray2<u32>>,
    inliers: Py<PyArray1<bool>>,
    matrix: Py<PyArray2<f64>>,
}

impl PyLoopCandidate {
    fn from_candidate(py: Python<'_>, c: LoopCandidate) -> Self {
        let (model, m) = match c.model {
            GeometricModel::Fundamental(m) => ("fundamental", m),
            GeometricModel::Homography(m) => ("homography", m),
        };
        let matrix = Array2::from_shape_fn((3, 3), |(i, j)| m[i][j]);
        let mut pairs = Array2::<u32>::zeros((c.matches.len(), 2));
        for (i, &(a, b)) in c.matches.iter().enumerate() {
            pairs[[i, 0]] = a;
            pairs[[i, 1]] = b;
        }
        Self {
            query_id: c.query_id,
            match_id: c.match_id,
            score: c.score,
            normalised_score: c.normalised_score,
            group_score: c.group_score,
            inlier_count: c.inlier_count,
            model,
            matches: pairs.into_pyarray(py).unbind(),
            inliers: vec_to_array(py, c.inliers).unbind(),
            matrix: matrix.into_pyarray(py).unbind(),
        }
    }
}

#[pymethods]
impl PyLoopCandidate {
    fn __repr__(&self) -> String {
        format!(
            "LoopCandidate(query_id={}, match_id={}, score={:.4}, inliers={}, model={:?})",
            self.query_id, self.match_id, self.score, self.inlier_count, self.model
        )
    }
}

/// The full outcome of a detection: `status` (why a loop was found or not:
/// `"loop_detected"`, `"too_soon"`, `"no_database_results"`, `"low_normalisation_factor"`,
/// `"low_scores"`, `"no_groups"`, `"no_temporal_consistency"`,
/// `"no_geometrical_consistency"`), the `candidate` (a `LoopCandidate` or `None`) and the
/// best database match before the checks (`best_match`, or `None`).
#[pyclass(name = "Detection", module = "thermal_vpr", frozen, get_all)]
pub struct PyDetection {
    status: &'static str,
    candidate: Option<Py<PyLoopCandidate>>,
    best_match: Option<u64>,
}

#[pymethods]
impl PyDetection {
    fn __repr__(&self) -> String {
        format!(
            "Detection(status={:?}, candidate={}, best_match={:?})",
            self.status,
            if self.candidate.is_some() {
                "LoopCandidate(...)"
            } else {
                "None"
            },
            self.best_match
        )
    }
}

fn status_name(s: DetectionStatus) -> &'static str {
    match s {
        DetectionStatus::LoopDetected => "loop_detected",
        DetectionStatus::TooSoon => "too_soon",
        DetectionStatus::NoDatabaseResults => "no_database_results",
        DetectionStatus::LowNormalisationFactor => "low_normalisation_factor",
        DetectionStatus::LowScores => "low_scores",
        DetectionStatus::NoGroups => "no_groups",
        DetectionStatus::NoTemporalConsistency => "no_temporal_consistency",
        DetectionStatus::NoGeometricalConsistency => "no_geometrical_consistency",
    }
}

fn detection(py: Python<'_>, d: Detection) -> PyResult<PyDetection> {
    Ok(PyDetection {
        status: status_name(d.status),
        candidate: match d.candidate {
            Some(c) => Some(Py::new(py, PyLoopCandidate::from_candidate(py, c))?),
            None => None,
        },
        best_match: d.best_match,
    })
}

/// A loop detector over one vocabulary: insert keyframes (id, timestamp, keypoints,
/// descriptors, optionally the covisible keyframes) in order and get verified loops back.
///
/// `strategy` is `"islands"` (DLoopDetector; `frequency` is the keyframe rate in Hz its time
/// windows are set from) or `"covisibility"` (ORB-SLAM's). `params`, a dict in the form of
/// the `params` property, sets every parameter instead.
#[pyclass(name = "LoopDetector", module = "thermal_vpr", frozen)]
pub struct PyLoopDetector {
    inner: Mutex<LoopDetector>,
}

impl PyLoopDetector {
    fn lock(&self) -> PyResult<MutexGuard<'_, LoopDetector>> {
        self.inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the loop detector's lock is poisoned"))
    }
}

#[pymethods]
impl PyLoopDetector {
    #[new]
    #[pyo3(signature = (vocabulary, strategy = "islands", frequency = 1.0, *, params = None))]
    fn new(
        py: Python<'_>,
        vocabulary: &PyVocabulary,
        strategy: &str,
        frequency: f64,
        params: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let p = match params {
            Some(d) => crate::json::from_python::<LoopDetectorParams>(py, d, "params")?,
            None => match strategy {
                "islands" => LoopDetectorParams::islands(frequency),
                "covisibility" => LoopDetectorParams::covisibility(),
                _ => {
                    return Err(invalid(
                        "strategy",
                        format!("{strategy:?}: expected \"islands\" or \"covisibility\""),
                    ))
                }
            },
        };
        let d = LoopDetector::new(Arc::clone(&vocabulary.inner), p).or_raise()?;
        Ok(Self {
            inner: Mutex::new(d),
        })
    }

    /// Inserts a keyframe and looks for a loop closing on an older one: the verified
    /// `LoopCandidate`, or `None`.
    ///
    /// `keypoints` is a structured array of `KEYPOINT_DTYPE` (fields `x`, `y` required;
    /// `angle` and `octave` used by the matching) or an `(N, 2)` array, `descriptors` an
    /// `(N, 32) uint8` array, index-aligned. `covisible` lists the already inserted
    /// keyframes that share map points with this one, best first (the covisibility strategy
    /// derives them from feature tracks when left out).
    #[pyo3(signature = (id, timestamp, keypoints, descriptors, covisible = None))]
    fn insert_and_detect(
        &self,
        py: Python<'_>,
        id: u64,
        timestamp: f64,
        keypoints: &Bound<'_, PyAny>,
        descriptors: &Bound<'_, PyAny>,
        covisible: Option<Vec<u64>>,
    ) -> PyResult<Option<PyLoopCandidate>> {
        let kf = keyframe(py, id, timestamp, keypoints, descriptors, covisible)?;
        let c = py.detach(|| self.lock()?.insert_and_detect(kf).or_raise())?;
        Ok(c.map(|c| PyLoopCandidate::from_candidate(py, c)))
    }

    /// As `insert_and_detect`, with the full `Detection` (why there was no loop).
    #[pyo3(signature = (id, timestamp, keypoints, descriptors, covisible = None))]
    fn insert_and_report(
        &self,
        py: Python<'_>,
        id: u64,
        timestamp: f64,
        keypoints: &Bound<'_, PyAny>,
        descriptors: &Bound<'_, PyAny>,
        covisible: Option<Vec<u64>>,
    ) -> PyResult<PyDetection> {
        let kf = keyframe(py, id, timestamp, keypoints, descriptors, covisible)?;
        let d = py.detach(|| self.lock()?.insert_and_report(kf).or_raise())?;
        detection(py, d)
    }

    /// Removes a keyframe (its id is never accepted again).
    fn remove_keyframe(&self, py: Python<'_>, id: u64) -> PyResult<()> {
        py.detach(|| self.lock()?.remove_keyframe(id).or_raise())
    }

    /// Replaces a keyframe's covisible keyframes (best first).
    fn update_covisibility(&self, py: Python<'_>, id: u64, covisible: Vec<u64>) -> PyResult<()> {
        py.detach(|| self.lock()?.update_covisibility(id, &covisible).or_raise())
    }

    /// Saves the detector's whole state atomically (its keyframes, database and strategy
    /// state), for `LoopDetector.load` with the same vocabulary.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.lock()?.save(&path).or_raise())
    }

    /// Loads a state saved by `save` (another vocabulary is refused).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf, vocabulary: &PyVocabulary) -> PyResult<Self> {
        let v = Arc::clone(&vocabulary.inner);
        let d = py.detach(|| LoopDetector::load(&path, v)).or_raise()?;
        Ok(Self {
            inner: Mutex::new(d),
        })
    }

    /// Every parameter, as a dict (the form `params=` takes).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::json::to_python(py, self.lock()?.params())
    }

    fn __contains__(&self, id: u64) -> PyResult<bool> {
        Ok(self.lock()?.contains(id))
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(self.lock()?.len())
    }

    fn __repr__(&self) -> PyResult<String> {
        Ok(format!("LoopDetector({} keyframes)", self.lock()?.len()))
    }
}

fn keyframe(
    py: Python<'_>,
    id: u64,
    timestamp: f64,
    keypoints: &Bound<'_, PyAny>,
    descriptors: &Bound<'_, PyAny>,
    covisible: Option<Vec<u64>>,
) -> PyResult<KeyframeInput> {
    let keypoints = keypoints_from_array(py, keypoints)?;
    let descriptors = descriptors_from_array(descriptors)?;
    if keypoints.len() != descriptors.len() {
        return Err(invalid(
            "descriptors",
            format!(
                "{} keypoints but {} descriptors (they must be index-aligned)",
                keypoints.len(),
                descriptors.len()
            ),
        ));
    }
    Ok(KeyframeInput {
        id,
        timestamp,
        keypoints,
        descriptors,
        covisible,
    })
}
